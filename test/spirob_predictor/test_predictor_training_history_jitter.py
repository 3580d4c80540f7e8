"""train.history_jitter_rad: the one-step loss sees histories with a random walk run backwards from
q_t (q_t exact), the recorded target, and the physics condition of the jittered history."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch

from spirob_predictor.config import ConfigError, ExperimentConfig
from spirob_predictor.training.trainer import Trainer
from training_support import TINY, quiet_trainer, tiny_config


def _trainer(data: Path, out: Path, sigma: float) -> Trainer:
    cfg = tiny_config(train={"stage1_epochs": 1, "val_every": 5, "history_jitter_rad": sigma})
    return quiet_trainer(cfg, data, out)


def test_jitter_is_a_backward_walk_from_the_exact_current_configuration(synthetic_dataset, tmp_path):
    sigma = 1e-3
    trainer = _trainer(synthetic_dataset, tmp_path / "flow.pt", sigma)
    ts = trainer.train_set
    rows = ts.samples[:2000]
    q_hist, _, u_now, _ = ts.one_step(rows)
    q_phys = trainer.q_phys_train[rows]
    jittered, phys = trainer._jittered(q_hist, u_now, q_phys, torch.Generator().manual_seed(0))
    assert jittered.shape == q_hist.shape
    assert torch.equal(jittered[:, -1], q_hist[:, -1])  # q_t exact: the target increment is the recorded one
    offset = jittered - q_hist
    steps = offset[:, :-1] - offset[:, 1:]  # the walk's steps, q_{t-j} against q_{t-j+1}
    assert abs(float(steps.std()) / sigma - 1) < 0.02 and abs(float(steps.mean())) < 0.02 * sigma
    # the farther back, the farther off: the offset's sd grows as sqrt(j)
    assert float(offset[:, 0].std()) == pytest.approx(sigma * (q_hist.shape[1] - 1) ** 0.5, rel=0.1)
    expected = trainer.physics.next_configuration(jittered[:, -1], jittered[:, -2], u_now, trainer.dt)
    assert torch.allclose(phys, expected) and not torch.allclose(phys, q_phys)


def test_the_loss_sees_jittered_histories_only_when_asked(synthetic_dataset, tmp_path, monkeypatch):
    rows = None
    for sigma in (0.0, 1e-3):
        trainer = _trainer(synthetic_dataset, tmp_path / f"flow{sigma}.pt", sigma)
        rows = trainer.train_set.samples[:64] if rows is None else rows
        seen = {}
        real = trainer.model.loss
        monkeypatch.setattr(trainer.model, "loss", lambda *a: (seen.__setitem__("q_hist", a[0]), real(*a))[1])
        loss = trainer._fm_loss(rows, torch.Generator().manual_seed(0))
        assert torch.isfinite(loss)
        recorded = trainer.train_set.one_step(rows)[0]
        assert torch.equal(seen["q_hist"], recorded) == (sigma == 0)
        assert torch.equal(seen["q_hist"][:, -1], recorded[:, -1])


def test_jitter_is_checked():
    cfg = ExperimentConfig.load(TINY).to_dict()
    for bad in (-1e-4, float("nan"), float("inf"), "0.1", True):
        cfg["train"]["history_jitter_rad"] = bad
        with pytest.raises(ConfigError, match="history_jitter_rad"):
            ExperimentConfig.from_dict(cfg)
    cfg["train"]["history_jitter_rad"] = 1e-4
    cfg["model"]["history_encoder"] = "stream"
    with pytest.raises(ConfigError, match="history_jitter_rad"):
        ExperimentConfig.from_dict(cfg)
