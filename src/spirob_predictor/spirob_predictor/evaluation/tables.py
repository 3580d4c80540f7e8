"""The paper's Tables II-VI from results/<variant>_<scenario>/ folders, paper numbers beside ours.

A result folder is named ``<variant>_<scenario>`` (e.g. ``flow_friction_variation``,
``flow_short_history_actuation_disturbance``), or ``heldout_<variant>_<scenario>`` for a
scenario's held-out test split (a generator seed that training and selection never saw:
its own table), holds the ``metrics.json`` that
``spirob-evaluate`` writes and optionally a ``timing.json`` (Table V) with the keys of
``TIMING_KEYS``, written by training (``n_params``, ``training_min``) and by the bench
(``next_step_ms``, ``rollout_5s_s``); missing timing falls back to what spirob-evaluate
measured itself (``metrics.json["timing"]``). A folder may override its parsed name with
``"variant"`` / ``"scenario"`` keys in metrics.json.

A folder ``<variant>_s<seed>_<scenario>`` (``camera_<variant>_s<seed>``) is training seed
<seed> of that cell, one without the suffix seed 0; the seeds of a cell may lie in several
results folders (``results`` and ``results/seeds``) and must share one test split and protocol.
A cell of several seeds is their mean +/- sample sd (issue 13: three training seeds per model
in every table); one seed's number alone is one draw of initialisation, data order and selection.

Every table with a recursive horizon has the split's floor (``evaluation.floor``: the ES
of the test repeats scored against each other) and each model's ES over it; the one-step table
has none (the floor is not defined for one-step queries). The held-out tables, the final
numbers, come from a YAML file that names each row's result folders (``load_heldout_tables``):
their recipes are trials whose folders follow no registry name.

``spirob-tables --results results results/seeds --heldout-tables results/heldout_tables.yaml``
writes results/README-tables.md, ``tables.json`` (the same numbers, per seed) and
``fig_fans_side_by_side.png``.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ..variants import LABELS, names

#: Scenario folder suffixes, in table order, and their labels.
SCENARIOS: dict[str, str] = {
    "friction_variation": "Internal friction variation",
    "actuation_disturbance": "Actuation disturbances",
    "physical": "Physical robot",
}
#: The simulated scenarios (a held-out table row's one folder pattern serves both).
SIMULATED = ("friction_variation", "actuation_disturbance")
#: Variant folder prefixes and their table labels (spirob_predictor.variants).
VARIANTS: dict[str, str] = LABELS
#: Folder prefix of results on a held-out test split.
HELDOUT_PREFIX = "heldout_"
#: Folder prefix of results of the physical protocol (lab_session data through camera_node).
CAMERA_PREFIX = "camera_"
MODELS = names("model")
ABLATIONS = (*names("ablation"), "flow")
#: Rows of the held-out table, in order.
HELDOUT_VARIANTS = (*names("online"), *MODELS, *names("ablation"), *names("reference"))
#: timing.json keys: parameter count, training wall minutes, next-step latency for 64 states
#: (ms), 5-s ensemble (64 x 300) wall seconds; optional: device, solver, steps, n_samples,
#: horizon_steps (free-form, shown in a note).
TIMING_KEYS = ("n_params", "training_min", "next_step_ms", "rollout_5s_s")

# The paper's numbers (Tables II-VI), keyed [scenario][variant].
PAPER_ONE_STEP = {  # Table II: Shape (mm), ES (mm)
    "friction_variation": {"cvae": (0.645, 0.454), "diffusion": (0.461, 0.327), "flow": (0.449, 0.318)},
    "actuation_disturbance": {"cvae": (0.594, 0.459), "diffusion": (0.161, 0.111), "flow": (0.103, 0.068)},
}
PAPER_FIVE_S = {  # Table III: Shape, EE, ES, D, M90, S90
    "friction_variation": {
        "cvae": (19.244, 28.445, 15.611, 1.884, 67.0, 68.6),
        "diffusion": (14.340, 25.296, 12.407, 1.505, 73.4, 74.1),
        "flow": (13.917, 25.469, 12.048, 1.559, 80.3, 85.3)},
    "actuation_disturbance": {
        "cvae": (15.246, 22.177, 15.759, 0.375, 20.9, 28.1),
        "diffusion": (10.251, 14.045, 10.377, 0.896, 65.9, 69.6),
        "flow": (8.785, 13.438, 9.290, 1.119, 70.3, 79.0)},
}
PAPER_ABLATIONS = {  # Table IV: Shape, ES, D, S90
    "friction_variation": {"flow_short_history": (43.305, 30.707, 4.100, 90.5),
                           "flow_no_physics": (17.827, 14.968, 1.697, 57.8),
                           "flow": (13.917, 12.048, 1.559, 85.3)},
    "actuation_disturbance": {"flow_short_history": (72.366, 57.666, 3.405, 36.5),
                              "flow_no_physics": (36.665, 30.920, 1.300, 22.5),
                              "flow": (8.785, 9.290, 1.119, 79.0)},
}
PAPER_TIMING = {  # Table V (friction variation, Apple M4 Max): params (M), train min, step ms, 5-s s
    "cvae": (2.2, 30.33, 10.199, 0.390), "diffusion": (2.2, 32.37, 29.670, 8.250),
    "flow": (2.2, 30.94, 21.600, 4.940)}
PAPER_PHYSICAL = {  # Table VI, per test input 1, 2: marker RMSE, ES, D, M90, S90
    1: {"cvae": (23.10, 15.45, 4.717, 82.1, 79.5), "diffusion": (26.79, 20.81, 1.920, 57.7, 50.3),
        "flow": (16.29, 11.91, 1.648, 50.8, 45.6)},
    2: {"cvae": (38.95, 25.92, 3.780, 82.3, 86.5), "diffusion": (40.48, 31.58, 1.775, 54.6, 47.9),
        "flow": (15.86, 11.42, 1.217, 64.9, 62.9)},
}


def parse_result_name(name: str) -> tuple[str, str] | None:
    """'flow_no_physics_friction_variation' -> ('flow_no_physics', 'friction_variation');
    'camera_flow' -> ('flow', 'physical') (Table VI: the physical protocol through the camera
    pipeline); a ``heldout_`` prefix is ignored here (``collect_results`` selects on it)."""
    name = name.removeprefix(HELDOUT_PREFIX)
    if name.startswith(CAMERA_PREFIX):
        variant = name.removeprefix(CAMERA_PREFIX)
        return (variant, "physical") if variant in VARIANTS else None
    for scenario in SCENARIOS:
        if name.endswith("_" + scenario):
            variant = name[: -len(scenario) - 1]
            if variant in VARIANTS:
                return variant, scenario
    return None


@dataclass
class Result:
    """One evaluated variant on one scenario, one training seed."""

    variant: str
    scenario: str
    folder: Path
    metrics: dict
    timing: dict = field(default_factory=dict)
    seed: int = 0

    def horizon(self, key: str) -> dict:
        return self.metrics.get("mean", {}).get(key, {})


#: A training-seed suffix of a result folder's variant: ``flow_s1_friction_variation``, ``camera_cvae_s2``.
SEED_SUFFIX = re.compile(r"_s(\d+)(?=_|$)")


def split_training_seed(name: str) -> tuple[str, int]:
    """'flow_s1_friction_variation' -> ('flow_friction_variation', 1); a name without a parsable
    ``_s<seed>`` suffix is training seed 0 (make reproduce's folders)."""
    for match in SEED_SUFFIX.finditer(name):
        stripped = name[: match.start()] + name[match.end():]
        if parse_result_name(stripped) is not None:
            return stripped, int(match.group(1))
    return name, 0


@dataclass
class Replicates:
    """The training seeds of one variant on one scenario: a table cell is their mean +/- sd.

    All members were scored on one test split with one protocol (``collect_results`` checks)."""

    variant: str
    scenario: str
    members: list[Result]

    @property
    def seeds(self) -> list[int]:
        return [r.seed for r in self.members]

    @property
    def metrics(self) -> dict:
        """The first seed's metrics.json: what all seeds share (split, protocol, commands)."""
        return self.members[0].metrics

    @property
    def timing(self) -> dict:
        return self.members[0].timing

    @property
    def folder(self) -> Path:
        return self.members[0].folder

    def values(self, horizon: str, key: str) -> list:
        return [r.horizon(horizon).get(key) for r in self.members]

    def command_values(self, command: str, horizon: str, key: str) -> list:
        return [r.metrics["commands"].get(command, {}).get("metrics", {}).get(horizon, {}).get(key)
                for r in self.members]


#: metrics.json keys that must agree across the seeds of one table cell, with the value a
#: spirob-evaluate older than the key used (it did not write it).
PROTOCOL_KEYS = {"n_samples": None, "steps": None, "solver": "euler", "initial_history": "mean",
                 "observations": "links"}


def _split_of(metrics: dict) -> tuple[str, int | None]:
    """(test split folder, generator seed) a result was scored on; results older than the
    test_split record give their data folder and no seed."""
    split = metrics.get("test_split") or {"folder": metrics.get("data", "?"), "generator_seed": None}
    return str(split.get("folder")), split.get("generator_seed")


def _seed_label(seed: int | None) -> str:
    return "unrecorded" if seed is None else str(seed)


def _check_replicates(rep: Replicates) -> None:
    first = rep.members[0]
    for other in rep.members[1:]:
        if _split_of(other.metrics) != _split_of(first.metrics):
            raise ValueError(f"{first.folder} and {other.folder} (training seeds of {rep.variant} on {rep.scenario}) "
                             f"were scored on different test splits: {_split_of(first.metrics)} against "
                             f"{_split_of(other.metrics)}")
        for key, default in PROTOCOL_KEYS.items():
            mine, theirs = first.metrics.get(key, default), other.metrics.get(key, default)
            if mine != theirs:
                raise ValueError(f"{first.folder} and {other.folder} (training seeds of {rep.variant} on "
                                 f"{rep.scenario}) differ in {key}: {mine!r} against {theirs!r}")


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid JSON: {exc}") from exc


def collect_results(results_dirs: str | Path | Sequence[str | Path],
                    heldout: bool = False) -> dict[tuple[str, str], Replicates]:
    """Every <variant>[_s<seed>]_<scenario>/metrics.json under the results folders (``heldout``:
    every heldout_<variant>[_s<seed>]_<scenario>/), keyed (variant, scenario), each key's
    training seeds together (a folder without ``_s<seed>`` is seed 0)."""
    roots = [Path(results_dirs)] if isinstance(results_dirs, (str, Path)) else [Path(d) for d in results_dirs]
    found: dict[tuple[str, str], dict[int, Result]] = {}
    for root in roots:
        if not root.is_dir():
            raise FileNotFoundError(f"results folder {root} does not exist")
        for metrics_path in sorted(root.glob("*/metrics.json")):
            if metrics_path.parent.name.startswith(HELDOUT_PREFIX) != heldout:
                continue
            metrics = _read_json(metrics_path)
            name, seed = split_training_seed(metrics_path.parent.name)
            parsed = parse_result_name(name)
            variant = metrics.get("variant", parsed[0] if parsed else None)
            scenario = metrics.get("scenario", parsed[1] if parsed else None)
            if variant not in VARIANTS or scenario not in SCENARIOS:
                continue  # not a table entry (another naming scheme); left alone
            timing = dict(metrics.get("timing", {}))
            timing_path = metrics_path.parent / "timing.json"
            if timing_path.is_file():
                timing.update(_read_json(timing_path))
            seeds = found.setdefault((variant, scenario), {})
            if seed in seeds:
                raise ValueError(f"{seeds[seed].folder} and {metrics_path.parent} are both training seed {seed} of "
                                 f"{variant} on {scenario}")
            seeds[seed] = Result(variant, scenario, metrics_path.parent, metrics, timing, seed)
    out = {}
    for key, seeds in found.items():
        out[key] = Replicates(*key, [seeds[s] for s in sorted(seeds)])
        _check_replicates(out[key])
    return out


def _finite(value) -> bool:
    return value is not None and not (isinstance(value, float) and not math.isfinite(value))


def _fmt(value, digits: int) -> str:
    return f"{value:.{digits}f}" if _finite(value) else "n/a"


def mean_sd(values: Sequence) -> tuple[float, float] | None:
    """Mean and sample sd (ddof 1; 0 for one value) over training seeds; None if any seed lacks the
    value (a mean over the seeds that have it would hide the missing ones)."""
    if not values or not all(_finite(v) for v in values):
        return None
    x = np.asarray(values, dtype=float)
    return float(x.mean()), float(x.std(ddof=1)) if len(x) > 1 else 0.0


def _stat(values: Sequence, digits: int) -> str:
    """One seed, or seeds that agree exactly (a split's floor): the value; several: mean +/- sd."""
    stats = mean_sd(values)
    if stats is None:
        return "n/a"
    return _fmt(stats[0], digits) if stats[1] == 0 else f"{stats[0]:.{digits}f} ± {stats[1]:.{digits}f}"


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(header: Sequence[str], rows: list[list[str]]) -> str:
    align = ["---" if i < 3 else "---:" for i in range(len(header))]
    return "\n".join([_row(header), _row(align), *map(_row, rows)])


FIVE_S_KEYS = ("shape_mm", "ee_mm", "es_mm", "floor_es_mm", "es_to_floor", "spread_ratio", "m90_pct", "s90_pct")
FIVE_S_DIGITS = (3, 3, 3, 3, 2, 3, 1, 1)
FIVE_S_HEADER = ("Shape ↓ (mm)", "EE ↓ (mm)", "ES ↓ (mm)", "Floor (mm)", "ES / floor → 1", "D → 1",
                 "M90 → 90 %", "S90 → 90 %")


def _paper_cells(paper: Sequence[float], keys: Sequence[str], digits: Sequence[int]) -> list[str]:
    """The paper's values in a row whose columns are ``keys``: the paper reports no floor."""
    values = iter(paper)
    return ["" if k in ("floor_es_mm", "es_to_floor") else _fmt(next(values), d) for k, d in zip(keys, digits)]


def _seeds(rep: Replicates) -> str:
    """The Seeds column: how many training seeds a cell averages, and which."""
    return f"{len(rep.seeds)} ({', '.join(map(str, rep.seeds))})"


def _cells(rep: Replicates | None, horizon: str, keys: Sequence[str], digits: Sequence[int]) -> list[str]:
    """A row's Seeds column and metric cells (mean +/- sd over the seeds), or "not run"."""
    if rep is None:
        return ["", "not run", *[""] * (len(keys) - 1)]
    return [_seeds(rep), *[_stat(rep.values(horizon, k), d) for k, d in zip(keys, digits)]]


def table_one_step(results: dict) -> str:
    """Table II: one-step Shape and ES per model and scenario."""
    rows = []
    for scenario in ("friction_variation", "actuation_disturbance"):
        for variant in MODELS:
            rows.append([SCENARIOS[scenario], VARIANTS[variant], "ours",
                         *_cells(results.get((variant, scenario)), "one_step", ("shape_mm", "es_mm"), (3, 3))])
            paper = PAPER_ONE_STEP[scenario][variant]
            rows.append(["", "", "paper", "", _fmt(paper[0], 3), _fmt(paper[1], 3)])
    return _table(["Scenario", "Model", "Source", "Seeds", "Shape (mm)", "ES (mm)"], rows)


def table_five_s(results: dict, horizon: str = "5s") -> str:
    """Table III: 5-s Shape, EE, ES, D, M90, S90 per model and scenario (+ physics reference, ours only)."""
    rows = []
    for scenario in ("friction_variation", "actuation_disturbance"):
        for variant in (*MODELS, "physics"):
            rows.append([SCENARIOS[scenario], VARIANTS[variant], "ours",
                         *_cells(results.get((variant, scenario)), horizon, FIVE_S_KEYS, FIVE_S_DIGITS)])
            paper = PAPER_FIVE_S[scenario].get(variant)
            if paper:
                rows.append(["", "", "paper", "", *_paper_cells(paper, FIVE_S_KEYS, FIVE_S_DIGITS)])
    return _table(["Scenario", "Model", "Source", "Seeds", *FIVE_S_HEADER], rows)


def table_heldout(results: dict, horizon: str = "5s") -> str:
    """Table III's layout on the held-out test splits, with the split's generator seed."""
    rows = []
    for scenario in ("friction_variation", "actuation_disturbance"):
        for variant in HELDOUT_VARIANTS:
            ours = results.get((variant, scenario))
            if ours is None:
                continue
            split = ours.metrics.get("test_split") or {}
            steps = ours.metrics.get("steps") if variant != "physics" else "-"
            rows.append([SCENARIOS[scenario], VARIANTS[variant], f"{split.get('generator_seed', 'n/a')}",
                         f"{steps}", *_cells(ours, horizon, FIVE_S_KEYS, FIVE_S_DIGITS)])
    if not rows:
        return "No held-out results (results/heldout_<variant>_<scenario>/) found."
    return _table(["Scenario", "Model", "Test generator seed", "Euler steps", "Seeds", *FIVE_S_HEADER], rows)


def table_ablations(results: dict) -> str:
    """Table IV: 5-s Shape, ES, D, S90 of the conditioning ablations."""
    keys, digits = ("shape_mm", "es_mm", "floor_es_mm", "es_to_floor", "spread_ratio", "s90_pct"), (3, 3, 3, 2, 3, 1)
    rows = []
    for scenario in ("friction_variation", "actuation_disturbance"):
        for variant in ABLATIONS:
            label = "Full conditioning" if variant == "flow" else VARIANTS[variant]
            rows.append([SCENARIOS[scenario], label, "ours", *_cells(results.get((variant, scenario)), "5s", keys,
                                                                     digits)])
            paper = PAPER_ABLATIONS[scenario][variant]
            rows.append(["", "", "paper", "", *_paper_cells(paper, keys, digits)])
    return _table(["Scenario", "Variant", "Source", "Seeds", "Shape (mm)", "ES (mm)", "Floor (mm)", "ES / floor", "D",
                   "S90 (%)"], rows)


def table_timing(results: dict, scenario: str = "friction_variation") -> str:
    """Table V: parameters, training minutes, next-step ms (64 states), 5-s seconds (64 x 300); the
    first training seed's run (the seeds share the architecture; their minutes are one machine's)."""
    rows = []
    for variant in MODELS:
        ours = results.get((variant, scenario))
        t = ours.timing if ours else {}
        n_params = t.get("n_params")
        rows.append(["", VARIANTS[variant], "ours (this machine)",
                     _fmt(n_params / 1e6, 2) if n_params else "n/a", _fmt(t.get("training_min"), 2),
                     _fmt(t.get("next_step_ms"), 3), _fmt(t.get("rollout_5s_s"), 3)])
        p = PAPER_TIMING[variant]
        rows.append(["", "", "paper (M4 Max)", f"≈ {p[0]:.1f}", _fmt(p[1], 2), _fmt(p[2], 3), _fmt(p[3], 3)])
    return _table(["", "Model", "Source", "Params (M)", "Training (min)", "Next step (ms)", "Five seconds (s)"],
                  rows)


def table_physical(results: dict) -> str:
    """Table VI: physical prediction per test input (commands in label order), 5-s horizon."""
    keys, digits = ("shape_mm", "es_mm", "floor_es_mm", "es_to_floor", "spread_ratio", "m90_pct", "s90_pct"), \
        (2, 2, 2, 2, 3, 1, 1)
    rows = []
    for number in (1, 2):
        for variant in MODELS:
            ours = results.get((variant, "physical"))
            commands = sorted(ours.metrics.get("commands", {})) if ours else []
            for member in ours.members if ours else []:  # inputs are matched by position across seeds
                if sorted(member.metrics.get("commands", {})) != commands:
                    raise ValueError(f"{ours.folder} and {member.folder} (training seeds of {variant}) were scored "
                                     f"on different test inputs: {commands} against "
                                     f"{sorted(member.metrics.get('commands', {}))}")
            if len(commands) >= number:
                command = commands[number - 1]
                label = f"{number} ({command})"
                cells = [_seeds(ours), *[_stat(ours.command_values(command, "5s", k), d) for k, d in zip(keys, digits)]]
            else:
                label, cells = str(number), ["", "not run", *[""] * (len(keys) - 1)]
            rows.append([label, VARIANTS[variant], "ours", *cells])
            rows.append(["", "", "paper", "", *_paper_cells(PAPER_PHYSICAL[number][variant], keys, digits)])
    return _table(["Input", "Model", "Source", "Seeds", "RMSE (mm)", "ES (mm)", "Floor (mm)", "ES / floor", "D",
                   "M90 (%)", "S90 (%)"], rows)


@dataclass
class ManifestRow:
    """One row of a held-out table (``--heldout-tables`` YAML): a label and, per scenario, a glob
    pattern of result folders relative to the YAML file, with ``{scenario}``, ``{seed}`` (each of
    ``seeds``; none: one trained file, one member) and ``{seed_suffix}`` ("" for seed 0, else
    "_s<seed>": camera_run.sh's names). The folders one seed matches are its evaluation seeds,
    and must be exactly ``eval_seeds``: their mean is that seed's figure."""

    label: str
    folders: dict[str, str]
    seeds: list[int] | None = None
    eval_seeds: list[int] = field(default_factory=lambda: [0])

    def members(self, root: Path, scenario: str) -> list[list[dict]]:
        """Per training seed, the metrics.json of each of its evaluation seeds (checked)."""
        pattern = self.folders[scenario]
        out = []
        for seed in self.seeds if self.seeds is not None else [None]:
            glob = pattern.format(scenario=scenario, seed=seed, seed_suffix=f"_s{seed}" if seed else "")
            paths = sorted(p / "metrics.json" for p in root.glob(glob) if (p / "metrics.json").is_file())
            metrics = [_read_json(p) for p in paths]
            recorded = sorted(m.get("seed") for m in metrics)
            if recorded != sorted(self.eval_seeds):
                raise ValueError(f"{self.label!r} on {scenario}: {root / glob} holds evaluation seeds {recorded} "
                                 f"({len(paths)} results), the table says {sorted(self.eval_seeds)}")
            splits = {_split_of(m) for m in metrics}
            if len(splits) != 1:
                raise ValueError(f"{self.label!r} on {scenario}: {root / glob} spans test splits {sorted(splits)}")
            out.append(metrics)
        return out


@dataclass
class HeldoutTable:
    title: str
    note: str
    rows: list[ManifestRow]


HELDOUT_KEYS = ("shape_mm", "es_mm", "floor_es_mm", "es_to_floor", "spread_ratio", "s90_pct")
HELDOUT_DIGITS = (2, 2, 2, 2, 2, 1)
HELDOUT_HEADER = ("Shape RMSE (mm)", "ES ↓ (mm)", "Floor (mm)", "ES / floor → 1", "D → 1", "S90 → 90 %")


def load_heldout_tables(path: str | Path) -> list[HeldoutTable]:
    """The held-out tables' YAML: ``tables: [{title, note, rows: [{label, folders, seeds,
    eval_seeds}]}]``; ``folders`` is one pattern with ``{scenario}`` or a scenario -> pattern map."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"held-out tables file {path} does not exist")
    data = yaml.safe_load(path.read_text()) or {}
    tables = []
    for t in data.get("tables", []):
        rows = []
        for r in t.get("rows", []):
            unknown = set(r) - {"label", "folders", "seeds", "eval_seeds"}
            if unknown or "label" not in r or "folders" not in r:
                raise ValueError(f"{path}: a row needs label and folders (and may give seeds, eval_seeds); got "
                                 f"{sorted(r)}")
            folders = r["folders"]
            folders = {s: folders for s in SIMULATED} if isinstance(folders, str) else dict(folders)
            bad = set(folders) - set(SCENARIOS)
            if bad:
                raise ValueError(f"{path}: row {r['label']!r} names unknown scenarios {sorted(bad)}")
            rows.append(ManifestRow(r["label"], folders, r.get("seeds"), r.get("eval_seeds", [0])))
        tables.append(HeldoutTable(t.get("title", "Held-out"), t.get("note", ""), rows))
    return tables


def _steps(metrics: dict) -> str:
    """The Steps column: the sampler's steps, with the solver where it is not Euler (DDIM for diffusion)."""
    if metrics.get("model") == "physics":
        return "-"
    solver = metrics.get("solver")
    steps = str(metrics.get("steps"))
    return steps if solver in (None, "euler") or metrics.get("model") == "diffusion" else f"{solver} {steps}"


def _five_s(metrics: dict, command: str | None) -> dict:
    """One result's 5-s metrics: the mean over its commands, or one command's (Table VI's inputs)."""
    if command is None:
        return metrics["mean"]["5s"]
    if command not in metrics.get("commands", {}):
        raise ValueError(f"{metrics.get('name')}: no test input {command!r} (it has {sorted(metrics.get('commands', {}))})")
    return metrics["commands"][command]["metrics"]["5s"]


def _heldout_row(row: ManifestRow, members: list[list[dict]], scenario: str,
                 command: str | None = None) -> tuple[list[str], dict, set[float]]:
    """A row's cells (seeds, evaluation seeds, steps, the metrics as mean +/- sd over training
    seeds of each seed's mean over its evaluation seeds, per-seed ES), its numbers, and the split's
    own S90 as its results recorded it; ``members``: ``row.members`` of the scenario."""
    blocks = [[_five_s(m, command) for m in evals] for evals in members]
    per_seed = {k: [float(np.mean([b[k] for b in evals])) if all(_finite(b.get(k)) for b in evals) else None
                    for evals in blocks] for k in HELDOUT_KEYS}
    steps = sorted({_steps(m) for evals in members for m in evals})
    seeds = "file" if row.seeds is None else f"{len(row.seeds)} ({', '.join(map(str, row.seeds))})"
    evals = ", ".join(map(str, sorted(row.eval_seeds)))
    each = " / ".join(_fmt(v, 2) for v in per_seed["es_mm"]) if row.seeds is not None and len(row.seeds) > 1 else ""
    cells = [row.label, seeds, evals, "/".join(steps), *[_stat(per_seed[k], d) for k, d in
                                                           zip(HELDOUT_KEYS, HELDOUT_DIGITS)], each]
    split = _split_of(members[0][0])
    own_s90 = {round(b["floor_s90_pct"], 6) for evals in blocks for b in evals if _finite(b.get("floor_s90_pct"))}
    return cells, {"label": row.label, "scenario": scenario, "command": command,
                   "seeds": row.seeds, "eval_seeds": row.eval_seeds,
                   "test_split": {"folder": split[0], "generator_seed": split[1]}, "per_seed": per_seed,
                   "folders": [m.get("name") for evals in members for m in evals]}, own_s90


def heldout_tables_markdown(path: str | Path) -> tuple[str, list[dict]]:
    """The held-out tables of a YAML file (``load_heldout_tables``), one per table and scenario."""
    root = Path(path).parent
    parts, numbers = [], []
    for table in load_heldout_tables(path):
        parts += [f"### {table.title}", "", table.note, ""] if table.note else [f"### {table.title}", ""]
        for scenario, label in SCENARIOS.items():
            rows_here = [row for row in table.rows if scenario in row.folders]
            if not rows_here:
                continue
            loaded = [row.members(root, scenario) for row in rows_here]
            commands: list[str | None] = [None]
            if scenario == "physical":  # Table VI: one table per test input, in label order
                commands = sorted(loaded[0][0][0].get("commands", {}))
            for number, command in enumerate(commands, 1):
                heading = label if command is None else f"Test input {number} ({command})"
                rows, here, own_s90 = [], [], set()
                for row, members in zip(rows_here, loaded):
                    cells, nums, row_s90 = _heldout_row(row, members, scenario, command)
                    rows.append(cells)
                    here.append(dict(nums, table=table.title))
                    own_s90 |= row_s90
                numbers += here
                seeds = sorted({_seed_label(n["test_split"]["generator_seed"]) for n in here})
                own = f", the split's own S90 {min(own_s90):.1f} %" if len(own_s90) == 1 else ""
                ranked = sorted((stats[0], n["label"]) for n in here
                                if n["seeds"] is not None and (stats := mean_sd(n["per_seed"]["es_mm"])) is not None)
                lowest = (f"Lowest mean ES of the trained rows: {ranked[0][1]}, {ranked[0][0]:.2f} mm; next "
                          f"{ranked[1][1]}, {ranked[1][0]:.2f} mm.") if len(ranked) > 1 else ""
                parts += [f"{heading} (test split generator seed {', '.join(seeds)}{own}):", "",
                          _table(["Model", "Training seeds", "Evaluation seeds", "Steps", *HELDOUT_HEADER,
                                  "ES per training seed"], rows), "", *([lowest, ""] if lowest else [])]
    return "\n".join(parts), numbers


def single_result_markdown(metrics: dict, variant: str | None = None, scenario: str | None = None) -> str:
    """table.md of one spirob-evaluate run: Table II/III layout per command and averaged."""
    lines = [f"# {metrics.get('name', 'evaluation')}: {metrics.get('model', '?')} on `{metrics.get('data', '?')}`",
             "", f"K = {metrics.get('n_samples')} samples, dt = {metrics.get('dt', float('nan')):.5f} s, "
             f"history L = {metrics.get('history_length')}, seed {metrics.get('seed')}.", "",
             "## One step from measured histories (Table II layout)", ""]
    rows = [[label, "ours", _fmt(c["metrics"]["one_step"].get("shape_mm"), 3),
             _fmt(c["metrics"]["one_step"].get("es_mm"), 3)] for label, c in metrics["commands"].items()]
    rows.append(["mean", "ours", _fmt(metrics["mean"]["one_step"].get("shape_mm"), 3),
                 _fmt(metrics["mean"]["one_step"].get("es_mm"), 3)])
    paper1 = PAPER_ONE_STEP.get(scenario or "", {}).get(variant or "")
    if paper1:
        rows.append(["mean", "paper", _fmt(paper1[0], 3), _fmt(paper1[1], 3)])
    lines += [_table(["Command", "Source", "Shape (mm)", "ES (mm)"], rows), ""]
    horizons = [h for h in metrics["mean"] if h != "one_step"]
    lines += ["## Recursive prediction (Table III layout)", ""]
    rows = []
    for h in horizons:
        for label, c in metrics["commands"].items():
            rows.append([h, label, "ours", *[_fmt(c["metrics"][h].get(k), d) for k, d in zip(FIVE_S_KEYS, FIVE_S_DIGITS)]])
        rows.append([h, "mean", "ours", *[_fmt(metrics["mean"][h].get(k), d) for k, d in zip(FIVE_S_KEYS, FIVE_S_DIGITS)]])
    paper5 = PAPER_FIVE_S.get(scenario or "", {}).get(variant or "")
    if paper5 and "5s" in horizons:
        rows.append(["5s", "mean", "paper", *_paper_cells(paper5, FIVE_S_KEYS, FIVE_S_DIGITS)])
    lines += [_table(["Horizon", "Command", "Source", *FIVE_S_HEADER], rows), "",
              "Floor: each test repeat scored against the other repeats of its command (leave one out, same "
              "window and Energy Score); ES / floor of the mean is the mean ES over the mean floor.", ""]
    return "\n".join(lines)


def side_by_side_figure(results: dict, out_path: Path) -> Path | None:
    """Flow / CVAE / diffusion 5-s fans side by side: one row per simulated scenario (first command)."""
    from .plots import plot_fans_side_by_side

    rows, labels = [], []
    for scenario in SCENARIOS:
        row, any_found = [], False
        for variant in ("flow", "cvae", "diffusion"):
            res = results.get((variant, scenario))
            files = sorted(res.folder.glob("ensembles_*.npz")) if res else []
            if files:
                with np.load(files[0]) as data:
                    row.append((f"{files[0].stem.removeprefix('ensembles_')} ({len(data['measured'])} repeats)",
                                data["predicted"], data["measured"], data["t"]))
                any_found = True
            else:
                row.append(None)
        if any_found:
            rows.append(row)
            labels.append(SCENARIOS[scenario])
    if not rows:
        return None
    return plot_fans_side_by_side(rows, labels, ["Flow", "CVAE", "Diffusion"], out_path,
                                  "5-s predicted fans (blue, colour = time) vs measured repeats (black)")


def test_splits_line(results: dict) -> str:
    """Which test splits (and generator seeds) the results were scored on, from metrics.json."""
    seen: dict[str, set] = {}
    for r in results.values():
        folder, seed = _split_of(r.metrics)
        seen.setdefault(folder, set()).add(seed)
    parts = [f"`{folder}` (generator seed {', '.join(_seed_label(x) for x in sorted(seeds, key=str))})"
             for folder, seeds in sorted(seen.items())]
    return "Test splits: " + ("; ".join(parts) if parts else "none") + "."


def _summary(rep: Replicates) -> dict:
    """tables.json's entry of one cell: its seeds and folders, the mean over seeds, each seed's."""
    first = rep.members[0]
    mean = {h: {k: stats[0] for k in first.horizon(h) if (stats := mean_sd(rep.values(h, k))) is not None}
            for h in first.metrics.get("mean", {})}
    return {"seeds": rep.seeds, "folders": [str(r.folder) for r in rep.members], "mean": mean,
            "per_seed": [r.metrics.get("mean", {}) for r in rep.members]}


def write_tables(results_dirs: str | Path | Sequence[str | Path], out_path: str | Path, figure: bool = True,
                 heldout_tables: str | Path | None = None) -> Path:
    """All tables into one Markdown file (+ tables.json beside it and the side-by-side figure).

    ``results_dirs``: folders of <variant>[_s<seed>]_<scenario>/ results (a cell is the mean +/- sd
    of its training seeds); ``heldout_tables``: the YAML of the held-out tables
    (``load_heldout_tables``), which then replace the table of heldout_<variant>_<scenario>/ folders."""
    results = collect_results(results_dirs)
    heldout = collect_results(results_dirs, heldout=True)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    found = ", ".join(f"{v}_{s} (seeds {', '.join(map(str, r.seeds))})" for (v, s), r in sorted(results.items())) \
        or "none"
    parts = ["# The paper's tables, reproduced", "",
             "Generated by `spirob-tables`; every row marked **ours** comes from `<variant>[_s<seed>]_<scenario>/"
             "metrics.json` (spirob-evaluate) in the results folders, every row marked **paper** is copied from the "
             "paper. A cell of several training seeds (column Seeds) is their mean ± sd (sample sd). "
             f"Results found: {found}.", "",
             "## Table II: one-step prediction from measured histories", "", table_one_step(results), "",
             "## Table III: five-second recursive prediction", "", table_five_s(results), "",
             test_splits_line(results), "",
             "Floor: the ES of each test repeat scored against the other repeats of its command (leave one out, "
             "same 5-s window after the common history, same Energy Score): what a perfect model scores on the "
             "split. ES / floor: the model's mean ES over the mean floor.", "",
             "## Table IV: five-second conditioning ablations", "", table_ablations(results), "",
             "## Table V: model size and computational cost (internal friction variation)", "",
             table_timing(results), "",
             "Ours: `timing.json` (training, bench) or, where absent, the timings spirob-evaluate measured.", ""]
    if any(s == "physical" for _, s in results):
        parts += ["## Table VI: physical motion prediction (5 s)", "", table_physical(results), ""]
    heldout_numbers: list[dict] = []
    if heldout_tables is not None:
        text, heldout_numbers = heldout_tables_markdown(heldout_tables)
        parts += ["## Final numbers: held-out test splits, five-second recursive prediction", "",
                  f"From `{heldout_tables}`: each scenario's test split from a generator seed that training and "
                  "selection never saw (Table VI's: command profiles never trained on). A row's figure per training seed is its mean over the evaluation seeds "
                  "(sampling seeds) named; the cell is the mean ± sd over training seeds (\"file\": one shipped "
                  "checkpoint). The split's own S90: each test repeat inside the other repeats' ellipse, what a "
                  "perfect model's S90 is near.", "", text]
    elif heldout:
        parts += ["## Held-out test splits: five-second recursive prediction", "",
                  "`heldout_<variant>_<scenario>/`: each scenario's test split from a generator seed that "
                  "training and dev selection never saw (column 3).", "", table_heldout(heldout), "",
                  test_splits_line(heldout), ""]
    if figure:
        fig_path = out.parent / "fig_fans_side_by_side.png"
        fig = side_by_side_figure(results, fig_path)
        if fig is not None:
            parts += ["## Five-second fans side by side", "", f"![fans]({fig.name})", ""]
        elif fig_path.is_file():  # ensembles_*.npz are not versioned: keep the figure of the run that had them
            parts += ["## Five-second fans side by side", "",
                      "Drawn by the run that had the ensembles (`ensembles_*.npz` are not in the repository); "
                      "not redrawn here.", "", f"![fans]({fig_path.name})", ""]
    out.write_text("\n".join(parts))
    summary = {f"{v}_{s}": dict(_summary(r), timing=r.timing) for (v, s), r in results.items()}
    summary.update({f"{HELDOUT_PREFIX}{v}_{s}": dict(_summary(r), test_split=r.metrics.get("test_split"))
                    for (v, s), r in heldout.items()})
    if heldout_numbers:
        summary["heldout_tables"] = heldout_numbers
    (out.parent / "tables.json").write_text(json.dumps(summary, indent=2, sort_keys=True))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="spirob-tables", description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", nargs="+", default=["results"],
                        help="folders of <variant>[_s<seed>]_<scenario>/ results (e.g. results results/seeds)")
    parser.add_argument("--heldout-tables", default=None,
                        help="YAML of the held-out tables (e.g. results/heldout_tables.yaml)")
    parser.add_argument("--out", default=None, help="Markdown file (default: <first results>/README-tables.md)")
    parser.add_argument("--no-figure", action="store_true", help="skip the side-by-side fan figure")
    args = parser.parse_args(argv)
    try:
        out = write_tables(args.results, args.out or Path(args.results[0]) / "README-tables.md", not args.no_figure,
                           args.heldout_tables)
    except (FileNotFoundError, ValueError, KeyError) as exc:
        print(f"spirob-tables: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
