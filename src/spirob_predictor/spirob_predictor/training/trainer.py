"""The training loop: stage 1 one-step flow matching (eq. 10), stage 2 progressively longer
rollouts with L = L_FM + lambda_geo L_geo (eq. 17); dev validation, best checkpoint, resume.

Reproducibility: the model is initialised from ``seed``; every epoch draws its batches from
a generator seeded by (seed, epoch) and its noise from (seed, epoch, rank), and the learning
rate is a function of (epoch, step), so a resumed run continues exactly as an uninterrupted
one. Gradients flow through sampled transitions and histories; the physics reference is
recomputed without gradients (``PhysicsReference`` runs under ``torch.no_grad``).
"""
from __future__ import annotations

import copy
import math
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from tqdm import tqdm

from spirob_description import NominalMechanics, forward_kinematics

from ..checkpoint import save_checkpoint
from ..config import ConfigError, ExperimentConfig
from ..data.dataset import TransitionSet, load_dataset
from ..data.normalizer import Normalizer
from ..evaluation import protocol
from ..forecaster import physics_condition, recursive_rollout, sample_rollout
from ..models.heads.base import source_noise
from ..models.transition import TransitionModel, count_parameters, limits_covering
from ..physics.fit import fit_physics, rollout_rmse_mm
from ..physics.reference import PhysicsParams, PhysicsReference, physics_identity
from .averaging import WeightAverage, decay_for
from .distributed import DistContext
from .losses import GeometricLoss


@dataclass
class Phase:
    kind: str  # "one_step" | "distill" | "rollout"
    horizon: int = 1
    burn_in: int = 0  # rollout: the most transitions sampled without gradient before the window


def _seed(*parts: int) -> int:
    value = 0
    for p in parts:
        value = (value * 1_000_003 + int(p) + 17) % (2**62)
    return value


def _generator(*parts: int) -> torch.Generator:
    return torch.Generator().manual_seed(_seed(*parts))


def backward_walk(q_hist: torch.Tensor, sigma: float, generator: torch.Generator) -> torch.Tensor:
    """q_hist [B, L, n] plus, joint by joint, a random walk of N(0, sigma^2) steps run backwards from
    the last sample, which stays exact (train.history_jitter_rad; history_jitter_diagnostic.py)."""
    steps = torch.randn(q_hist.shape[0], q_hist.shape[1] - 1, q_hist.shape[2], generator=generator,
                        dtype=q_hist.dtype) * sigma
    return torch.cat([q_hist[:, :-1] + steps.flip(1).cumsum(1).flip(1), q_hist[:, -1:]], dim=1)


def state_path_for(out: Path) -> Path:
    return out.with_name(out.stem + ".state.pt")


class Trainer:
    """One run of ``spirob-train``. ``run()`` trains and returns a summary dict."""

    def __init__(self, cfg: ExperimentConfig, data_root: str | Path, out: str | Path, *, debug: bool = False,
                 resume: bool = False, progress: bool = True, log: Callable[[str], None] | None = None) -> None:
        self.cfg, self.debug, self.progress = cfg, debug, progress
        self.out = Path(out)
        self.state_path = state_path_for(self.out)
        self.out.parent.mkdir(parents=True, exist_ok=True)  # --out bags/checkpoints/new/x.pt just works
        self.dist = DistContext.from_env()
        log = log or (lambda msg: print(msg, flush=True))
        self.log = log if self.dist.is_main else (lambda _msg: None)
        if self.dist.active:
            torch.set_num_threads(max(1, torch.get_num_threads() // self.dist.world))
        tc = cfg.train
        extra = cfg.data.extra_train_split
        dataset = load_dataset(data_root, ("train", "dev") + ((extra,) if extra else ()), cfg.data.rate_tolerance)
        self.robot, self.dt = dataset.robot, dataset.dt
        self.history_length = cfg.data.history_length(self.dt)
        # fit_set: the recorded training executions, which alone fit the reference, the normalizer and the data
        # limits; train_set: those first, then data.extra_train_split's, so the two share their first rows.
        self.fit_set = TransitionSet(dataset.splits["train"], self.history_length, "train")
        self.train_set = (TransitionSet(dataset.splits["train"] + dataset.splits[extra], self.history_length,
                                        f"train + {extra}") if extra else self.fit_set)
        self.dev_set = TransitionSet(dataset.splits["dev"], self.history_length, "dev")
        self.dev_groups = protocol.group_by_command(  # the test protocol's grouping (spirob-evaluate)
            [protocol.Execution(e.name, e.t, e.q, e.u) for e in dataset.splits["dev"]],
            align_onset_n=cfg.data.align_commands_n)
        self.mechanics = NominalMechanics.load(cfg.physics.mechanics)
        self.physics = PhysicsReference(self.robot, self.mechanics, substeps=cfg.physics.substeps,
                                        armature_kgm2=cfg.physics.armature_kgm2)
        self.phases = self._phases()
        self.resume_state = self._read_state() if resume else None
        self.fit_report = self._fit_physics()
        extra_note = f" + {len(dataset.splits[extra])} {extra} (train only, no fit)" if extra else ""
        self.log(f"data: {len(dataset.splits['train'])} train{extra_note} / {len(dataset.splits['dev'])} dev executions, "
                 f"{len(self.train_set.samples)} train transitions, dt {self.dt * 1e3:.3f} ms, L {self.history_length}")
        self.model: TransitionModel | None = None
        if cfg.model.type == "physics":
            return
        self.q_phys_train = self._physics_condition(self.train_set) if cfg.model.use_physics else None
        torch.manual_seed(tc.seed)
        lower, upper = torch.as_tensor(self.robot.lower), torch.as_tensor(self.robot.upper)
        if cfg.model.projection_limits == "data":
            nominal = (lower, upper)
            lower, upper = limits_covering(lower, upper, self.fit_set.q)
            past = max(float((nominal[0] - lower).max()), float((upper - nominal[1]).max()))
            self.log(f"projection limits: the training split's joint range, up to {past * 1e3:.2f} mrad past the nominal")
        self.model = TransitionModel(cfg.model, self._fit_normalizer(), lower, upper)
        self.dist.broadcast_parameters(self.model)
        self.n_parameters = count_parameters(self.model)
        self.log(f"model {cfg.model.type}: {self.n_parameters:,} parameters ({self.n_parameters / 1e6:.2f} M)")
        self.optimizer = torch.optim.AdamW(self.model.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
        norm = self.model.normalizer
        self.geo_loss = GeometricLoss(tc.geo_weights, float(norm.pos_scale), float(norm.vel_scale), self.dt)
        self.epoch, self.best_val, self.lambda_geo, self.history = 0, math.inf, tc.lambda_geo, []
        self.lambda_horizon = 0  # the window lambda_geo was last calibrated for
        self.teacher: TransitionModel | None = None  # few-step distillation's frozen stage-1 model
        self.average = WeightAverage(self.model) if tc.ema_epochs > 0 else None
        if tc.distill_weight > 0 and cfg.model.type != "flow":
            raise ConfigError(f"train.distill_weight > 0 distils a Flow sampler; model.type is {cfg.model.type!r}")
        if tc.fm_source != "gaussian" and cfg.model.type != "flow":
            raise ConfigError(f"train.fm_source {tc.fm_source!r} sets a Flow head's source; model.type is "
                              f"{cfg.model.type!r}")
        if self.resume_state is not None:
            self._restore(self.resume_state)

    # --- setup -----------------------------------------------------------------------
    def _phases(self) -> list[Phase]:
        tc = self.cfg.train
        burn_in = [int(b) for b in tc.rollout_burn_in] or [0] * len(tc.rollout_windows)
        rollout = [Phase("rollout", int(h), b) for h, b in zip(tc.rollout_windows, burn_in)]
        if self.debug:
            return [Phase("one_step")] * min(1, tc.stage1_epochs) + [Phase("distill")] * min(1, tc.distill_epochs) + [
                rollout[0]] * min(1, tc.rollout_epochs)
        return [Phase("one_step")] * tc.stage1_epochs + [Phase("distill")] * tc.distill_epochs + [
            phase for phase in rollout for _ in range(tc.rollout_epochs)]

    def _fit_physics(self) -> dict:
        if self.resume_state is not None:
            self.physics.params = PhysicsParams.from_dict(self.resume_state["physics_params"])
            return self.resume_state["fit"]
        ts, pc = self.fit_set, self.cfg.physics
        starts = ts.window_starts(pc.fit_window_steps)
        if len(starts) == 0:
            raise ConfigError(f"physics.fit_window_steps {pc.fit_window_steps} is longer than the training executions")
        rng = np.random.default_rng(_seed(self.cfg.train.seed, 7))
        rows = torch.as_tensor(np.sort(rng.choice(starts.numpy(), min(len(starts), max(1, pc.fit_transitions // pc.fit_window_steps)), replace=False)))
        steps = torch.arange(-1, pc.fit_window_steps + 1)
        q, u = ts.q[rows[:, None] + steps], ts.u[rows[:, None] + steps[1:-1]]
        if not pc.fit:
            err = rollout_rmse_mm(self.physics, q, u, self.dt)
            return {"params": self.physics.params.to_dict(), "nominal_rmse_mm": err, "fitted_rmse_mm": err,
                    "windows": int(len(rows)), "window_steps": pc.fit_window_steps}
        report = fit_physics(self.physics, q, u, self.dt, pc.fit_rounds)
        self.log(f"physics fit on {report.windows} train windows of {report.window_steps} steps: open-loop RMSE "
                 f"nominal {report.nominal_rmse_mm:.3f} mm, least squares {report.least_squares_rmse_mm:.3f} mm, "
                 f"fitted {report.fitted_rmse_mm:.3f} mm; params {report.params.to_dict()}")
        return report.to_dict()

    def _fit_normalizer(self) -> Normalizer:
        ts = self.fit_set
        t = ts.samples  # also rows of train_set (fit_set is its first part), which q_phys_train is indexed by
        q, q_next, q_prev = ts.q[t], ts.q[t + 1], ts.q[t - 1]
        pos = forward_kinematics(q, self.robot)
        vel = (pos - forward_kinematics(q_prev, self.robot)) / self.dt
        residual = q_next - self.q_phys_train[t] if self.cfg.model.increment_base == "reference" else None
        return Normalizer.fit(q, q_next - q, ts.u[t], pos, vel, residual)

    def _physics_condition(self, ts: TransitionSet) -> torch.Tensor:
        """q_phys_{t+1} for every sample row (rows elsewhere stay NaN), computed once."""
        out = torch.full_like(ts.q, float("nan"))
        for chunk in torch.split(ts.samples, 4096):
            out[chunk] = self.physics.next_configuration(ts.q[chunk], ts.q[chunk - 1], ts.u[chunk], self.dt)
        return out

    # --- state -----------------------------------------------------------------------
    def _read_state(self) -> dict | None:
        if not self.state_path.is_file():
            raise FileNotFoundError(f"--resume: no training state {self.state_path} (run without --resume first)")
        state = torch.load(self.state_path, map_location="cpu", weights_only=True)
        if state.get("config") != self.cfg.to_dict() or state.get("debug") != self.debug:
            raise ConfigError(f"--resume: {self.state_path} was written by a run with another config or --debug setting")
        # The config names the mechanics file, not its values: a state from another nominal
        # mechanics or another set of physics terms would resume with a stale reference.
        if state.get("physics_identity") != physics_identity(self.mechanics):
            raise ConfigError(f"--resume: {self.state_path} was written with other nominal mechanics or physics "
                              "reference terms")
        return state

    def _restore(self, state: dict) -> None:
        self.model.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.epoch, self.best_val = int(state["epoch"]), float(state["best_val"])
        self.lambda_geo, self.history = state["lambda_geo"], list(state["history"])
        self.lambda_horizon = int(state.get("lambda_horizon", 0))
        if state.get("teacher") is not None:
            self.teacher = copy.deepcopy(self.model).eval().requires_grad_(False)
            self.teacher.load_state_dict(state["teacher"])
        if self.average is not None:
            self.average.load_state_dict(state["average"])
        self.log(f"resumed after epoch {self.epoch} (best dev ES {self.best_val:.3f} mm)")

    def _save_state(self) -> None:
        state = {"config": self.cfg.to_dict(), "debug": self.debug, "model": self.model.state_dict(),
                 "optimizer": self.optimizer.state_dict(), "epoch": self.epoch, "best_val": self.best_val,
                 "lambda_geo": self.lambda_geo, "lambda_horizon": self.lambda_horizon, "history": self.history,
                 "physics_params": self.physics.params.to_dict(), "fit": self.fit_report,
                 "physics_identity": physics_identity(self.mechanics),
                 "teacher": None if self.teacher is None else self.teacher.state_dict(),
                 "average": None if self.average is None else self.average.state_dict()}
        tmp = self.state_path.with_name(self.state_path.name + ".tmp")
        torch.save(state, tmp)
        tmp.replace(self.state_path)

    def _weights(self) -> dict | None:
        """The weights that are validated and saved: the running average if there is one."""
        if self.model is None:
            return None
        return self.model.state_dict() if self.average is None else self.average.state_dict()

    @contextmanager
    def _evaluated(self):
        """The model holds the weights that are validated and saved (see _weights) inside."""
        if self.average is None:
            yield
            return
        trained = {name: value.clone() for name, value in self.model.state_dict().items()}
        self.model.load_state_dict(self.average.average)
        try:
            yield
        finally:
            self.model.load_state_dict(trained)

    def _save_checkpoint(self, extra: dict) -> None:
        save_checkpoint(self.out, config=self.cfg, state_dict=self._weights(),
                        dt=self.dt, history_length=self.history_length, physics_params=self.physics.params,
                        mechanics=self.mechanics, robot=self.robot, fit=self.fit_report, train=extra)

    # --- steps -----------------------------------------------------------------------
    def _lr(self, epoch: int, step: int, steps: int) -> float:
        tc = self.cfg.train
        if self.phases[epoch].kind != "one_step":
            return tc.lr * tc.rollout_lr_scale
        n1 = sum(p.kind == "one_step" for p in self.phases)
        progress = (epoch + step / max(steps, 1)) / max(n1, 1)
        return tc.lr * (tc.min_lr_scale + (1 - tc.min_lr_scale) * 0.5 * (1 + math.cos(math.pi * min(progress, 1.0))))

    def _fm_loss(self, rows: torch.Tensor, noise: torch.Generator) -> torch.Tensor:
        history = None
        if self.model.streams_history:
            rows, history = self._streamed_rows(rows, noise)
        q_hist, u_hist, u_now, q_next = self.train_set.one_step(rows)
        q_phys = None if self.q_phys_train is None else self.q_phys_train[rows]
        if self.cfg.train.history_jitter_rad > 0:
            q_hist, q_phys = self._jittered(q_hist, u_now, q_phys, noise)
        truncate = self.cfg.train.fm_source == "sampling" and self.cfg.sampling.truncate
        return self.model.loss(q_hist, u_hist, u_now, q_phys, q_next, noise, history, truncate)

    def _jittered(self, q_hist: torch.Tensor, u_now: torch.Tensor, q_phys: torch.Tensor | None,
                  noise: torch.Generator) -> tuple[torch.Tensor, torch.Tensor | None]:
        """q_hist [B, L, n] with train.history_jitter_rad's random walk run backwards from q_t
        (q_t exact, q_{t-j} off by the sum of j steps), and the physics condition of it."""
        q_hist = backward_walk(q_hist, self.cfg.train.history_jitter_rad, noise)
        if q_phys is not None:
            q_phys = physics_condition(self.physics, q_hist, u_now, self.dt)
        return q_hist, q_phys

    def _distill_loss(self, rows: torch.Tensor, noise: torch.Generator) -> torch.Tensor:
        """Few-step distillation (train.distill_*): the shipped sampler (sampling.steps,
        sampling.solver) from z0 against the frozen stage-1 teacher's distill_teacher_steps Euler
        steps from the same z0 and history, mean squared distance in z."""
        tc, sc = self.cfg.train, self.cfg.sampling
        if self.teacher is None:
            self.teacher = copy.deepcopy(self.model).eval().requires_grad_(False)
        student_code = teacher_code = None
        if self.model.streams_history:
            (rows, student_code), (_, teacher_code) = self._streamed_rows(rows, noise, (self.model, self.teacher))
        q_hist, u_hist, u_now, _ = self.train_set.one_step(rows)
        q_phys = None if self.q_phys_train is None else self.q_phys_train[rows]
        z0 = source_noise((len(rows), q_hist.shape[-1]), noise, sc.truncate)
        with torch.no_grad():
            c_teacher = self.teacher.condition(q_hist, u_hist, u_now, q_phys, teacher_code)
        c = self.model.condition(q_hist, u_hist, u_now, q_phys, student_code)
        return self.model.head.distillation_loss(z0, c, self.teacher.head, c_teacher, sc.steps, sc.solver,
                                                 tc.distill_teacher_steps)

    def _streamed_rows(self, rows: torch.Tensor, noise: torch.Generator, models: tuple | None = None):
        """Rows and codes of a streaming encoder as a rollout reaches them: j transitions after
        its window, its state is the GRU from a zero state over the L + j samples ending at t.
        One GRU pass over each of len(rows) // 16 sequences (ending at the first rows, L +
        stream_history_steps samples, clipped at the execution's start) gives the code after
        every prefix; len(rows) of those with at least L samples are drawn uniformly (j uniform
        up to stream_history_steps), at the cost of one windowed pass over the whole batch.
        ``models``: the same rows encoded by each of these models ([(rows, codes)] per model)."""
        ts, length = self.train_set, self.history_length
        anchors = rows[:max(1, len(rows) // 16)]
        starts = torch.as_tensor(ts.starts)
        first = starts[torch.searchsorted(starts, anchors, right=True) - 1]
        n = length + torch.clamp(anchors - first - length, min=0, max=self.cfg.train.stream_history_steps)
        steps = torch.arange(int(n.max()))
        positions = torch.minimum((anchors - n + 1)[:, None] + steps, anchors[:, None])  # padded after its end
        seq, pos = ((steps[None] >= length - 1) & (steps[None] < n[:, None])).nonzero(as_tuple=True)
        pick = torch.randint(len(seq), rows.shape, generator=noise)
        seq, pos = seq[pick], pos[pick]
        q, u = ts.q[positions], ts.u[positions - 1]
        out = [(positions[seq, pos], m.history_encoder.sequence(q, u, m.normalizer)[seq, pos])
               for m in (models or (self.model,))]
        return out if models else out[0]

    def _geo_loss(self, rows: torch.Tensor, horizon: int, noise: torch.Generator, burn_in: int = 0):
        """L_geo of K rollouts of ``horizon`` transitions from rows t; with ``burn_in`` b, they
        first sample b transitions without gradient (train.rollout_burn_in) and the window is
        scored against q_{t+b+1..t+b+H} from each rollout's own state at t + b."""
        tc, sc = self.cfg.train, self.cfg.sampling
        k, b = tc.rollout_samples, len(rows)
        q_hist, u_hist, u_future, q_future = self.train_set.window(rows, burn_in + horizon)
        q_start, pred_start, samples = q_hist[:, -1], None, k
        latent = self.model.draw_latent(k * b, noise)  # one per rollout, kept from burn-in through the window
        if burn_in:
            rho = tc.rollout_burn_in_source_correlation
            lead = sample_rollout(self.model, self.physics, self.dt, q_hist, u_hist, u_future[:, :burn_in], k, noise,
                                  tc.rollout_sample_steps, sc.solver, sc.truncate,
                                  source_correlation=sc.source_correlation if rho is None else rho,
                                  latent=latent)  # [K, B, b, n]
            length = self.history_length
            # row k * B + i: rollout k of history i (recursive_rollout's order), one sample each
            q_hist = torch.cat([q_hist.expand(k, -1, -1, -1), lead], 2)[:, :, -length:].flatten(0, 1)
            u_hist = torch.cat([u_hist, u_future[:, :burn_in]], 1)[:, -length:].repeat(k, 1, 1)
            q_start, pred_start, samples = q_future[:, burn_in - 1], lead[:, :, -1], 1
            u_future, q_future = u_future[:, burn_in:].repeat(k, 1, 1), q_future[:, burn_in:]
        q_pred = recursive_rollout(self.model, self.physics, self.dt, q_hist, u_hist, u_future, samples, noise,
                                   tc.rollout_sample_steps, sc.solver, sc.truncate,
                                   grad_block=tc.rollout_grad_block,
                                   source_correlation=sc.source_correlation, latent=latent).reshape(k, b, horizon, -1)
        fk = lambda q: forward_kinematics(q, self.robot)  # noqa: E731
        return self.geo_loss(fk(q_pred), fk(q_future), fk(q_start), None if pred_start is None else fk(pred_start))

    def _optimizer_step(self, loss: torch.Tensor, lr: float) -> float:
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        params = [p for p in self.model.parameters() if p.requires_grad]
        self.dist.average_gradients(params)
        norm = torch.nn.utils.clip_grad_norm_(params, self.cfg.train.grad_clip)
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        self.optimizer.step()
        return float(norm)

    def _grad_norm(self, loss: torch.Tensor) -> float:
        params = [p for p in self.model.parameters() if p.requires_grad]
        grads = torch.autograd.grad(loss, params, allow_unused=True)
        return float(torch.sqrt(sum(g.pow(2).sum() for g in grads if g is not None)))

    def _calibrate_lambda(self, horizon: int) -> float:
        """lambda_geo so that its gradient norm is geo_grad_ratio times L_FM's on training batches."""
        tc = self.cfg.train
        data, noise = _generator(tc.seed, 99), _generator(tc.seed, 99, self.dist.rank)
        starts = self.train_set.window_starts(horizon)
        fm_norms, geo_norms = [], []
        for _ in range(tc.calibration_batches):
            rows = self.dist.shard(self.train_set.samples[torch.randint(len(self.train_set.samples), (tc.batch_size,),
                                                                        generator=data)])
            fm_norms.append(self._grad_norm(self._fm_loss(rows, noise)))
            rows = self.dist.shard(starts[torch.randint(len(starts), (tc.rollout_batch,), generator=data)])
            geo_norms.append(self._grad_norm(self._geo_loss(rows, horizon, noise)[0]))
        fm, geo = self.dist.mean(np.mean(fm_norms)), self.dist.mean(np.mean(geo_norms))
        value = tc.geo_grad_ratio * fm / max(geo, 1e-12)
        self.log(f"lambda_geo calibrated at H={horizon}: |grad L_FM| {fm:.4g}, |grad L_geo| {geo:.4g} -> "
                 f"lambda_geo {value:.4g}")
        return value

    def _run_epoch(self, epoch: int) -> dict:
        tc, phase = self.cfg.train, self.phases[epoch]
        data, noise = _generator(tc.seed, epoch), _generator(tc.seed, epoch, self.dist.rank)
        new_stage = epoch == 0 or self.phases[epoch - 1].kind != phase.kind
        if new_stage and epoch > 0 and tc.stage_from_average:
            self.model.load_state_dict(self.average.average)  # before lambda_geo is calibrated on it
        samples = self.train_set.samples
        if phase.kind in ("one_step", "distill"):
            order = samples[torch.randperm(len(samples), generator=data)]
            steps = self.cfg.train.debug_steps if self.debug else max(1, len(order) // tc.batch_size)
        else:
            recalibrate = tc.lambda_per_window and tc.lambda_geo is None and self.lambda_horizon != phase.horizon
            if self.lambda_geo is None or recalibrate:
                self.lambda_geo = self._calibrate_lambda(phase.horizon)
                self.lambda_horizon = phase.horizon
            reach = phase.horizon + phase.burn_in
            if len(self.train_set.window_starts(reach)) == 0:
                raise ConfigError(f"rollout window {phase.horizon} after a burn-in of {phase.burn_in} is longer "
                                  f"than every training execution allows")
            starts_for = {}  # burn-in -> the rows with a full history and burn-in + window recorded after them
            steps = self.cfg.train.debug_steps if self.debug else tc.rollout_steps_per_epoch
        if self.average is not None and new_stage:
            self.average.restart(self.model)
        decay = decay_for(tc.ema_epochs, steps)
        sums: dict[str, float] = {}
        bar = tqdm(range(steps), desc=f"epoch {epoch + 1}/{len(self.phases)} {phase.kind} H={phase.horizon}",
                   disable=not (self.progress and self.dist.is_main), leave=False)
        for step in bar:
            lr = self._lr(epoch, step, steps)
            if phase.kind == "one_step":
                rows = order[(step * tc.batch_size) % len(order):][:tc.batch_size]
                fm = self._fm_loss(self.dist.shard(rows), noise)
                loss, parts = fm, {"fm": float(fm.detach())}
            elif phase.kind == "distill":
                rows = self.dist.shard(order[(step * tc.batch_size) % len(order):][:tc.batch_size])
                fm = self._fm_loss(rows, noise)
                distill = self._distill_loss(rows, noise)
                loss = fm + tc.distill_weight * distill
                parts = {"fm": float(fm.detach()), "distill": float(distill.detach())}
            else:
                rows = samples[torch.randint(len(samples), (tc.batch_size,), generator=data)]
                fm = self._fm_loss(self.dist.shard(rows), noise)
                burn_in = int(torch.randint(phase.burn_in + 1, (), generator=data)) if phase.burn_in else 0
                if burn_in not in starts_for:
                    starts_for[burn_in] = self.train_set.window_starts(phase.horizon + burn_in)
                starts = starts_for[burn_in]
                starts_rows = starts[torch.randint(len(starts), (tc.rollout_batch,), generator=data)]
                geo, geo_parts = self._geo_loss(self.dist.shard(starts_rows), phase.horizon, noise, burn_in)
                loss = fm + self.lambda_geo * geo
                parts = {"fm": float(fm.detach()), "geo": float(geo.detach()), **geo_parts}
                if tc.distill_weight > 0:
                    distill = self._distill_loss(self.dist.shard(rows), noise)
                    loss = loss + tc.distill_weight * distill
                    parts["distill"] = float(distill.detach())
            parts["grad_norm"] = self._optimizer_step(loss, lr)
            if self.average is not None:
                self.average.update(self.model, decay)
            for key, value in parts.items():
                sums[key] = sums.get(key, 0.0) + value
            if step % tc.log_every == 0:
                bar.set_postfix({k: f"{v:.4f}" for k, v in parts.items() if k in ("fm", "geo", "distill")})
        return {k: v / steps for k, v in sums.items()}

    @torch.no_grad()
    def validate(self) -> dict:
        """The test protocol on the dev split (the selection metric, ``es_mm``), through
        ``evaluation.protocol``: its grouping of repeats, its windows (the repeats' mean history,
        the first start at its common start max(L, 0.5 s)) and its scoring (``score_rollout``,
        the Energy Score of spirob-evaluate). Per command group, val_samples rollouts of
        val_horizon transitions from val_starts start indices (batched in one rollout); the ES
        of the window and of its 1-s and 2-s prefixes and the window's spread ratio D, averaged
        over starts, then equally over commands."""
        tc, length = self.cfg.train, self.history_length
        horizon = min(tc.val_horizon, 5) if self.debug else tc.val_horizon
        n_starts = 1 if self.debug else tc.val_starts
        first = protocol.ProtocolConfig().common_start(length, self.dt)
        scores: dict[str, list[float]] = {}
        for group in self.dev_groups:
            first_g = min(first, group.q.shape[1] - 2)  # a short dev recording still gets a window from L
            h = min(horizon, group.q.shape[1] - 1 - first_g)
            if h < 1 or first_g < length:
                continue
            starts = np.unique(np.linspace(first_g, group.q.shape[1] - 1 - h, n_starts).round().astype(int))
            windows = [protocol.rollout_window(group, s, length, h) for s in starts]
            stack = lambda key: torch.as_tensor(np.stack([getattr(w, key) for w in windows]),  # noqa: E731
                                                dtype=torch.float32)
            q_pred = sample_rollout(self.model, self.physics, self.dt, stack("q_hist"), stack("u_hist"),
                                    stack("u_future"), tc.val_samples, _generator(tc.seed, 424242),
                                    tc.val_sample_steps, self.cfg.sampling.solver, self.cfg.sampling.truncate,
                                    source_correlation=self.cfg.sampling.source_correlation,
                                    source_scale=self.cfg.sampling.source_scale)  # the test protocol's sampling
            horizons = {key: steps * self.dt for steps, key in
                        ((round(1.0 / self.dt), "es_1s_mm"), (round(2.0 / self.dt), "es_2s_mm"), (h, "es_mm"))
                        if steps <= h}
            per_start: dict[str, list[float]] = {}
            for i, w in enumerate(windows):
                m = protocol.score_rollout(q_pred[:, i].double().numpy(), w.measured_q, self.robot, self.dt,
                                           list(horizons.values()))
                for key, seconds in horizons.items():
                    per_start.setdefault(key, []).append(m[protocol.horizon_name(seconds)].es_mm)
                if w.measured_q.shape[0] >= 2:  # a command recorded once has no measured spread
                    per_start.setdefault("spread_ratio", []).append(
                        m[protocol.horizon_name(horizons["es_mm"])].spread_ratio)
            for key, values in per_start.items():
                scores.setdefault(key, []).append(float(np.mean(values)))
        if not scores:
            raise ConfigError(f"dev split: no execution is longer than the history ({length}) plus one transition")
        return {name: float(np.mean(values)) for name, values in scores.items()}

    def _finalize_checkpoint(self, minutes: float) -> None:
        """Record the run's total time in the best checkpoint (or write the last model if no
        epoch ever produced a finite dev score)."""
        if not self.out.is_file():
            self._save_checkpoint({"epoch": self.epoch, "dev_es_mm": math.nan, "history": self.history,
                                   "lambda_geo": self.lambda_geo, "parameters": self.n_parameters})
        data = torch.load(self.out, map_location="cpu", weights_only=True)
        data["train"].update({"minutes": minutes, "epochs": len(self.phases), "full_history": self.history})
        tmp = self.out.with_name(self.out.name + ".tmp")
        torch.save(data, tmp)
        tmp.replace(self.out)

    def _validates(self, epoch: int) -> bool:
        """Stage-1 epochs are validated every val_every epochs and at the stage's end; stage 2 always."""
        phase, nxt = self.phases[epoch], self.phases[epoch + 1] if epoch + 1 < len(self.phases) else None
        last_one_step = phase.kind == "one_step" and (nxt is None or nxt.kind != "one_step")
        return phase.kind != "one_step" or last_one_step or (epoch + 1) % self.cfg.train.val_every == 0

    # --- run -------------------------------------------------------------------------
    def run(self, max_epochs: int | None = None) -> dict:
        """Train to the end of the schedule (or stop after ``max_epochs`` more epochs, leaving a
        state that ``resume`` continues from)."""
        t0 = time.time()
        stop = len(self.phases) if max_epochs is None else min(len(self.phases), self.epoch + max_epochs)
        if self.model is None:
            if self.dist.is_main:
                self._save_checkpoint({"minutes": 0.0})
            self.log(f"physics-only checkpoint written to {self.out}")
            return {"out": str(self.out), "model_type": "physics", "fit": self.fit_report}
        self.model.train()
        while self.epoch < stop:
            e0 = time.time()
            stats = self._run_epoch(self.epoch)
            self.model.eval()
            with self._evaluated():
                dev = self.validate() if self.dist.is_main and self._validates(self.epoch) else {}
            val = dev.get("es_mm", math.nan)
            self.model.train()
            self.epoch += 1
            record = {"epoch": self.epoch, "phase": self.phases[self.epoch - 1].kind,
                      "horizon": self.phases[self.epoch - 1].horizon, "dev_es_mm": val,
                      **{f"dev_{k}": v for k, v in dev.items() if k != "es_mm"},
                      "seconds": time.time() - e0, **stats}
            self.history.append(record)
            improved = self.dist.is_main and val < self.best_val
            if improved:
                self.best_val = val
            if self.dist.is_main:
                if improved:
                    self._save_checkpoint({"epoch": self.epoch, "dev_es_mm": val, "history": self.history,
                                           "lambda_geo": self.lambda_geo, "parameters": self.n_parameters})
                self._save_state()
            self.log(f"epoch {self.epoch}/{len(self.phases)} {record['phase']} H={record['horizon']}: "
                     + ", ".join(f"{k} {v:.4f}" for k, v in stats.items())
                     + (f"; dev ES {val:.3f} mm (1 s {dev.get('es_1s_mm', math.nan):.3f}, 2 s "
                        f"{dev.get('es_2s_mm', math.nan):.3f}, D {dev.get('spread_ratio', math.nan):.2f})"
                        f"{' (best)' if improved else ''}" if dev else "; not validated")
                     + f"; {record['seconds']:.1f} s")
        self.dist.barrier()
        minutes = (time.time() - t0) / 60
        if self.dist.is_main and self.epoch == len(self.phases):
            self._finalize_checkpoint(minutes)
        self.log(f"done in {minutes:.2f} min; best dev ES {self.best_val:.3f} mm -> {self.out}")
        return {"out": str(self.out), "model_type": self.cfg.model.type, "best_dev_es_mm": self.best_val,
                "minutes": minutes, "parameters": self.n_parameters, "history": self.history, "fit": self.fit_report}
