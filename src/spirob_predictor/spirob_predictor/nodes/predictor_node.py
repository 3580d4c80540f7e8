"""`ros2 run spirob_predictor predictor_node`: 5-s ensembles online from joint states and commands.

Loads a checkpoint (default: the one shipped in the package, data/flow_online_friction_variation.pt,
the compact online Flow of config/train/flow_online.yaml, a 64 x 300 ensemble in about 0.65 s),
feeds `joint_states`, `tendon_command` and `tendon_command_plan` into
spirob_predictor.online.OnlinePredictor (validation, rolling history on the checkpoint's
interval with resampling, zero-order-hold commands, the plan over the horizon), and every
`period` seconds (steady clock) a worker thread samples K trajectories and publishes
`prediction/ensemble` (PointCloud2, reliable; header stamp = the newest configuration it was
conditioned on) and `prediction/markers` (MarkerArray for RViz). The subscription callbacks
never wait for sampling; every buffer is bounded. Diagnostics: latency (receipt of the newest
joint state -> ensemble published), publish rate, rejected inputs by reason, history state,
resets, resampling, command age and plan. A missing or corrupt checkpoint or a bad parameter
is a clear message and exit code 2.
"""
from __future__ import annotations

import importlib.resources
import sys
import threading
import time
from collections import deque

import numpy as np
import torch
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Point
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from spirob_msgs_py import topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.codecs import (BASE_FRAME, CodecError, decode_command_plan, decode_joint_state,
                                   decode_tendon_command, encode_ensemble, seconds_to_stamp)
from spirob_msgs_py.qos import command_qos, ensemble_qos, sensor_qos

from ..checkpoint import load_forecaster
from ..online import MarkerSpec, OnlineConfig, OnlinePredictor, PredictionError, marker_specs, rejection_reason
from . import diagnostic_array

SHIPPED_CHECKPOINT = "flow_online_friction_variation.pt"


def shipped_checkpoint() -> str:
    """Path of the pretrained checkpoint inside the installed package."""
    return str(importlib.resources.files("spirob_predictor") / "data" / SHIPPED_CHECKPOINT)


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
            m.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in spec.points]
        else:
            m.type = Marker.CYLINDER
            m.pose.position.x, m.pose.position.y = (float(v) for v in spec.center)
            m.pose.orientation.z, m.pose.orientation.w = float(np.sin(spec.yaw / 2)), float(np.cos(spec.yaw / 2))
            m.scale.x, m.scale.y, m.scale.z = max(spec.axes[0], 1e-4), max(spec.axes[1], 1e-4), 1e-3
        markers.append(m)
    return MarkerArray(markers=markers)


class PredictorNode(Node):
    """Callbacks -> OnlinePredictor; worker thread: query -> predict -> publish; diagnostics."""

    def __init__(self) -> None:
        super().__init__("predictor_node")
        p = self._param
        path = (p("checkpoint", "", "checkpoint file; '' = the pretrained one shipped in the package")
                or shipped_checkpoint())
        config = OnlineConfig(
            horizon_s=p("horizon_s", 5.0, "prediction horizon (s)"),
            n_samples=p("K", 64, "sampled trajectories per ensemble"),
            max_gap_s=p("max_gap_s", 0.0, "a longer pause between joint states resets the history (s); "
                        "0 = 2.5 x max(checkpoint interval, input interval)"),
            rate_tolerance=p("rate_tolerance", 0.05, "relative rate difference above which input is resampled"))
        steps = p("steps", 0, "ODE steps per transition; 0 = the checkpoint's sampling config")
        solver = p("solver", "", "ODE solver (euler | midpoint); '' = the checkpoint's")
        self.period_s = p("period", 1.0, "a new ensemble every this many seconds (steady clock)")
        device = p("device", "cpu", "torch device of the forecaster (the forecasters run on the CPU)")
        seed = p("seed", 0, "seed of the sampling noise (same inputs and seed -> same ensembles)")
        threads = p("threads", 1, "torch intra-op threads for sampling (1 is fastest on a shared 2-core machine)")
        self.marker_times = list(p("marker_times_s", [1.0, 2.5, 5.0],
                                   "horizon times of the mean bodies and tip regions"))
        self.marker_paths = p("marker_paths", 16, "sampled tip paths drawn in RViz")
        self.frame_id = p("frame_id", BASE_FRAME, "frame of the ensemble and markers")
        diagnostics_s = p("diagnostics_period_s", 1.0, "diagnostics period (s)")
        if self.period_s <= 0 or diagnostics_s <= 0 or threads < 1 or self.marker_paths < 0:
            raise ValueError(f"need period > 0, diagnostics_period_s > 0, threads >= 1, marker_paths >= 0; got "
                             f"{self.period_s}, {diagnostics_s}, {threads}, {self.marker_paths}")
        if device != "cpu":
            raise ValueError(f"device {device!r}: the forecasters (learned model and physics reference) run on "
                             f"the CPU only; use device: cpu")
        torch.set_num_threads(threads)
        forecaster = load_forecaster(path)
        self.core = OnlinePredictor(forecaster, config, steps or None, solver or None)
        self.checkpoint = path
        self.generator = torch.Generator().manual_seed(seed)
        self.latencies_s: deque[float] = deque(maxlen=100)
        self.compute_s: deque[float] = deque(maxlen=100)
        self.publish_times: deque[float] = deque(maxlen=20)
        self.published = 0
        self.overruns = 0
        self.prediction_errors = 0
        self.last_error = ""
        self.last_stamp: float | None = None
        self.ensemble_pub = self.create_publisher(PointCloud2, topics.PREDICTION_ENSEMBLE, ensemble_qos())
        self.marker_pub = self.create_publisher(MarkerArray, topics.PREDICTION_MARKERS, ensemble_qos())
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_state, sensor_qos())
        self.create_subscription(JointState, topics.TENDON_COMMAND, self.on_command, command_qos())
        self.create_subscription(JointTrajectory, topics.TENDON_COMMAND_PLAN, self.on_plan, command_qos())
        self.create_timer(diagnostics_s, self.on_diagnostics)
        self.stop_event = threading.Event()
        self.worker = threading.Thread(target=self.sample_loop, name="predictor_sampling", daemon=True)
        self.worker.start()
        sampling = self.core.sampling or {"model": "physics (deterministic)"}
        self.get_logger().info(f"{path}: dt {self.core.dt * 1e3:.2f} ms, L {forecaster.history_length}, "
                               f"K {config.n_samples}, H {self.core.horizon_steps} ({config.horizon_s:g} s), "
                               f"{sampling}, every {self.period_s:g} s")

    def _param(self, name: str, default, description: str):
        return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

    # ------------------------------------------------------------------ intake (executor thread)
    def on_joint_state(self, msg: JointState) -> None:
        received = time.monotonic()
        try:
            sample = decode_joint_state(msg, self.core.joint_names)
        except CodecError as err:
            self.core.reject(rejection_reason(msg.name, self.core.joint_names, err))
            return
        self.core.add_joint_state(sample.stamp_s, sample.position, received)

    def on_command(self, msg: JointState) -> None:
        try:
            stamp, tensions = decode_tendon_command(msg)
        except CodecError:
            self.core.reject("bad_command")
            return
        self.core.add_command(stamp, tensions)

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
        while not self.stop_event.wait(max(0.0, due - time.monotonic())):
            due += self.period_s
            query = self.core.query()
            if query is None or query.stamp_s == self.last_stamp:
                continue  # not ready, or nothing new since the last ensemble
            start = time.monotonic()
            try:
                prediction = self.core.predict(query, self.generator)
                ensemble = encode_ensemble(prediction.stamp_s, prediction.positions, prediction.angles,
                                           prediction.times, self.frame_id)
            except (PredictionError, CodecError, ValueError, RuntimeError) as err:
                self.prediction_errors += 1
                self.last_error = str(err)
                self.get_logger().error(f"prediction failed, nothing published: {err}")
                continue
            if self.stop_event.is_set():
                return
            self.ensemble_pub.publish(ensemble)
            done = time.monotonic()
            self.marker_pub.publish(to_marker_array(marker_specs(prediction, self.marker_times, self.marker_paths),
                                                    prediction.stamp_s, self.frame_id))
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
        status = self.core.status()
        values = {"ensembles_published": self.published, "publish_rate_hz": f"{self.publish_rate_hz():.3f}",
                  "history": status.history, "resampling": status.note, "accepted_joint_states": status.accepted,
                  "resets": sum(status.resets.values()), "last_reset": status.last_reset,
                  "commands_received": status.commands, "plan": status.plan,
                  "history_points": status.history_points, "commands_kept": status.commands_kept,
                  "command_age_s": "none" if status.command_age_s is None else f"{status.command_age_s:.3f}",
                  "prediction_errors": self.prediction_errors, "overruns": self.overruns,
                  "K": self.core.config.n_samples, "H": self.core.horizon_steps, "checkpoint": self.checkpoint,
                  **{f"sampling_{k}": v for k, v in self.core.sampling.items()}}
        for name, series in (("latency", self.latencies_s), ("compute", self.compute_s)):
            if series:
                values[f"{name}_ms_last"] = f"{series[-1] * 1e3:.1f}"
                values[f"{name}_ms_p50"] = f"{np.median(series) * 1e3:.1f}"
                values[f"{name}_ms_max"] = f"{max(series) * 1e3:.1f}"
        values.update({f"rejected_{reason}": count for reason, count in sorted(status.rejected.items())})
        values.update({f"resets_{reason}": count for reason, count in sorted(status.resets.items())})
        if self.prediction_errors and self.last_error:
            level, message = DiagnosticStatus.ERROR, f"prediction failed: {self.last_error}"
        elif status.waiting_for:
            level, message = DiagnosticStatus.WARN, f"not predicting: {status.waiting_for}"
        elif status.rejected or status.resets:
            level, message = DiagnosticStatus.WARN, f"predicting; {sum(status.rejected.values())} input(s) rejected"
        else:
            level, message = DiagnosticStatus.OK, "predicting"
        self.diag_pub.publish(diagnostic_array(self, "prediction", level, message, values))

    def stop(self) -> None:
        self.stop_event.set()
        self.worker.join(timeout=30.0)


def main(args=None) -> int:
    return spin_node("predictor_node", PredictorNode, args, cleanup=lambda node: node.stop())


if __name__ == "__main__":
    sys.exit(main())
