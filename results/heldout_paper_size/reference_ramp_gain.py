"""The physics reference's own reaction to a drift in its history (physics_substeps_rule.md): the ramp of
history_jitter_diagnostic.py (a coherent drift in the record's release direction before q_t, at rest on the
actuation split's first 16 training executions) fed to the reference alone, at 1 and 4 linearly implicit
substeps, for each checkpoint's fitted reference. A model generating increments from the reference inherits
this reaction unless it learns to cancel it.

    .venv/bin/python results/heldout_paper_size/reference_ramp_gain.py <checkpoint>... [--out NAME.md]
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import history_jitter_diagnostic as H  # noqa: E402
from spirob_predictor.checkpoint import load_forecaster  # noqa: E402
from spirob_predictor.data.dataset import TransitionSet, load_dataset  # noqa: E402
from spirob_predictor.forecaster import PhysicsForecaster  # noqa: E402
from spirob_predictor.physics.reference import PhysicsReference  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--data", default=str(H.ROOT / "bags/actuation_disturbance"))
    ap.add_argument("--out", help="a table in this folder (default: printed only)")
    args = ap.parse_args()
    data = load_dataset(args.data, ("train",))
    lines = ["# The physics reference's reaction to a drift in its history (reference_ramp_gain.py)", "",
             f"`{Path(args.data).name}`: train rows 0.5-0.75 s into its first 16 executions; each checkpoint's "
             "fitted reference alone, clamped to the nominal limits as the physics forecaster is.", "",
             "| checkpoint | its substeps | reference substeps | summed increment at rest (mrad) | ramp gain at "
             + " / ".join(f"{r:g}" for r in H.RAMPS_MRAD) + " mrad a transition |", "|---|---:|---:|---:|---|"]
    for path in args.checkpoints:
        f = load_forecaster(path)
        for substeps in (1, 4):
            physics = PhysicsReference(f.robot, f.physics.mechanics, f.physics.params, substeps=substeps)
            g = PhysicsForecaster(physics, f.dt, f.history_length, f.robot)
            train = TransitionSet(data.splits["train"], g.history_length, "train")
            q_hist, u_hist, u_now, _ = train.one_step(H.rows_in(train, 16))
            direction = H.release_direction(train)[None, None]
            base = float((g.one_step(q_hist, u_hist, u_now, 1) - q_hist[:, -1][None]).sum(-1).mean()) * 1e3
            gains = H.ramp_gains(g, q_hist, u_hist, u_now, direction, base, 1)
            lines.append(f"| {Path(path).stem} | {f.physics.substeps} | {substeps} | {base:+.3f} | "
                         + " / ".join(f"{x:.2f}" for x in gains) + " |")
    text = "\n".join(lines) + "\n"
    if args.out:
        (H.HERE / args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
