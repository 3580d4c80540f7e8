"""The per-rollout latent (model.rollout_latent_dim): one draw w per rollout, A w added to every
transition's condition, kept when a rollout is continued (the trainer's burn-in, then its window).
The compiled rollout against the torch path with a latent: test_predictor_compiled_flow.py."""
from __future__ import annotations

import pytest
import torch

from spirob_description import default_robot
from spirob_predictor.config import ConfigError, ExperimentConfig
from spirob_predictor.forecaster import physics_condition, recursive_rollout, sample_rollout
from spirob_predictor.models import compiled_flow
from spirob_predictor.models.transition import TransitionModel
from spirob_predictor.physics.reference import PhysicsReference
from spirob_predictor.training import trainer as trainer_module
from test_predictor_sampler import _model as tiny_model
from training_support import TINY, quiet_trainer, tiny_config
ROBOT = default_robot()
DT = 1 / 60


def _model(latent_dim: int, seed: int = 0) -> TransitionModel:
    model = tiny_model(seed=seed, rollout_latent_dim=latent_dim)
    if latent_dim:
        with torch.no_grad():
            model.latent_in.weight.mul_(20.0)  # large enough that its effect cannot hide in rounding
    return model


def _inputs(batch: int, length: int, horizon: int):
    gen = torch.Generator().manual_seed(1)
    q = torch.cumsum(torch.randn(batch, length, ROBOT.n_joints, generator=gen) * 3e-3, 1)
    u = torch.rand(batch, length, 2, generator=gen) * 5
    return q, u, torch.rand(batch, horizon, 2, generator=gen) * 5


def test_each_rollout_keeps_one_latent_added_to_every_condition():
    model, physics = _model(3), PhysicsReference(ROBOT, substeps=2)
    q, u, uf = _inputs(2, 6, 5)
    k, rows = 4, 4 * 2
    with torch.no_grad():
        latent = torch.randn(rows, 3, generator=torch.Generator().manual_seed(7))
        out = recursive_rollout(model, physics, DT, q, u, uf, k, torch.Generator().manual_seed(4), steps=2,
                                latent=latent)
        gen = torch.Generator().manual_seed(4)
        qh, uh, ufr = q.repeat(k, 1, 1), u.repeat(k, 1, 1), uf.repeat(k, 1, 1)
        shift = latent @ model.latent_in.weight.T
        expected = []
        for j in range(5):
            q_phys = physics_condition(physics, qh, ufr[:, j], DT)
            c = model.condition(qh, uh, ufr[:, j], q_phys) + shift
            q_next = model.sample_next(qh, uh, ufr[:, j], q_phys, gen, 2, condition=c)
            expected.append(q_next)
            qh, uh = torch.cat([qh[:, 1:], q_next[:, None]], 1), torch.cat([uh[:, 1:], ufr[:, j, None]], 1)
        assert torch.allclose(out, torch.stack(expected, 1).reshape(k, 2, 5, -1), atol=1e-5)
        # Without a given latent it is drawn from the generator first, one per rollout row.
        gen = torch.Generator().manual_seed(4)
        drawn = recursive_rollout(model, physics, DT, q, u, uf, k, gen, steps=2)
        gen = torch.Generator().manual_seed(4)
        first = torch.randn(rows, 3, generator=gen)
        assert torch.equal(drawn, recursive_rollout(model, physics, DT, q, u, uf, k, gen, steps=2, latent=first))
        # Another latent, the same per-transition sources: another ensemble.
        other = recursive_rollout(model, physics, DT, q, u, uf, k, torch.Generator().manual_seed(4), steps=2,
                                  latent=-latent)
        assert (other - out).abs().max() > 1e-4
        with pytest.raises(ValueError, match="one row per rollout"):
            recursive_rollout(model, physics, DT, q, u, uf, k, None, steps=2, latent=latent[:3])


def test_a_continued_rollout_with_its_latent_equals_the_whole_rollout():
    """The trainer's burn-in then window: the window's rollouts continue the burn-in's with the
    same latent, so the two calls give what one rollout over both gives, draw for draw."""
    model, physics = _model(2), PhysicsReference(ROBOT, substeps=2)
    q, u, uf = _inputs(3, 6, 7)
    k, burn = 2, 4
    latent = torch.randn(k * 3, 2, generator=torch.Generator().manual_seed(9))
    with torch.no_grad():
        whole = recursive_rollout(model, physics, DT, q, u, uf, k, torch.Generator().manual_seed(5), steps=2,
                                  latent=latent)
        gen = torch.Generator().manual_seed(5)
        lead = sample_rollout(model, physics, DT, q, u, uf[:, :burn], k, gen, steps=2, latent=latent)
        qh = torch.cat([q.expand(k, -1, -1, -1), lead], 2)[:, :, -6:].flatten(0, 1)
        uh = torch.cat([u, uf[:, :burn]], 1)[:, -6:].repeat(k, 1, 1)
        rest = recursive_rollout(model, physics, DT, qh, uh, uf[:, burn:].repeat(k, 1, 1), 1, gen, steps=2,
                                 latent=latent).reshape(k, 3, 7 - burn, -1)
    assert torch.allclose(torch.cat([lead, rest], 2), whole, atol=1e-5)
    assert compiled_flow.compiled_rollout(model) is not None  # the burn-in ran compiled, with the given latent
    plain = _model(0)
    runner = compiled_flow.compiled_rollout(plain)
    with pytest.raises(ValueError, match="without one"):
        runner.rollout(physics, DT, q, u, uf, k, None, 2, latent=latent)


def test_only_the_rollout_loss_trains_the_latent():
    model = _model(3).train()
    q, u, uf = _inputs(4, 6, 1)
    physics = PhysicsReference(ROBOT, substeps=2)
    q_phys = physics_condition(physics, q, uf[:, 0], DT)
    model.loss(q, u, uf[:, 0], q_phys, q[:, -1] + 1e-3, torch.Generator().manual_seed(0)).backward()
    assert model.latent_in.weight.grad is None  # the one-step loss sees w = 0
    out = recursive_rollout(model, physics, DT, q, u, uf, 2, torch.Generator().manual_seed(0), steps=2)
    out.square().sum().backward()
    assert float(model.latent_in.weight.grad.abs().max()) > 0
    assert _model(0).draw_latent(5) is None
    cfg = ExperimentConfig.load(TINY).to_dict()
    cfg["model"]["rollout_latent_dim"] = -1
    with pytest.raises(ConfigError, match="rollout_latent_dim"):
        ExperimentConfig.from_dict(cfg)


def test_the_trainer_keeps_each_rollouts_latent_from_burn_in_through_the_window(synthetic_dataset, tmp_path,
                                                                               monkeypatch):
    cfg = tiny_config(model={"rollout_latent_dim": 2}, train={"stage1_epochs": 1, "rollout_burn_in": [0, 4]})
    trainer = quiet_trainer(cfg, synthetic_dataset, tmp_path / "flow.pt")
    seen = {}
    for name in ("sample_rollout", "recursive_rollout"):
        real = getattr(trainer_module, name)
        monkeypatch.setattr(trainer_module, name,
                            lambda *a, _real=real, _name=name, **kw: (seen.__setitem__(_name, kw["latent"]),
                                                                      _real(*a, **kw))[1])
    rows = trainer.train_set.window_starts(4 + 3)[:3]
    loss, _ = trainer._geo_loss(rows, 3, torch.Generator().manual_seed(0), burn_in=4)
    k = trainer.cfg.train.rollout_samples
    assert seen["sample_rollout"].shape == (k * 3, 2) and seen["recursive_rollout"] is seen["sample_rollout"]
    loss.backward()
    assert float(trainer.model.latent_in.weight.grad.abs().max()) > 0
