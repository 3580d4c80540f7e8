"""Forecasters: the one interface every consumer samples through (evaluation, the online
predictor, the benches), over a learned transition model or the physics reference alone.

Time index t, history length L: q_hist [B, L, n] = q_{t-L+1..t}; u_hist [B, L, 2] =
u_{t-L..t-1}; u_now [B, 2] = u_t; u_future [H, 2] with u_future[0] = u_t. All float32, CPU.
K trajectories run as one batch of K * B rows, each appending its own predictions to its own
history and recomputing its own physics reference; the condition is computed once per
transition, and the only Python loops are over time and ODE steps.
"""
from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import torch

from spirob_description import RobotDescription

from .config import SamplingConfig, check_source_correlation, check_source_scale
from .models import compiled_flow
from .models.compiled_flow import RolloutJob, compiled_rollout, run_jobs
from .models.heads.base import correlated_draw, source_noise
from .models.transition import TransitionModel
from .physics.reference import PhysicsReference


@runtime_checkable
class Forecaster(Protocol):
    dt: float
    history_length: int
    robot: RobotDescription

    def one_step(self, q_hist: torch.Tensor, u_hist: torch.Tensor, u_now: torch.Tensor, n_samples: int,
                 generator: torch.Generator | None = None) -> torch.Tensor:
        """[n_samples, B, n] draws of q_{t+1}."""

    def rollout(self, q_hist: torch.Tensor, u_hist: torch.Tensor, u_future: torch.Tensor, n_samples: int,
                generator: torch.Generator | None = None) -> torch.Tensor:
        """[n_samples, H, n] = q_{t+1..t+H} from one history q_hist [L, n], u_hist [L, 2]."""

    def rollout_each(self, q_hist: torch.Tensor, u_hist: torch.Tensor, u_future: torch.Tensor,
                     generator: torch.Generator | None = None) -> torch.Tensor:
        """[K, H, n]: trajectory k from history k (q_hist [K, L, n], u_hist [K, L, 2]) under one
        command u_future [H, 2]. The evaluation's start from each repeat's own history takes its
        K samples from N histories in one rollout, instead of K from each and keeping K of N * K."""


def _check_rollout(q_hist: torch.Tensor, u_hist: torch.Tensor, u_future: torch.Tensor, history_length: int,
                   n: int) -> None:
    """Histories q_hist [B >= 1, L, n], u_hist [B, L, 2] and one command u_future [H >= 1, 2]."""
    _check_history(q_hist, u_hist, history_length, n)
    if q_hist.shape[0] < 1:
        raise ValueError("a rollout needs at least one history, got none")
    if u_future.ndim != 2 or u_future.shape[1] != 2 or u_future.shape[0] < 1:
        raise ValueError(f"u_future must be [H >= 1, 2], got {tuple(u_future.shape)}")


def _check_history(q_hist: torch.Tensor, u_hist: torch.Tensor, history_length: int, n: int) -> None:
    if q_hist.ndim != 3 or q_hist.shape[1:] != (history_length, n):
        raise ValueError(f"q_hist must be [B, {history_length}, {n}], got {tuple(q_hist.shape)}")
    if u_hist.shape != (q_hist.shape[0], history_length, 2):
        raise ValueError(f"u_hist must be [B, {history_length}, 2], got {tuple(u_hist.shape)}")
    for name, x in (("q_hist", q_hist), ("u_hist", u_hist)):
        if not torch.isfinite(x).all():
            raise ValueError(f"{name} contains NaN or inf")


def physics_condition(physics: PhysicsReference, q_hist: torch.Tensor, u_now: torch.Tensor, dt: float) -> torch.Tensor:
    """q_phys_{t+1} [B, n] from the two latest configurations, outside the autograd graph."""
    return physics.next_configuration(q_hist[:, -1], q_hist[:, -2], u_now, dt)


def recursive_rollout(model: TransitionModel, physics: PhysicsReference, dt: float, q_hist: torch.Tensor,
                      u_hist: torch.Tensor, u_future: torch.Tensor, n_samples: int,
                      generator: torch.Generator | None = None, steps: int = 40, solver: str = "euler",
                      truncate: bool = False, grad_block: int | None = None,
                      source_correlation: float = 0.0, latent: torch.Tensor | None = None,
                      source_scale: float = 1.0) -> torch.Tensor:
    """K = n_samples trajectories per history: q_hist [B, L, n], u_hist [B, L, 2], u_future
    [B, H, 2] -> [K, B, H, n]. Differentiable through the sampled transitions and histories
    (the trainer's stage 2); wrap in ``torch.no_grad`` for inference. ``source_correlation``:
    the head's source drawn as an AR(1) process over the transitions (SamplingConfig), from the
    same draws of ``generator`` as independent sources; ``source_scale``: every source draw
    multiplied by it (SamplingConfig.source_scale; 1: the head's own draws, unchanged).

    The physics condition stays outside the autograd graph as a whole: the model sees the
    reference increment q_phys - q_t as a constant (detaching q_phys alone would leave a
    spurious -1 / sigma_Delta gradient through q_t). ``grad_block`` truncates backpropagation
    through the recursion: the model's inputs keep gradients only back to the start of the
    current block of ``grad_block`` transitions, while each output keeps its gradient to all
    earlier increments through q_{t+1} = q_t + Delta_t (values are unchanged).

    A streaming model (``model.streams_history``) encodes the window once and then advances
    its GRU state by one step per transition; it keeps only the last two configurations (the
    physics reference's inputs) instead of the whole sliding window.

    A model with a per-rollout latent (model.rollout_latent_dim) adds A w to every condition of
    row r, w = ``latent[r]`` [K * B, d] where given (a rollout continued, as after the trainer's
    burn-in), else drawn from ``generator`` before the first transition."""
    k, (b, horizon) = n_samples, u_future.shape[:2]
    if latent is None:
        latent = model.draw_latent(k * b, generator)
    elif latent.shape[0] != k * b:
        raise ValueError(f"latent needs one row per rollout ({k * b}), got {tuple(latent.shape)}")
    shift = model.latent_shift(latent)
    qh = q_hist.repeat(k, 1, 1)  # row r = sample r // B of history r % B
    uh = u_hist.repeat(k, 1, 1)
    uf = u_future.repeat(k, 1, 1)
    stream = model.streams_history
    # The K copies of a history share its code, its first physics step and so its first
    # condition c_t: computed on the B distinct rows, then repeated.
    state = model.history_encoder.initial_state(q_hist, u_hist, model.normalizer)
    q_phys0 = physics_condition(physics, q_hist, u_future[:, 0], dt) if model.uses_physics else None
    first = model.condition(q_hist, u_hist, u_future[:, 0], q_phys0, state[-1]).repeat(k, 1)
    state = state.repeat(1, k, 1) if stream else None
    if stream:
        qh, uh = qh[:, -2:], uh[:, -2:]  # the encoder never re-reads the window
    q_out = qh[:, -1]  # the output chain (differs from qh[:, -1] only in its graph)
    check_source_correlation(source_correlation, truncate)
    check_source_scale(source_scale)
    draw, source = None, None
    out = []
    for j in range(horizon):
        u_now = uf[:, j]
        condition = None
        if j == 0:  # the condition is given; the reference is needed only as an increment's base
            q_phys, condition = (q_phys0.repeat(k, 1) if model.from_reference else None), first
        elif model.uses_physics:
            q_phys = physics_condition(physics, qh, u_now, dt)
            if qh.requires_grad:
                q_phys = q_phys + (qh[:, -1] - qh[:, -1].detach())
        else:
            q_phys = None
        if shift is not None:
            if condition is None:
                condition = model.condition(qh, uh, u_now, q_phys, None if state is None else state[-1])
            condition = condition + shift
        if source_correlation or source_scale != 1.0:  # the head's own draw, correlated and/or scaled
            draw = correlated_draw(draw, source_noise((qh.shape[0], model.head.source_dim), generator, truncate),
                                   source_correlation)
            source = draw if source_scale == 1.0 else draw * source_scale
        q_next = model.sample_next(qh, uh, u_now, q_phys, generator, steps, solver, truncate,
                                   history=None if state is None else state[-1], condition=condition, source=source)
        if grad_block is not None:
            free = ((q_next > model.lower) & (q_next < model.upper)).to(q_next.dtype)
            q_out = q_next + free * (q_out - qh[:, -1])
            out.append(q_out)
        else:
            out.append(q_next)
        if stream and j + 1 < horizon:
            state = model.history_encoder.step(state, q_next, qh[:, -1], u_now, model.normalizer)
        qh = torch.cat([qh[:, 1:], q_next[:, None]], 1)
        uh = torch.cat([uh[:, 1:], u_now[:, None]], 1)
        if grad_block is not None and (j + 1) % grad_block == 0:
            qh = qh.detach()
            state = None if state is None else state.detach()
    return torch.stack(out, 1).reshape(k, b, horizon, -1)


def sample_rollout(model: TransitionModel, physics: PhysicsReference, dt: float, q_hist: torch.Tensor,
                   u_hist: torch.Tensor, u_future: torch.Tensor, n_samples: int,
                   generator: torch.Generator | None = None, steps: int = 40, solver: str = "euler",
                   truncate: bool = False, compiled: bool = True, bf16: bool = False,
                   source_correlation: float = 0.0, latent: torch.Tensor | None = None,
                   source_scale: float = 1.0) -> torch.Tensor:
    """``recursive_rollout`` for inference, no autograd: [K, B, H, n], a tensor the caller owns.

    With ``compiled`` (and the physics kernel on, ``physics.fast``), a model the compiled rollout
    runs (models/compiled_flow.py: Flow heads) takes it: the same draws from ``generator``, the
    same ensemble to float32 rounding (the node's default 64 x 300: 1.13 -> 0.45 s on one thread,
    README "Sampling speed"); ``bf16``: its hidden-layer matmuls in bf16 (SamplingConfig.bf16).
    Anything else runs the torch path (float32). ``latent``: a per-rollout latent model's w,
    ``source_scale``: the source's standard deviation (recursive_rollout)."""
    runner = compiled_rollout(model) if compiled and physics.fast else None
    if runner is not None:
        return runner.rollout(physics, dt, q_hist, u_hist, u_future, n_samples, generator, steps, solver, truncate,
                              bf16=bf16, source_correlation=source_correlation, latent=latent,
                              source_scale=source_scale)
    with torch.inference_mode():
        out = recursive_rollout(model, physics, dt, q_hist, u_hist, u_future, n_samples, generator, steps, solver,
                                truncate, source_correlation=source_correlation, latent=latent,
                                source_scale=source_scale)
    return out.clone()


class _SampledForecaster:
    """``one_step``, ``rollout`` and ``rollout_each`` of a learned forecaster: the inputs checked
    once, then ``self._sample(q_hist [B, L, n], u_hist [B, L, 2], u_future [B, H, 2], K, ...)`` ->
    [K, B, H, n], or ``self._sample_each`` for one sample of each history."""

    def one_step(self, q_hist, u_hist, u_now, n_samples, generator=None, steps=None, solver=None, truncate=None):
        _check_history(q_hist, u_hist, self.history_length, self.robot.n_joints)
        if u_now.shape != (q_hist.shape[0], 2):
            raise ValueError(f"u_now must be [B, 2], got {tuple(u_now.shape)}")
        return self._sample(q_hist, u_hist, u_now[:, None], n_samples, generator, steps, solver, truncate)[:, :, 0]

    def rollout(self, q_hist, u_hist, u_future, n_samples, generator=None, steps=None, solver=None, truncate=None):
        _check_rollout(q_hist[None], u_hist[None], u_future, self.history_length, self.robot.n_joints)
        return self._sample(q_hist[None], u_hist[None], u_future[None], n_samples, generator, steps, solver,
                            truncate)[:, 0]

    def rollout_each(self, q_hist, u_hist, u_future, generator=None, steps=None, solver=None, truncate=None):
        _check_rollout(q_hist, u_hist, u_future, self.history_length, self.robot.n_joints)
        u_future = u_future[None].expand(q_hist.shape[0], -1, -1)
        return self._sample_each(q_hist, u_hist, u_future, generator, steps, solver, truncate)

    def _sample_each(self, q_hist, u_hist, u_future, generator, steps, solver, truncate) -> torch.Tensor:
        """[B, H, n]: one sample of each history (``_sample`` with K = 1)."""
        return self._sample(q_hist, u_hist, u_future, 1, generator, steps, solver, truncate)[0]


class _CheckedSampling:
    """A float sampling attribute of a GenerativeForecaster, checked by its ``validate_<name>``
    when set, so a wrong value is refused then, not at the first rollout."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name, self.stored = name, "_" + name

    def __get__(self, obj, owner=None):
        return self if obj is None else getattr(obj, self.stored)

    def __set__(self, obj, value: float) -> None:
        getattr(obj, f"validate_{self.name}")(value)
        setattr(obj, self.stored, float(value))


class GenerativeForecaster(_SampledForecaster):
    """A trained transition model (Flow, CVAE or diffusion) as a Forecaster.

    ``steps``, ``solver`` and ``truncate`` default to the checkpoint's sampling config and
    may be changed on the object or per call (the speed benchmark sweeps them). ``compiled``
    (default True) samples Flow models through the compiled rollout (``sample_rollout``), with
    its hidden-layer matmuls in bf16 where ``bf16`` (default: the checkpoint's sampling config);
    ``source_correlation`` (the same default) draws rollout sources as an AR(1) process,
    ``source_scale`` (the same default) scales them (SamplingConfig).
    """

    def __init__(self, model: TransitionModel, physics: PhysicsReference, dt: float, history_length: int,
                 robot: RobotDescription, sampling: SamplingConfig | None = None, model_type: str = "flow") -> None:
        self.model = model.eval()
        self.physics = physics
        self.dt = float(dt)
        self.history_length = int(history_length)
        self.robot = robot
        self.model_type = model_type
        sampling = sampling or SamplingConfig()
        self.steps, self.solver, self.truncate = sampling.steps, sampling.solver, sampling.truncate
        self.compiled, self.bf16 = True, sampling.bf16
        self.source_correlation = sampling.source_correlation
        self.source_scale = sampling.source_scale

    source_correlation = _CheckedSampling()
    source_scale = _CheckedSampling()

    def validate_source_scale(self, scale: float) -> None:
        """Raises ValueError where ``scale`` cannot be this model's source scale."""
        check_source_scale(scale, model_type=self.model_type)

    def validate_source_correlation(self, rho: float) -> None:
        """Raises ValueError where ``rho`` cannot be this model's source correlation (the node
        checks a live change with it before handing it to the sampling thread)."""
        check_source_correlation(rho, self.truncate, model_type=self.model_type)

    def _sampling(self, steps, solver, truncate):
        return (self.steps if steps is None else steps, self.solver if solver is None else solver,
                self.truncate if truncate is None else truncate)

    def _sample(self, q_hist, u_hist, u_future, n_samples, generator, steps, solver, truncate) -> torch.Tensor:
        """``sample_rollout``: no autograd bookkeeping, and a result callers may write to."""
        steps, solver, truncate = self._sampling(steps, solver, truncate)
        return sample_rollout(self.model, self.physics, self.dt, q_hist, u_hist, u_future, n_samples, generator, steps,
                              solver, truncate, self.compiled, self.bf16, self.source_correlation,
                              source_scale=self.source_scale)

    def _runner(self):
        """The compiled rollout this forecaster samples with, or None (see sample_rollout)."""
        return compiled_rollout(self.model) if self.compiled and self.physics.fast else None

    @property
    def runs_compiled(self) -> bool:
        """Whether rollouts take the compiled path (see sample_rollout)."""
        return self._runner() is not None

    @property
    def precision(self) -> str:
        """What the rollouts' hidden-layer matmuls run in: "bf16" (on the compiled path, where the
        host has AVX512-BF16, in the layers whose columns are whole 16-float vectors) or "fp32"."""
        return "bf16" if self.bf16 and self.runs_compiled and compiled_flow.bf16_supported() else "fp32"

    def job(self, q_hist, u_hist, u_future, n_samples, generator=None, steps=None, solver=None,
            truncate=None) -> RolloutJob | None:
        """The batched rollout (q_hist [B, L, n], u_hist [B, L, 2], u_future [B, H, 2], inputs
        checked by the caller) prepared on the compiled path, its source drawn from
        ``generator``, not yet run: for ``run_jobs`` (a seed ensemble's members share the
        threads). None, with nothing drawn, where rollouts do not run compiled."""
        runner = self._runner()
        if runner is None:
            return None
        steps, solver, truncate = self._sampling(steps, solver, truncate)
        return runner.prepare(self.physics, self.dt, q_hist, u_hist, u_future, n_samples, generator, steps, solver,
                              truncate, bf16=self.bf16, source_correlation=self.source_correlation,
                              source_scale=self.source_scale)


class PhysicsForecaster:
    """The fitted structural reference alone: deterministic, n_samples identical copies."""

    model_type = "physics"

    def __init__(self, physics: PhysicsReference, dt: float, history_length: int, robot: RobotDescription) -> None:
        self.physics = physics
        self.dt = float(dt)
        self.history_length = int(history_length)
        self.robot = robot

    def _limit(self, q: torch.Tensor) -> torch.Tensor:
        return torch.clamp(q, self.physics.lower.to(q.dtype), self.physics.upper.to(q.dtype))

    @torch.no_grad()
    def one_step(self, q_hist, u_hist, u_now, n_samples, generator=None):
        _check_history(q_hist, u_hist, self.history_length, self.robot.n_joints)
        q_next = self._limit(physics_condition(self.physics, q_hist, u_now, self.dt))
        return q_next[None].expand(n_samples, -1, -1).clone()

    @torch.no_grad()
    def rollout(self, q_hist, u_hist, u_future, n_samples, generator=None):
        _check_rollout(q_hist[None], u_hist[None], u_future, self.history_length, self.robot.n_joints)
        return self._trajectories(q_hist[None], u_future).expand(n_samples, -1, -1).clone()

    @torch.no_grad()
    def rollout_each(self, q_hist, u_hist, u_future, generator=None):
        _check_rollout(q_hist, u_hist, u_future, self.history_length, self.robot.n_joints)
        return self._trajectories(q_hist, u_future)

    def _trajectories(self, q_hist: torch.Tensor, u_future: torch.Tensor) -> torch.Tensor:
        """[B, H, n]: the reference's trajectory from each history q_hist [B, L, n]."""
        q_prev, q_t = q_hist[:, -2], q_hist[:, -1]
        out = []
        for j in range(u_future.shape[0]):
            u_now = u_future[j].expand(q_t.shape[0], 2)
            q_next = self._limit(self.physics.next_configuration(q_t, q_prev, u_now, self.dt))
            out.append(q_next)
            q_prev, q_t = q_t, q_next
        return torch.stack(out, 1)


def check_member_weights(weights: list[float] | None, n_members: int) -> tuple[float, ...]:
    """An ensemble's member weights (None: equal), refused unless one positive finite number per member."""
    if weights is None:
        return (1.0,) * n_members
    values = tuple(float(w) for w in weights)
    if len(values) != n_members or not all(math.isfinite(w) and w > 0 for w in values):
        raise ValueError(f"member weights must be {n_members} positive numbers, one per member, got {list(weights)}")
    return values


class EnsembleForecaster(_SampledForecaster):
    """Models of one config trained from different seeds, as one Forecaster: a mixture, of equal
    weights unless ``weights`` (one positive number per member, the bundle's member_weights)
    say otherwise. The K samples are split over the members in proportion (member i draws
    ``split(K)[i]`` of them, in member order, from the one generator), so an ensemble costs
    what one model costs at the same K, plus a little for the smaller batches.

    Why: the held-out 5-s ES of single online Flow models varies from seed to seed by more
    than anything else measured (15-46 mm on friction_variation over nine seeds), and the dev
    split does not tell the good seeds from the bad; mixtures of three score near the good ones
    and vary less (data/README.md, "the online checkpoints").
    """

    model_type = "ensemble"

    def __init__(self, members: list[GenerativeForecaster], weights: list[float] | None = None) -> None:
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least 2 members, got {len(members)}")
        self.weights = check_member_weights(weights, len(members))
        first = members[0]
        for i, m in enumerate(members):
            if not isinstance(m, GenerativeForecaster):
                raise ValueError(f"ensemble member {i} is a {type(m).__name__}, not a trained model")
            if (m.dt, m.history_length) != (first.dt, first.history_length) or not m.robot.matches(first.robot):
                raise ValueError(f"ensemble member {i} differs from member 0 in dt, history length or robot")
        self.members = list(members)
        self.dt, self.history_length, self.robot = first.dt, first.history_length, first.robot
        self.physics = first.physics  # member 0's fitted reference: what spirob-evaluate --physics scores

    # the sampling settings of the members (the node and the benches read and set them here)
    steps = property(lambda self: self.members[0].steps, lambda self, v: self._set("steps", v))
    solver = property(lambda self: self.members[0].solver, lambda self, v: self._set("solver", v))
    truncate = property(lambda self: self.members[0].truncate, lambda self, v: self._set("truncate", v))
    compiled = property(lambda self: self.members[0].compiled, lambda self, v: self._set("compiled", v))
    bf16 = property(lambda self: self.members[0].bf16, lambda self, v: self._set("bf16", v))
    source_correlation = property(lambda self: self.members[0].source_correlation,
                                  lambda self, v: self._set("source_correlation", v))
    source_scale = property(lambda self: self.members[0].source_scale, lambda self, v: self._set("source_scale", v))
    precision = property(lambda self: self.members[0].precision)

    def _set(self, name: str, value) -> None:
        for m in self.members:
            setattr(m, name, value)

    def validate_source_correlation(self, rho: float) -> None:
        """The members' check (one config: member 0 speaks for all)."""
        self.members[0].validate_source_correlation(rho)

    def validate_source_scale(self, scale: float) -> None:
        """The members' check (member 0 speaks for all)."""
        self.members[0].validate_source_scale(scale)

    def n_parameters(self) -> int:
        return sum(p.numel() for m in self.members for p in m.model.parameters())

    def split(self, n_samples: int) -> list[int]:
        """Samples per member in proportion to the weights, by largest remainder, ties to the
        earlier member (equal weights: as even as possible, the first members one more)."""
        total = sum(self.weights)
        quotas = [n_samples * w / total for w in self.weights]
        shares = [math.floor(q) for q in quotas]
        ahead = sorted(range(len(shares)), key=lambda i: (shares[i] - quotas[i], i))
        for i in ahead[:n_samples - sum(shares)]:
            shares[i] += 1
        return shares

    def _sample(self, q_hist, u_hist, u_future, n_samples, generator, steps, solver, truncate) -> torch.Tensor:
        """[K, B, H, n] from checked inputs: the members' shares, drawn in member order."""
        calls = [(m, q_hist, u_hist, u_future, k) for m, k in zip(self.members, self.split(n_samples)) if k]
        return torch.cat(self._run_members(calls, generator, steps, solver, truncate))

    def _sample_each(self, q_hist, u_hist, u_future, generator, steps, solver, truncate) -> torch.Tensor:
        """[B, H, n], one sample of each history: member i takes the block of rows that it draws
        as samples in ``_sample`` (its share of B), so with B copies of one history this is
        ``_sample`` of B samples, draw for draw."""
        calls, start = [], 0
        for m, k in zip(self.members, self.split(q_hist.shape[0])):
            if k:
                rows = slice(start, start + k)
                calls.append((m, q_hist[rows], u_hist[rows], u_future[rows], 1))
            start += k
        return torch.cat(self._run_members(calls, generator, steps, solver, truncate), 1)[0]

    @staticmethod
    def _run_members(calls, generator, steps, solver, truncate) -> list[torch.Tensor]:
        """Each (member, q_hist, u_hist, u_future, K) call's [K, B, H, n], drawn in call order.
        Compiled members run in one ``run_jobs`` call, so their samples share the threads
        equally (and a next step costs one C call per member, the inputs checked once)."""
        parts, jobs = [], []
        for m, q, u, uf, k in calls:
            job = m.job(q, u, uf, k, generator, steps, solver, truncate)
            if job is None:
                parts.append(m._sample(q, u, uf, k, generator, steps, solver, truncate))
            else:
                jobs.append(job)
                parts.append(job)
        run_jobs(jobs)
        return [p.result() if isinstance(p, RolloutJob) else p for p in parts]
