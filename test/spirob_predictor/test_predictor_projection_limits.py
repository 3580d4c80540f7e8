"""model.projection_limits: eq. 12's projection onto the nominal joint limits, or onto the range the
training split reaches (a soft-limited robot sits past its nominal limits under load)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from spirob_description import default_robot
from spirob_msgs_py.bags import write_execution_bag
from spirob_predictor.checkpoint import (CheckpointError, load_forecaster, read_checkpoint, save_ensemble,
                                         with_data_limits, write_checkpoint)
from spirob_predictor.config import ConfigError, ModelConfig
from spirob_predictor.data.dataset import load_dataset
from spirob_predictor.models.transition import limits_covering

from conftest import synthetic_execution
from training_support import quiet_trainer, tiny_config

PAST = 2e-3  # rad past the upper limit of joint JOINT in one training execution
JOINT = 5


def test_limits_covering_widens_only_where_the_data_goes_past():
    lower, upper = -torch.ones(3), torch.ones(3)
    q = torch.tensor([[0.0, 1.2, -0.5], [0.3, 0.9, -1.1]])
    lo, hi = limits_covering(lower, upper, q)
    assert torch.equal(hi, torch.tensor([1.0, 1.2, 1.0])) and torch.allclose(lo, torch.tensor([-1.0, -1.0, -1.1]))
    assert torch.equal(lower, -torch.ones(3))  # the nominal limits are not edited in place
    with pytest.raises(ValueError, match="finite"):
        limits_covering(lower, upper, torch.tensor([[0.0, float("nan"), 0.0]]))
    with pytest.raises(ValueError, match="none"):
        limits_covering(lower, upper, torch.zeros(0, 3))


def test_unknown_projection_limits_are_refused():
    with pytest.raises(ConfigError, match="projection_limits"):
        ModelConfig(projection_limits="soft")


@pytest.fixture(scope="module")
def past_the_limit(tmp_path_factory) -> Path:
    """A dataset whose first training execution holds joint JOINT PAST past its upper limit."""
    root = tmp_path_factory.mktemp("past_limit") / "data"
    robot = default_robot()
    root.mkdir(parents=True)
    robot.save_yaml(root / "robot.yaml")
    rng = np.random.default_rng(3)
    for split, count in {"train": 3, "dev": 2, "test": 1}.items():
        for i in range(count):
            t, q, u = synthetic_execution(rng)
            if split == "train" and i == 0:
                q[20:40, JOINT] = robot.upper[JOINT] + PAST
            write_execution_bag(root / split / f"exec_{i:03d}", t, q, u)
    return root


def _train(data: Path, out: Path, limits: str, logs: list | None = None) -> Path:
    cfg = tiny_config(model={"projection_limits": limits},
                      train={"stage1_epochs": 1, "rollout_windows": [2], "val_every": 5})
    quiet_trainer(cfg, data, out, log=(logs if logs is not None else []).append).run()
    return out


@pytest.fixture(scope="module")
def nominal_checkpoint(past_the_limit, tmp_path_factory) -> Path:
    return _train(past_the_limit, tmp_path_factory.mktemp("nominal") / "flow.pt", "nominal")


def _train_q(data: Path) -> np.ndarray:
    return np.concatenate([e.q for e in load_dataset(data, ("train",)).splits["train"]])


@pytest.mark.parametrize("limits", ["nominal", "data"])
def test_trainer_stores_the_limits_the_config_asks_for(past_the_limit, nominal_checkpoint, tmp_path, limits):
    logs: list[str] = []
    out = nominal_checkpoint if limits == "nominal" else _train(past_the_limit, tmp_path / "flow.pt", limits, logs)
    if limits == "data":  # the log says how far past the nominal limits the training split goes
        assert any(m.startswith("projection limits: the training split's joint range, up to 2.00 mrad") for m in logs)
    robot = default_robot()
    fc = load_forecaster(out)
    nominal_upper = np.asarray(robot.upper, dtype=np.float32)
    q_train = _train_q(past_the_limit)
    expected = np.maximum(nominal_upper, q_train.max(0)) if limits == "data" else nominal_upper
    assert fc.model.upper.numpy() == pytest.approx(expected, abs=1e-6)
    assert expected[JOINT] == pytest.approx(robot.upper[JOINT] + (PAST if limits == "data" else 0.0), abs=1e-6)
    assert read_checkpoint(out)["config"]["model"]["projection_limits"] == limits
    # a configuration the training data holds: projected onto itself with the data limits only
    held = torch.as_tensor(np.asarray(robot.upper), dtype=torch.float32).clone()
    held[JOINT] += PAST
    assert torch.equal(fc.model.project(held[None])[0], held) == (limits == "data")


def test_a_trained_checkpoint_given_its_data_limits(past_the_limit, nominal_checkpoint, tmp_path):
    """with_data_limits: what the trainer would have stored, weights untouched; an ensemble's members
    alike; refused twice and for the physics model."""
    q_train = torch.as_tensor(_train_q(past_the_limit))
    nominal = read_checkpoint(nominal_checkpoint)
    copy = with_data_limits(nominal, q_train)
    robot = default_robot()
    lower, upper = limits_covering(torch.as_tensor(robot.lower), torch.as_tensor(robot.upper), q_train)
    assert torch.equal(copy["state_dict"]["upper"], upper) and torch.equal(copy["state_dict"]["lower"], lower)
    assert copy["config"]["model"]["projection_limits"] == "data"
    assert nominal["config"]["model"]["projection_limits"] == "nominal"  # the input is not edited
    weights = [k for k in nominal["state_dict"] if k not in ("lower", "upper")]
    assert weights and all(copy["state_dict"][k] is nominal["state_dict"][k] for k in weights)
    fc = load_forecaster(write_checkpoint(copy, tmp_path / "data.pt"))
    assert torch.equal(fc.model.upper, upper)
    with pytest.raises(CheckpointError, match="already"):
        with_data_limits(copy, q_train)
    bundle = read_checkpoint(save_ensemble(tmp_path / "bundle.pt", [nominal_checkpoint, nominal_checkpoint]))
    relimited = with_data_limits(bundle, q_train)
    assert all(torch.equal(m["state_dict"]["upper"], upper) for m in relimited["members"])
    assert relimited["config"]["model"]["projection_limits"] == "data"
    with pytest.raises(CheckpointError, match="physics"):
        with_data_limits({**nominal, "model_type": "physics"}, q_train)
    with pytest.raises(CheckpointError, match="finite"):
        with_data_limits(nominal, torch.full((2, robot.n_joints), float("nan")))
