"""A small synthetic dataset for the predictor's tests, generated once per session.

Trajectories come from the package's own PhysicsReference with randomly varied stiffness,
damping and actuation gain per execution plus measurement noise, written as real rosbag2
folders with spirob_msgs_py.bags (no simulator needed). About 1.5 s per execution at 60 Hz.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from spirob_description import NominalMechanics, default_robot
from spirob_msgs_py.bags import write_execution_bag
from spirob_predictor.physics.reference import PhysicsParams, PhysicsReference

DT = 1.0 / 60.0

# One intra-op thread per test process: with pytest -n 2 on two shared cores, OpenMP threads
# that wait for each other make small tensor ops 5-10 times slower.
torch.set_num_threads(1)


def synthetic_execution(rng: np.random.Generator, steps: int = 90, dt: float = DT):
    """(t, q, u) of one execution with hidden per-execution mechanics."""
    robot = default_robot()
    params = PhysicsParams(stiffness_scale=rng.uniform(0.7, 1.3), coupling_scale=1.0,
                           damping_scale=rng.uniform(0.6, 1.6), actuation_gain=list(rng.uniform(0.8, 1.1, 2)))
    physics = PhysicsReference(robot, NominalMechanics.load(), params, substeps=2)
    t = np.arange(steps) * dt
    peak = rng.uniform(3.0, 6.0)
    u = np.stack([0.5 + (peak - 0.5) * np.clip(t / 1.0, 0, 1), 0.5 + 0.5 * np.sin(2 * np.pi * 0.7 * t) ** 2], -1)
    u += rng.normal(0, 0.05, u.shape)
    q = torch.zeros(steps, robot.n_joints, dtype=torch.float64)
    qd = torch.zeros(robot.n_joints, dtype=torch.float64)
    for k in range(steps - 1):
        q[k + 1], qd = physics.integrate(q[k], qd, torch.as_tensor(u[k]), dt)
    q = q.numpy() + rng.normal(0, 2e-4, (steps, robot.n_joints))
    return t, q, np.maximum(u, 0.0)


def write_dataset(root: Path, counts: dict[str, int], seed: int = 0, steps: int = 90) -> Path:
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    default_robot().save_yaml(root / "robot.yaml")
    for split, count in counts.items():
        for i in range(count):
            t, q, u = synthetic_execution(rng, steps)
            write_execution_bag(root / split / f"exec_{i:03d}", t, q, u)
    return root


@pytest.fixture(scope="session")
def synthetic_dataset(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("predictor_data") / "synthetic", {"train": 4, "dev": 2, "test": 2})


@pytest.fixture
def no_compiler(monkeypatch, tmp_path):
    """The compiled kernels as on a machine without a C compiler: nothing built yet, CC missing;
    the first use warns once and every caller keeps its torch path."""
    from spirob_predictor import native
    from spirob_predictor.physics import fast
    monkeypatch.setattr(fast, "_kernel", None)
    monkeypatch.setattr(native, "_library", None)
    monkeypatch.setattr(native, "_error", None)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
