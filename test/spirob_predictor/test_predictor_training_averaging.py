"""The weight average (train.ema_epochs): its update, and that the trainer validates and saves
the average, keeps training the last iterate, and resumes it exactly."""
from __future__ import annotations

import pytest
import torch
from torch import nn

from spirob_predictor.checkpoint import read_checkpoint
from spirob_predictor.config import ConfigError, ExperimentConfig
from spirob_predictor.training.averaging import WeightAverage, decay_for
from spirob_predictor.training.trainer import state_path_for
from training_support import TINY, quiet_trainer, tiny_config


def test_average_update_restart_and_decay():
    model = nn.Sequential(nn.Linear(3, 2), nn.BatchNorm1d(2))
    average = WeightAverage(model)
    start = {k: v.clone() for k, v in model.state_dict().items()}
    with torch.no_grad():
        model[0].weight.add_(1.0)
    model[1].num_batches_tracked += 5  # an integer buffer: copied, not averaged
    average.update(model, 0.75)
    torch.testing.assert_close(average.average["0.weight"], 0.75 * start["0.weight"] + 0.25 * model[0].weight)
    torch.testing.assert_close(average.average["0.bias"], start["0.bias"])
    assert int(average.average["1.num_batches_tracked"]) == 5
    average.restart(model)
    assert all(torch.equal(average.average[k], v) for k, v in model.state_dict().items())
    assert decay_for(0, 100) == 0.0 and decay_for(2, 50) == pytest.approx(0.99)
    with pytest.raises(KeyError, match="mismatched"):
        average.load_state_dict({"0.weight": start["0.weight"]})


def test_ema_epochs_is_checked():
    cfg = ExperimentConfig.load(TINY).to_dict()
    cfg["train"]["ema_epochs"] = -1
    with pytest.raises(ConfigError, match="ema_epochs"):
        ExperimentConfig.from_dict(cfg)


def _config(ema_epochs: float) -> ExperimentConfig:
    return tiny_config(train={"ema_epochs": ema_epochs, "val_every": 1})


def test_trainer_validates_and_saves_the_average_and_trains_the_last_iterate(synthetic_dataset, tmp_path):
    trainer = quiet_trainer(_config(5.0), synthetic_dataset, tmp_path / "ema.pt")
    trainer.run(max_epochs=1)
    saved = read_checkpoint(tmp_path / "ema.pt")["state_dict"]
    average, last = trainer.average.average, trainer.model.state_dict()
    assert all(torch.equal(saved[k], average[k]) for k in saved)  # the checkpoint is the average
    differs = [k for k in saved if saved[k].is_floating_point() and not torch.equal(saved[k], last[k])]
    assert differs, "the average equals the last iterate: nothing was averaged"
    # validation scored the average, not the last iterate, and gave the last iterate back
    state = torch.load(state_path_for(tmp_path / "ema.pt"), weights_only=True)
    assert all(torch.equal(state["model"][k], last[k]) for k in last)
    trainer.model.eval()
    of_last = trainer.validate()["es_mm"]
    trainer.model.load_state_dict(average)
    assert trainer.validate()["es_mm"] == pytest.approx(trainer.history[-1]["dev_es_mm"], rel=1e-6)
    assert of_last != pytest.approx(trainer.history[-1]["dev_es_mm"], rel=1e-6)


def test_resume_continues_the_average_exactly(synthetic_dataset, tmp_path):
    cfg = _config(1.0)
    full = quiet_trainer(cfg, synthetic_dataset, tmp_path / "full.pt")
    full.run()
    quiet_trainer(cfg, synthetic_dataset, tmp_path / "part.pt").run(max_epochs=3)
    resumed = quiet_trainer(cfg, synthetic_dataset, tmp_path / "part.pt", resume=True)
    resumed.run()
    a = torch.load(state_path_for(tmp_path / "full.pt"), weights_only=True)["average"]
    b = torch.load(state_path_for(tmp_path / "part.pt"), weights_only=True)["average"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert full.best_val == resumed.best_val


@pytest.mark.parametrize("from_average", [False, True])
def test_stage_two_trains_on_from_the_average_only_when_asked(synthetic_dataset, tmp_path, from_average):
    """train.stage_from_average: the first stage-2 epoch (its lambda_geo calibration included)
    starts from the weight average stage 1 ended with; without it, from stage 1's last iterate."""
    cfg = _config(5.0)
    cfg.train.stage_from_average = from_average
    cfg.train.lambda_geo = None
    trainer = quiet_trainer(cfg, synthetic_dataset, tmp_path / "stage.pt")
    trainer.run(max_epochs=cfg.train.stage1_epochs)
    assert trainer.phases[trainer.epoch].kind == "rollout" and trainer.phases[trainer.epoch - 1].kind == "one_step"
    average = {k: v.clone() for k, v in trainer.average.average.items()}
    last = {k: v.clone() for k, v in trainer.model.state_dict().items()}
    seen = {}
    calibrate = trainer._calibrate_lambda

    def spy(horizon):
        seen.update({k: v.clone() for k, v in trainer.model.state_dict().items()})
        return calibrate(horizon)

    trainer._calibrate_lambda = spy
    trainer.run(max_epochs=1)
    expected = average if from_average else last
    other = last if from_average else average
    assert all(torch.equal(seen[k], expected[k]) for k in seen)
    assert any(not torch.equal(seen[k], other[k]) for k in seen if seen[k].is_floating_point())


def test_stage_from_average_needs_an_average():
    cfg = ExperimentConfig.load(TINY).to_dict()
    cfg["train"].update(stage_from_average=True, ema_epochs=0)
    with pytest.raises(ConfigError, match="stage_from_average needs a weight average"):
        ExperimentConfig.from_dict(cfg)
