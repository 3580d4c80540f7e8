"""Normalizer (eq. 9) round trips, joint-limit projection (eq. 12), truncated source, configs."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch

from spirob_description import default_robot
from spirob_predictor.config import ConfigError, ExperimentConfig
from spirob_predictor.data.normalizer import Normalizer
from spirob_predictor.models.heads import source_noise
from spirob_predictor.models.transition import TransitionModel

CONFIGS = Path(__file__).resolve().parents[2] / "config" / "train"


def _fitted() -> Normalizer:
    gen = torch.Generator().manual_seed(0)
    q = torch.randn(200, 23, generator=gen) * 0.2
    delta = torch.randn(200, 23, generator=gen) * torch.linspace(1e-3, 1e-2, 23) + 0.003
    delta[:, 5] = 0.0  # a joint that never moved
    u = torch.rand(200, 2, generator=gen) * 5
    pos = torch.randn(200, 23, 2, generator=gen)
    return Normalizer.fit(q, delta, u, pos, pos * 3)


def test_round_trip_and_state_dict():
    norm = _fitted()
    delta = torch.randn(50, 23) * 0.01
    assert torch.allclose(norm.z_to_delta(norm.delta_to_z(delta)), delta, atol=1e-7)
    assert (norm.delta_std > 0).all() and torch.isfinite(norm.delta_to_z(delta)).all()
    other = Normalizer(23)
    other.load_state_dict(norm.state_dict())
    assert torch.equal(other.delta_to_z(delta), norm.delta_to_z(delta))
    assert float(other.vel_scale) == pytest.approx(3 * float(other.pos_scale), rel=0.05)


def test_residual_statistics_are_fitted_when_given_and_default_in_older_checkpoints():
    gen = torch.Generator().manual_seed(1)
    q, delta, u = torch.randn(200, 23, generator=gen), torch.randn(200, 23, generator=gen), torch.rand(200, 2)
    pos = torch.randn(200, 23, 2, generator=gen)
    residual = torch.randn(200, 23, generator=gen) * 2e-3 + 1e-3
    norm = Normalizer.fit(q, delta, u, pos, pos, residual)
    assert torch.allclose(norm.residual_mean, residual.mean(0))
    assert torch.allclose(norm.residual_std, residual.std(0, unbiased=False))
    plain = Normalizer.fit(q, delta, u, pos, pos)
    assert torch.equal(plain.residual_mean, torch.zeros(23)) and torch.equal(plain.residual_std, torch.ones(23))
    residual[3, 4] = float("nan")
    with pytest.raises(ValueError, match="residual"):
        Normalizer.fit(q, delta, u, pos, pos, residual)
    # A state dict written before the residual statistics existed still loads (strictly).
    old = {k: v for k, v in norm.state_dict().items() if not k.startswith("residual")}
    loaded = Normalizer(23)
    loaded.load_state_dict(old)
    assert torch.equal(loaded.delta_std, norm.delta_std) and torch.equal(loaded.residual_std, torch.ones(23))


def test_normalizer_refuses_non_finite_data():
    q = torch.zeros(10, 23)
    q[3, 2] = float("nan")
    with pytest.raises(ValueError, match="finite"):
        Normalizer.fit(q, q, torch.zeros(10, 2), torch.zeros(10, 23, 2), torch.zeros(10, 23, 2))


def test_joint_limit_projection_clips_each_joint():
    robot = default_robot()
    model = TransitionModel(ExperimentConfig.load(CONFIGS / "flow_tiny.yaml").model, _fitted(),
                            torch.as_tensor(robot.lower), torch.as_tensor(robot.upper))
    q = torch.tensor([[-2.0] * 11 + [0.1] + [2.0] * 11])
    out = model.project(q)
    assert torch.allclose(out[0, :11], torch.as_tensor(robot.lower[:11], dtype=torch.float32))
    assert torch.allclose(out[0, 12:], torch.as_tensor(robot.upper[12:], dtype=torch.float32))
    assert float(out[0, 11]) == pytest.approx(0.1)


def test_truncated_source_stays_inside_unit_box():
    gen = torch.Generator().manual_seed(1)
    z = source_noise((4000, 23), gen, truncate=True)
    assert z.abs().max() <= 1.0 and z.std() < 0.6  # a truncated N(0, 1) has std ~0.54
    assert source_noise((4000, 23), gen, truncate=False).abs().max() > 2.0


@pytest.mark.parametrize("name", sorted(p.name for p in CONFIGS.glob("*.yaml")))
def test_committed_configs_load(name):
    cfg = ExperimentConfig.load(CONFIGS / name)
    assert cfg.train.rollout_samples >= 2


def test_config_errors_name_the_bad_value(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  type: gan\n")
    with pytest.raises(ConfigError, match="gan"):
        ExperimentConfig.load(bad)
    bad.write_text("train:\n  rollout_samples: 1\n")
    with pytest.raises(ConfigError, match="rollout_samples"):
        ExperimentConfig.load(bad)
    bad.write_text("model:\n  hiden: 3\n")
    with pytest.raises(ConfigError, match="hiden"):
        ExperimentConfig.load(bad)


def test_variant_configs_override_only_what_differs():
    base = ExperimentConfig.load(CONFIGS / "flow.yaml")
    short = ExperimentConfig.load(CONFIGS / "flow_short_history.yaml")
    no_physics = ExperimentConfig.load(CONFIGS / "flow_no_physics.yaml")
    assert short.data.history_length(1 / 60) == 2 and base.data.history_length(1 / 60) == 30
    assert not no_physics.model.use_physics and base.model.use_physics
    assert short.model == base.model and no_physics.train == base.train


@pytest.mark.parametrize("yaml_text, field", [
    ('train:\n  batch_size: "256"\n', "batch_size"),
    ("model:\n  gru_hidden: 12.7\n", "gru_hidden"),
    ("sampling:\n  steps: 2.5\n", "steps"),
    ('model:\n  use_physics: "no"\n', "use_physics"),
    ("train:\n  rollout_windows: [4, '8']\n", r"rollout_windows\[1\]"),
    ("train:\n  geo_weights: {body: '1'}\n", "geo_weights.body"),
    ("train:\n  lr: true\n", "lr"),
    ("data:\n  align_commands_n: 0\n", "align_commands_n"),
    ("data:\n  align_commands_n: .nan\n", "align_commands_n"),
    ("train:\n  fm_source: truncated\n", "fm_source"),
    ("model:\n  diffusion_prediction: x0\n", "diffusion_prediction"),
])
def test_config_values_must_have_their_field_type(tmp_path, yaml_text, field):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml_text)
    with pytest.raises(ConfigError, match=field):
        ExperimentConfig.load(bad)


def test_config_accepts_an_int_for_a_float_and_null_for_optionals(tmp_path):
    ok = tmp_path / "ok.yaml"
    ok.write_text("train:\n  lr: 1\n  lambda_geo: null\n  rollout_grad_block: 4\n")
    cfg = ExperimentConfig.load(ok)
    assert isinstance(cfg.train.lr, float) and cfg.train.lr == 1.0
    assert cfg.train.lambda_geo is None and cfg.train.rollout_grad_block == 4
