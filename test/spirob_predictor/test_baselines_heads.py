"""The generative heads (Flow, CVAE, diffusion) behind one interface: training signal, sample
shapes, gradients through sampling, checkpoint round trip; plus the CVAE's KL schedule and
the diffusion schedules, and the paper-size parameter counts."""
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch

from spirob_description import NominalMechanics, default_robot
from spirob_predictor.checkpoint import load_forecaster, save_checkpoint
from spirob_predictor.config import ExperimentConfig
from spirob_predictor.data.normalizer import Normalizer
from spirob_predictor.forecaster import physics_condition
from spirob_predictor.models.heads import HEADS, CVAEHead, DiffusionHead
from spirob_predictor.models.heads.diffusion import cosine_alpha_bar
from spirob_predictor.models.transition import TransitionModel, count_parameters
from spirob_predictor.physics.reference import PhysicsParams

HEAD_TYPES = ("flow", "cvae", "diffusion")
CONFIG_DIR = Path(__file__).resolve().parents[2] / "config" / "train"
D, C = 3, 4
TINY = SimpleNamespace(cond_dim=C, head_hidden=32, head_layers=2, time_embed_dim=8, diffusion_prediction="epsilon")


def _toy_batch(n: int, generator: torch.Generator, weights: torch.Tensor):
    """z = 0.5 c W + 0.3 eps: a conditional Gaussian whose mean the condition determines."""
    c = torch.randn(n, C, generator=generator)
    return c, 0.5 * c @ weights + 0.3 * torch.randn(n, D, generator=generator)


@pytest.fixture(scope="module")
def trained():
    """Each head trained for 150 Adam steps on the toy distribution: (head, losses)."""
    weights = torch.randn(C, D, generator=torch.Generator().manual_seed(5))
    out = {}
    for kind in HEAD_TYPES:
        torch.manual_seed(0)
        head = HEADS[kind](TINY, D)
        optimizer = torch.optim.Adam(head.parameters(), lr=3e-3)
        data, noise = torch.Generator().manual_seed(1), torch.Generator().manual_seed(2)
        losses = []
        for _ in range(150):
            c, z = _toy_batch(128, data, weights)
            loss = head.loss(z, c, noise)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(float(loss.detach()))
        out[kind] = head, losses
    return out


@pytest.mark.parametrize("kind", HEAD_TYPES)
def test_loss_is_finite_and_decreases_on_a_toy_conditional_distribution(kind, trained):
    losses = trained[kind][1]
    assert all(torch.isfinite(torch.tensor(losses)))
    first, last = sum(losses[:15]) / 15, sum(losses[-15:]) / 15
    assert last < first - 0.1 * abs(first), (first, last)


@pytest.mark.parametrize("kind", HEAD_TYPES)
def test_sample_shapes_seeding_and_truncation(kind):
    torch.manual_seed(0)
    head = HEADS[kind](TINY, D).eval()
    c = torch.randn(7, C)
    draw = lambda seed, **kw: head.sample(c, torch.Generator().manual_seed(seed), steps=5, **kw)  # noqa: E731
    a, b, other = draw(3), draw(3), draw(4)
    assert a.shape == (7, D) and torch.isfinite(a).all()
    assert torch.equal(a, b)  # a fixed seed reproduces the draw
    assert not torch.allclose(a, other)  # another seed gives another draw
    assert torch.isfinite(draw(3, truncate=True)).all()


@pytest.mark.parametrize("kind", HEAD_TYPES)
def test_gradients_reach_the_condition_through_sample(kind, trained):
    head = trained[kind][0]
    head.zero_grad()
    c = torch.randn(6, C, requires_grad=True)
    z = head.sample(c, torch.Generator().manual_seed(0), steps=4)
    (z ** 2).sum().backward()
    assert c.grad is not None and torch.isfinite(c.grad).all() and (c.grad.abs().sum(1) > 0).all()
    sampling_params = [p for name, p in head.named_parameters() if not name.startswith("recognition.")]
    assert all(p.grad is not None for p in sampling_params)  # every sampling weight is trained by rollouts


def _tiny_model(kind: str) -> tuple[ExperimentConfig, TransitionModel]:
    cfg = ExperimentConfig.from_dict({"name": f"{kind}_tiny", "model": {
        "type": kind, "gru_hidden": 8, "gru_layers": 1, "cond_dim": 8, "cond_hidden": 8, "head_hidden": 16,
        "head_layers": 2, "time_embed_dim": 8}, "sampling": {"steps": 5}})
    robot = default_robot()
    torch.manual_seed(0)
    norm = Normalizer(robot.n_joints)
    norm.delta_std.fill_(1e-3)
    model = TransitionModel(cfg.model, norm, torch.as_tensor(robot.lower), torch.as_tensor(robot.upper))
    return cfg, model


@pytest.mark.parametrize("kind", HEAD_TYPES)
def test_checkpoint_round_trip_reproduces_the_samples(kind, tmp_path):
    cfg, model = _tiny_model(kind)
    # Put a training step into the state (the CVAE's KL counter, the diffusion clip range).
    q_hist, u_hist = torch.randn(4, 3, 23) * 0.1, torch.rand(4, 3, 2)
    q_next = q_hist[:, -1] + 1e-3 * torch.randn(4, 23)
    model.train()
    model.loss(q_hist, u_hist, u_hist[:, -1], q_next, q_next, torch.Generator().manual_seed(0)).backward()
    robot = default_robot()
    path = save_checkpoint(tmp_path / f"{kind}.pt", config=cfg, state_dict=model.state_dict(), dt=1 / 60,
                           history_length=3, physics_params=PhysicsParams(), mechanics=NominalMechanics.load(),
                           robot=robot)
    forecaster = load_forecaster(path)
    assert forecaster.model_type == kind and type(forecaster.model.head) is type(model.head)
    for key, value in model.state_dict().items():
        assert torch.equal(forecaster.model.state_dict()[key], value), key
    q0 = torch.zeros(1, 3, 23)
    u0 = torch.full((1, 3, 2), 1.0)
    first = forecaster.one_step(q0, u0, u0[:, -1], 5, torch.Generator().manual_seed(9))
    again = forecaster.one_step(q0, u0, u0[:, -1], 5, torch.Generator().manual_seed(9))
    assert first.shape == (5, 1, 23) and torch.equal(first, again)
    roll = forecaster.rollout(q0[0], u0[0], torch.ones(4, 2), 3, torch.Generator().manual_seed(9))
    assert roll.shape == (3, 4, 23) and torch.isfinite(roll).all()
    assert (roll <= torch.as_tensor(robot.upper, dtype=torch.float32) + 1e-6).all()
    # Every head's draw is a deterministic map of its standard source: the same draws in give the
    # sample back, so a rollout may draw the source itself and correlate it in time.
    c = torch.randn(6, model.head.cond_dim)
    source = torch.randn(6, model.head.source_dim, generator=torch.Generator().manual_seed(3))
    if kind == "cvae":  # its sample draws the latent's noise, then the decoder's
        assert model.head.source_dim == model.head.latent_dim + 23
        g = torch.Generator().manual_seed(3)
        source = torch.cat([torch.randn(6, model.head.latent_dim, generator=g), torch.randn(6, 23, generator=g)], -1)
    torch.testing.assert_close(model.head.integrate(source, c, 4),
                               model.head.sample(c, torch.Generator().manual_seed(3), 4))
    with pytest.raises(ValueError, match="source is"):
        forecaster.model.sample_next(q0, u0, u0[:, -1], q0[:, -1], source=torch.zeros(1, 5))
    forecaster.source_correlation = 0.9
    correlated = forecaster.rollout(q0[0], u0[0], torch.ones(4, 2), 3, torch.Generator().manual_seed(9))
    assert torch.isfinite(correlated).all() and not torch.equal(correlated, roll)
    if kind != "cvae":  # the first transition takes the head's own draw (the CVAE's: one [B, 39] draw, not two)
        assert torch.equal(correlated[:, 0], roll[:, 0])
    # sampling.source_scale multiplies every draw: towards 0 the samples collapse onto the zero
    # source's draw, and 1 is the head's own draws again.
    forecaster.source_correlation = 0.0
    with pytest.raises(ValueError, match="source_scale"):
        forecaster.source_scale = 0.0
    q_phys = physics_condition(forecaster.physics, q0, u0[:, -1], forecaster.dt)
    with torch.no_grad():
        centre = forecaster.model.sample_next(q0, u0, u0[:, -1], q_phys, steps=5,
                                              source=torch.zeros(1, model.head.source_dim))
    spread = {}
    for scale in (1e-6, 1.0, 2.0):
        forecaster.source_scale = scale
        draws = forecaster.one_step(q0, u0, u0[:, -1], 64, torch.Generator().manual_seed(9))[:, 0]
        spread[scale] = float(draws.std(0).mean())
        if scale == 1e-6:
            torch.testing.assert_close(draws, centre.expand(64, -1), rtol=0, atol=1e-5)
    assert spread[1e-6] < 1e-4 * spread[1.0], spread
    # wider for the two heads whose draw grows with the source (untrained DDIM clips its x0)
    assert spread[2.0] > 1.3 * spread[1.0] if kind != "diffusion" else spread[2.0] != spread[1.0], spread
    forecaster.source_scale = 1.0
    assert torch.equal(forecaster.one_step(q0, u0, u0[:, -1], 5, torch.Generator().manual_seed(9)), first)


def test_cvae_kl_annealing_counts_training_steps_only():
    head = CVAEHead(D, C, 16, 2, latent_dim=4, kl_crossover=10, kl_divisor=2.0)
    assert head.beta(0) < 0.01 and head.beta(10) == pytest.approx(0.5, abs=1e-3) and head.beta(40) > 0.999
    assert all(head.beta(s) <= head.beta(s + 1) for s in range(30))
    c, z = torch.randn(8, C), torch.randn(8, D)
    for _ in range(3):
        head.loss(z, c).backward()
    with torch.no_grad():
        head.loss(z, c)  # evaluation-only calls do not advance the schedule
    assert int(head.train_steps) == 3 and "train_steps" in head.state_dict()


def test_cvae_free_bits_floor_the_kl_penalty():
    """With a recognition network that equals the prior, KL = 0 and the loss is NLL +
    beta * free_bits * latent_dim (per target dimension)."""
    head = CVAEHead(D, C, 16, 2, latent_dim=4, free_bits=0.5, beta_start=1.0, beta_max=1.0).eval()
    c, z = torch.randn(8, C), torch.randn(8, D)
    with torch.no_grad():
        nll, kl = head.terms(z, c, torch.Generator().manual_seed(0))
        loss = head.loss(z, c, torch.Generator().manual_seed(0))
    assert (kl >= 0).all() and kl.shape == (8, 4)
    floored = torch.clamp(kl.mean(0), min=0.5).sum()
    assert float(loss) == pytest.approx(float((nll.mean() + floored) / D), rel=1e-5)
    assert float(floored) >= 4 * 0.5


def test_diffusion_schedules():
    ab = cosine_alpha_bar(100)
    assert ab[0] == 1 and (ab[1:] < ab[:-1]).all() and 0 < ab[-1] < 1e-5
    head = DiffusionHead(D, C, 16, 2, 8, timesteps=100)
    grid = head.schedule(40)
    assert grid[0] == 100 and grid[-1] == 0 and len(grid) == 41 and all(a > b for a, b in zip(grid, grid[1:]))
    assert head.schedule(100) == list(range(100, -1, -1))
    with pytest.raises(ValueError, match="DDIM steps"):
        head.schedule(101)
    # Before training x0 is clipped to +-clip_x0; afterwards to the seen target range (+ margin).
    low, high = head.clip_range()
    assert torch.equal(high, torch.full((D,), 10.0))
    head.train()
    head.loss(torch.tensor([[0.0, -1.0, 2.0], [1.0, 1.0, 2.0]]), torch.zeros(2, C))
    low, high = head.clip_range()
    assert torch.allclose(low, torch.tensor([-0.1, -1.2, 2.0])) and torch.allclose(high, torch.tensor([1.1, 1.2, 2.0]))


def test_diffusion_v_prediction_recovers_a_narrow_conditional_distribution():
    """Two conditions with means 3 apart and std 0.1 (narrow, as the camera data's one-step
    increments are against their normalised range): after the same 400 steps, v-prediction's
    40-step DDIM samples have the right mean and spread, and a spread closer to the truth than
    epsilon prediction's (whose x0 estimate divides the network's error by sqrt(alpha_bar))."""
    conds, means = torch.eye(2, C), torch.tensor([[2.0, -1.0, 0.5], [-1.0, 0.0, 3.0]])
    worst = {}
    for prediction in ("epsilon", "v"):
        torch.manual_seed(0)
        gen = torch.Generator().manual_seed(1)
        head = HEADS["diffusion"](SimpleNamespace(**{**vars(TINY), "head_hidden": 48, "head_layers": 3,
                                                     "time_embed_dim": 16, "diffusion_prediction": prediction}), D)
        assert head.prediction == prediction
        optimizer = torch.optim.Adam(head.parameters(), lr=3e-3)
        for _ in range(400):
            idx = torch.randint(2, (256,), generator=gen)
            loss = head.loss(means[idx] + 0.1 * torch.randn(256, D, generator=gen), conds[idx], gen)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        with torch.no_grad():
            z = head.eval().sample(conds[0].expand(512, C), gen, 40)
        worst[prediction] = float((z.std(0) - 0.1).abs().max())
        if prediction == "v":
            assert float((z.mean(0) - means[0]).abs().max()) < 0.1
    assert worst["v"] < 0.03 and worst["v"] < worst["epsilon"], worst


def test_paper_size_baselines_match_the_flow_parameter_count():
    """config/train/{cvae,diffusion}.yaml are within 5 % of the Flow's ~2.2 M parameters."""
    robot = default_robot()
    counts = {}
    for kind in HEAD_TYPES:
        path = CONFIG_DIR / f"{kind}.yaml"
        cfg = ExperimentConfig.load(path)
        assert cfg.model.type == kind
        model = TransitionModel(cfg.model, Normalizer(robot.n_joints), torch.as_tensor(robot.lower),
                                torch.as_tensor(robot.upper))
        counts[kind] = count_parameters(model)
    print("parameters:", counts)
    assert 2.0e6 < counts["flow"] < 2.4e6
    for kind in ("cvae", "diffusion"):
        assert abs(counts[kind] - counts["flow"]) <= 0.05 * counts["flow"], counts
