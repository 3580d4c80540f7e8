"""Cheap transitions: the streaming history encoder against the windowed GRU it
replaces, the streamed rollout against re-encoding everything, stage 1's streamed histories,
a few-step sampler's Energy Score against the 40-step sampler's, and the source correlated in
time (sampling.source_correlation)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from spirob_description import default_robot
from spirob_predictor.config import ConfigError, SamplingConfig
from spirob_predictor.data.normalizer import Normalizer
from spirob_predictor.forecaster import physics_condition, recursive_rollout
from spirob_predictor.models.heads.base import correlate_in_time
from spirob_predictor.models.transition import TransitionModel
from spirob_predictor.physics.reference import PhysicsReference
from training_support import quiet_trainer, tiny_config

ROBOT = default_robot()


def _model(history_encoder: str = "window", seed: int = 0, **changes) -> TransitionModel:
    """flow_tiny.yaml's model with ``changes`` to its ModelConfig (test_predictor_rollout_latent.py too)."""
    cfg = tiny_config(model={"history_encoder": history_encoder, **changes}).model
    torch.manual_seed(seed)
    norm = Normalizer(ROBOT.n_joints)
    norm.delta_std.fill_(2e-3)
    norm.q_std.fill_(0.3)
    norm.u_std.fill_(2.0)
    return TransitionModel(cfg, norm, torch.as_tensor(ROBOT.lower), torch.as_tensor(ROBOT.upper)).eval()


def _sequences(batch: int, steps: int, seed: int = 1):
    gen = torch.Generator().manual_seed(seed)
    q = torch.cumsum(torch.randn(batch, steps, ROBOT.n_joints, generator=gen) * 3e-3, 1)
    u = torch.rand(batch, steps, 2, generator=gen) * 5
    return q, u


def test_streamed_state_equals_the_windowed_gru_over_everything_seen():
    model = _model("stream")
    enc, norm = model.history_encoder, model.normalizer
    q, u = _sequences(3, 6 + 9)
    with torch.no_grad():
        state = enc.initial_state(q[:, :6], u[:, :6], norm)
        assert torch.allclose(state[-1], enc(q[:, :6], u[:, :6], norm), atol=1e-6)
        for i in range(6, 15):
            state = enc.step(state, q[:, i], q[:, i - 1], u[:, i], norm)
            assert torch.allclose(state[-1], enc(q[:, :i + 1], u[:, :i + 1], norm), atol=1e-5)
        # It is not the windowed code of the last 6 samples (it remembers more).
        assert not torch.allclose(state[-1], enc(q[:, -6:], u[:, -6:], norm), atol=1e-3)
        # The code after every prefix in one call.
        codes = enc.sequence(q, u, norm)
        for n in (1, 6, 11, 15):
            assert torch.allclose(codes[:, n - 1], enc(q[:, :n], u[:, :n], norm), atol=1e-5)


def test_streamed_rollout_equals_reencoding_the_whole_history_each_transition():
    """recursive_rollout of a streaming model gives, draw for draw, what sample_next gives with
    the history code recomputed from scratch over the window and every sample appended since."""
    model = _model("stream")
    physics = PhysicsReference(ROBOT, substeps=2)
    q, u = _sequences(2, 6)
    u_future = torch.rand(2, 7, 2, generator=torch.Generator().manual_seed(3)) * 5
    with torch.no_grad():
        out = recursive_rollout(model, physics, 1 / 60, q, u, u_future, 3, torch.Generator().manual_seed(4), steps=3)
        gen = torch.Generator().manual_seed(4)
        qs, us, uf = q.repeat(3, 1, 1), u.repeat(3, 1, 1), u_future.repeat(3, 1, 1)
        expected = []
        for j in range(7):
            code = model.history_encoder(qs, us, model.normalizer)
            q_phys = physics_condition(physics, qs, uf[:, j], 1 / 60)
            q_next = model.sample_next(qs[:, -6:], us[:, -6:], uf[:, j], q_phys, gen, 3, history=code)
            expected.append(q_next)
            qs, us = torch.cat([qs, q_next[:, None]], 1), torch.cat([us, uf[:, j, None]], 1)
    expected = torch.stack(expected, 1).reshape(3, 2, 7, -1)
    assert torch.allclose(out, expected, atol=1e-5)
    # The first transition is the windowed model's (same weights, same noise): both encode the window.
    window = _model("window")
    window.load_state_dict(model.state_dict())
    with torch.no_grad():
        first = recursive_rollout(window, physics, 1 / 60, q, u, u_future[:, :1], 3, torch.Generator().manual_seed(4),
                                  steps=3)
    assert torch.allclose(first[:, :, 0], out[:, :, 0], atol=1e-6)


def test_stage_one_trains_the_stream_on_rollout_length_histories(synthetic_dataset, tmp_path):
    """Each row's code is the GRU over the L + j samples ending at its t (j <= stream_history_steps,
    inside its execution), and j varies between rows."""
    cfg = tiny_config(model={"history_encoder": "stream"}, train={"stream_history_steps": 12})
    trainer = quiet_trainer(cfg, synthetic_dataset, tmp_path / "s.pt", debug=True)
    ts, length, model = trainer.train_set, trainer.history_length, trainer.model
    rows = ts.samples[torch.randperm(len(ts.samples), generator=torch.Generator().manual_seed(0))[:64]]
    with torch.no_grad():
        picked, codes = trainer._streamed_rows(rows, torch.Generator().manual_seed(1))
    assert picked.shape == rows.shape and codes.shape == (64, cfg.model.gru_hidden)
    seen = []
    for b, t in enumerate(picked.tolist()):
        first = int(ts.starts[np.searchsorted(ts.starts, t, side="right") - 1])
        assert t - first >= length  # a full window and u_{t-L} exist: a training row
        matches = []
        for n in range(length, min(length + 12, t - first) + 1):
            idx = torch.arange(t - n + 1, t + 1)
            with torch.no_grad():
                code = model.history_encoder(ts.q[idx][None], ts.u[idx - 1][None], model.normalizer)[0]
            if torch.allclose(code, codes[b], atol=1e-5):
                matches.append(n)
        assert matches, f"row {t}: no history of length {length}..{length + 12} inside its execution gives its code"
        seen.append(matches[0])
    assert len(set(seen)) > 5  # j varies


def test_distilled_one_step_sampler_matches_the_forty_step_energy_score():
    """A tiny Flow head on a bimodal target (two conditions, modes at +-1.5 along one axis each):
    its 1-step Euler sampler blurs the modes (ES > 1.2x its 40-step ES); after few-step
    distillation (FlowHead.distillation_loss, the trainer's train.distill_*) the 1-step sampler
    is within 6 % of the 40-step teacher."""
    import copy

    from spirob_predictor.models.heads.flow import FlowHead

    torch.manual_seed(0)
    conds = torch.eye(2, 4)
    gen = torch.Generator().manual_seed(1)

    def target(idx):
        sign = torch.where(torch.rand(idx.shape, generator=gen) < 0.5, -1.5, 1.5)
        z = 0.1 * torch.randn(len(idx), 2, generator=gen)
        z[idx == 0, 0] += sign[idx == 0]
        z[idx == 1, 1] += sign[idx == 1]
        return z

    def energy_score(head, steps):
        total = 0.0
        for i in range(2):
            obs = target(torch.full((400,), i))
            pred = head.integrate(torch.randn(256, 2, generator=gen), conds[i].expand(256, 4), steps)
            total += float(torch.cdist(pred, obs).mean() - torch.cdist(pred, pred).sum() / (2 * 256 * 255)) / 2
        return total

    head = FlowHead(2, 4, hidden=48, layers=3, time_embed_dim=16)
    opt = torch.optim.Adam(head.parameters(), 3e-3)
    for _ in range(200):
        idx = torch.randint(2, (128,), generator=gen)
        loss = head.loss(target(idx), conds[idx], gen)
        opt.zero_grad()
        loss.backward()
        opt.step()
    teacher = copy.deepcopy(head).requires_grad_(False)
    with torch.no_grad():
        es40, es1 = energy_score(teacher, 40), energy_score(teacher, 1)
    assert es1 > 1.2 * es40, (es1, es40)
    opt = torch.optim.Adam(head.parameters(), 1e-3)
    for _ in range(100):
        c = conds[torch.randint(2, (128,), generator=gen)]
        loss = head.distillation_loss(torch.randn(128, 2, generator=gen), c, teacher, c, 1, "euler", 40)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        distilled = energy_score(head, 1)
    assert distilled < 1.06 * es40, (distilled, es40)


def test_flow_trained_from_the_truncated_source_keeps_the_targets_spread():
    """Sampled from a source truncated to [-1, 1], a flow trained from N(0, I) reaches only the
    central part of a wide target (about half its spread); trained from the truncated source
    (train.fm_source: sampling) it carries that source onto the whole target."""
    from spirob_predictor.models.heads.flow import FlowHead

    cond = torch.zeros(256, 4)
    target_std = 2.0

    def trained(truncate: bool) -> FlowHead:
        torch.manual_seed(0)
        gen = torch.Generator().manual_seed(1)
        head = FlowHead(2, 4, hidden=48, layers=3, time_embed_dim=16)
        opt = torch.optim.Adam(head.parameters(), 3e-3)
        for _ in range(200):
            loss = head.loss(target_std * torch.randn(256, 2, generator=gen), cond, gen, truncate)
            opt.zero_grad()
            loss.backward()
            opt.step()
        return head

    heads = {truncate: trained(truncate) for truncate in (False, True)}
    gen = torch.Generator().manual_seed(2)
    with torch.no_grad():
        stds = {truncate: float(head.sample(cond, gen, 20, truncate=True).std()) for truncate, head in heads.items()}
    assert stds[False] < 0.7 * target_std, stds
    assert abs(stds[True] - target_std) < 0.15 * target_std, stds


def test_fm_source_is_refused_for_heads_without_a_flow_source(synthetic_dataset, tmp_path):
    from spirob_predictor.config import ConfigError
    cfg = tiny_config(model={"type": "cvae"}, train={"fm_source": "sampling"})
    with pytest.raises(ConfigError, match="fm_source"):
        quiet_trainer(cfg, synthetic_dataset, tmp_path / "c.pt", debug=True)
    from spirob_predictor.models.heads import HEADS
    for kind in ("cvae", "diffusion"):  # the heads themselves refuse it too
        head = HEADS[kind](cfg.model, 23)
        with pytest.raises(ValueError, match="no source"):
            head.loss(torch.zeros(4, 23), torch.zeros(4, cfg.model.cond_dim), None, True)


def test_trainer_distils_after_stage_one_and_resumes_with_its_teacher(synthetic_dataset, tmp_path):
    """A distill phase follows stage 1; the teacher is the stage-1 model, frozen, and a resumed
    run gets the same teacher back from the state file."""
    cfg = tiny_config(model={"history_encoder": "stream"},
                      train={"stream_history_steps": 12, "distill_epochs": 1, "distill_weight": 1.0,
                             "distill_teacher_steps": 8})
    out = tmp_path / "d.pt"
    trainer = quiet_trainer(cfg, synthetic_dataset, out, debug=True)
    assert [p.kind for p in trainer.phases] == ["one_step", "distill", "rollout"]
    trainer.run(max_epochs=1)
    stage1 = {k: v.clone() for k, v in trainer.model.state_dict().items()}
    trainer.run(max_epochs=1)
    assert trainer.history[-1]["phase"] == "distill" and np.isfinite(trainer.history[-1]["distill"])
    assert all(torch.equal(v, stage1[k]) for k, v in trainer.teacher.state_dict().items())
    assert not all(torch.equal(v, stage1[k]) for k, v in trainer.model.state_dict().items())
    resumed = quiet_trainer(cfg, synthetic_dataset, out, debug=True, resume=True)
    assert all(torch.equal(v, stage1[k]) for k, v in resumed.teacher.state_dict().items())
    resumed.run()
    assert np.isfinite(resumed.history[-1]["distill"]) and out.is_file()


@pytest.mark.parametrize("rho", [0.6, -0.4])
def test_the_correlated_source_keeps_standard_draws_with_the_asked_lag_correlation(rho):
    noise = torch.randn(40, 20000, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    z = correlate_in_time(noise, rho)
    assert torch.equal(z[0], noise[0])
    std = z.std(1)  # every transition still N(0, 1), so one-step sampling is the model's own
    assert (std - 1).abs().max() < 0.03 and z.mean(1).abs().max() < 0.03
    for lag in (1, 2, 5):
        corr = (z[lag:] * z[:-lag]).mean(1).mean()  # unit variance: the mean product is the correlation
        assert abs(corr - rho ** lag) < 0.01, (lag, float(corr))
    assert correlate_in_time(noise, 0.0) is noise
    # Independent draws would sum to a variance of H; correlated ones to H (1 + rho) / (1 - rho) roughly.
    ratio = float(z.sum(0).var() / noise.sum(0).var())
    assert abs(ratio - (1 + rho) / (1 - rho)) < 0.25 * (1 + rho) / (1 - rho)


@pytest.mark.parametrize("bad, match", [({"source_correlation": 1.0}, "in \\(-1, 1\\)"),
                                        ({"source_correlation": float("nan")}, "in \\(-1, 1\\)"),
                                        ({"source_correlation": 0.5, "truncate": True}, "untruncated")])
def test_sampling_refuses_a_source_correlation_it_cannot_draw(bad, match):
    with pytest.raises(ConfigError, match=match):
        SamplingConfig(**bad)
    assert SamplingConfig(source_correlation=-0.99).source_correlation == -0.99


def _train_spying_rollouts(dataset, out: Path, monkeypatch, sampling: dict, train: dict) -> list[tuple[str, int, dict]]:
    """Train flow_tiny.yaml with ``sampling`` and ``train`` changes into ``out``, recording each of
    the trainer's rollout calls as (function, n_samples, keyword arguments)."""
    from spirob_predictor import forecaster
    from spirob_predictor.training import trainer as trainer_module
    seen: list[tuple[str, int, dict]] = []
    for name in ("recursive_rollout", "sample_rollout"):
        def wrapped(*args, _fn=getattr(forecaster, name), _name=name, **kwargs):
            seen.append((_name, args[6], kwargs))
            return _fn(*args, **kwargs)
        monkeypatch.setattr(trainer_module, name, wrapped)
    quiet_trainer(tiny_config(sampling=sampling, train=train), dataset, out, debug=True).run()
    return seen


def test_a_config_s_source_correlation_reaches_training_rollouts_and_the_checkpoint(synthetic_dataset, tmp_path,
                                                                                   monkeypatch):
    """The rollout solver is the inference solver: stage 2's burn-in and scored windows and the
    dev selection sample with sampling.source_correlation, and the checkpoint samples with it."""
    from spirob_predictor.checkpoint import load_forecaster
    out = tmp_path / "rho.pt"
    seen = _train_spying_rollouts(synthetic_dataset, out, monkeypatch, {"source_correlation": 0.6},
                                  {"rollout_burn_in": [0, 3]})
    assert {name for name, _, _ in seen} == {"recursive_rollout", "sample_rollout"}
    assert all(kw.get("source_correlation", 0.0) == 0.6 for _, _, kw in seen), seen
    assert load_forecaster(out).source_correlation == 0.6


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan"), float("inf"), True, "1.1"])
def test_sampling_refuses_a_source_scale_that_is_no_standard_deviation(scale):
    with pytest.raises(ConfigError, match="source_scale"):
        SamplingConfig(source_scale=scale)
    assert SamplingConfig(source_scale=1.2, truncate=True).source_scale == 1.2


def test_a_config_s_source_scale_reaches_the_dev_selection_and_the_checkpoint_not_training(synthetic_dataset,
                                                                                          tmp_path, monkeypatch):
    """sampling.source_scale is the test protocol's: the trainer's dev selection samples with it
    and the checkpoint keeps it, while stage 2's rollouts (burn-in and scored windows) draw the
    source the model is trained from (scale 1)."""
    from spirob_predictor.checkpoint import load_forecaster
    out = tmp_path / "scale.pt"
    seen = _train_spying_rollouts(synthetic_dataset, out, monkeypatch, {"source_scale": 1.25},
                                  {"rollout_burn_in": [0, 3], "val_samples": 5, "rollout_samples": 3})
    scale = lambda kw: kw.get("source_scale", 1.0)  # noqa: E731
    dev = {scale(kw) for name, k, kw in seen if name == "sample_rollout" and k == 5}  # val_samples: the selection
    training = {scale(kw) for name, k, kw in seen if not (name == "sample_rollout" and k == 5)}
    assert dev == {1.25} and training == {1.0}, seen
    assert load_forecaster(out).source_scale == 1.25
