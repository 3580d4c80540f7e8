"""Frozen outputs of the shipped checkpoints (the stored-artifact pattern of lerobot's policy
tests): a fixed history from a committed sample bag, a fixed seed, K = 8 trajectories of
H = 12 transitions at each checkpoint's own sampling settings, in float32 (sampling.bf16 off).

Regenerate after retraining a shipped checkpoint (and only then), from the workspace root:
    .venv/bin/python test/artifacts/shipped_checkpoints.py [NAME ...]
(NAME: a checkpoint's stem, e.g. flow_online_actuation_disturbance; default: every shipped one).
"""
from __future__ import annotations

import importlib.resources
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
SAMPLE_BAG = HERE.parents[1] / "bags/samples/friction_variation/test/000_curl"
K, H, SEED = 8, 12, 1234


def shipped_checkpoints() -> list[Path]:
    data = importlib.resources.files("spirob_predictor") / "data"
    return sorted(Path(str(p)) for p in data.iterdir() if str(p).endswith(".pt"))


def artifact_path(checkpoint: Path) -> Path:
    return HERE / f"{checkpoint.stem}.npz"


def frozen_inputs(history_length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_hist [L, n], u_hist [L, 2] (u_{t-L..t-1}), u_future [H, 2] from the sample bag, with
    the history ending 0.6 s in (the curl under way, so the ensemble has spread)."""
    from spirob_msgs_py.bags import read_bag_arrays

    bag = read_bag_arrays(SAMPLE_BAG)
    t = int(round(0.6 / float(np.median(np.diff(bag.t)))))
    return (bag.q[t - history_length + 1:t + 1], bag.u[t - history_length:t], bag.u[t:t + H])


def sample(checkpoint: Path, q_hist: np.ndarray, u_hist: np.ndarray, u_future: np.ndarray) -> np.ndarray:
    """[K, H, n] angles with the checkpoint's default sampling, one thread, fixed seed."""
    from spirob_predictor.checkpoint import load_forecaster

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        forecaster = load_forecaster(checkpoint)
        forecaster.bf16 = False  # float32 on every host (bf16 runs only where AVX512-BF16 is: its own tests)
        out = forecaster.rollout(torch.as_tensor(q_hist, dtype=torch.float32),
                                 torch.as_tensor(u_hist, dtype=torch.float32),
                                 torch.as_tensor(u_future, dtype=torch.float32), K,
                                 torch.Generator().manual_seed(SEED))
    finally:
        torch.set_num_threads(threads)
    return out.numpy()


def main(names: list[str] | None = None) -> None:
    from spirob_predictor.checkpoint import load_forecaster

    checkpoints = [c for c in shipped_checkpoints() if not names or c.stem in names]
    missing = sorted(set(names or ()) - {c.stem for c in checkpoints})
    if missing:
        raise SystemExit(f"not shipped: {missing}; shipped: {[c.stem for c in shipped_checkpoints()]}")
    for checkpoint in checkpoints:
        inputs = frozen_inputs(load_forecaster(checkpoint).history_length)
        angles = sample(checkpoint, *inputs)
        np.savez_compressed(artifact_path(checkpoint), q_hist=inputs[0], u_hist=inputs[1], u_future=inputs[2],
                            angles=angles, seed=SEED)
        print(f"{artifact_path(checkpoint)}: {angles.shape}, spread at H {angles[:, -1].std(0).mean():.2e} rad")


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
