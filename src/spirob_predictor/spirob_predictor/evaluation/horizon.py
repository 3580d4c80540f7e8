"""ES, D and S90 against horizon from spirob-evaluate ensembles (results/<name>/ensembles_<command>.npz).

Why: the 5-s score is one number; the curve shows where in the rollout two models separate,
and how far each is from the split's floor at every horizon (``evaluation.floor``: the test
repeats scored against each other; for S90 the split's own, each repeat inside the others'
ellipse). The value at t is the metric of the leading t of the
rollout (as spirob-evaluate's horizons), averaged over commands. All folders must be scored
on one split (the floor is drawn once).

    .venv/bin/python -m spirob_predictor.evaluation.horizon --out results/<figure folder> \
        "Flow=results/flow_friction_variation" "physics=results/physics_friction_variation" ...
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .floor import leave_one_out_floors  # noqa: E402
from .metrics import DEFAULT_COV_REG_MM, energy_score_mm, s90_pct, spread_ratio  # noqa: E402


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


def _steps(n_steps: int, stride: int) -> list[int]:
    """Every stride-th leading horizon, and the whole window."""
    steps = list(range(stride, n_steps + 1, stride))
    return steps if steps[-1] == n_steps else [*steps, n_steps]


def curves(folder: Path, stride: int, cov_reg_mm: float = DEFAULT_COV_REG_MM) -> dict[str, list[float]]:
    """Mean over the folder's commands of ES (mm), D and S90 (%) over the leading steps, every
    stride steps; ``_measured`` holds the commands' measured repeats (``floor_curves``)."""
    files = sorted(folder.glob("ensembles_*.npz"))
    if not files:
        raise FileNotFoundError(f"{folder}: no ensembles_*.npz (run spirob-evaluate without deleting them)")
    es, d, s90, t_s, measured = [], [], [], None, []
    for f in files:
        data = np.load(f)
        pred, meas, t = data["predicted"], data["measured"], data["t"]
        steps = _steps(pred.shape[1], stride)
        es.append([energy_score_mm(pred[:, :s], meas[:, :s]) for s in steps])
        d.append([spread_ratio(pred[:, :s], meas[:, :s]) for s in steps])
        s90.append([s90_pct(pred[:, :s], meas[:, :s], cov_reg_mm=cov_reg_mm) for s in steps])
        measured.append(meas)
        dt = float(t[1] - t[0])
        t_s = [s * dt for s in steps]  # horizon: time after the rollout start
    return {"t_s": t_s, "es_mm": np.mean(es, axis=0).tolist(), "spread_ratio": np.mean(d, axis=0).tolist(),
            "s90_pct": np.mean(s90, axis=0).tolist(), "_measured": measured}


def floor_curves(measured: list[np.ndarray], stride: int, cov_reg_mm: float = DEFAULT_COV_REG_MM
                 ) -> dict[str, list[float]]:
    """The split's floor and own S90 at the same horizons as ``curves``, mean over its commands
    (measured [N, H, J, 2] per command): a property of the split, drawn once for every model."""
    floor, own = [], []
    for meas in measured:
        steps = _steps(meas.shape[1], stride)
        es_by, s90_by = leave_one_out_floors(meas, {str(s): s for s in steps}, cov_reg_mm=cov_reg_mm)
        floor.append([es_by[str(s)] for s in steps])
        own.append([s90_by[str(s)] for s in steps])
    return {"floor_es_mm": np.mean(floor, axis=0).tolist(), "floor_s90_pct": np.mean(own, axis=0).tolist()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder for es_vs_horizon.json and fig_es_vs_horizon.png")
    parser.add_argument("--stride", type=_positive, default=5, help="steps between evaluated horizons")
    parser.add_argument("--cov-reg-mm", type=float, default=DEFAULT_COV_REG_MM,
                        help="S90 regularisation (0.5 sim, 0.556 physical), as spirob-evaluate's")
    parser.add_argument("models", nargs="+", help="label=results_folder")
    args = parser.parse_args(argv)
    try:
        pairs = [m.split("=", 1) for m in args.models]
        if any(len(p) != 2 for p in pairs):
            raise ValueError(f"models must be label=folder, got {args.models}")
        data = {label: curves(Path(folder), args.stride, args.cov_reg_mm) for label, folder in pairs}
        first = next(iter(data.values()))["_measured"]
        for label, c in data.items():
            mine = c.pop("_measured")
            if len(mine) != len(first) or not all(a.shape == b.shape and np.array_equal(a, b)
                                                  for a, b in zip(mine, first)):
                raise ValueError(f"{label} was scored on another split or window than {pairs[0][0]}")
        floors = floor_curves(first, args.stride, args.cov_reg_mm)
        for c in data.values():
            c.update(floors)
    except (ValueError, FileNotFoundError) as exc:
        print(f"horizon: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "es_vs_horizon.json").write_text(json.dumps(data))
    fig, (ax_es, ax_d, ax_s) = plt.subplots(1, 3, figsize=(16, 4))
    for label, c in data.items():
        ax_es.plot(c["t_s"], c["es_mm"], label=label)
        ax_d.plot(c["t_s"], c["spread_ratio"], label=label)
        ax_s.plot(c["t_s"], c["s90_pct"], label=label)
    floor = next(iter(data.values()))
    ax_es.plot(floor["t_s"], floor["floor_es_mm"], "k--", lw=1.2, label="floor (repeats vs each other)")
    ax_s.plot(floor["t_s"], floor["floor_s90_pct"], "k--", lw=1.2, label="the split's own (repeats vs each other)")
    ax_s.set(xlabel="horizon (s)", ylabel="S90 of the leading horizon (%)", title="S90 vs horizon")
    ax_es.set(xlabel="horizon (s)", ylabel="ES of the leading horizon (mm)", title="Energy Score vs horizon")
    ax_d.axhline(1.0, color="k", lw=0.8, ls="--")
    ax_d.set(xlabel="horizon (s)", ylabel="D (spread ratio, -> 1)", title="D vs horizon")
    for ax in (ax_es, ax_d, ax_s):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig_es_vs_horizon.png", dpi=110)
    print(json.dumps({k: {"es_5s_mm": v["es_mm"][-1], "floor_5s_mm": v["floor_es_mm"][-1],
                          "d_5s": v["spread_ratio"][-1], "s90_5s_pct": v["s90_pct"][-1],
                          "floor_s90_5s_pct": v["floor_s90_pct"][-1]} for k, v in data.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
