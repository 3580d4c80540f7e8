"""One Energy Score and one grouping: the trainer's dev selection is spirob-evaluate's protocol
(grouping, window from the common 0.5-s history, scoring) on the dev split."""
from pathlib import Path

import numpy as np
import pytest
import torch

from spirob_description import default_robot
from spirob_msgs_py.bags import write_execution_bag
from spirob_predictor.config import SamplingConfig
from spirob_predictor.evaluation import protocol
from spirob_predictor.forecaster import GenerativeForecaster
from spirob_predictor.training.trainer import _seed

from conftest import synthetic_execution
from training_support import quiet_trainer, tiny_config


def _dataset(root: Path) -> Path:
    """Three dev repeats of one command (different measurement noise) and two train executions."""
    root.mkdir(parents=True)
    default_robot().save_yaml(root / "robot.yaml")
    rng = np.random.default_rng(5)
    for name, n_rep in (("train/a", 1), ("train/b", 1), ("dev/cmd", 3)):
        t, q, u = synthetic_execution(rng, steps=90)
        for r in range(n_rep):
            write_execution_bag(root / f"{name}_r{r}", t, q + rng.normal(0, 5e-4, q.shape), u)
    return root


def test_dev_selection_scores_what_spirob_evaluate_scores(tmp_path):
    data = _dataset(tmp_path / "data")
    cfg = tiny_config(train={"val_horizon": 40, "val_starts": 1, "val_samples": 8})
    trainer = quiet_trainer(cfg, data, tmp_path / "flow.pt")
    assert [(g.label, len(g.executions)) for g in trainer.dev_groups] == [("cmd", 3)]  # protocol's grouping
    trainer.model.eval()
    dev = trainer.validate()

    # spirob-evaluate's path: its loader and grouping, a Forecaster, the 0.5-s common start, its scoring.
    robot = default_robot()
    group, = protocol.group_by_command(protocol.load_executions(data / "dev", robot, progress=False))
    start = protocol.ProtocolConfig().common_start(trainer.history_length, trainer.dt)
    assert start == 30 > trainer.history_length  # the test window, not one starting at L
    sampling = SamplingConfig(steps=cfg.train.val_sample_steps, solver=cfg.sampling.solver,
                              truncate=cfg.sampling.truncate)
    forecaster = GenerativeForecaster(trainer.model, trainer.physics, trainer.dt, trainer.history_length, robot,
                                      sampling)
    roll = protocol.recursive_forecast(forecaster, group, 40, 8, start,
                                       torch.Generator().manual_seed(_seed(cfg.train.seed, 424242)))
    window = protocol.horizon_name(40 * trainer.dt)
    metrics = protocol.rollout_metrics(roll, robot, trainer.dt, [40 * trainer.dt], 0.5)[window]
    assert dev["es_mm"] == pytest.approx(metrics.es_mm, abs=1e-6)
    assert dev["spread_ratio"] == pytest.approx(metrics.spread_ratio, abs=1e-6)


def test_dev_repeats_of_a_recorded_session_are_grouped_as_spirob_evaluate_groups_them(tmp_path):
    """Recorded repeats (lab_session) start at different offsets into their profile: with
    data.align_commands_n the trainer aligns and groups them like spirob-evaluate --align-commands,
    so dev selection scores the repeats' spread instead of each repeat alone."""
    root = tmp_path / "data"
    root.mkdir()
    default_robot().save_yaml(root / "robot.yaml")
    rng = np.random.default_rng(7)
    for name in ("train/a", "train/b"):
        write_execution_bag(root / name, *synthetic_execution(rng, steps=90))
    t, q, u = synthetic_execution(rng, steps=120)
    u[:20] = u[20]  # the settle tension held, then the profile
    for r, offset in enumerate((0, 4, 9)):
        n = len(t) - offset
        write_execution_bag(root / f"dev/cmd_r{r}", t[:n], q[offset:] + rng.normal(0, 5e-4, (n, q.shape[1])),
                            u[offset:])
    cfg = tiny_config()
    assert len(quiet_trainer(cfg, root, tmp_path / "a.pt").dev_groups) == 3
    cfg.data.align_commands_n = 0.05
    trainer = quiet_trainer(cfg, root, tmp_path / "b.pt")
    evaluated = protocol.group_by_command(protocol.load_executions(root / "dev", default_robot(), progress=False),
                                          align_onset_n=0.05)
    assert [(g.label, len(g.executions)) for g in trainer.dev_groups] == [("cmd", 3)]
    np.testing.assert_allclose(trainer.dev_groups[0].q, evaluated[0].q, atol=1e-6)
    assert trainer.dev_groups[0].q.shape[1] == 120 - 9  # cut to the shortest aligned repeat
