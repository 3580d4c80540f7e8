"""`ros2 run spirob_predictor predictor_node`: 5-s ensembles online from joint states and commands.

A lifecycle node (rclpy.lifecycle, like the J60 driver). With `autostart` (default true) it
configures and activates itself, so the one-line `ros2 run` predicts; with `autostart:=false`
it waits for `ros2 lifecycle set predictor_node configure|activate|deactivate|cleanup`:
- configure loads and checks the checkpoint (default: the one shipped in the package,
  data/flow_online_friction_variation.pt, the compact online Flow of
  config/train/flow_online.yaml; its speed: README.md, "Sampling speed"; `checkpoint` takes a
  file or a shipped checkpoint's name, e.g. flow_online_actuation_disturbance) and subscribes to
  `joint_states`, `tendon_command` and `tendon_command_plan`; a missing or corrupt checkpoint
  is FAILURE with the reason logged and in diagnostics (naming the shipped checkpoints when
  the value is neither a file nor one of their names), the node stays unconfigured;
- activate starts the worker thread: every `period` seconds (steady clock) it samples K
  trajectories and publishes `prediction/ensemble` (std_msgs/Float32MultiArray of joint angles,
  dims sample, step, joint; reliable; its stamp = the newest
  configuration it was conditioned on, carried in the step label: see
  spirob_msgs_py.codecs.encode_ensemble) and `prediction/markers` (MarkerArray for RViz); with
  `cloud_every` n > 0 also every n-th ensemble as `prediction/ensemble_cloud` (PointCloud2);
- deactivate stops sampling and keeps the history (still subscribed); cleanup frees the model.
The inputs feed spirob_predictor.runtime.online.OnlinePredictor (validation, rolling history on the
checkpoint's interval with resampling, zero-order-hold commands, the plan over the horizon).
The subscription callbacks never wait for sampling; every buffer is bounded.
Stamps are compared on one time base: each stream's lag behind this node's clock (wall time,
or /clock with use_sim_time) is measured, and an offset between the joint-state and command
publishers' clocks beyond 0.5 s is applied to align them (diagnostics `clock`). Every change
of state (predicting, not predicting and why, a history reset, an offset in use) is logged
once, throttled. Inputs rejected, counted in diagnostics as `rejected_<reason>`:
joint_states: non_finite, wrong_count, unknown_names, malformed (codec refusals),
out_of_order, repeated_stamp; tendon_command: bad_command (malformed or non-finite),
command_out_of_range (outside 0 to the description's tension_max_n, 40 N),
command_out_of_order; tendon_command_plan: bad_plan, plan_out_of_range, plan_out_of_order.

Parameters (PredictorNodeConfig; `ros2 param describe` lists them): period, K, steps, solver,
precision, source_correlation, source_scale, marker_times_s, marker_paths and frame_id change live (at the next
sampling cycle); the others are read at configure or once. A refused value is reported with its reason.
Diagnostics on /diagnostics: lifecycle state, latency (receipt of the newest joint state ->
ensemble published), publish rate, rejected inputs by reason, history state, resets,
resampling, command age and plan, the clock offset. With autostart, a bad checkpoint or parameter is a clear
message and exit code 2.
"""
from __future__ import annotations

from spirob_msgs_py.node_main import stop_early

stop_early(__name__, "predictor_node")  # clean SIGINT/SIGTERM also while the imports below load

import importlib.resources
import math
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from spirob_msgs_py import topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.node_support import (CONFIGURE, LIVE, NodeParameters, ReleasingTransitions, diagnostic_array,
                                         diagnostics_publisher, param)
from spirob_msgs_py.codecs import (BASE_FRAME, CodecError, decode_command_plan, decode_joint_state,
                                   decode_tendon_command, encode_ensemble, encode_ensemble_cloud, seconds_to_stamp)
from spirob_msgs_py.qos import command_qos, ensemble_qos, sensor_qos

from ...checkpoint import CheckpointError, load_forecaster
from ...config import SOLVERS
from ..online import MarkerSpec, OnlineConfig, OnlinePredictor, PredictionError, marker_specs, rejection_reason

SHIPPED_CHECKPOINT = "flow_online_friction_variation.pt"
PRECISIONS = ("", "fp32", "bf16")  # the precision parameter: "" = the checkpoint's sampling.bf16
CHECKPOINT_CORRELATION = -1.0  # the source_correlation parameter: the checkpoint's (outside the valid (-1, 1))
CHECKPOINT_SCALE = 0.0  # the source_scale parameter: the checkpoint's (a scale is > 0)


def shipped_checkpoints() -> dict[str, str]:
    """{name: path} of the pretrained checkpoints inside the installed package; a name is the
    file's stem (``flow_online_friction_variation``, ``flow_online_actuation_disturbance``, ...)."""
    folder = importlib.resources.files("spirob_predictor") / "data"
    return {entry.name[:-3]: str(entry) for entry in sorted(folder.iterdir(), key=lambda e: e.name)
            if entry.name.endswith(".pt") and entry.is_file()}


def shipped_checkpoint(name: str = "") -> str:
    """Path of the shipped checkpoint ``name`` (its file stem, ``.pt`` optional); '' = the
    default, SHIPPED_CHECKPOINT. An unknown name: CheckpointError naming the shipped ones."""
    stem = (name or SHIPPED_CHECKPOINT).removesuffix(".pt")
    shipped = shipped_checkpoints()
    if stem not in shipped:
        raise CheckpointError(f"no shipped checkpoint named {name!r}; shipped: {', '.join(shipped) or 'none'}")
    return shipped[stem]


def resolve_checkpoint(value: str) -> str:
    """The file the ``checkpoint`` parameter names: '' -> the shipped default, an existing
    file -> itself, else the name of a shipped checkpoint -> its file. Neither a file nor a
    shipped name: CheckpointError saying so and naming the shipped checkpoints."""
    if not value:
        return shipped_checkpoint()
    if Path(value).is_file():
        return value
    shipped = shipped_checkpoints()
    if value.removesuffix(".pt") in shipped:
        return shipped[value.removesuffix(".pt")]
    raise CheckpointError(f"checkpoint not found: {value} is neither a file nor the name of a shipped checkpoint "
                          f"(shipped: {', '.join(shipped) or 'none'})")


def slower_than_period(compute_s, period_s: float) -> str | None:
    """What diagnostics say when sampling (median of the recent ensembles, at least 3) takes
    longer than the period, so ensembles come slower than asked; else None."""
    if len(compute_s) < 3 or (took := float(np.median(compute_s))) <= period_s:
        return None
    return f"sampling takes {took:.2f} s, longer than the period {period_s:g} s: one ensemble every {took:.2f} s"


def to_marker_array(specs: list[MarkerSpec], stamp_s: float, frame_id: str) -> MarkerArray:
    """MarkerSpecs -> MarkerArray, led by a DELETEALL so markers of older ensembles vanish."""
    header = {"stamp": seconds_to_stamp(stamp_s), "frame_id": frame_id}
    markers = [Marker(action=Marker.DELETEALL)]
    for spec in specs:
        m = Marker(ns=spec.ns, id=spec.id, action=Marker.ADD)
        m.header.stamp, m.header.frame_id = header["stamp"], header["frame_id"]
        m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in spec.rgba)
        m.pose.orientation.w = 1.0
        if spec.kind == "line_strip":
            m.type = Marker.LINE_STRIP
            m.scale.x = spec.width
            m.points = [Point(x=x, y=y) for x, y in spec.points.tolist()]  # from plain floats: 2.7x faster
        else:
            m.type = Marker.CYLINDER
            m.pose.position.x, m.pose.position.y = (float(v) for v in spec.center)
            m.pose.orientation.z, m.pose.orientation.w = float(np.sin(spec.yaw / 2)), float(np.cos(spec.yaw / 2))
            m.scale.x, m.scale.y, m.scale.z = max(spec.axes[0], 1e-4), max(spec.axes[1], 1e-4), 1e-3
        markers.append(m)
    return MarkerArray(markers=markers)


#: The source parameters: each applied onto the forecaster and checked by its validate_<name>.
SOURCE_PARAMETERS = {"source_correlation": CHECKPOINT_CORRELATION, "source_scale": CHECKPOINT_SCALE}
#: The sampling parameters and their "the checkpoint's" values.
SAMPLING_PARAMETERS = {"steps": 0, "solver": "", "precision": "", **SOURCE_PARAMETERS}


def physics_refusal(checkpoint: str, cfg: "PredictorNodeConfig", names: set[str]) -> None:
    """ValueError where any of ``names`` sets a sampling parameter away from 'the checkpoint's'
    for the deterministic physics model, which has no sampler to apply it to."""
    set_ = [n for n, own in SAMPLING_PARAMETERS.items() if n in names and getattr(cfg, n) != own]
    if set_:
        raise ValueError(f"{checkpoint} is the deterministic physics model: {', '.join(set_)} "
                         f"{'does' if len(set_) == 1 else 'do'} not apply (leave steps 0, solver and precision '', "
                         "source_correlation -1, source_scale 0)")


@dataclass
class PredictorNodeConfig:
    """The predictor node's parameters (config/predictor_node.yaml); each field is one ROS
    parameter (spirob_msgs_py.node_support): LIVE ones apply at the next sampling cycle,
    CONFIGURE ones are read at configure (set them while unconfigured), STARTUP ones once."""

    checkpoint: str = param("", "checkpoint file, or the name of one shipped in the package (e.g. "
                            "flow_online_actuation_disturbance; flow_online_<scenario>_looped for looped commands); "
                            "'' = the shipped flow_online_friction_variation", when=CONFIGURE)
    horizon_s: float = param(5.0, "prediction horizon (s)", range=(0.0, 60.0), when=CONFIGURE)
    K: int = param(64, "sampled trajectories per ensemble", range=(2, 4096), when=LIVE)
    max_gap_s: float = param(0.0, "a longer pause between joint states resets the history (s); "
                             "0 = 2.5 x max(checkpoint interval, input interval), at least 0.2 s (shorter pauses, "
                             "e.g. samples lost under load, are interpolated over)", range=(0.0, None), when=CONFIGURE)
    rate_tolerance: float = param(0.05, "relative rate difference above which input is resampled",
                                  range=(0.0, 0.5), when=CONFIGURE)
    steps: int = param(0, "ODE steps per transition; 0 = the checkpoint's sampling config", range=(0, 1000), when=LIVE)
    solver: str = param("", "ODE solver; '' = the checkpoint's", choices=("", *SOLVERS), when=LIVE)
    precision: str = param("", "matmuls between the compiled rollout's hidden layers: 'bf16' (about 1.4x faster where "
                           "the CPU has AVX512-BF16, float32 elsewhere), 'fp32'; '' = the checkpoint's sampling.bf16 "
                           "(diagnostics sampling_precision: what runs)", choices=PRECISIONS, when=LIVE)
    source_correlation: float = param(CHECKPOINT_CORRELATION, "learned rollouts (Flow, CVAE, diffusion): the "
                                      "correlation of each transition's source draw with the previous one's (an "
                                      "AR(1) process in time; 0 = independent draws, the paper's sampler); -1 = "
                                      "the checkpoint's sampling.source_correlation "
                                      "(diagnostics sampling_source_correlation: what runs)", range=(-1.0, 1.0),
                                      when=LIVE)
    source_scale: float = param(CHECKPOINT_SCALE, "learned rollouts: every source draw multiplied by this (the "
                                "source's standard deviation; 1 = the trained source, the paper); 0 = the "
                                "checkpoint's sampling.source_scale (diagnostics sampling_source_scale: what runs)",
                                range=(0.0, 10.0), when=LIVE)
    period: float = param(0.25, "a new ensemble every this many seconds (steady clock); where sampling takes "
                          "longer, one as soon as the last is out (diagnostics say so)", range=(0.01, 3600.0), when=LIVE)
    seed: int = param(0, "seed of the sampling noise (same inputs and seed -> same ensembles); reset at configure",
                      when=CONFIGURE)
    threads: int = param(1, "sampling threads (torch intra-op; the compiled rollout splits the K samples over them)",
                         range=(1, 256), when=CONFIGURE)
    marker_times_s: list = param([1.0, 2.5, 5.0], "horizon times of the mean bodies and tip regions (s)", when=LIVE)
    marker_paths: int = param(16, "sampled tip paths drawn in RViz", range=(0, 1024), when=LIVE)
    frame_id: str = param(BASE_FRAME, "frame of the ensemble and markers", when=LIVE)
    cloud_every: int = param(0, "also publish prediction/ensemble_cloud (PointCloud2 for RViz, 14 MB at 64 x 300) "
                             "with every n-th ensemble; 0 = never", range=(0, 1000), when=CONFIGURE)
    diagnostics_period_s: float = param(1.0, "diagnostics period (s)", range=(0.01, 3600.0))
    autostart: bool = param(True, "configure and activate at start (false: wait for `ros2 lifecycle set`)")

    def __post_init__(self) -> None:
        self.online_config()  # OnlineConfig's checks (K >= 2, horizon, gaps ...)
        if self.source_correlation != CHECKPOINT_CORRELATION and not -1.0 < self.source_correlation < 1.0:
            raise ValueError(f"source_correlation must lie in (-1, 1), or be -1 for the checkpoint's; "
                             f"got {self.source_correlation!r}")
        if not (self.source_scale == CHECKPOINT_SCALE or 0.0 < self.source_scale < math.inf):
            raise ValueError(f"source_scale must be > 0, or 0 for the checkpoint's; got {self.source_scale!r}")
        if not all(math.isfinite(t) and t > 0 for t in self.marker_times_s):
            raise ValueError(f"marker_times_s must be finite and > 0, got {self.marker_times_s}")

    def online_config(self) -> OnlineConfig:
        return OnlineConfig(horizon_s=self.horizon_s, n_samples=self.K, max_gap_s=self.max_gap_s,
                            rate_tolerance=self.rate_tolerance)


class PredictorNode(ReleasingTransitions, LifecycleNode):
    """Lifecycle: configure loads and checks the checkpoint and subscribes (the history fills
    from then on); activate starts the sampling thread and the ensemble publishers; deactivate
    stops sampling and keeps the history; cleanup frees the model. Diagnostics in every state.
    Callbacks -> OnlinePredictor; worker thread: query -> predict -> publish."""

    def __init__(self, **kwargs) -> None:
        super().__init__("predictor_node", **kwargs)
        self.core: OnlinePredictor | None = None
        self.forecaster = None
        self.checkpoint = ""
        self.configure_error = ""
        self.subscriptions_: list = []
        self.ensemble_pub = self.marker_pub = self.cloud_pub = None
        self.worker: threading.Thread | None = None
        self.stop_event = threading.Event()
        self.wake = threading.Event()
        self.lock = threading.Lock()
        self.pending: PredictorNodeConfig | None = None
        self.params = NodeParameters(self, PredictorNodeConfig, apply=self.on_parameters,
                                     configured=lambda: self.core is not None)
        self.config = self.params.config  # what the sampling thread uses (changes at a cycle's start)
        self.reset_statistics()
        self.diag_pub = diagnostics_publisher(self)
        self.create_timer(self.config.diagnostics_period_s, self.on_diagnostics)

    def reset_statistics(self) -> None:
        self.latencies_s: deque[float] = deque(maxlen=100)
        self.compute_s: deque[float] = deque(maxlen=100)
        self.publish_times: deque[float] = deque(maxlen=20)
        self.published = 0
        self.overruns = 0
        self.prediction_errors = 0
        self.last_error = ""
        self.last_stamp: float | None = None

    @property
    def state_label(self) -> str:
        return self._state_machine.current_state[1]

    # ------------------------------------------------------------------ parameters
    def on_parameters(self, new: PredictorNodeConfig, changed: set[str]) -> None:
        """A LIVE change (validated by NodeParameters): checked against the checkpoint, then
        handed to the sampling thread, which takes it at its next cycle."""
        if self.core is not None and not self.core.sampling:
            physics_refusal(self.checkpoint, new, changed)
        elif self.core is not None:
            for name, own in SOURCE_PARAMETERS.items():
                if name in changed and getattr(new, name) != own:
                    getattr(self.forecaster, f"validate_{name}")(getattr(new, name))
        with self.lock:
            self.pending = new
        self.wake.set()
        if self.worker is None:
            self.take_pending()

    def take_pending(self) -> None:
        with self.lock:
            new, self.pending = self.pending, None
        if new is None:
            return
        self.config = new
        if self.core is not None:
            self.core.config = replace(self.core.config, n_samples=new.K)
            if self.core.sampling:
                self.core.sampling = {"steps": new.steps or self.forecaster.steps,
                                      "solver": new.solver or self.forecaster.solver}
                self.apply_sampling(new)

    def apply_sampling(self, cfg: PredictorNodeConfig) -> None:
        """The precision, source_correlation and source_scale parameters onto the forecaster ('', -1
        and 0: the checkpoint's sampling.bf16, sampling.source_correlation and sampling.source_scale)."""
        self.forecaster.bf16 = cfg.precision == "bf16" if cfg.precision else self.checkpoint_sampling["bf16"]
        for name, own in SOURCE_PARAMETERS.items():
            value = getattr(cfg, name)
            setattr(self.forecaster, name, self.checkpoint_sampling[name] if value == own else value)

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load and check the checkpoint, build the online core, subscribe.
        SUCCESS -> inactive; FAILURE (missing or corrupt checkpoint, settings it refuses) ->
        unconfigured, with the reason logged and in diagnostics."""
        cfg = self.config = self.params.config
        try:
            path = resolve_checkpoint(cfg.checkpoint)
            torch.set_num_threads(cfg.threads)
            forecaster = load_forecaster(path)
            core = OnlinePredictor(forecaster, cfg.online_config(), cfg.steps or None, cfg.solver or None)
            self.forecaster = forecaster
            if core.sampling:
                self.checkpoint_sampling = {"bf16": forecaster.bf16,
                                            **{name: getattr(forecaster, name) for name in SOURCE_PARAMETERS}}
                self.apply_sampling(cfg)  # refuses a correlation the model has no source for (CVAE, diffusion)
            else:
                physics_refusal(path, cfg, set(SAMPLING_PARAMETERS))
        except (CheckpointError, OSError, ValueError, RuntimeError) as err:
            self.forecaster = None
            self.configure_error = str(err)
            self.get_logger().error(f"configure failed: {err}")
            return TransitionCallbackReturn.FAILURE
        self.core, self.checkpoint, self.configure_error = core, path, ""
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.reset_statistics()
        self.ensemble_pub = self.create_lifecycle_publisher(Float32MultiArray, topics.PREDICTION_ENSEMBLE,
                                                            ensemble_qos())
        self.cloud_pub = (self.create_lifecycle_publisher(PointCloud2, topics.PREDICTION_ENSEMBLE_CLOUD, ensemble_qos())
                          if cfg.cloud_every else None)
        self.marker_pub = self.create_lifecycle_publisher(MarkerArray, topics.PREDICTION_MARKERS, ensemble_qos())
        self.subscriptions_ = [
            self.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_state, sensor_qos()),
            self.create_subscription(JointState, topics.TENDON_COMMAND, self.on_command, command_qos()),
            self.create_subscription(JointTrajectory, topics.TENDON_COMMAND_PLAN, self.on_plan, command_qos())]
        sampling = ({**core.sampling, "precision": forecaster.precision,
                     **{name: getattr(forecaster, name) for name in SOURCE_PARAMETERS}} if core.sampling
                    else {"model": "physics (deterministic)"})
        self.get_logger().info(f"{path}: dt {core.dt * 1e3:.2f} ms, L {forecaster.history_length}, "
                               f"K {cfg.K}, H {core.horizon_steps} ({cfg.horizon_s:g} s), "
                               f"{sampling}, every {cfg.period:g} s")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start the sampling thread (ensembles every `period`) -> active."""
        result = super().on_activate(state)  # enables the lifecycle publishers
        self.take_pending()
        self.stop_event.clear()
        self.wake.clear()
        self.worker = threading.Thread(target=self.sample_loop, name="predictor_sampling", daemon=True)
        self.worker.start()
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop sampling; the history and commands are kept (still subscribed) -> inactive."""
        self.stop()
        return super().on_deactivate(state)

    def release(self) -> None:
        """cleanup, shutdown, error (ReleasingTransitions): stop sampling, unsubscribe, drop the
        publishers, free the model and history."""
        self.stop()
        for sub in self.subscriptions_:
            self.destroy_subscription(sub)
        for pub in (self.ensemble_pub, self.marker_pub, self.cloud_pub):
            if pub is not None:
                self.destroy_lifecycle_publisher(pub)
        self.subscriptions_, self.ensemble_pub, self.marker_pub, self.cloud_pub = [], None, None, None
        self.core = self.forecaster = None

    def stop(self) -> None:
        """Stop the sampling thread and wait for it (before the context goes away)."""
        if self.worker is not None:
            self.stop_event.set()
            self.wake.set()
            self.worker.join(timeout=30.0)
            self.worker = None

    def destroy_node(self) -> None:
        self.release()
        super().destroy_node()

    # ------------------------------------------------------------------ intake (executor thread)
    def on_joint_state(self, msg: JointState) -> None:
        received = time.monotonic()
        try:
            sample = decode_joint_state(msg, self.core.joint_names)
        except CodecError as err:
            self.core.reject(rejection_reason(msg.name, self.core.joint_names, err))
            return
        self.core.add_joint_state(sample.stamp_s, sample.position, received, self.clock_s())

    def on_command(self, msg: JointState) -> None:
        try:
            stamp, tensions = decode_tendon_command(msg)
        except CodecError:
            self.core.reject("bad_command")
            return
        self.core.add_command(stamp, tensions, self.clock_s())  # out of range: rejected there, by reason

    def clock_s(self) -> float:
        """The node's clock (wall time, or /clock with use_sim_time): the time base of the stamps."""
        return self.get_clock().now().nanoseconds * 1e-9

    def on_plan(self, msg: JointTrajectory) -> None:
        try:
            plan = decode_command_plan(msg)
        except CodecError:
            self.core.reject("bad_plan")
            return
        self.core.add_plan(plan.stamp_s, plan.times, plan.tensions)

    # ------------------------------------------------------------------ sampling (worker thread)
    def sample_loop(self) -> None:
        due = time.monotonic()
        while True:
            self.wake.wait(max(0.0, due - time.monotonic()))
            if self.stop_event.is_set():
                return
            if self.wake.is_set():  # a live parameter change: take it now, reschedule by the new period
                self.wake.clear()
                self.take_pending()
                due = min(due, time.monotonic() + self.config.period)
                if time.monotonic() < due:
                    continue
            cfg, core = self.config, self.core
            due += cfg.period
            query = core.query()
            if query is None or query.stamp_s == self.last_stamp:
                # Not ready, or nothing new: look again after one input interval, not a whole
                # period, so predicting resumes as soon as the inputs allow.
                due = min(due, time.monotonic() + core.dt)
                continue
            start = time.monotonic()
            try:
                prediction = core.predict(query, self.generator)
                ensemble = encode_ensemble(prediction.stamp_s, prediction.angles, prediction.times)
                cloud = (encode_ensemble_cloud(prediction.stamp_s, prediction.positions, prediction.angles,
                                               prediction.times, cfg.frame_id)
                         if self.cloud_pub is not None and self.published % cfg.cloud_every == 0 else None)
                markers = to_marker_array(marker_specs(prediction, cfg.marker_times_s, cfg.marker_paths),
                                          prediction.stamp_s, cfg.frame_id)
            except (PredictionError, CodecError, ValueError, RuntimeError) as err:
                self.prediction_errors += 1
                self.last_error = str(err)
                self.get_logger().error(f"prediction failed, nothing published: {err}")
                continue
            if self.stop_event.is_set():
                return  # stopping: publish nothing more (the context may be going away)
            self.ensemble_pub.publish(ensemble)
            done = time.monotonic()
            self.marker_pub.publish(markers)
            if cloud is not None:
                self.cloud_pub.publish(cloud)
            self.last_stamp = query.stamp_s
            self.published += 1
            self.latencies_s.append(done - query.received_s)
            self.compute_s.append(done - start)
            self.publish_times.append(done)
            if done > due:
                self.overruns += 1
                due = done

    def publish_rate_hz(self) -> float:
        times = self.publish_times
        return (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and times[-1] > times[0] else 0.0

    def on_diagnostics(self) -> None:
        core, state = self.core, self.state_label
        if core is None:
            level = DiagnosticStatus.ERROR if self.configure_error else DiagnosticStatus.WARN
            message = (f"{state}: configure failed: {self.configure_error}" if self.configure_error
                       else f"{state}: no model loaded (configure to start)")
            self.diag_pub.publish(diagnostic_array(self, "prediction", level, message,
                                                   {"lifecycle_state": state, "ensembles_published": self.published}))
            return
        status = core.status(time.monotonic())
        for line in core.events(time.monotonic()):  # each state change once, throttled
            self.get_logger().info(line) if line.startswith("state: predicting") else self.get_logger().warning(line)
        values = {"clock": status.clock, "clock_offset_s": f"{status.offset_s:.3f}",
                  "history_length_s": f"{core.history.length * core.dt:.3f}", "tension_max_n": f"{core.tension_max_n:g}",
                  "lifecycle_state": state, "ensembles_published": self.published, "publish_rate_hz": f"{self.publish_rate_hz():.3f}",
                  "history": status.history, "resampling": status.note, "accepted_joint_states": status.accepted,
                  "resets": sum(status.resets.values()), "last_reset": status.last_reset,
                  "gaps_bridged": status.bridged,
                  "commands_received": status.commands, "plan": status.plan,
                  "history_points": status.history_points, "commands_kept": status.commands_kept,
                  "command_age_s": "none" if status.command_age_s is None else f"{status.command_age_s:.3f}",
                  "prediction_errors": self.prediction_errors, "overruns": self.overruns,
                  "K": core.config.n_samples, "H": core.horizon_steps, "checkpoint": self.checkpoint,
                  "period_s": f"{self.config.period:g}", **{f"sampling_{k}": v for k, v in core.sampling.items()}}
        if core.sampling:
            values["sampling_precision"] = self.forecaster.precision
            values["sampling_source_correlation"] = f"{self.forecaster.source_correlation:g}"
            values["sampling_source_scale"] = f"{self.forecaster.source_scale:g}"
        for name, series in (("latency", self.latencies_s), ("compute", self.compute_s)):
            if series:
                values[f"{name}_ms_last"] = f"{series[-1] * 1e3:.1f}"
                values[f"{name}_ms_p50"] = f"{np.median(series) * 1e3:.1f}"
                values[f"{name}_ms_max"] = f"{max(series) * 1e3:.1f}"
        values.update({f"rejected_{reason}": count for reason, count in sorted(status.rejected.items())})
        values.update({f"resets_{reason}": count for reason, count in sorted(status.resets.items())})
        if self.prediction_errors and self.last_error:
            level, message = DiagnosticStatus.ERROR, f"prediction failed: {self.last_error}"
        elif state != "active":
            level, message = DiagnosticStatus.WARN, f"{state}: not sampling (activate to predict); history {status.history}"
        elif status.waiting_for:
            level, message = DiagnosticStatus.WARN, f"not predicting: {status.waiting_for}"
        elif status.offset_s:
            level, message = DiagnosticStatus.WARN, f"predicting; clock offset between publishers: {status.clock}"
        elif status.rejected or status.resets:
            level, message = DiagnosticStatus.WARN, f"predicting; {sum(status.rejected.values())} input(s) rejected"
        elif (slow := slower_than_period(self.compute_s, self.config.period)) is not None:
            level, message = DiagnosticStatus.WARN, f"predicting; {slow}"
        else:
            level, message = DiagnosticStatus.OK, "predicting"
        self.diag_pub.publish(diagnostic_array(self, "prediction", level, message, values))



def autostart(node: PredictorNode) -> bool:
    """With `autostart` (the default), configure and activate, as `ros2 run` users expect;
    False (exit code 2) when configure fails (its reason is already logged)."""
    if not node.config.autostart:
        node.get_logger().info("autostart false: unconfigured; `ros2 lifecycle set <node> configure` to start")
        return True
    if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
        print(f"predictor_node: {node.configure_error}", file=sys.stderr)
        return False
    return node.trigger_activate() == TransitionCallbackReturn.SUCCESS


def main(args=None) -> int:
    return spin_node("predictor_node", PredictorNode, args, start=autostart)


if __name__ == "__main__":
    sys.exit(main())
