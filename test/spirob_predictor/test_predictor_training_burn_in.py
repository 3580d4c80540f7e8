"""Stage-2 rollouts that first sample without gradient (train.rollout_burn_in): the window starts
where each rollout itself got to, and is scored against the record that many transitions on."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from spirob_description import forward_kinematics
from spirob_predictor.config import ConfigError, ExperimentConfig
from spirob_predictor.training import trainer as trainer_module
from spirob_predictor.training.trainer import Trainer
from training_support import TINY, quiet_trainer, tiny_config


def _trainer(data: Path, out: Path, burn_in: list[int]) -> Trainer:
    cfg = tiny_config(train={"stage1_epochs": 1, "val_every": 5, "rollout_burn_in": burn_in})
    return quiet_trainer(cfg, data, out)


def test_burned_in_window_continues_each_rollout_against_the_later_record(synthetic_dataset, tmp_path, monkeypatch):
    trainer = _trainer(synthetic_dataset, tmp_path / "flow.pt", [0, 4])
    seen = {}

    def spy(name, fn):
        def wrapped(*args, **kwargs):
            out = fn(*args, **kwargs)
            seen[name] = (args, out)
            return out
        monkeypatch.setattr(trainer_module, name, wrapped)

    spy("sample_rollout", trainer_module.sample_rollout)
    spy("recursive_rollout", trainer_module.recursive_rollout)
    real_loss = trainer.geo_loss
    trainer.geo_loss = lambda *args: (seen.__setitem__("loss", args), real_loss(*args))[1]

    ts, length, k, burn, horizon = trainer.train_set, trainer.history_length, trainer.cfg.train.rollout_samples, 4, 3
    rows = ts.window_starts(burn + horizon)[:3]
    loss, parts = trainer._geo_loss(rows, horizon, torch.Generator().manual_seed(0), burn_in=burn)

    q_hist, u_hist, u_future, _ = ts.window(rows, burn + horizon)
    lead_args, lead = seen["sample_rollout"]
    assert torch.equal(lead_args[3], q_hist) and torch.equal(lead_args[5], u_future[:, :burn])
    assert lead.shape == (k, 3, burn, 23) and not lead.requires_grad
    (_, _, _, qh, uh, uf, n_samples, *_), pred = seen["recursive_rollout"]
    later_q, later_u = ts.history(rows + burn)  # the recorded history at t + b
    assert n_samples == 1 and qh.shape == (k * 3, length, 23)
    for j in range(k):  # row j * B + i: rollout j of history i
        block = qh[j * 3:(j + 1) * 3]
        assert torch.equal(block[:, -burn:], lead[j])  # its own samples ...
        assert torch.equal(block[:, :length - burn], later_q[:, :length - burn])  # ... after the recorded ones
        assert torch.equal(uh[j * 3:(j + 1) * 3], later_u)
        assert torch.equal(uf[j * 3:(j + 1) * 3], ts.window(rows + burn, horizon)[2])
    pred_pos, obs_pos, start, pred_start = seen["loss"]
    fk = lambda q: forward_kinematics(q, trainer.robot)  # noqa: E731
    assert torch.allclose(obs_pos, fk(ts.window(rows + burn, horizon)[3]))  # q_{t+b+1 .. t+b+H}
    assert torch.allclose(start, fk(ts.q[rows + burn])) and torch.allclose(pred_start, fk(lead[:, :, -1]))
    assert pred_pos.shape == (k, 3, horizon, 23, 2) and torch.allclose(pred_pos, fk(pred.reshape(k, 3, horizon, 23)))
    assert torch.isfinite(loss) and loss.requires_grad and set(parts) >= {"body", "motion"}
    loss.backward()
    grads = [p.grad for p in trainer.model.head.parameters() if p.grad is not None]
    assert grads and max(float(g.abs().max()) for g in grads) > 0


def test_burn_in_runs_in_training_and_is_checked(synthetic_dataset, tmp_path):
    trainer = _trainer(synthetic_dataset, tmp_path / "flow.pt", [0, 5])
    assert [(p.horizon, p.burn_in) for p in trainer.phases if p.kind == "rollout"] == [(2, 0), (3, 5)]
    summary = trainer.run()
    assert np.isfinite(summary["best_dev_es_mm"]) and all(np.isfinite(h["dev_es_mm"]) for h in trainer.history)
    cfg = ExperimentConfig.load(TINY).to_dict()
    for bad in ([4], [0, -1]):
        cfg["train"]["rollout_burn_in"] = bad
        with pytest.raises(ConfigError, match="rollout_burn_in"):
            ExperimentConfig.from_dict(cfg)
    too_long = _trainer(synthetic_dataset, tmp_path / "long.pt", [0, 10_000])
    with pytest.raises(ConfigError, match="burn-in of 10000"):
        too_long.run()


def test_burn_in_can_draw_its_source_correlated_in_time(synthetic_dataset, tmp_path, monkeypatch):
    """train.rollout_burn_in_source_correlation reaches the burn-in's sampler only; the window
    keeps the sampler's own (sampling.source_correlation, 0 here)."""
    trainer = _trainer(synthetic_dataset, tmp_path / "flow.pt", [0, 4])
    trainer.cfg.train.rollout_burn_in_source_correlation = 0.65
    rhos = {}
    for name in ("sample_rollout", "recursive_rollout"):
        fn = getattr(trainer_module, name)
        monkeypatch.setattr(trainer_module, name, lambda *a, _fn=fn, _name=name, **kw: (
            rhos.__setitem__(_name, kw["source_correlation"]), _fn(*a, **kw))[1])
    rows = trainer.train_set.window_starts(7)[:2]
    loss, _ = trainer._geo_loss(rows, 3, torch.Generator().manual_seed(0), burn_in=4)
    assert rhos == {"sample_rollout": 0.65, "recursive_rollout": 0.0} and torch.isfinite(loss)
    cfg = ExperimentConfig.load(TINY).to_dict()
    for bad, message in ((1.0, "lie in"), (float("nan"), "lie in")):
        cfg["train"]["rollout_burn_in_source_correlation"] = bad
        with pytest.raises(ConfigError, match=message):
            ExperimentConfig.from_dict(cfg)
    cfg["train"]["rollout_burn_in_source_correlation"] = 0.5
    cfg["sampling"]["truncate"] = True
    with pytest.raises(ConfigError, match="untruncated"):
        ExperimentConfig.from_dict(cfg)
