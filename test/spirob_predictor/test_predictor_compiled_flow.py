"""The compiled Flow rollout (models/flow_rollout.c) against the torch rollout it replaces at
inference: the same source draws from the same generator give the same ensemble, for every
encoder, solver and conditioning the C code has a branch for, and the forecaster takes it by
default and rebuilds it when the weights change."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch

from spirob_description import default_robot
from spirob_predictor.config import ExperimentConfig, SamplingConfig
from spirob_predictor.data.normalizer import Normalizer
from spirob_predictor.forecaster import GenerativeForecaster, recursive_rollout, sample_rollout
from spirob_predictor.models import compiled_flow
from spirob_predictor.models.transition import TransitionModel
from spirob_predictor.physics.reference import PhysicsReference

ROOT = Path(__file__).resolve().parents[2]
ROBOT = default_robot()
DT = 1 / 60


def _model(seed: int = 0, **changes) -> TransitionModel:
    """A small Flow model with widths that are not multiples of the kernel's 8-float vectors."""
    widths = {"gru_hidden": 13, "cond_hidden": 37, "cond_dim": 19, "head_hidden": 29, "head_layers": 3}
    cfg = dataclasses.replace(ExperimentConfig.load(ROOT / "config" / "train" / "flow_tiny.yaml").model,
                              **{**widths, **changes})
    torch.manual_seed(seed)
    norm = Normalizer(ROBOT.n_joints)
    norm.delta_mean.normal_(0, 1e-4)
    norm.delta_std.uniform_(1e-3, 4e-3)
    norm.q_mean.normal_(0, 0.1)
    norm.q_std.fill_(0.3)
    norm.u_mean.fill_(3.0)
    norm.u_std.fill_(2.0)
    norm.residual_mean.normal_(0, 1e-4)
    norm.residual_std.uniform_(5e-4, 2e-3)
    model = TransitionModel(cfg, norm, torch.as_tensor(ROBOT.lower), torch.as_tensor(ROBOT.upper)).eval()
    with torch.no_grad():  # LayerNorm affine parameters away from their 1 / 0 initialisation
        for module in model.head.modules():
            if isinstance(module, torch.nn.LayerNorm):
                module.weight.uniform_(0.5, 1.5)
                module.bias.normal_(0, 0.2)
    return model


def _inputs(batch: int, length: int, horizon: int, seed: int = 1):
    gen = torch.Generator().manual_seed(seed)
    q = torch.cumsum(torch.randn(batch, length, ROBOT.n_joints, generator=gen) * 3e-3, 1)
    q[:, :, :3] += 0.3  # some joints at the limit: the projection's branch
    q = torch.minimum(torch.maximum(q, torch.as_tensor(ROBOT.lower).float()), torch.as_tensor(ROBOT.upper).float())
    u = torch.rand(batch, length, 2, generator=gen) * 8
    u_future = torch.rand(batch, horizon, 2, generator=gen) * 8
    return q, u, u_future


#: Layers of 48 columns and more (GRU 3 x 24, condition 56, head 64): on an AVX-512 host the
#: kernel's 16-float tile takes the first 48 columns and the 8-float tiles the rest.
WIDE = {"gru_hidden": 21, "cond_hidden": 53, "head_hidden": 61}


@pytest.mark.parametrize("widths", [{}, WIDE], ids=["narrow", "wide"])
@pytest.mark.parametrize("encoder, use_physics, solver, steps, truncate, samples, rho, base, latent, scale", [
    ("window", True, "euler", 2, False, 5, 0.0, "state", 0, 1.0),
    ("window", True, "euler", 2, False, 8, 0.0, "state", 0, 1.0),  # 2 x 8 rows x 23 joints: the source in one call
    ("window", True, "euler", 2, False, 8, 0.6, "state", 0, 1.0),  # the same draws, correlated in time
    ("window", True, "euler", 2, False, 8, 0.6, "state", 0, 1.3),  # ... and scaled (sampling.source_scale)
    ("window", True, "midpoint", 3, True, 5, 0.0, "state", 0, 1.0),
    ("window", True, "midpoint", 3, True, 5, 0.0, "state", 0, 0.7),  # a truncated source, scaled
    ("stream", True, "euler", 1, False, 5, -0.4, "state", 0, 1.0),
    ("window", False, "euler", 4, False, 5, 0.0, "state", 0, 1.0),
    ("window", True, "euler", 2, False, 5, 0.0, "reference", 0, 1.0),  # increments from the physics reference
    ("stream", True, "midpoint", 2, False, 8, 0.6, "reference", 0, 1.0),
    ("window", True, "euler", 2, False, 5, 0.0, "state", 3, 1.0),  # a per-rollout latent
    ("stream", True, "midpoint", 2, False, 8, 0.6, "reference", 2, 1.2),
])
def test_compiled_rollout_equals_the_torch_rollout(encoder, use_physics, solver, steps, truncate, samples, rho, base,
                                                   latent, scale, widths):
    model = _model(history_encoder=encoder, use_physics=use_physics, increment_base=base, rollout_latent_dim=latent,
                   **widths)
    if latent:
        with torch.no_grad():
            model.latent_in.weight.mul_(20.0)  # large enough that a latent misplaced by a row would show
    physics = PhysicsReference(ROBOT, substeps=2)
    q, u, u_future = _inputs(2, 6, 12)
    assert compiled_flow.supports(model) is None
    runner = compiled_flow.compiled_rollout(model)
    assert runner is not None, compiled_flow.native.library_error()
    with torch.inference_mode():
        expected = recursive_rollout(model, physics, DT, q, u, u_future, samples, torch.Generator().manual_seed(7),
                                     steps, solver, truncate, source_correlation=rho, source_scale=scale)
    got = runner.rollout(physics, DT, q, u, u_future, samples, torch.Generator().manual_seed(7), steps, solver,
                         truncate, source_correlation=rho, source_scale=scale)
    assert got.shape == expected.shape == (samples, 2, 12, ROBOT.n_joints)
    assert (expected - q[None, :, -1:]).abs().max() > 1e-2  # the ensemble moved
    assert torch.allclose(got, expected, rtol=0, atol=2e-5), (got - expected).abs().max()
    # Split over threads, the samples are the same (each trajectory is independent).
    threaded = runner.rollout(physics, DT, q, u, u_future, samples, torch.Generator().manual_seed(7), steps, solver,
                              truncate, threads=2, source_correlation=rho, source_scale=scale)
    assert torch.equal(threaded, got)
    if rho or scale != 1.0:  # the correlation or the scale changed the ensemble, from the same draws
        independent = runner.rollout(physics, DT, q, u, u_future, samples, torch.Generator().manual_seed(7), steps,
                                     solver, truncate)
        assert (independent - got).abs().max() > 1e-3
    # A next step (H = 1): the window only on the distinct histories, nothing spread but the condition.
    with torch.inference_mode():
        first = recursive_rollout(model, physics, DT, q, u, u_future[:, :1], samples, torch.Generator().manual_seed(9),
                                  steps, solver, truncate)
    for threads in (1, 2):
        next_step = runner.rollout(physics, DT, q, u, u_future[:, :1], samples, torch.Generator().manual_seed(9), steps,
                                   solver, truncate, threads=threads)
        assert torch.allclose(next_step, first, rtol=0, atol=2e-5), (next_step - first).abs().max()
    # Another generator seed gives another ensemble (the draws are the generator's).
    other = runner.rollout(physics, DT, q, u, u_future, samples, torch.Generator().manual_seed(8), steps, solver,
                           truncate)
    assert (other - got).abs().max() > 1e-3


@pytest.mark.parametrize("encoder", ["window", "stream"])
def test_one_sample_per_history_splits_over_threads_by_rows(encoder):
    """K = 1 from B distinct histories (rollout_each): the job's units are rows, so a block of rows
    reads its own histories; every thread split gives the torch rollout's ensemble."""
    model = _model(history_encoder=encoder)
    physics = PhysicsReference(ROBOT, substeps=2)
    q, u, u_future = _inputs(5, 6, 10)
    runner = compiled_flow.compiled_rollout(model)
    assert runner is not None, compiled_flow.native.library_error()
    with torch.inference_mode():
        expected = recursive_rollout(model, physics, DT, q, u, u_future, 1, torch.Generator().manual_seed(7), 2)
    job = runner.prepare(physics, DT, q, u, u_future, 1, torch.Generator().manual_seed(7), 2)
    assert job.units == 5  # rows, where a sample of B histories would be one unit
    for threads in (1, 2, 3):
        got = runner.rollout(physics, DT, q, u, u_future, 1, torch.Generator().manual_seed(7), 2, threads=threads)
        assert got.shape == (1, 5, 10, ROBOT.n_joints)
        assert torch.allclose(got, expected, rtol=0, atol=2e-5), (threads, (got - expected).abs().max())
    assert (expected[0, 1:] - expected[0, :1]).abs().max() > 1e-2  # the histories' trajectories differ


def test_rollout_each_from_copies_of_one_history_is_rollout_draw_for_draw():
    model = _model()
    fc = GenerativeForecaster(model, PhysicsReference(ROBOT, substeps=1), DT, 6, ROBOT, SamplingConfig(steps=2))
    q, u, u_future = _inputs(3, 6, 8)
    for compiled in (True, False):
        fc.compiled = compiled
        one = fc.rollout(q[0], u[0], u_future[0], 6, torch.Generator().manual_seed(3))
        each = fc.rollout_each(q[0].expand(6, -1, -1), u[0].expand(6, -1, -1), u_future[0],
                               torch.Generator().manual_seed(3))
        assert each.shape == one.shape == (6, 8, ROBOT.n_joints)
        assert torch.allclose(each, one, rtol=0, atol=1e-6)
        # Row k starts from history k: changing history 2 changes only trajectory 2.
        moved = q[0].expand(6, -1, -1).clone()
        moved[2] = q[1]
        other = fc.rollout_each(moved, u[0].expand(6, -1, -1), u_future[0], torch.Generator().manual_seed(3))
        changed = (other - each).abs().amax((1, 2)) > 1e-4
        assert changed.tolist() == [False, False, True, False, False, False]
    with pytest.raises(ValueError, match="u_hist must be"):
        fc.rollout_each(q, u[:2], u_future[0])
    with pytest.raises(ValueError, match="u_future must be"):
        fc.rollout_each(q, u, u_future)
    with pytest.raises(ValueError, match="at least one history"):
        fc.rollout_each(q[:0], u[:0], u_future[0])


def test_increments_from_the_reference_are_the_same_draws_moved_to_its_base():
    """Two models with the same weights, one measuring increments from the state (eq. 9) and
    one from the physics reference: from the same source draws z, a next step of the first is
    q_t + mu_Delta + sigma_Delta z and of the second q_phys + mu_r + sigma_r z (where neither is
    at a joint limit), compiled and torch alike."""
    state, reference = _model(increment_base="state"), _model(increment_base="reference")
    assert all(torch.equal(a, b) for a, b in zip(state.state_dict().values(), reference.state_dict().values()))
    physics = PhysicsReference(ROBOT, substeps=2)
    q, u, u_future = _inputs(2, 6, 1)
    ensembles = {}
    for model in (state, reference):
        runner = compiled_flow.compiled_rollout(model)
        assert runner is not None, compiled_flow.native.library_error()
        got = runner.rollout(physics, DT, q, u, u_future, 4, torch.Generator().manual_seed(7), 2, "euler")
        with torch.inference_mode():
            torch_path = recursive_rollout(model, physics, DT, q, u, u_future, 4, torch.Generator().manual_seed(7), 2)
        assert torch.allclose(got, torch_path, rtol=0, atol=2e-5)
        ensembles[model.cfg.increment_base] = got[:, :, 0]
    q_phys = physics.next_configuration(q[:, -1], q[:, -2], u_future[:, 0], DT)
    norm = state.normalizer
    z = (ensembles["state"] - q[:, -1] - norm.delta_mean) / norm.delta_std
    moved = q_phys + norm.residual_mean + norm.residual_std * z
    lower, upper = torch.as_tensor(ROBOT.lower).float(), torch.as_tensor(ROBOT.upper).float()
    free = ((ensembles["state"] > lower) & (ensembles["state"] < upper) & (moved > lower) & (moved < upper))
    assert free.float().mean() > 0.5
    assert torch.allclose(ensembles["reference"][free], moved[free], rtol=0, atol=2e-5)
    assert (moved - ensembles["state"])[free].abs().max() > 1e-3  # the bases differ


def test_increments_from_the_reference_need_the_reference():
    with pytest.raises(ValueError, match="increment_base"):
        _model(increment_base="reference", use_physics=False)
    with pytest.raises(ValueError, match="increment_base"):
        _model(increment_base="residual")
    model = _model(increment_base="reference")
    q, u, _ = _inputs(2, 6, 1)
    with pytest.raises(ValueError, match="physics reference"):
        model.loss(q, u, u[:, -1], None, q[:, -1])


def test_the_forecaster_samples_compiled_and_follows_weight_changes():
    model = _model()
    physics = PhysicsReference(ROBOT, substeps=1)
    fc = GenerativeForecaster(model, physics, DT, 6, ROBOT, SamplingConfig(steps=2, solver="euler"))
    q, u, u_future = _inputs(1, 6, 8)

    def sample(compiled: bool) -> torch.Tensor:
        fc.compiled = compiled
        return fc.rollout(q[0], u[0], u_future[0], 4, torch.Generator().manual_seed(3))

    fast, torch_path = sample(True), sample(False)
    assert torch.allclose(fast, torch_path, rtol=0, atol=2e-5)
    runner = compiled_flow.compiled_rollout(model)
    assert compiled_flow.compiled_rollout(model) is runner  # built once per version of the weights
    with torch.no_grad():
        model.head.out.bias.add_(0.5)  # an in-place change, as an optimizer step makes
    assert compiled_flow.compiled_rollout(model) is not runner
    moved_fast, moved_torch = sample(True), sample(False)
    assert (moved_fast - fast).abs().max() > 1e-4
    assert torch.allclose(moved_fast, moved_torch, rtol=0, atol=2e-5)
    # The physics kernel switched off (the bench's reference path) means the torch path throughout.
    physics.fast = False
    reference = sample_rollout(model, physics, DT, q, u, u_future, 4, torch.Generator().manual_seed(3), 2)[:, 0]
    assert torch.allclose(reference, moved_torch, rtol=0, atol=1e-5)


def test_models_the_compiled_rollout_does_not_run_fall_back_to_torch():
    from spirob_predictor.models.heads.cvae import CVAEHead
    cfg = dataclasses.replace(ExperimentConfig.load(ROOT / "config" / "train" / "cvae_tiny.yaml").model)
    model = TransitionModel(cfg, Normalizer(ROBOT.n_joints), torch.as_tensor(ROBOT.lower), torch.as_tensor(ROBOT.upper))
    assert isinstance(model.head, CVAEHead)
    assert "not a Flow head" in compiled_flow.supports(model)
    assert compiled_flow.compiled_rollout(model) is None
    # The diffusion head subclasses FlowHead (its network) with its own DDIM sampler: run as a
    # Flow, its noise predictions were integrated as velocities (camera_diffusion, 2026-12-17).
    diffusion = _model(type="diffusion")
    assert "DiffusionHead, not a Flow head" in compiled_flow.supports(diffusion)
    assert compiled_flow.compiled_rollout(diffusion) is None
    two_layers = _model(gru_layers=2)
    assert "more than one layer" in compiled_flow.supports(two_layers)
    physics = PhysicsReference(ROBOT, substeps=1)
    q, u, u_future = _inputs(1, 6, 3)
    for model in (two_layers, diffusion):
        with torch.inference_mode():
            expected = recursive_rollout(model, physics, DT, q, u, u_future, 2, torch.Generator().manual_seed(0), 2)
        got = sample_rollout(model, physics, DT, q, u, u_future, 2, torch.Generator().manual_seed(0), 2)
        assert torch.equal(got, expected)


def test_without_a_compiler_flow_models_sample_through_torch(no_compiler):
    model = _model()
    with pytest.warns(RuntimeWarning, match="kernels unavailable"):
        assert compiled_flow.compiled_rollout(model) is None
    physics = PhysicsReference(ROBOT, substeps=1)
    q, u, u_future = _inputs(1, 6, 3)
    with torch.inference_mode():
        expected = recursive_rollout(model, physics, DT, q, u, u_future, 2, torch.Generator().manual_seed(0), 2)
    assert torch.equal(sample_rollout(model, physics, DT, q, u, u_future, 2, torch.Generator().manual_seed(0), 2),
                       expected)


def test_the_cache_follows_replaced_parameters_and_lets_models_go():
    import gc
    import weakref
    model = _model()
    runner = compiled_flow.compiled_rollout(model)
    model.head.out.bias = torch.nn.Parameter(model.head.out.bias.detach() + 0.5)  # replaced, not modified
    assert compiled_flow.compiled_rollout(model) is not runner
    gone = weakref.ref(model)
    del model, runner
    gc.collect()
    assert gone() is None  # the cache does not keep a model alive


#: Every hidden layer a whole number of 16-float vectors (GRU 3 x 16, condition 64, head 64), so
#: each of them takes the bf16 matmul where the host has AVX512-BF16.
BF16_WIDTHS = {"gru_hidden": 16, "cond_hidden": 64, "head_hidden": 64, "head_layers": 3}


def test_bf16_matmuls_stay_near_float32_and_only_where_the_host_has_them(monkeypatch):
    """SamplingConfig.bf16 on the compiled path: where the build has AVX512-BF16, a 12-transition
    ensemble moves off the float32 one by rounding only (far less than its own spread) and
    layers whose columns are not whole 16-float vectors stay float32; elsewhere the request is
    a warning and float32, the same numbers."""
    monkeypatch.setattr(compiled_flow, "_warned_no_bf16", False)  # warned once a process: not by an earlier test
    physics = PhysicsReference(ROBOT, substeps=1)
    q, u, u_future = _inputs(2, 6, 12)

    def ensembles(model) -> tuple[torch.Tensor, torch.Tensor]:
        runner = compiled_flow.compiled_rollout(model)
        return tuple(runner.rollout(physics, DT, q, u, u_future, 16, torch.Generator().manual_seed(4), 2, "euler",
                                    bf16=bf16) for bf16 in (False, True))

    model = _model(**BF16_WIDTHS)
    fc = GenerativeForecaster(model, physics, DT, 6, ROBOT, SamplingConfig(steps=2, bf16=True))
    if compiled_flow.bf16_supported():
        fp32, bf16 = ensembles(model)
        assert fc.precision == "bf16"
        moved = (bf16 - fp32).abs().max()
        spread = (fp32 - fp32.mean(0)).abs().max()
        assert 0 < moved < 0.02 * spread, (moved, spread)
        # GRU 3 x pad8(5) = 24 columns, condition 40, head 24: no layer of whole 16-float vectors.
        narrow_fp32, narrow_bf16 = ensembles(_model(gru_hidden=5, head_hidden=21))
        assert torch.equal(narrow_fp32, narrow_bf16)
        fc.bf16 = False
        assert fc.precision == "fp32"
    else:
        with pytest.warns(RuntimeWarning, match="no AVX512-BF16"):
            fp32, bf16 = ensembles(model)
        assert torch.equal(fp32, bf16) and fc.precision == "fp32"
    # The torch path (compiled off) is float32 whatever sampling.bf16 says.
    fc.bf16, fc.compiled = True, False
    assert fc.precision == "fp32"


def test_bf16_asked_for_on_a_host_without_it_is_float32_with_a_warning(monkeypatch):
    monkeypatch.setattr(compiled_flow, "bf16_supported", lambda: False)
    monkeypatch.setattr(compiled_flow, "_warned_no_bf16", False)
    model = _model(**BF16_WIDTHS)  # a new model: its runner reads the host's support when built
    runner = compiled_flow.compiled_rollout(model)
    physics = PhysicsReference(ROBOT, substeps=1)
    q, u, u_future = _inputs(1, 6, 5)
    fp32 = runner.rollout(physics, DT, q, u, u_future, 8, torch.Generator().manual_seed(4), 2, "euler")
    with pytest.warns(RuntimeWarning, match="no AVX512-BF16"):
        asked = runner.rollout(physics, DT, q, u, u_future, 8, torch.Generator().manual_seed(4), 2, "euler", bf16=True)
    assert torch.equal(asked, fp32)
