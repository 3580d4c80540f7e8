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

Every table with a recursive horizon has the split's floor (``evaluation.floor``: the ES
of the test repeats scored against each other) and each model's ES over it; the one-step table
has none (the floor is not defined for one-step queries).

``spirob-tables --results results --out results/README-tables.md`` writes the Markdown
tables, ``tables.json`` (the same numbers) and ``fig_fans_side_by_side.png``.
"""
from __future__ import annotations

import argparse
import json
import math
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
    """One evaluated variant on one scenario."""

    variant: str
    scenario: str
    folder: Path
    metrics: dict
    timing: dict = field(default_factory=dict)

    def horizon(self, key: str) -> dict:
        return self.metrics.get("mean", {}).get(key, {})


def collect_results(results_dir: str | Path, heldout: bool = False) -> dict[tuple[str, str], Result]:
    """Every <variant>_<scenario>/metrics.json under results_dir (``heldout``: every
    heldout_<variant>_<scenario>/), keyed (variant, scenario)."""
    root = Path(results_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"results folder {root} does not exist")
    found: dict[tuple[str, str], Result] = {}
    for metrics_path in sorted(root.glob("*/metrics.json")):
        if metrics_path.parent.name.startswith(HELDOUT_PREFIX) != heldout:
            continue
        try:
            metrics = json.loads(metrics_path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{metrics_path} is not valid JSON: {exc}") from exc
        parsed = parse_result_name(metrics_path.parent.name)
        variant = metrics.get("variant", parsed[0] if parsed else None)
        scenario = metrics.get("scenario", parsed[1] if parsed else None)
        if variant not in VARIANTS or scenario not in SCENARIOS:
            continue  # not a table entry (another naming scheme); left alone
        timing = dict(metrics.get("timing", {}))
        timing_path = metrics_path.parent / "timing.json"
        if timing_path.is_file():
            try:
                timing.update(json.loads(timing_path.read_text()))
            except json.JSONDecodeError as exc:
                raise ValueError(f"{timing_path} is not valid JSON: {exc}") from exc
        found[(variant, scenario)] = Result(variant, scenario, metrics_path.parent, metrics, timing)
    return found


def _fmt(value, digits: int) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return f"{value:.{digits}f}"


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


def table_one_step(results: dict) -> str:
    """Table II: one-step Shape and ES per model and scenario."""
    rows = []
    for scenario in ("friction_variation", "actuation_disturbance"):
        for variant in MODELS:
            ours = results.get((variant, scenario))
            m = ours.horizon("one_step") if ours else {}
            rows.append([SCENARIOS[scenario], VARIANTS[variant], "ours",
                         _fmt(m.get("shape_mm"), 3) if ours else "not run", _fmt(m.get("es_mm"), 3) if ours else ""])
            paper = PAPER_ONE_STEP[scenario][variant]
            rows.append(["", "", "paper", _fmt(paper[0], 3), _fmt(paper[1], 3)])
    return _table(["Scenario", "Model", "Source", "Shape (mm)", "ES (mm)"], rows)


def table_five_s(results: dict, horizon: str = "5s") -> str:
    """Table III: 5-s Shape, EE, ES, D, M90, S90 per model and scenario (+ physics reference, ours only)."""
    rows = []
    for scenario in ("friction_variation", "actuation_disturbance"):
        for variant in (*MODELS, "physics"):
            ours = results.get((variant, scenario))
            m = ours.horizon(horizon) if ours else {}
            cells = [_fmt(m.get(k), d) for k, d in zip(FIVE_S_KEYS, FIVE_S_DIGITS)] if ours else \
                ["not run", *[""] * (len(FIVE_S_KEYS) - 1)]
            rows.append([SCENARIOS[scenario], VARIANTS[variant], "ours", *cells])
            paper = PAPER_FIVE_S[scenario].get(variant)
            if paper:
                rows.append(["", "", "paper", *_paper_cells(paper, FIVE_S_KEYS, FIVE_S_DIGITS)])
    return _table(["Scenario", "Model", "Source", *FIVE_S_HEADER], rows)


def table_heldout(results: dict, horizon: str = "5s") -> str:
    """Table III's layout on the held-out test splits, with the split's generator seed."""
    rows = []
    for scenario in ("friction_variation", "actuation_disturbance"):
        for variant in HELDOUT_VARIANTS:
            ours = results.get((variant, scenario))
            if ours is None:
                continue
            split = ours.metrics.get("test_split") or {}
            m = ours.horizon(horizon)
            steps = ours.metrics.get("steps") if variant != "physics" else "-"
            rows.append([SCENARIOS[scenario], VARIANTS[variant], f"{split.get('generator_seed', 'n/a')}",
                         f"{steps}", *[_fmt(m.get(k), d) for k, d in zip(FIVE_S_KEYS, FIVE_S_DIGITS)]])
    if not rows:
        return "No held-out results (results/heldout_<variant>_<scenario>/) found."
    return _table(["Scenario", "Model", "Test generator seed", "Euler steps", *FIVE_S_HEADER], rows)


def table_ablations(results: dict) -> str:
    """Table IV: 5-s Shape, ES, D, S90 of the conditioning ablations."""
    keys, digits = ("shape_mm", "es_mm", "floor_es_mm", "es_to_floor", "spread_ratio", "s90_pct"), (3, 3, 3, 2, 3, 1)
    rows = []
    for scenario in ("friction_variation", "actuation_disturbance"):
        for variant in ABLATIONS:
            ours = results.get((variant, scenario))
            m = ours.horizon("5s") if ours else {}
            label = "Full conditioning" if variant == "flow" else VARIANTS[variant]
            cells = [_fmt(m.get(k), d) for k, d in zip(keys, digits)] if ours else ["not run", *[""] * (len(keys) - 1)]
            rows.append([SCENARIOS[scenario], label, "ours", *cells])
            paper = PAPER_ABLATIONS[scenario][variant]
            rows.append(["", "", "paper", *_paper_cells(paper, keys, digits)])
    return _table(["Scenario", "Variant", "Source", "Shape (mm)", "ES (mm)", "Floor (mm)", "ES / floor", "D",
                   "S90 (%)"], rows)


def table_timing(results: dict, scenario: str = "friction_variation") -> str:
    """Table V: parameters, training minutes, next-step ms (64 states), 5-s seconds (64 x 300)."""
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
            m = ours.metrics["commands"][commands[number - 1]]["metrics"].get("5s", {}) \
                if len(commands) >= number else {}
            cells = [_fmt(m.get(k), d) for k, d in zip(keys, digits)] if m else ["not run", *[""] * (len(keys) - 1)]
            label = f"{number} ({commands[number - 1]})" if len(commands) >= number else str(number)
            rows.append([label, VARIANTS[variant], "ours", *cells])
            rows.append(["", "", "paper", *_paper_cells(PAPER_PHYSICAL[number][variant], keys, digits)])
    return _table(["Input", "Model", "Source", "RMSE (mm)", "ES (mm)", "Floor (mm)", "ES / floor", "D", "M90 (%)",
                   "S90 (%)"], rows)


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
        split = r.metrics.get("test_split") or {"folder": r.metrics.get("data", "?"), "generator_seed": None}
        seen.setdefault(str(split.get("folder")), set()).add(split.get("generator_seed"))
    name = lambda seed: "unrecorded" if seed is None else str(seed)  # noqa: E731
    parts = [f"`{folder}` (generator seed {', '.join(name(x) for x in sorted(seeds, key=str))})"
             for folder, seeds in sorted(seen.items())]
    return "Test splits: " + ("; ".join(parts) if parts else "none") + "."


def write_tables(results_dir: str | Path, out_path: str | Path, figure: bool = True) -> Path:
    """All tables into one Markdown file (+ tables.json beside it and the side-by-side figure)."""
    results = collect_results(results_dir)
    heldout = collect_results(results_dir, heldout=True)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    found = ", ".join(f"{v}_{s}" for v, s in sorted(results)) or "none"
    parts = ["# The paper's tables, reproduced", "",
             "Generated by `spirob-tables`; every row marked **ours** comes from `results/<variant>_<scenario>/"
             "metrics.json` (spirob-evaluate), every row marked **paper** is copied from the paper. "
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
    if heldout:
        parts += ["## Held-out test splits: five-second recursive prediction", "",
                  "`results/heldout_<variant>_<scenario>/`: each scenario's test split from a generator seed that "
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
    summary = {f"{v}_{s}": {"mean": r.metrics.get("mean", {}), "timing": r.timing} for (v, s), r in results.items()}
    summary.update({f"{HELDOUT_PREFIX}{v}_{s}": {"mean": r.metrics.get("mean", {}),
                                                "test_split": r.metrics.get("test_split")}
                    for (v, s), r in heldout.items()})
    (out.parent / "tables.json").write_text(json.dumps(summary, indent=2, sort_keys=True))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="spirob-tables", description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", default="results", help="folder of <variant>_<scenario>/ results")
    parser.add_argument("--out", default=None, help="Markdown file (default: <results>/README-tables.md)")
    parser.add_argument("--no-figure", action="store_true", help="skip the side-by-side fan figure")
    args = parser.parse_args(argv)
    try:
        out = write_tables(args.results, args.out or Path(args.results) / "README-tables.md", not args.no_figure)
    except (FileNotFoundError, ValueError) as exc:
        print(f"spirob-tables: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
