"""Command line: ``python -m campaign run|status|plot``.

  python -m campaign run CAMPAIGN.toml --out DIR [--scheduler ADDRESS] [--workers N]
                         [--hil-bench PATH] [--model DIR] [--config-dir DIR] [--retry-failed]
                         [--progress-every N] [--no-plots] [--stall-timeout S]
  python -m campaign status DIR [--json]     # counts; rebuilds table.csv and summary.*
  python -m campaign plot DIR                # rebuilds table, summary and plots/*.png

Exit codes: 0 done, 1 some points are still to run (stopped runs, or tasks that never ran
hil_bench: their errors in DIR/errors/), 2 bad input (one line on stderr), 130 interrupted (run the
same command again to continue).
"""
from __future__ import annotations

import argparse  # noqa: F401 (the parser objects: tests/fuzz/cli_fuzz.py)
import json
import sys
from pathlib import Path

from campaign.spec import CampaignError, load_campaign
from gen.cli_args import Int, OneLineParser, PathArg, Text, Workers, os_error_line, output_folder


# A stall timeout longer than a week is a typo (it would also overflow the timers it sizes).
MAX_STALL_S = 7 * 24 * 3600


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="python -m campaign",
                     description="Campaigns of hil_bench runs on Dask: run, status, plot (docs/campaigns.md).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser("run", help="run (or continue) a campaign", description="run (or continue) a campaign")
    r.add_argument("campaign", type=PathArg("in"), help="the campaign file (TOML; examples in campaigns/)")
    r.add_argument("--out", type=PathArg("out", folder=True), required=True, help="output folder (a stopped campaign continues there)")
    r.add_argument("--scheduler", type=Text("a Dask scheduler address"), help="address of an existing Dask scheduler (default: a LocalCluster here)")
    r.add_argument("--workers", type=Workers(),
                   help="LocalCluster workers (default: the number of cores)")
    r.add_argument("--hil-bench", type=PathArg("in"), help="hil_bench to run (default: the file's, or build/hil_bench)")
    r.add_argument("--model", type=PathArg("in", folder=True), help="model folder (default: the file's, or build/model)")
    r.add_argument("--config-dir", type=PathArg("in", folder=True), help="config folder model errors edit (default: the file's, or config/)")
    r.add_argument("--retry-failed", action="store_true", help="run the failed points again")
    r.add_argument("--progress-every", type=Int(1, 10**9), default=10,
                   help="a progress line every N points when stderr is not a terminal (default 10)")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--stall-timeout", type=Int(1, MAX_STALL_S, unit="s"), default=60, metavar="S",
                   help="a worker without heartbeat for S s is taken out, a task running longer than 2 x "
                        "campaign.timeout_s + S is stalled, no worker for S s ends the run (default 60)")
    s = sub.add_parser("status", help="progress of a campaign folder; rebuilds its table and summary",
                       description="progress of a campaign folder; rebuilds its table and summary")
    s.add_argument("out", type=PathArg("in", folder=True), help="the campaign's output folder")
    s.add_argument("--json", action="store_true", help="print summary.json instead of the text")
    p = sub.add_parser("plot", help="rebuild table, summary and plots of a campaign folder",
                       description="rebuild table, summary and plots of a campaign folder")
    p.add_argument("out", type=PathArg("in", folder=True), help="the campaign's output folder")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            if args.scheduler and args.workers:
                raise CampaignError("command line", "--workers",
                                    "sizes the LocalCluster; with --scheduler the cluster brings its own workers (drop one)")
            from campaign.runner import run_campaign
            c = load_campaign(args.campaign, hil_bench=args.hil_bench, model=args.model, config_dir=args.config_dir)
            problem = output_folder(args.out)
            if problem:
                raise CampaignError(args.out, "--out", problem)
            return run_campaign(c, args.out, scheduler=args.scheduler, workers=args.workers,
                                retry_failed=args.retry_failed, progress_every=args.progress_every,
                                plots=not args.no_plots, stall_s=args.stall_timeout)
        from campaign.runner import folder_busy, load_output_campaign
        from campaign.table import rebuild, summary_text
        c = load_output_campaign(args.out)
        rows, summary = rebuild(c, args.out.resolve())
        if args.command == "status":
            if args.json:
                print(json.dumps(summary, indent=1))
            else:
                state = "a runner is working on it" if folder_busy(args.out.resolve()) else "no runner active"
                sys.stdout.write(summary_text(summary))
                print(f"{args.out}: {state}")
            return 0
        from campaign.plots import make_plots
        for path in make_plots(c, rows, args.out.resolve()):
            print(path)
        return 0
    except CampaignError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be read or written (a full disk, a device, a folder in the way)
        print(f"error: python -m campaign {args.command}: {os_error_line(exc, getattr(args, 'out', None))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `status DIR | head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
