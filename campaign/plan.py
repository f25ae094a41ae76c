"""The points of a campaign: grid x Monte Carlo samples x replicates, seeds, models, commands.

Order: the grid axes in file order (the last one varies fastest), then the Monte Carlo sample, then
the replicate. Point ``n`` is ``p00000n``-style (``point_id``). Everything here is a pure function
of the campaign file and the config folder: the same campaign gives the same points, seeds, draws
and model keys on every machine, which is what lets a stopped campaign continue.

Seeds (``[seeds] policy``):

- ``per_point`` (default): ``derive_seed(campaign seed, point index)``, a different noise
  realisation for every point;
- ``per_replicate``: ``derive_seed(campaign seed, sample x replicates + replicate)``, the same
  noise for every grid point of one replicate (common random numbers: differences along an axis
  are not blurred by noise);
- ``fixed``: ``value`` for every point; or a ``seed`` axis: its values.

Random axes (``uniform``/``normal``) draw ``samples`` values each from numpy's PCG64 seeded with
(campaign seed, a hash of the axis name): adding an axis does not change the others' draws, and
sample k has the same value at every grid point.

Model errors: a point whose config axes change nothing (scale 1, offset 0, set to the nominal
value) runs on the campaign's model itself. Any other gets a model built from an edited copy of
the config folder, keyed by the hash of that copy, the part and the generator's sources
(``model_key``): points with the same edits share one build.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from campaign.spec import Campaign, CampaignError
from campaign.tomledit import dumps, get_path, set_path

# Files of a generated model that the plant reads (host/plant/README.md). With [model] part = "plant"
# only these come from the edited config; the controller keeps the campaign model's files.
PLANT_FILES = ("plant.json", "force_field.json", "bench_plant.json")
GEN_DIR = Path(__file__).resolve().parent.parent / "gen"


def derive_seed(campaign_seed: int, index: int) -> int:
    """A 32-bit noise seed from the campaign seed and an index (SHA-256: stable everywhere).

    >>> derive_seed(0, 0), derive_seed(0, 1), derive_seed(2024, 0)
    (415426338, 2985621246, 3041727841)
    """
    digest = hashlib.sha256(f"amb-hil campaign {campaign_seed} point {index}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


def point_id(index: int) -> str:
    """The point's name in files and the table.

    >>> point_id(7)
    'p000007'
    """
    return f"p{index:06d}"


def draws(campaign_seed: int, axis_name: str, kind: str, a: float, b: float, samples: int) -> list[float]:
    """Monte Carlo values of one random axis (deterministic in the campaign seed and the axis name)."""
    stream = int.from_bytes(hashlib.sha256(axis_name.encode()).digest()[:8], "little")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([campaign_seed, stream])))
    values = rng.uniform(a, b, samples) if kind == "uniform" else rng.normal(a, b, samples)
    return [float(v) for v in values]


def format_arg(value: Any) -> str:
    """A value as a hil_bench argument: ints as ints, floats in their shortest exact form.

    >>> format_arg(3000), format_arg(0.1), format_arg(1e-05)
    ('3000', '0.1', '1e-05')
    """
    if isinstance(value, bool):
        raise TypeError("no boolean option values")
    if isinstance(value, float):
        return repr(value)
    return str(value)


def sources_hash(folder: Path = GEN_DIR) -> str:
    """SHA-256 over the generator's Python sources: a changed generator never reuses a cached model."""
    h = hashlib.sha256()
    for p in sorted(folder.glob("*.py")):
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


@dataclass
class ModelVariant:
    """One model a point runs on: the campaign's (``key == "base"``) or one built from edited configs."""

    key: str
    edits: list[dict] = field(default_factory=list)       # [{axis, config, key, mode, value, new}]
    configs: dict[str, str] = field(default_factory=dict)  # file name -> TOML text of the edited copy
    part: str = "plant"


@dataclass
class Point:
    index: int
    id: str
    axes: dict[str, Any]
    sample: int | None
    replicate: int | None
    seed: int
    args: list[str]          # hil_bench arguments, without the model and the report
    model: ModelVariant
    fingerprint: str = ""

    def record(self) -> dict:
        """What the plan file keeps of the point."""
        return {"id": self.id, "index": self.index, "axes": self.axes, "sample": self.sample,
                "replicate": self.replicate, "seed": self.seed, "args": self.args,
                "model_key": self.model.key, "fingerprint": self.fingerprint}


def _fitted_parameters(model_dir: Path) -> dict[str, float]:
    path = model_dir / "rotor.json"
    try:
        params = json.loads(path.read_text())["parameters"]
    except (OSError, ValueError, KeyError, TypeError):
        raise CampaignError(path, "parameters", "cannot read the nominal rotor calibration (needed to keep it "
                                                "under a rotor.toml model error; rebuild the model, or set "
                                                "[model] refit = true)") from None
    return {k: float(v) for k, v in params.items()}


def _freeze_rotor_fit(doc: dict, fitted: dict[str, float], where: Path) -> None:
    """Replace every ``fit = true`` parameter by the nominal model's fitted value (no new fit)."""
    params = doc.get("parameters", {})
    for name, raw in list(params.items()):
        if isinstance(raw, dict) and raw.get("fit") is True:
            if name not in fitted:
                raise CampaignError(where, f"parameters.{name}", "the nominal model's rotor.json has no fitted value "
                                                                 "for it (rebuild the model from this config)")
            params[name] = fitted[name]


def _edited_value(mode: str, nominal: Any, value: Any) -> Any:
    if mode == "set":
        return value
    if mode == "scale":
        out = nominal * value
    else:
        out = nominal + value
    return float(out) if isinstance(out, float) or isinstance(nominal, float) else out


def make_points(c: Campaign, config_dir: Path | None = None, model_dir: Path | None = None) -> list[Point]:
    """Every point of campaign ``c``. ``config_dir``/``model_dir`` (default: the campaign's) are the
    folders the model errors edit and the nominal calibration is read from."""
    config_dir = Path(config_dir or c.config_dir)
    model_dir = Path(model_dir or c.model)
    grid_axes = [a for a in c.axes if not a.random]
    random_axes = [a for a in c.axes if a.random]
    drawn = {a.name: draws(c.seed, a.name, a.draw[0], a.draw[1], a.draw[2], c.samples) for a in random_axes}

    base_docs: dict[str, dict] = {}
    base_texts: dict[str, str] = {}
    fitted: dict[str, float] | None = None
    gen_hash = ""
    if c.config_axes:
        for p in sorted(config_dir.glob("*.toml")):
            base_texts[p.name] = p.read_text()
            base_docs[p.name] = tomllib.loads(base_texts[p.name])
        gen_hash = sources_hash()
    variants: dict[str, ModelVariant] = {}

    def model_for(values: dict[str, Any]) -> ModelVariant:
        edits = []
        changed: set[str] = set()
        for a in c.config_axes:
            nominal = get_path(base_docs[a.config], a.key)
            new = _edited_value(a.mode, nominal, values[a.name])
            edits.append({"axis": a.name, "config": a.config, "key": a.key, "mode": a.mode,
                          "value": values[a.name], "nominal": nominal, "new": new})
            if new != nominal or type(new) is not type(nominal):
                changed.add(a.config)
        if not changed:
            return variants.setdefault("base", ModelVariant(key="base"))
        docs = {name: copy.deepcopy(base_docs[name]) for name in changed}
        if "rotor.toml" in docs and not c.refit:
            nonlocal fitted
            if fitted is None:
                fitted = _fitted_parameters(model_dir)
            _freeze_rotor_fit(docs["rotor.toml"], fitted, config_dir / "rotor.toml")
        for e in edits:
            if e["config"] in docs:
                set_path(docs[e["config"]], e["key"], e["new"])
        texts = dict(base_texts)
        for name, doc in docs.items():
            texts[name] = dumps(doc)
        h = hashlib.sha256()
        h.update(f"part={c.model_part}\0gen={gen_hash}\0".encode())
        for name in sorted(texts):
            h.update(name.encode() + b"\0" + texts[name].encode() + b"\0")
        key = h.hexdigest()[:20]
        if key not in variants:
            variants[key] = ModelVariant(key=key, edits=edits, configs=texts, part=c.model_part)
        return variants[key]

    fixed_args: list[str] = ["--scenario", c.scenario]
    from campaign.spec import OPTIONS
    for name, value in c.options.items():
        fixed_args += [OPTIONS[name][0], format_arg(value)]
    fixed_args += list(c.flags)

    points: list[Point] = []
    index = 0
    grids = itertools.product(*[a.values for a in grid_axes]) if grid_axes else [()]
    for combo in grids:
        for sample in range(c.samples) if c.samples else [None]:
            for replicate in range(c.replicates):
                values: dict[str, Any] = {}
                gi = iter(combo)
                for a in c.axes:
                    values[a.name] = drawn[a.name][sample] if a.random else next(gi)
                if c.seed_policy == "axis":
                    seed = int(values["seed"])
                elif c.seed_policy == "fixed":
                    seed = int(c.fixed_seed)
                elif c.seed_policy == "per_replicate":
                    seed = derive_seed(c.seed, (sample or 0) * c.replicates + replicate)
                else:
                    seed = derive_seed(c.seed, index)
                args = list(fixed_args)
                for a in c.axes:
                    if a.kind == "option" and a.name != "seed":
                        args += [a.flag, format_arg(values[a.name])]
                args += ["--seed", str(seed)]
                variant = model_for(values) if c.config_axes else variants.setdefault("base", ModelVariant("base"))
                p = Point(index=index, id=point_id(index), axes=values,
                          sample=sample, replicate=replicate if c.replicates > 1 else None,
                          seed=seed, args=args, model=variant)
                p.fingerprint = fingerprint(p)
                points.append(p)
                index += 1
    for p in points:
        for v in p.axes.values():
            if isinstance(v, float) and not math.isfinite(v):
                raise CampaignError(c.path, "axes", f"point {p.id}: a value is not finite")
    return points


def fingerprint(p: Point) -> str:
    """What makes a point's run: its arguments and its model (a changed campaign changes it)."""
    # Not the model key itself: it hashes the generator's sources too, and a changed generator
    # should rebuild the remaining points' models, not make the campaign a different one.
    model = "base" if p.model.key == "base" else {"part": p.model.part, "edits": [
        {k: e[k] for k in ("config", "key", "mode", "new")} for e in p.model.edits]}
    blob = json.dumps({"args": p.args, "model": model}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
