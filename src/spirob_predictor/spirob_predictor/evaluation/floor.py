"""The floor of a test split: the Energy Score that a perfect forecaster reaches.

Why: no forecaster can beat the true distribution of what the robot does next, and the other
repeats of a command are draws from it. Each repeat is scored against the OTHER repeats of its
command as if they were the ensemble (leave one out: K = N - 1 samples, the same 5-s window
after the common history, the same ``energy_score_mm``), and the N scores are averaged. The
fair Energy Score with K samples is unbiased for the score of the distribution they were drawn
from, so this is what a model that samples the true distribution would be expected to score
on the split. A model's ``es_to_floor`` (its ES over the floor) says how far it is from there.

The same leave-one-out gives the split's S90 (``floor_s90_pct`` beside ``s90_pct``): how many
of a repeat's points fall inside the Gaussian 90 % ellipse of the other repeats. The true
distribution need not be Gaussian and N - 1 repeats estimate its covariance, so this is what a
perfect model's S90 is near on the split, not 90 %: a model's S90 short of it is the model's.

The floor is defined for the recursive horizons only: a one-step query conditions on each
repeat's own measured history, and the other repeats are not draws from that conditional.

    python -m spirob_predictor.evaluation.floor results/<name> [results/<name> ...]

adds the floors to result folders written before it existed, from their recorded test split,
rollout start and horizons, and rewrites their ``table.md``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from functools import partial
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from .metrics import DEFAULT_COV_REG_MM, energy_score_mm, s90_pct

#: The fewest repeats with a floor: leaving one out must leave the two samples a fair ES needs.
MIN_REPEATS = 3
#: The metrics.json keys written beside ``es_mm``.
FLOOR_KEY, RATIO_KEY, FLOOR_S90_KEY = "floor_es_mm", "es_to_floor", "floor_s90_pct"


def leave_one_out_es_mm(measured, steps: Mapping[str, int], valid=None) -> dict[str, float]:
    """The floor (mm) per horizon: measured [N, H, J, 2] positions (m) of one command's repeats
    over the scored window, ``steps`` {horizon name: leading steps scored}. NaN for fewer than
    ``MIN_REPEATS`` repeats (no floor can be estimated).

    ``valid`` [N, H, J] (marker observations: occluded or unmatched markers are False): repeat
    i is scored on its points that every other repeat observed too (the ensemble of the others
    must be complete where it is scored); invalid entries of ``measured`` may be NaN. A repeat
    with no such point is left out; NaN if fewer than ``MIN_REPEATS`` remain.

    Without ``valid`` every repeat is scored on the whole window, and the N leave-one-out scores
    come from one matrix of pairwise distances (``_leave_one_out_es_complete``): O(N^2) instead of
    the O(N^3) of N separate scores (128 repeats: 0.03 s instead of 86 s; bench/bench_floor.py)."""
    if valid is None:
        m = _checked_window(measured, None)[0]
        return {name: _leave_one_out_es_complete(m[:, :_steps(name, n_steps, m)]) for name, n_steps in steps.items()}
    return _leave_one_out(measured, steps, valid, energy_score_mm)


def _leave_one_out_es_complete(window: np.ndarray) -> float:
    """The mean leave-one-out fair Energy Score (mm) of repeats [N, h, J, 2] all valid: with d the
    RMS body distance (``energy_score_mm``'s), r_i = sum_j d_ij and S = sum_i r_i, repeat i's score
    against the other N - 1 is r_i / (N - 1) - (S - 2 r_i) / (2 (N - 1) (N - 2))."""
    n = window.shape[0]
    if n < MIN_REPEATS:
        return math.nan
    flat = window.reshape(n, -1)
    flat = flat - flat.mean(0)  # centred: the Gram form below then loses no digits to the arm's offset
    norms = np.einsum("np,np->n", flat, flat)
    sq = np.maximum(norms[:, None] + norms[None] - 2.0 * flat @ flat.T, 0.0) / (flat.shape[1] // 2)
    d = np.sqrt(sq)
    np.fill_diagonal(d, 0.0)
    r = d.sum(1)
    scores = r / (n - 1) - (r.sum() - 2.0 * r) / (2.0 * (n - 1) * (n - 2))
    return float(scores.mean() * 1e3)


def leave_one_out_s90_pct(measured, steps: Mapping[str, int], valid=None,
                          cov_reg_mm: float = DEFAULT_COV_REG_MM) -> dict[str, float]:
    """The split's S90 (%) per horizon, each repeat against the others as ``leave_one_out_es_mm``
    scores it (the same arguments, the same support), with the evaluation's ``cov_reg_mm``."""
    return _leave_one_out(measured, steps, valid, partial(s90_pct, cov_reg_mm=cov_reg_mm))


def leave_one_out_floors(measured, steps: Mapping[str, int], valid=None, cov_reg_mm: float = DEFAULT_COV_REG_MM
                         ) -> tuple[dict[str, float], dict[str, float]]:
    """(``leave_one_out_es_mm``, ``leave_one_out_s90_pct``) of one command's repeats: the two
    floors every scoring writes beside a model's ES and S90."""
    return (leave_one_out_es_mm(measured, steps, valid),
            leave_one_out_s90_pct(measured, steps, valid, cov_reg_mm))


def _checked_window(measured, valid) -> tuple[np.ndarray, np.ndarray]:
    """measured as float64 [N, H, J, 2] and its validity mask (all True without ``valid``); a clear
    error for a wrong shape, a mask that is not one, or a non-finite value at a valid point."""
    m = np.asarray(measured, np.float64)
    if m.ndim != 4 or m.shape[-1] != 2:
        raise ValueError(f"measured must have shape [N, H, J, 2], got {m.shape}")
    v = np.ones(m.shape[:3], bool) if valid is None else np.asarray(valid)
    if v.dtype != bool or v.shape != m.shape[:3]:
        raise ValueError(f"valid must be a bool mask of shape {m.shape[:3]}, got {v.dtype} {v.shape}")
    if not np.all(np.isfinite(m[v])):
        raise ValueError("measured holds NaN or inf at a valid point")
    return m, v


def _steps(name: str, n_steps, m: np.ndarray) -> int:
    """A horizon's leading steps, refused unless the window holds them."""
    if not 1 <= int(n_steps) <= m.shape[1]:
        raise ValueError(f"horizon {name!r}: {n_steps} steps, the window holds {m.shape[1]}")
    return int(n_steps)


def _leave_one_out(measured, steps: Mapping[str, int], valid, score: Callable[..., float]) -> dict[str, float]:
    """``score(others [N-1, h, J, 2], repeat [1, h, J, 2], valid [1, h, J] | None)`` averaged over
    the repeats, per horizon of ``steps``."""
    m, v = _checked_window(measured, valid)
    out: dict[str, float] = {}
    for name, n_steps in steps.items():
        n_steps = _steps(name, n_steps, m)
        window, ok = m[:, :n_steps], v[:, :n_steps]
        scores = []
        for i in range(m.shape[0]) if m.shape[0] >= MIN_REPEATS else ():
            others = np.delete(np.arange(m.shape[0]), i)
            support = ok[i] & ok[others].all(0)
            if not support.any():
                continue
            ensemble = np.where(support[None, ..., None], window[others], 0.0)  # unscored points: any finite value
            scores.append(score(ensemble, np.where(support[..., None], window[i], 0.0)[None],
                                None if valid is None else support[None]))
        out[name] = float(np.mean(scores)) if len(scores) >= MIN_REPEATS else math.nan
    return out


def _ratio(es, floor) -> float | None:
    ok = all(isinstance(v, (int, float)) and math.isfinite(v) for v in (es, floor))
    return float(es) / float(floor) if ok and floor > 0 else None


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def attach_floor(metrics: dict, floors: Mapping[str, Mapping[str, float]],
                 s90_floors: Mapping[str, Mapping[str, float]] | None = None) -> dict:
    """Write ``floor_es_mm`` and ``es_to_floor`` beside ``es_mm`` into a metrics.json dict, per
    command (``floors`` {command: {horizon: mm}}) and in ``mean`` (the mean floor over the
    commands that have one; the ratio is mean ES over mean floor, as the tables quote it), and
    ``floor_s90_pct`` beside ``s90_pct`` where ``s90_floors`` (the same layout, %) is given.
    Returns ``metrics`` (changed in place)."""
    _attach(metrics, floors, FLOOR_KEY, "es_mm")
    if s90_floors is not None:
        _attach(metrics, s90_floors, FLOOR_S90_KEY, None)
    return metrics


def _attach(metrics: dict, floors: Mapping[str, Mapping[str, float]], key: str, ratio_of: str | None) -> None:
    """One floor ``key`` per command and horizon, and its mean over commands; with ``ratio_of``
    also RATIO_KEY = cell[ratio_of] / floor."""
    commands = metrics.get("commands", {})
    unknown = sorted(set(floors) - set(commands))
    if unknown:
        raise ValueError(f"floor for commands {unknown} that the metrics do not hold ({sorted(commands)})")
    horizons = sorted({h for f in floors.values() for h in f})
    for label, per_h in floors.items():
        for h, value in per_h.items():
            cell = commands[label]["metrics"].get(h)
            if cell is None:
                raise ValueError(f"command {label!r} has no horizon {h!r} in the metrics")
            cell[key] = _finite_or_none(value)
            if ratio_of is not None:
                cell[RATIO_KEY] = _ratio(cell.get(ratio_of), value)
    for h in horizons:
        values = [floors[c][h] for c in floors if h in floors[c] and math.isfinite(floors[c][h])]
        cell = metrics.get("mean", {}).get(h)
        if cell is not None:
            cell[key] = float(np.mean(values)) if values else None
            if ratio_of is not None:
                cell[RATIO_KEY] = _ratio(cell.get(ratio_of), cell[key])


def floors_from_result(folder: str | Path, data: str | Path | None = None
                       ) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, float]]]:
    """The floors (ES in mm, S90 in % at the recorded ``cov_reg_mm``) of each command of a
    spirob-evaluate result folder, recomputed from its test split (``data``, default the
    folder's recorded ``data``) with the protocol's grouping, the recorded rollout start and
    horizons. Refuses a split whose repeats differ from the ones the metrics were computed on.
    Scored on the joint-state bodies: a folder scored on marker observations is refused (its
    floor needs the markers' validity, which only spirob-evaluate has)."""
    from spirob_description import RobotDescription, forward_kinematics

    from .protocol import group_by_command, load_executions

    root = Path(folder)
    path = root / "metrics.json"
    if not path.is_file():
        raise FileNotFoundError(f"{root}: no metrics.json")
    metrics = json.loads(path.read_text())
    steps = {h: int(s) for h, s in metrics.get("horizons", {}).items() if h != "one_step"}
    if not steps:
        raise ValueError(f"{path}: no recursive horizons recorded")
    if metrics.get("observations", "links") != "links":
        raise ValueError(f"{path}: scored on {metrics['observations']}; rerun spirob-evaluate for its floor")
    split = Path(data if data is not None else metrics["data"])
    if not (split.parent / "robot.yaml").is_file():
        raise FileNotFoundError(f"{split.parent}: no robot.yaml (the description the split was recorded with)")
    robot = RobotDescription.load_yaml(split.parent / "robot.yaml")
    groups = {g.label: g for g in group_by_command(load_executions(split, robot, progress=False))}
    cov_reg_mm = float(metrics.get("cov_reg_mm", DEFAULT_COV_REG_MM))
    es, s90 = {}, {}
    for label, record in metrics.get("commands", {}).items():
        group = groups.get(label)
        names = [e.name for e in group.executions] if group else None
        if names != record.get("executions"):
            raise ValueError(f"{split}: command {label!r} holds {names}, the metrics were computed on "
                             f"{record.get('executions')}")
        start = int(round(record["rollout_start_s"] / group.dt))
        window = group.q[:, start + 1:start + 1 + max(steps.values())]
        es[label], s90[label] = leave_one_out_floors(forward_kinematics(window, robot), steps, cov_reg_mm=cov_reg_mm)
    return es, s90


def backfill(folder: str | Path) -> dict:
    """Add the floor (and, where missing, the test split record) to one result folder's
    metrics.json and table.md; returns the metrics."""
    from .cli import test_split_record
    from .tables import parse_result_name, single_result_markdown

    root = Path(folder)
    metrics = attach_floor(json.loads((root / "metrics.json").read_text()), *floors_from_result(root))
    metrics.setdefault("test_split", test_split_record(Path(metrics["data"])))
    (root / "metrics.json").write_text(json.dumps(metrics, indent=2))
    parsed = parse_result_name(root.name)
    (root / "table.md").write_text(single_result_markdown(metrics, *(parsed or (None, None))))
    return metrics


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m spirob_predictor.evaluation.floor",
                                     description="add the leave-one-out floor to existing result folders")
    parser.add_argument("folders", nargs="+", help="results/<name> folders written by spirob-evaluate")
    args = parser.parse_args(argv)
    failed = 0
    for folder in args.folders:
        try:
            metrics = backfill(folder)
        except (FileNotFoundError, ValueError, KeyError, json.JSONDecodeError) as exc:
            print(f"floor: {folder}: {exc}", file=sys.stderr)
            failed += 1
            continue
        cells = ", ".join(f"{h} floor {c.get(FLOOR_KEY) or float('nan'):.2f} mm (ES/floor "
                          f"{c.get(RATIO_KEY) or float('nan'):.2f}, S90 {c.get(FLOOR_S90_KEY) or float('nan'):.1f} %)"
                          for h, c in metrics["mean"].items() if FLOOR_KEY in c)
        print(f"{folder}: {cells}")
    return 2 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
