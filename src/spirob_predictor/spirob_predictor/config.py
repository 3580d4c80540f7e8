"""Typed training/model configuration (config/train/*.yaml), loaded in one place.

Every section is a dataclass whose ``__post_init__`` rejects bad values with a message that
shows them; unknown YAML keys are errors (a typo must not silently fall back to a default), and
every value must have its field's type (`batch_size: "256"` or `use_physics: "no"` is an error).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from pathlib import Path
from types import UnionType
from typing import Any, Union, get_args, get_origin, get_type_hints

import yaml

SOLVERS = ("euler", "midpoint")
# Model types whose head draws as a deterministic map of a standard Gaussian source (the Flow ODE,
# DDIM with eta = 0, the CVAE's latent and decoder noises), so that a rollout can draw the source
# itself (SamplingConfig.source_correlation); not the physics reference.
SOURCE_MAPPED = ("flow", "cvae", "diffusion")
FM_SOURCES = ("gaussian", "sampling")
DIFFUSION_PREDICTIONS = ("epsilon", "v")
INCREMENT_BASES = ("state", "reference")
PROJECTION_LIMITS = ("nominal", "data")
DISTANCES = ("body", "ee", "terminal", "motion")


def model_types() -> tuple[str, ...]:
    """The legal model.type values (spirob_predictor.variants.MODEL_TYPES)."""
    from .variants import MODEL_TYPES

    return tuple(t.name for t in MODEL_TYPES)


class ConfigError(ValueError):
    """A configuration file or value is wrong; the message says which and why."""


def _check(cond: bool, message: str) -> None:
    if not cond:
        raise ConfigError(message)


@dataclass
class DataConfig:
    """Args:
        history_s: history length in seconds (the paper: 0.5 s -> 30 samples at 60 Hz).
        history_steps: explicit history length L (overrides history_s; "short history" = 2).
        rate_tolerance: largest allowed |stamp interval - dt| / dt inside a bag.
        align_commands_n: recorded sessions (lab_session): dev repeats are grouped by command
            after aligning their command onsets, equal within this many newtons, as
            spirob-evaluate --align-commands groups the test split; None: exact equality
            (simulated datasets).
        extra_train_split: a split folder of the dataset whose executions train the model beside
            train's but fit neither the physics reference, the normalizer nor the data projection
            limits, which stay those of the recorded executions. For executions no robot recorded
            as a whole, such as the simulator's answers from a model's own rollout states
            (results/own_states/): their histories hold the model's motion, and their
            snap-backs are not the robot's increment statistics. None: train only.
    """

    history_s: float = 0.5
    history_steps: int | None = None
    rate_tolerance: float = 0.05
    align_commands_n: float | None = None
    extra_train_split: str | None = None

    def __post_init__(self) -> None:
        _check(self.history_s > 0, f"data.history_s must be > 0, got {self.history_s}")
        _check(self.history_steps is None or int(self.history_steps) >= 2,
               f"data.history_steps must be >= 2 (the physics reference needs two configurations), got {self.history_steps}")
        _check(0 < self.rate_tolerance < 0.5, f"data.rate_tolerance must be in (0, 0.5), got {self.rate_tolerance}")
        _check(self.align_commands_n is None or (math.isfinite(self.align_commands_n) and self.align_commands_n > 0),
               f"data.align_commands_n must be a positive tension tolerance (N) or null, got {self.align_commands_n}")
        _check(self.extra_train_split is None or (isinstance(self.extra_train_split, str) and self.extra_train_split
                                                  and self.extra_train_split not in ("train", "dev", "test")),
               f"data.extra_train_split must name a split folder other than train, dev and test, or be null; "
               f"got {self.extra_train_split!r}")

    def history_length(self, dt: float) -> int:
        if self.history_steps is not None:
            return int(self.history_steps)
        return max(2, int(round(self.history_s / dt)))


@dataclass
class PhysicsConfig:
    """Args:
        substeps: linearly implicit substeps per sampling interval.
        fit: fit stiffness, coupling, damping and actuation gains on the training split.
        fit_transitions: training transitions used by the fit, as fit_transitions //
            fit_window_steps recorded windows (drawn with the train seed).
        fit_window_steps: open-loop steps per window whose error the fit minimises.
        fit_rounds: rounds of the multiplicative coordinate search after least squares.
        mechanics: path of a mechanics YAML (None: the package's nominal file).
        armature_kgm2: rotor-like inertia added to every hinge of the reference (0: none).
    """

    substeps: int = 4
    fit: bool = True
    fit_transitions: int = 4000
    fit_window_steps: int = 10
    fit_rounds: int = 3
    mechanics: str | None = None
    armature_kgm2: float = 0.0

    def __post_init__(self) -> None:
        _check(self.armature_kgm2 >= 0, f"physics.armature_kgm2 must be >= 0, got {self.armature_kgm2}")
        _check(1 <= self.substeps <= 100, f"physics.substeps must be in 1..100, got {self.substeps}")
        _check(self.fit_window_steps >= 1, f"physics.fit_window_steps must be >= 1, got {self.fit_window_steps}")
        _check(self.fit_transitions >= self.fit_window_steps,
               f"physics.fit_transitions ({self.fit_transitions}) must be >= fit_window_steps ({self.fit_window_steps})")
        _check(self.fit_rounds >= 0, f"physics.fit_rounds must be >= 0, got {self.fit_rounds}")


@dataclass
class ModelConfig:
    """Args:
        type: "flow" | "cvae" | "diffusion" | "physics" (physics: the fitted reference alone).
        use_physics: feed q_phys to the condition encoder (False: the "without physics" ablation).
        gru_hidden, gru_layers: recurrent history encoder.
        history_encoder: "window" (the paper: the GRU re-encodes the last L samples from a zero
            state at every transition, L steps each) or "stream" (its state is carried through a
            rollout, one GRU step per transition, so it has seen everything since the rollout's
            history began; trained on histories of those lengths, see train.stream_history_steps).
        cond_dim, cond_hidden, cond_layers: condition encoder E_c output width, hidden width and
            number of hidden layers (computed once per transition, so cheap to make wide).
        head_hidden, head_layers, time_embed_dim: the velocity field v_theta.
        diffusion_prediction: what the diffusion baseline's network predicts, "epsilon" (the
            paper's DDPM baseline) or "v" (Salimans & Ho 2022; models/heads/diffusion.py).
        increment_base: what the generated increment is measured from: "state" (the paper's
            eq. 9, z = (q_{t+1} - q_t - mu_Delta) / sigma_Delta) or "reference" (the physics
            reference's next configuration, z = (q_{t+1} - q_phys_{t+1}) / sigma_Delta: the head
            models the correction to the nominal dynamics, so off the training states a sample
            keeps the reference's motion unless the correction it learned says otherwise; not
            in the paper, needs use_physics).
        rollout_latent_dim: width d of a latent w ~ N(0, I_d) drawn once per rollout and kept for
            all its transitions, added to the condition as A w (A learned, [cond_dim, d]); 0 (the
            paper) draws none. A per-execution unknown such as the friction scenario's coefficient
            moves a whole trajectory one way, which independent per-transition sources average out;
            w gives the model one draw that lasts the rollout. The one-step loss sees w = 0, so only
            the rollout Energy Score (stage 2) teaches A. Not in the paper.
        projection_limits: the joint limits of eq. 12's projection Pi: "nominal" (the robot's,
            the paper's) or "data" (the nominal limits widened to the training split's per-joint
            extremes). The simulated robot's limits are soft: a loaded joint sits past its nominal
            limit (by up to 0.2 mrad curled on tendon 1, 2.7 mrad on tendon 2), and clipping it
            there moves a resting robot off its limits at the first transition, which the history
            then shows as a release (results/heldout_paper_size/projection_limits_rule.md).
    """

    type: str = "flow"
    use_physics: bool = True
    gru_hidden: int = 192
    gru_layers: int = 1
    history_encoder: str = "window"
    cond_dim: int = 256
    cond_hidden: int = 704
    cond_layers: int = 3
    head_hidden: int = 384
    head_layers: int = 4
    time_embed_dim: int = 64
    diffusion_prediction: str = "epsilon"
    increment_base: str = "state"
    rollout_latent_dim: int = 0
    projection_limits: str = "nominal"

    def __post_init__(self) -> None:
        _check(self.diffusion_prediction in DIFFUSION_PREDICTIONS,
               f"model.diffusion_prediction must be one of {DIFFUSION_PREDICTIONS}, got {self.diffusion_prediction!r}")
        _check(self.type in model_types(), f"model.type must be one of {model_types()}, got {self.type!r}")
        for name in ("gru_hidden", "gru_layers", "cond_dim", "cond_hidden", "cond_layers", "head_hidden", "head_layers",
                     "time_embed_dim"):
            _check(int(getattr(self, name)) >= 1, f"model.{name} must be >= 1, got {getattr(self, name)}")
        _check(int(self.rollout_latent_dim) >= 0,
               f"model.rollout_latent_dim must be >= 0, got {self.rollout_latent_dim}")
        _check(self.time_embed_dim % 2 == 0, f"model.time_embed_dim must be even, got {self.time_embed_dim}")
        _check(self.history_encoder in ("window", "stream"),
               f"model.history_encoder must be 'window' or 'stream', got {self.history_encoder!r}")
        _check(self.increment_base in INCREMENT_BASES,
               f"model.increment_base must be one of {INCREMENT_BASES}, got {self.increment_base!r}")
        _check(self.projection_limits in PROJECTION_LIMITS,
               f"model.projection_limits must be one of {PROJECTION_LIMITS}, got {self.projection_limits!r}")
        _check(self.increment_base != "reference" or self.use_physics,
               "model.increment_base 'reference' measures increments from the physics reference: it needs use_physics")


@dataclass
class SamplingConfig:
    """Args:
        steps: ODE steps per transition at inference (the paper: 40 Euler steps).
        solver: "euler" | "midpoint".
        truncate: draw the Gaussian source inside [-1, 1] by rejection (the paper's physical data).
        bf16: the compiled rollout's matmuls between hidden layers (GRU recurrence, condition MLP
            after its first layer, head blocks) in bf16 with float32 sums, where the host has
            AVX512-BF16 (else float32, with a warning): about 1.4x faster there. The layers that
            read measured quantities and the output layer stay float32. The torch path (training,
            CVAE, diffusion) is float32 throughout. README, "Sampling speed", has its effect on ES.
        source_correlation: rho, the correlation of one transition's source draw with the previous
            one's in a rollout (SOURCE_MAPPED: the Flow ODE's z0, DDIM's z_T, the CVAE's noises):
            the draws form a stationary AR(1) process in time,
            z_j = rho z_{j-1} + sqrt(1 - rho^2) e_j, so each is still N(0, I) but consecutive
            increments are drawn alike. 0 (the paper): independent draws. Why: the disturbances of
            the robot persist over many transitions, and independent draws average their effect
            out of a 5-s rollout, which comes out too narrow (data/README.md, "Correlated source").
            Not with ``truncate`` (an AR(1) step leaves [-1, 1]).
        source_scale: s, the source's standard deviation at inference (SOURCE_MAPPED: every draw,
            after the AR(1) step and the truncation, is multiplied by s). 1 (the paper): the
            source the model was trained from. One transition's draw narrows with s < 1 (a
            flow's "temperature"), but a 5-s rollout need not: the paper-size Flow's too-wide
            actuation fans are rollouts that do not snap through, and s 1.1 takes them through
            (D 1.34 -> 1.11 held-out), while s 0.9 widens them (README, "The source's scale"). A
            post-hoc calibration chosen on dev, the same knob for every model (DDIM's z_T, the
            CVAE's two noises). Training rollouts always draw at 1: the model is fit to its own
            source; the trainer's selection on dev samples at s.
    """

    steps: int = 40
    solver: str = "euler"
    truncate: bool = False
    bf16: bool = False
    source_correlation: float = 0.0
    source_scale: float = 1.0

    def __post_init__(self) -> None:
        _check(self.steps >= 1, f"sampling.steps must be >= 1, got {self.steps}")
        _check(self.solver in SOLVERS, f"sampling.solver must be one of {SOLVERS}, got {self.solver!r}")
        check_source_correlation(self.source_correlation, self.truncate, ConfigError)
        check_source_scale(self.source_scale, ConfigError)


def check_source_correlation(rho: float, truncate: bool, error: type[Exception] = ValueError,
                             model_type: str | None = None) -> None:
    """Refuse a source correlation outside (-1, 1) (NaN included), with a truncated source, or,
    where ``model_type`` is given, for a model with no source (SOURCE_MAPPED: the physics reference)."""
    if not (isinstance(rho, (int, float)) and -1.0 < rho < 1.0):
        raise error(f"sampling.source_correlation must lie in (-1, 1), got {rho!r}")
    if rho and truncate:
        raise error("sampling.source_correlation needs the untruncated source (truncate: an AR(1) step "
                    "would leave [-1, 1])")
    if rho and model_type is not None and model_type not in SOURCE_MAPPED:
        raise error(f"sampling.source_correlation is for {', '.join(SOURCE_MAPPED)} models, not {model_type}")


def check_source_scale(scale: float, error: type[Exception] = ValueError, model_type: str | None = None) -> None:
    """Refuse a source scale that is not a finite number > 0 (NaN, inf, 0, negative, a string),
    or other than 1 for a model with no source (where ``model_type`` is given)."""
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0.0 < scale < math.inf:
        raise error(f"sampling.source_scale must be a finite number > 0, got {scale!r}")
    if scale != 1.0 and model_type is not None and model_type not in SOURCE_MAPPED:
        raise error(f"sampling.source_scale is for {', '.join(SOURCE_MAPPED)} models, not {model_type}")


@dataclass
class TrainConfig:
    """Args:
        seed: one seed for initialisation, shuffling and noise (same seed -> same run).
        batch_size: one-step transitions per optimiser step (global, split over ranks).
        lr, weight_decay, grad_clip: AdamW settings and global gradient-norm clip.
        min_lr_scale: stage 1 decays the rate by a cosine from lr to lr * min_lr_scale.
        rollout_lr_scale: stage 2 runs at lr * rollout_lr_scale.
        stage1_epochs: epochs of one-step flow matching (eq. 10).
        fm_source: the source z0 of stage 1's flow-matching pairs (Flow only). "gaussian":
            N(0, I), eq. 10 as written. "sampling": drawn as the shipped sampler draws it, i.e.
            truncated to [-1, 1] by rejection when sampling.truncate: the learned flow then
            carries that source onto the whole increment distribution, where one trained from
            N(0, I) and sampled truncated reaches only its central part (the rare large
            increments, such as a curl's onset, come from the source's tails).
        rollout_windows: stage 2's progressively extended rollout windows H (transitions).
        rollout_epochs: stage 2 epochs per window.
        rollout_steps_per_epoch: optimiser steps per stage-2 epoch.
        rollout_batch: recorded histories per stage-2 step; rollout_samples: K (>= 2).
        rollout_sample_steps: ODE steps per transition inside training rollouts (paper: 40).
        rollout_grad_block: truncated backpropagation through the recursive histories: the
            model's inputs (history, current configuration) carry gradients only back to the
            start of the current block of this many transitions, while every predicted
            position keeps its gradient to all earlier sampled increments through
            q_{t+1} = q_t + Delta_t. None: full backpropagation (the paper).
        rollout_burn_in: per rollout window, the most transitions each stage-2 rollout first
            samples without gradient (at every step a number drawn uniformly from 0 to it, the
            inference sampler, K rollouts from the recorded history): the window then starts
            from each rollout's own configuration and history there and is scored against the
            record after as many transitions. So rollouts reach the full 5 s (284 + 16 = 300
            at 60 Hz) at the cost of inference, and the model learns from the states its own
            rollouts reach, with backpropagation truncated to the window. [] (default): 0 for
            every window, the recorded history's window only.
        rollout_burn_in_source_correlation: the burn-in's Flow source correlation (AR(1) over
            its transitions, as sampling.source_correlation); None: the sampler's. A correlated
            source drifts whole rollouts (slow or fast ones, not jitter), so the windows start
            more often from states off the record that the model must learn to leave: stalled
            curls the independent draws reach in a few of 256 samples.
        history_jitter_rad: sd (rad) of the steps of a random walk added, joint by joint, to the
            configurations of every flow-matching history before q_t (q_t itself exact, so the
            target increment is the recorded one; the physics condition is recomputed from the
            jittered q_{t-1}). A rollout's history holds its own draws' jitter, which no
            recorded history shows: a resting arm's models read it as the onset of motion and
            release early (results/heldout_paper_size/history_jitter_rule.md). With it the
            one-step loss sees such histories with the recorded next configuration. 0: off (the
            paper). Not with model.history_encoder "stream" (its code is of the recorded
            samples).
        geo_weights: w_r for body, ee, terminal, motion (eq. 16).
        lambda_geo: fixed weight of L_geo; None: calibrated from training-set gradient norms
            so that lambda_geo |grad L_geo| = geo_grad_ratio |grad L_FM|.
        lambda_per_window: recalibrate lambda_geo at every new rollout window (the geometric
            gradient grows with the window; False: once, at the first window).
        calibration_batches: training batches averaged by that calibration.
        stream_history_steps: with model.history_encoder "stream", stage 1 runs the GRU from
            a zero state over L + j recorded samples, j uniform in [0, stream_history_steps]
            (clipped at the execution's start), which is what its state has seen j transitions
            into a rollout (300: the 5-s window at 60 Hz).
        distill_epochs, distill_weight, distill_teacher_steps: few-step sampling (Flow only).
            With distill_weight > 0 the model at the end of stage 1, frozen, is a teacher: from
            the same source draw z0 and history, the sampler the model ships with
            (sampling.steps, sampling.solver) is trained to land where the teacher's
            distill_teacher_steps Euler steps land (mean squared z distance, weight
            distill_weight, added to L_FM) for distill_epochs epochs after stage 1 and in every
            stage-2 epoch. 0: off (the paper).
        ema_epochs: time constant, in epochs, of an exponential moving average of the weights
            (training.averaging), restarted at each stage; the average is what is validated,
            selected and saved. 0: the last-iterate weights (the paper).
        stage_from_average: with ema_epochs, each new stage trains on from the weight average
            the previous stage ended with (what validation scored and selection kept), not from
            its last iterate; the average then restarts from those weights. Why it exists: stage 2
            started from the swinging last iterate validates worse at its first epoch; started
            from the average it does not, but its models scored worse on the test splits
            (results/heldout_paper_size/stage_from_average_rule.md). False (every shipped
            config): the last iterate trains on.
        val_starts, val_horizon, val_samples, val_sample_steps: the dev-split validation, which
            selects the best checkpoint: the test protocol on the dev split, i.e. per dev
            command group, val_samples rollouts of val_horizon transitions from the repeats'
            mean history at val_starts evenly spaced start indices (the first at the test
            protocol's common start, max(L, 0.5 s)), scored by spirob-evaluate's Energy Score
            (``evaluation.protocol.score_rollout``) against every dev repeat.
        val_every: stage-1 epochs between validations (the last stage-1 epoch and every
            stage-2 epoch are always validated).
        debug_steps: with --debug, optimiser steps per epoch (and one epoch per stage).
        log_every: steps between progress-bar postfix updates.
    """

    seed: int = 0
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-5
    grad_clip: float = 1.0
    min_lr_scale: float = 0.1
    rollout_lr_scale: float = 0.3
    stage1_epochs: int = 20
    fm_source: str = "gaussian"
    rollout_windows: list[int] = field(default_factory=lambda: [2, 4, 8])
    rollout_epochs: int = 1
    rollout_steps_per_epoch: int = 60
    rollout_batch: int = 32
    rollout_samples: int = 4
    rollout_sample_steps: int = 4
    rollout_grad_block: int | None = None
    rollout_burn_in: list[int] = field(default_factory=list)
    rollout_burn_in_source_correlation: float | None = None
    stream_history_steps: int = 300
    history_jitter_rad: float = 0.0
    distill_epochs: int = 0
    distill_weight: float = 0.0
    distill_teacher_steps: int = 40
    geo_weights: dict[str, float] = field(default_factory=lambda: {"body": 1.0, "ee": 0.5, "terminal": 0.5,
                                                                  "motion": 0.5})
    lambda_geo: float | None = None
    geo_grad_ratio: float = 1.0
    lambda_per_window: bool = True
    calibration_batches: int = 4
    ema_epochs: float = 0.0
    stage_from_average: bool = False
    val_starts: int = 2
    val_horizon: int = 300
    val_samples: int = 16
    val_sample_steps: int = 10
    val_every: int = 1
    debug_steps: int = 3
    log_every: int = 10

    def __post_init__(self) -> None:
        for name in ("batch_size", "rollout_batch", "rollout_sample_steps", "calibration_batches", "val_starts",
                     "val_horizon", "val_sample_steps", "val_every", "debug_steps", "log_every",
                     "rollout_steps_per_epoch"):
            _check(int(getattr(self, name)) >= 1, f"train.{name} must be >= 1, got {getattr(self, name)}")
        _check(self.stage1_epochs >= 0 and self.rollout_epochs >= 0,
               f"train epochs must be >= 0, got stage1 {self.stage1_epochs}, rollout {self.rollout_epochs}")
        _check(self.fm_source in FM_SOURCES, f"train.fm_source must be one of {FM_SOURCES}, got {self.fm_source!r}")
        _check(isinstance(self.history_jitter_rad, (int, float)) and not isinstance(self.history_jitter_rad, bool)
               and 0.0 <= self.history_jitter_rad < math.inf,
               f"train.history_jitter_rad must be a finite number >= 0 (rad), got {self.history_jitter_rad!r}")
        _check(self.rollout_samples >= 2, f"train.rollout_samples (K) must be >= 2, got {self.rollout_samples}")
        _check(self.val_samples >= 2, f"train.val_samples must be >= 2, got {self.val_samples}")
        _check(self.ema_epochs >= 0 and math.isfinite(self.ema_epochs),
               f"train.ema_epochs must be finite and >= 0, got {self.ema_epochs}")
        _check(not self.stage_from_average or self.ema_epochs > 0,
               "train.stage_from_average needs a weight average (train.ema_epochs > 0)")
        _check(all(int(h) >= 1 for h in self.rollout_windows),
               f"train.rollout_windows must be positive, got {self.rollout_windows}")
        _check(self.lr > 0 and self.weight_decay >= 0 and self.grad_clip > 0,
               f"need lr > 0, weight_decay >= 0, grad_clip > 0; got {self.lr}, {self.weight_decay}, {self.grad_clip}")
        _check(0 < self.min_lr_scale <= 1 and 0 < self.rollout_lr_scale <= 1,
               f"train.min_lr_scale and rollout_lr_scale must be in (0, 1], got {self.min_lr_scale}, {self.rollout_lr_scale}")
        unknown = sorted(set(self.geo_weights) - set(DISTANCES))
        _check(not unknown, f"train.geo_weights has unknown distances {unknown}; known {DISTANCES}")
        self.geo_weights = {r: float(self.geo_weights.get(r, 0.0)) for r in DISTANCES}
        _check(all(w >= 0 for w in self.geo_weights.values()), f"train.geo_weights must be >= 0, got {self.geo_weights}")
        _check(self.lambda_geo is None or self.lambda_geo >= 0, f"train.lambda_geo must be >= 0 or null, got {self.lambda_geo}")
        _check(not self.rollout_burn_in or (len(self.rollout_burn_in) == len(self.rollout_windows)
                                            and all(int(b) >= 0 for b in self.rollout_burn_in)),
               f"train.rollout_burn_in must be [] or one count >= 0 per rollout window "
               f"{self.rollout_windows}, got {self.rollout_burn_in}")
        if self.rollout_burn_in_source_correlation is not None:
            _check(-1.0 < self.rollout_burn_in_source_correlation < 1.0,
                   f"train.rollout_burn_in_source_correlation must lie in (-1, 1) or be null, got "
                   f"{self.rollout_burn_in_source_correlation}")
        _check(self.rollout_grad_block is None or int(self.rollout_grad_block) >= 1,
               f"train.rollout_grad_block must be >= 1 or null (full backpropagation), got {self.rollout_grad_block}")
        _check(int(self.distill_epochs) >= 0 and self.distill_weight >= 0 and int(self.distill_teacher_steps) >= 1,
               f"train.distill_epochs >= 0, distill_weight >= 0 and distill_teacher_steps >= 1 needed, got "
               f"{self.distill_epochs}, {self.distill_weight}, {self.distill_teacher_steps}")
        _check(int(self.stream_history_steps) >= 0,
               f"train.stream_history_steps must be >= 0, got {self.stream_history_steps}")
        _check(self.geo_grad_ratio >= 0, f"train.geo_grad_ratio must be >= 0, got {self.geo_grad_ratio}")


@dataclass
class ExperimentConfig:
    """One training run: data, physics reference, model, sampling and training settings."""

    name: str = "flow"
    data: DataConfig = field(default_factory=DataConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    train: TrainConfig = field(default_factory=TrainConfig)

    def __post_init__(self) -> None:
        if self.train.rollout_burn_in_source_correlation:
            _check(not self.sampling.truncate, "train.rollout_burn_in_source_correlation needs the untruncated "
                                               "source (sampling.truncate: an AR(1) step would leave [-1, 1])")
        _check(not (self.train.history_jitter_rad > 0 and self.model.history_encoder == "stream"),
               "train.history_jitter_rad jitters windowed histories; model.history_encoder 'stream' codes the recorded "
               "samples (use 'window' or history_jitter_rad 0)")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict, source: str = "config") -> "ExperimentConfig":
        return _build(cls, data, source)

    @classmethod
    def load(cls, path: str | Path) -> "ExperimentConfig":
        """A YAML file; ``base: other.yaml`` (relative to the file) starts from another config
        and overrides only the keys given, so a variant states just what differs."""
        return cls.from_dict(_read_yaml(Path(path)), str(path))


def _merge(base: dict, override: dict) -> dict:
    out = dict(base)
    for key, value in override.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _read_yaml(path: Path, seen: tuple[Path, ...] = ()) -> dict:
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    if path.resolve() in seen:
        raise ConfigError(f"{path}: circular 'base' chain {[str(p) for p in seen]}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    base = data.pop("base", None)
    if base is None:
        return data
    return _merge(_read_yaml(path.parent / str(base), seen + (path.resolve(),)), data)


def _typed(value: Any, hint: Any, where: str) -> Any:
    """``value`` checked against the field's type ``hint`` (int, float, bool, str, X | None,
    list[X], dict[str, X]); an int is accepted for a float and converted. YAML's "256",
    12.7 for an int, or "no" for a bool are errors, not silently coerced or truthy."""
    origin, args = get_origin(hint), get_args(hint)
    if origin in (Union, UnionType):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        if len(options) == 1:
            return _typed(value, options[0], where)
    elif origin is list:
        if not isinstance(value, list):
            raise ConfigError(f"{where} must be a list, got {value!r}")
        return [_typed(v, args[0], f"{where}[{i}]") for i, v in enumerate(value)] if args else value
    elif origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a mapping, got {value!r}")
        return {_typed(k, args[0], f"{where} key"): _typed(v, args[1], f"{where}.{k}") for k, v in value.items()} \
            if args else value
    elif hint is bool:
        if isinstance(value, bool):
            return value
    elif hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif hint is str:
        if isinstance(value, str):
            return value
    else:
        return value  # a type this loader does not check (Any)
    name = getattr(hint, "__name__", str(hint))
    raise ConfigError(f"{where} must be {name}, got {value!r} ({type(value).__name__})")


def _build(cls, data: Any, where: str):
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {data!r}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ConfigError(f"{where}: unknown keys {unknown}; known {sorted(known)}")
    hints = get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        default = known[name].default_factory() if callable(known[name].default_factory) else None
        if is_dataclass(default):
            kwargs[name] = _build(type(default), value or {}, f"{where}.{name}")
        else:
            kwargs[name] = _typed(value, hints[name], f"{where}.{name}")
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None
