"""Does a model read jitter in its history as motion? (history_jitter_rule.md.) On the recorded rest
of the actuation split (0.5-0.75 s after each execution's start, 15 rows of each of its first 16
executions: the arm curled and holding), three figures per checkpoint:

- its one-step draws (K = 64, its own sampling): the per-joint sd of the sampled increment (mrad),
  the jitter its rollouts put into their own histories;
- the mean summed increment (mrad per transition; < 0 releases) from the recorded histories and from
  the same histories with a random walk of sd SIGMA per step added before q_t (q_t exact), beside the
  record's: a model that reads the walk as motion releases faster the larger it is;
- the mean summed increment from the same histories with a coherent ramp instead, the record's mean
  release direction (its increments 1-1.5 s in) at a summed slope of RAMP mrad a transition before q_t:
  the gain with which a model carries a drift that looks like a release under way on (its summed
  increment beyond the one from the unramped history, over the slope; 1: it goes on as it was; above 1:
  it speeds up, so a drift of its own grows from one transition to the next);
- the mean summed-angle change (mrad) 5, 15 and 30 transitions into rollouts (K = 32) from the dev
  split's first 8 executions at the same start, beside the record's.

    .venv/bin/python results/heldout_paper_size/history_jitter_diagnostic.py <checkpoint>... [--out NAME.md]
        [--sampling STEPS:RHO:SCALE ...]

(``--sampling``: each checkpoint once per setting, its sampler steps, source correlation and source
scale set as spirob-evaluate sets them, on the forecaster; "" or none: the checkpoint's own sampling.
online_sampling_rule.md's rows: ``--sampling 40:0:1.1 40:0:1 2:0:1 4:0:1 40:0.3:0.8 2:0.3:0.8``.)
"""
from __future__ import annotations

import argparse
from pathlib import Path

import torch

from spirob_predictor.checkpoint import load_forecaster
from spirob_predictor.data.dataset import TransitionSet, load_dataset
from spirob_predictor.training.trainer import backward_walk

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SIGMAS_MRAD = (0.0, 0.035, 0.1, 0.3)
RAMPS_MRAD = (0.1, 0.5, 1.0)  # summed slope, mrad a transition, in the release direction
REST = range(30, 45)  # transitions after the execution's start: 0.5-0.75 s at 60 Hz
DRIFT_AT = (5, 15, 30)


def rows_in(ts: TransitionSet, executions: int, span: range = REST) -> torch.Tensor:
    rows = torch.cat([int(s) + torch.as_tensor(list(span)) for s in ts.starts[:executions]])
    return rows[torch.isin(rows, ts.samples)]


def release_direction(ts: TransitionSet) -> torch.Tensor:
    """The record's mean increment over 1-1.5 s of its first 16 executions (the release), scaled to a
    summed increment of -1."""
    rows = rows_in(ts, 16, range(60, 90))
    d = (ts.q[rows + 1] - ts.q[rows]).mean(0)
    return d / d.sum().abs()


def ramp_gains(f, q_hist: torch.Tensor, u_hist: torch.Tensor, u_now: torch.Tensor, direction: torch.Tensor,
               base_mrad: float, n_samples: int) -> list[float]:
    """Per slope of RAMPS_MRAD: the forecaster's mean summed increment from q_hist with a coherent ramp
    in ``direction`` before q_t (q_{t-j} = q_t - j * slope * direction), beyond ``base_mrad`` (its increment
    without the ramp), over the slope. Also reference_ramp_gain.py's, for the reference alone."""
    back = torch.arange(q_hist.shape[1] - 1, -1, -1, dtype=q_hist.dtype)[None, :, None]  # j before t
    gains = []
    for ramp in RAMPS_MRAD:
        qh = q_hist - back * (ramp * 1e-3) * direction
        inc = f.one_step(qh, u_hist, u_now, n_samples, generator=torch.Generator().manual_seed(0)) - qh[:, -1][None]
        gains.append(-(float(inc.sum(-1).mean()) * 1e3 - base_mrad) / ramp)
    return gains


def sampling_override(setting: str, ap: argparse.ArgumentParser) -> dict:
    """--sampling's STEPS:RHO:SCALE as the forecaster attributes it sets; "" -> {} (the checkpoint's own)."""
    if not setting:
        return {}
    parts = setting.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        return {"steps": int(parts[0]), "source_correlation": float(parts[1]), "source_scale": float(parts[2])}
    except ValueError:
        ap.error(f"--sampling takes STEPS:RHO:SCALE (e.g. 2:0.3:0.8), got {setting!r}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--data", default=str(ROOT / "bags/actuation_disturbance"))
    ap.add_argument("--out", help="a table in this folder (default: printed only)")
    ap.add_argument("--sampling", nargs="+", default=[""], metavar="STEPS:RHO:SCALE",
                    help="sampling settings to override (default: the checkpoint's own)")
    args = ap.parse_args()
    overrides = [sampling_override(setting, ap) for setting in args.sampling]
    runs = [(path, override) for path in args.checkpoints for override in overrides]
    data = load_dataset(args.data, ("train", "dev"))
    lines = ["# Jitter in the history at rest (history_jitter_diagnostic.py)", "",
             f"`{Path(args.data).name}`: train rows 0.5-0.75 s into its first 16 executions; rollouts from dev's first 8.", "",
             "| checkpoint | one-step sd (mrad) | mean summed increment (mrad), walk sd "
             + " / ".join(f"{s:g}" for s in SIGMAS_MRAD) + " mrad | record | ramp gain at "
             + " / ".join(f"{r:g}" for r in RAMPS_MRAD) + " mrad a transition | rollout summed change at "
             + " / ".join(str(h) for h in DRIFT_AT) + " transitions (mrad) | record |", "|---|---:|---|---:|---|---|---|"]
    for path, override in runs:
        f = load_forecaster(path)
        for name, value in override.items():
            setattr(f, name, value)
        label = Path(path).stem + (" (steps {steps}, correlation {source_correlation:g}, scale {source_scale:g})"
                                   .format(**override) if override else "")
        train = TransitionSet(data.splits["train"], f.history_length, "train")
        q_hist, u_hist, u_now, q_next = train.one_step(rows_in(train, 16))
        direction = release_direction(train)[None, None]
        record = float((q_next - q_hist[:, -1]).sum(-1).mean()) * 1e3
        means, sd = [], None
        with torch.no_grad():
            for sigma in SIGMAS_MRAD:
                qh = backward_walk(q_hist, sigma * 1e-3, torch.Generator().manual_seed(1))
                inc = f.one_step(qh, u_hist, u_now, 64, generator=torch.Generator().manual_seed(0)) - qh[:, -1][None]
                sd = float(inc.std(0).mean()) * 1e3 if sigma == 0 else sd
                means.append(float(inc.sum(-1).mean()) * 1e3)
            gains = ramp_gains(f, q_hist, u_hist, u_now, direction, means[0], 64)
            dev = TransitionSet(data.splits["dev"], f.history_length, "dev")
            model, true = [], []
            for s in dev.starts[:8]:
                qh, uh, uf, qf = dev.window(torch.tensor([int(s) + REST.start]), max(DRIFT_AT))
                draws = f.rollout(qh[0], uh[0], uf[0], 32, generator=torch.Generator().manual_seed(0))
                model.append((draws.sum(-1) - qh[0, -1].sum()).mean(0))
                true.append(qf[0].sum(-1) - qh[0, -1].sum())
        m, t = torch.stack(model).mean(0) * 1e3, torch.stack(true).mean(0) * 1e3
        lines.append(f"| {label} | {sd:.4f} | " + " / ".join(f"{v:+.3f}" for v in means) + f" | {record:+.3f} | "
                     + " / ".join(f"{g:.2f}" for g in gains) + " | " + " / ".join(f"{float(m[h - 1]):+.1f}" for h in DRIFT_AT) + " | "
                     + " / ".join(f"{float(t[h - 1]):+.1f}" for h in DRIFT_AT) + " |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.out:
        (HERE / args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
