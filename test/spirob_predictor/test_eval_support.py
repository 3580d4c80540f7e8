"""Shared helpers of the evaluation tests: a Gaussian random-walk forecaster implementing the
contract's Forecaster interface, and synthetic test splits written as real rosbag2 bags."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from spirob_description import default_robot
from spirob_msgs_py.bags import write_execution_bag

DT = 0.05  # 20 Hz: a 5-s horizon is 100 steps
HISTORY = 10
GAIN = 2e-3  # rad per step per N of tension difference
SIGMA = 2e-3  # rad per step


def drift(u: np.ndarray | torch.Tensor, n: int):
    """The process's mean increment for commands u [..., 2]: a uniform curl toward tendon 1."""
    return GAIN * (u[..., 0:1] - u[..., 1:2]) * (torch.ones(n) if isinstance(u, torch.Tensor) else np.ones(n))


class RandomWalkForecaster:
    """q_{t+1} = q_t + drift(u_t) + sigma * N(0, I): the synthetic process itself (sigma_scale 1)."""

    def __init__(self, sigma_scale: float = 1.0, dt: float = DT, history_length: int = HISTORY) -> None:
        self.dt, self.history_length, self.robot = dt, history_length, default_robot()
        self.sigma = SIGMA * sigma_scale

    def one_step(self, q_hist, u_hist, u_now, n_samples, generator=None):
        n = q_hist.shape[-1]
        noise = torch.randn((n_samples, *q_hist.shape[:1], n), generator=generator)
        return q_hist[:, -1] + drift(u_now, n) + self.sigma * noise

    def rollout(self, q_hist, u_hist, u_future, n_samples, generator=None):
        return self.rollout_each(q_hist[None].expand(n_samples, -1, -1), u_hist, u_future, generator)

    def rollout_each(self, q_hist, u_hist, u_future, generator=None):
        q, n = q_hist[:, -1], q_hist.shape[-1]
        out = []
        for u in u_future:
            q = q + drift(u, n) + self.sigma * torch.randn(q.shape, generator=generator)
            out.append(q)
        return torch.stack(out, 1)


def command_profile(kind: int, steps: int) -> np.ndarray:
    """Two distinct nominal commands [T, 2] (N) that start identically (a shared ramp)."""
    t = np.arange(steps) * DT
    ramp = np.clip(t / 1.0, 0.0, 1.0)
    if kind == 0:
        return np.stack([2.0 + 0.5 * ramp, 2.0 + 0.0 * t], -1)
    return np.stack([2.0 + 0.5 * ramp * np.cos(0.8 * np.maximum(t - 1.0, 0.0)), 2.0 + 0.0 * t], -1)


def simulate(u: np.ndarray, rng: np.random.Generator, q0: np.ndarray | None = None) -> np.ndarray:
    """One execution of the random-walk process under commands u [T, 2] -> q [T, 23]."""
    n = 23
    q = np.zeros((len(u), n)) if q0 is None else np.repeat(q0[None], len(u), 0)
    for k in range(1, len(u)):
        q[k] = q[k - 1] + drift(u[k - 1], n) + SIGMA * rng.standard_normal(n)
    return q


def write_split(folder: Path, repeats: int = 3, steps: int = 130, seed: int = 0,
                names: tuple[str, str] = ("curl_r{:02d}", "chirp_r{:02d}")) -> Path:
    """A test split of two commands x ``repeats`` executions, each with a sidecar execution.yaml
    that is deliberately not valid YAML (the predictor side must never read it)."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    for kind, pattern in enumerate(names):
        u = command_profile(kind, steps)
        for r in range(repeats):
            bag = folder / pattern.format(r)
            t = 100.0 + np.arange(steps) * DT  # stamps need not start at zero
            write_execution_bag(bag, t, simulate(u, rng), u)
            (bag / "execution.yaml").write_text("hidden: [friction: {unbalanced\n")
    default_robot().save_yaml(folder.parent / "robot.yaml")
    return folder


def test_support_forecaster_and_split_follow_the_contract(tmp_path):
    from spirob_msgs_py.bags import read_bag_arrays
    from spirob_predictor.forecaster import Forecaster

    f = RandomWalkForecaster()
    assert isinstance(f, Forecaster)
    split = write_split(tmp_path / "data" / "test", repeats=1, steps=20)
    arrays = read_bag_arrays(split / "chirp_r00")
    assert arrays.q.shape == (20, 23) and np.allclose(arrays.u, command_profile(1, 20))
    q_hist = torch.zeros(4, HISTORY, 23)
    assert f.one_step(q_hist, torch.zeros(4, HISTORY, 2), torch.ones(4, 2), 5).shape == (5, 4, 23)
    assert f.rollout(q_hist[0], torch.zeros(HISTORY, 2), torch.ones(7, 2), 5).shape == (5, 7, 23)
    assert f.rollout_each(q_hist, torch.zeros(4, HISTORY, 2), torch.ones(7, 2)).shape == (4, 7, 23)
