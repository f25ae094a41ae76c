"""Typed, ranged argparse values and a parser whose errors are one line, for every command line of
the project (``python -m gen``, ``python -m campaign``, the scripts in scripts/).

Each value type is an object that argparse calls and that also declares itself (``kind``, ``min``,
``max``, ``unit``): tests/fuzz/cli_fuzz.py reads the declarations from the parser objects and
generates command lines from them. The rules (docs/guarantees.md, bad input):

- an integer is a decimal integer (``[+-]digits``; no float, no ``1e3``, no ``0x``, no ``_``, no
  other digits) in its range; never wrapped, never clamped;
- a number is finite (``nan``, ``inf`` and ``1e400`` are refused) and in its range;
- a path is never empty (``""`` would mean the current folder);
- a count of workers is bounded by the cores and the memory of this machine, with a line that says so;
- an option given twice is refused (argparse would silently keep the last);
- every error is one line on stderr, ``error: PROG: argument --x: problem (see PROG --help)``, exit 2.
"""
from __future__ import annotations

import argparse
import errno
import math
import os
import re
import stat
import sys
import tempfile
from pathlib import Path

_INTEGER = re.compile(r"[+-]?[0-9]+\Z")


def _show(text: str) -> str:
    """The value as it can be printed on one line."""
    shown = "".join(c if c.isprintable() else "?" for c in text)
    return repr(shown if len(shown) <= 80 else shown[:77] + "...")


class Int:
    """A decimal integer in [min, max] (None: unbounded on that side)."""

    kind = "integer"

    def __init__(self, min: int | None = None, max: int | None = None, unit: str = ""):
        self.min, self.max, self.unit = min, max, unit
        self.__name__ = "integer"

    def range_text(self) -> str:
        lo = "-inf" if self.min is None else str(self.min)
        hi = "inf" if self.max is None else str(self.max)
        return f"[{lo}, {hi}]" + (f" {self.unit}" if self.unit else "")

    def help_text(self) -> str:
        return f"integer in {self.range_text()}"

    def __call__(self, text: str) -> int:
        if not _INTEGER.match(text) or not text.isascii():
            raise argparse.ArgumentTypeError(f"{_show(text)} is not an integer (give a whole number in "
                                             f"{self.range_text()})")
        value = int(text)
        if (self.min is not None and value < self.min) or (self.max is not None and value > self.max):
            raise argparse.ArgumentTypeError(f"{value} is out of range: must be in {self.range_text()}")
        return value


class Float:
    """A finite number in its range (min_open / max_open: the bound itself excluded)."""

    kind = "number"

    def __init__(self, min: float | None = None, max: float | None = None, *, min_open: bool = False,
                 max_open: bool = False, unit: str = ""):
        self.min, self.max, self.min_open, self.max_open, self.unit = min, max, min_open, max_open, unit
        self.__name__ = "number"

    def range_text(self) -> str:
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        return (("(" if self.min_open or self.min is None else "[") + f"{lo}, {hi}" +
                (")" if self.max_open or self.max is None else "]") + (f" {self.unit}" if self.unit else ""))

    def help_text(self) -> str:
        return f"finite number in {self.range_text()}"

    def __call__(self, text: str) -> float:
        try:
            if text != text.strip() or not text.isascii() or "_" in text:
                raise ValueError
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{_show(text)} is not a number (give one in {self.range_text()})") \
                from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{_show(text)} is not a finite number (give one in "
                                             f"{self.range_text()})")
        low_ok = self.min is None or (value > self.min if self.min_open else value >= self.min)
        high_ok = self.max is None or (value < self.max if self.max_open else value <= self.max)
        if not (low_ok and high_ok):
            raise argparse.ArgumentTypeError(f"{value:g} is out of range: must be in {self.range_text()}")
        return value


class PathArg:
    """A path that is not empty. ``role``: "out" (written: a file or a folder, see ``folder``) or "in"."""

    kind = "path"

    def __init__(self, role: str = "in", folder: bool = False):
        self.role, self.folder = role, folder
        self.__name__ = "path"

    def help_text(self) -> str:
        what = "folder" if self.folder else ("file" if self.role == "out" else "regular file")
        return f"{'output' if self.role == 'out' else 'input'} {what}, not empty"

    def __call__(self, text: str) -> Path:
        if text == "":
            raise argparse.ArgumentTypeError("the path is empty (give " +
                                             ("a folder" if self.folder else "a file") + " name)")
        if "\0" in text:
            raise argparse.ArgumentTypeError(f"{_show(text)} holds a NUL character")
        path = Path(text)
        if self.role == "in" and not self.folder:
            # A FIFO or a device read as a file would block or never end: only a regular file.
            try:
                st = path.stat()
            except OSError:
                st = None   # missing: the reader says so
            if st is not None and not stat.S_ISREG(st.st_mode):
                raise argparse.ArgumentTypeError(f"{_show(text)} is not a regular file (give a file)")
        return path


class Text:
    """A value that is not empty (a name, an address)."""

    kind = "string"

    def __init__(self, what: str = "a value"):
        self.what = what
        self.__name__ = "text"

    def help_text(self) -> str:
        return "not empty"

    def __call__(self, text: str) -> str:
        if text == "":
            raise argparse.ArgumentTypeError(f"the value is empty (give {self.what})")
        return text


def memory_bytes() -> int | None:
    """Memory this machine can give (MemAvailable), or None where /proc/meminfo does not say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


class Workers(Int):
    """A count of worker processes: at least 1, at most what this machine can run at once (one per
    usable core, and ``per_worker_bytes`` of available memory each)."""

    def __init__(self, per_worker_bytes: int = 512 << 20):
        super().__init__(1, None)
        self.per_worker_bytes = per_worker_bytes

    def limit(self) -> tuple[int, str]:
        cores = usable_cores()
        memory = memory_bytes()
        by_memory = memory // self.per_worker_bytes if memory else cores
        n = max(1, min(cores, by_memory))
        why = (f"this machine has {cores} usable core{'s' if cores != 1 else ''}"
               + (f" and {memory / 2**30:.1f} GiB available ({self.per_worker_bytes >> 20} MiB a worker)"
                  if memory else ""))
        return n, why

    @property
    def max(self):  # noqa: D401 - the bound is the machine's, looked up when asked
        return self.limit()[0]

    @max.setter
    def max(self, value):
        pass

    def help_text(self) -> str:
        n, why = self.limit()
        return f"integer in [1, {n}]: {why}"

    def __call__(self, text: str) -> int:
        value = Int(1, None)(text)
        n, why = self.limit()
        if value > n:
            raise argparse.ArgumentTypeError(f"{value} workers is more than this machine can run at once: {why}; "
                                             f"give at most {n}")
        return value


class _Once(argparse.Action):
    """Stores the value, and refuses a second one (argparse would silently keep the last)."""

    def __call__(self, parser, namespace, values, option_string=None):
        seen = namespace.__dict__.setdefault("_given_once", set())
        if self.dest in seen:
            parser.error(f"argument {'/'.join(self.option_strings)}: given twice (give it once)")
        seen.add(self.dest)
        setattr(namespace, self.dest, self.const if self.nargs == 0 else values)


class _OnceTrue(_Once):
    """A flag (store_true) that is refused when given twice."""

    def __init__(self, option_strings, dest, default=False, required=False, help=None):
        super().__init__(option_strings, dest, nargs=0, const=True, default=default, required=required, help=help)


class OneLineParser(argparse.ArgumentParser):
    """argparse with a usage error on one line, options given twice refused, and every
    subparser of the same kind."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self.register("action", "store", _Once)
        self.register("action", None, _Once)
        self.register("action", "store_true", _OnceTrue)

    def add_argument(self, *args, **kwargs):
        """The value's type and range (its declaration, gen/cli_args) shown in --help after the meaning."""
        kind = kwargs.get("type")
        if hasattr(kind, "help_text") and kwargs.get("help") not in (None, argparse.SUPPRESS):
            kwargs["help"] = f"{kwargs['help']} [{kind.help_text()}]"
        return super().add_argument(*args, **kwargs)

    def add_subparsers(self, **kwargs):
        kwargs.setdefault("parser_class", type(self))
        return super().add_subparsers(**kwargs)

    def parse_args(self, args=None, namespace=None):
        ns = super().parse_args(args, namespace)
        ns.__dict__.pop("_given_once", None)
        return ns

    def error(self, message: str):
        message = " ".join(message.split())
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def output_folder(path: Path) -> str | None:
    """Creates the output folder ``path`` (and its parents); the one-line problem when it cannot be
    (a file in the way, no permission, a read-only or special file system), else None."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        return "a file is in the way (give a folder)"
    except NotADirectoryError:
        return "a part of the path is a file, not a folder (give another place)"
    except PermissionError:
        return "no permission to create the folder (choose another place)"
    except OSError as exc:
        return f"cannot create the folder ({exc.strerror or exc}; choose another place)"
    if not path.is_dir():
        return "not a folder (give a folder)"
    if not os.access(path, os.W_OK | os.X_OK):
        return "the folder is not writable (choose another place)"
    return None


def _follow_links(path: Path) -> Path:
    """The last target of the symbolic links from ``path`` (which may not exist yet)."""
    p = str(path)
    for _ in range(41):
        if not os.path.islink(p):
            return Path(p)
        link = os.readlink(p)
        p = link if os.path.isabs(link) else os.path.join(os.path.dirname(p), link)
    raise OSError(errno.ELOOP, "too many levels of symbolic links (a link loop)", str(path))


def write_output(path: Path, data: bytes | str) -> None:
    """Writes a named output file whole or not at all, never replacing what is not a regular file
    (the rules of hil_bench's outputs, host/bench/output_file.h): a symbolic link is followed and
    its target gets the output; a regular file, or a name that does not exist yet, is written to a
    temporary file beside it and renamed over it when complete; a character device or a FIFO is
    written through; anything else is refused. Raises OSError (with the file name) on any problem,
    the old file left as it was."""
    try:
        _write_output(Path(path), data.encode() if isinstance(data, str) else data)
    except OSError as exc:
        if exc.filename is None:   # os.write's: the file it failed on named, for the one line
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        raise


def _write_output(path: Path, data: bytes) -> None:
    target = _follow_links(path)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    if st is not None and (stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode)):
        fd = os.open(target, os.O_WRONLY | os.O_NOCTTY | os.O_CLOEXEC)   # never created or truncated
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)
        return
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a folder (give a file name)", str(path))
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OSError(errno.EINVAL, "not a regular file, a character device or a FIFO (choose another path)",
                      str(path))
    if st is not None:
        mode = stat.S_IMODE(st.st_mode)
    else:
        mask = os.umask(0)
        os.umask(mask)
        mode = 0o666 & ~mask
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.tmp.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def os_error_line(exc: OSError, out: Path | None = None) -> str:
    """An OSError as one line: the file, what failed, the fix. ``out``: the output folder named
    when the error has no file name (a write to a full disk)."""
    name = exc.filename if exc.filename is not None else ""
    if out is not None and (not name or exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS)):
        name = f"--out {out}"   # a full disk is where the output goes (a copy's error names its source)
    what = exc.strerror or type(exc).__name__
    return f"{name}: {what} (check the path, its permissions and the free space)" if name else \
        f"{what} (check the paths, their permissions and the free space)"


def die(prog: str, line: str, code: int = 2) -> int:
    print(f"error: {prog}: {' '.join(str(line).split())}", file=sys.stderr)
    return code
