"""data.extra_train_split: executions that train the model beside train's but fit neither the physics
reference, the normalizer nor the data projection limits (results/own_states/: the simulator's answers
from a model's own rollout states)."""
from __future__ import annotations

import shutil

import pytest
import torch

from conftest import write_dataset
from spirob_predictor.config import ConfigError, ExperimentConfig
from training_support import TINY, quiet_trainer, tiny_config


def test_extra_executions_train_but_fit_nothing(synthetic_dataset, tmp_path):
    data = tmp_path / "data"
    shutil.copytree(synthetic_dataset, data)
    extra = write_dataset(tmp_path / "other", {"extra": 3}, seed=7)  # other mechanics, other commands
    shutil.copytree(extra / "extra", data / "extra")
    (data / "extra" / "exec_000").rename(data / "extra" / "exec_000_faster")
    cfg = dict(train={"stage1_epochs": 1, "val_every": 5}, model={"projection_limits": "data"})
    alone = quiet_trainer(tiny_config(**cfg), data, tmp_path / "a.pt")
    both = quiet_trainer(tiny_config(data={"extra_train_split": "extra"}, **cfg), data, tmp_path / "b.pt")
    assert both.fit_report == alone.fit_report
    for name, buffer in alone.model.normalizer.named_buffers():
        assert torch.equal(buffer, dict(both.model.normalizer.named_buffers())[name]), name
    assert torch.equal(both.model.lower, alone.model.lower) and torch.equal(both.model.upper, alone.model.upper)
    recorded = len(alone.train_set.q)
    assert torch.equal(both.train_set.q[:recorded], alone.train_set.q)  # the recorded rows first
    assert len(both.train_set.samples) > len(alone.train_set.samples)
    assert int(both.train_set.samples.max()) >= recorded  # the extra executions are trained on
    assert both.fit_set.q.shape == alone.train_set.q.shape


def test_the_extra_split_is_checked(synthetic_dataset, tmp_path):
    cfg = ExperimentConfig.load(TINY).to_dict()
    for bad in ("train", "dev", "test", "", 3):
        cfg["data"]["extra_train_split"] = bad
        with pytest.raises(ConfigError, match="extra_train_split"):
            ExperimentConfig.from_dict(cfg)
    with pytest.raises(Exception, match="missing"):
        quiet_trainer(tiny_config(data={"extra_train_split": "missing"}), synthetic_dataset, tmp_path / "c.pt")
