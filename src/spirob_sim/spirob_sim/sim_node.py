"""`ros2 run spirob_sim sim_node`: the MuJoCo SpiRob as a ROS 2 node.

It starts in the namespace it is given (`/` from a plain `ros2 run`, the launch files'
`namespace`, or `--ros-args -r __ns:=/x`); every topic name is relative. Steps
spirob_sim.Simulator one sampling interval (1/60 s) at a time, paced by the wall clock
(`real_time_factor`, 0 = as fast as possible; with `publish_clock` the simulated time goes out
on /clock for nodes running with use_sim_time). After every step it publishes, all with the
same stamp = `start_time_s` + simulated time of the measurement (+ the start-up wait and any
time skipped after falling more than `max_catch_up_s` behind, unless /clock or start_time_s
sets the time base: so the stamps never drift behind the wall clock; StepPacer.stamp):
- `joint_states` (joint_1..joint_23: position, velocity),
- `sim/tendon_state` (tendon_1, tendon_2: position = tendon length m, velocity m/s, effort =
  the nominal tension applied over the last step; never the hidden disturbed tension),
- `sim/markers` (ground-truth PointCloud2, id = index in the robot's marker list, all valid),
- every n-th step, with `publish_camera`, `camera/image_raw` (rgb8 640x480, top-down).
The ground truth has its own `sim/` names so that it never shares a topic with the J60
driver's `tendon_state` or camera_node's `markers`; with camera_node in the same namespace
(it publishes `joint_states` too) remap this node's joint states away
(`-r joint_states:=sim/joint_states`, as the launch files do when the camera runs).
It applies the latest valid `tendon_command` from the next step on (its stamp is only checked
for order: older than the previous one is rejected); a missing or stale one is held, then
decays to the pretension (spirob_sim.sim_runtime.CommandHold). Parameters: SimNodeConfig
(`ros2 param describe sim_node <name>`); real_time_factor, command_timeout_s, decay_time_s,
camera_rate_hz, frame_id and diagnostics_period_s change live, the others are read once.
Diagnostics on /diagnostics: rejected commands, command age, pacing and step time; OK while
idle (no command yet, or at the pretension after the last one), WARN while a command stream
broke off (decaying), for rejected commands and when the real-time factor falls behind.
"""
from __future__ import annotations

from spirob_msgs_py.node_main import stop_early

stop_early(__name__, "sim_node")  # clean SIGINT/SIGTERM also while the imports below load

import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Image, JointState, PointCloud2
from std_msgs.msg import Header

from spirob_description import TENDON_NAMES
from spirob_msgs_py import topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.node_support import LIVE, NodeParameters, diagnostic_array, diagnostics_publisher
from spirob_msgs_py.codecs import (RCLPY, decode_tendon_command, encode_joint_state, encode_markers,
                                   seconds_to_nanoseconds)
from spirob_msgs_py.qos import command_qos, sensor_qos

from .scenarios import load_scenario
from .sim_runtime import DECAYING, CommandHold, CommandHoldConfig, SimNodeConfig, StepPacer
from .simulator import SimState, Simulator

#: Ranges of SimNodeConfig's parameters and the ones this node applies live (the rest: read once).
PARAMETER_METADATA = {
    "seed": {"range": (0, 2**32 - 1)},
    "real_time_factor": {"range": (0.0, 1000.0), "when": LIVE},
    "camera_rate_hz": {"range": (0.0, 60.0), "when": LIVE},
    "command_timeout_s": {"range": (0.0, 3600.0), "when": LIVE},
    "decay_time_s": {"range": (0.0, 3600.0), "when": LIVE},
    "frame_id": {"when": LIVE},
    "diagnostics_period_s": {"range": (0.01, 3600.0), "when": LIVE},
    "initial_q": {"item": float},
    "initial_tensions": {"item": float},
}


class SimNode(Node):
    """Steady-clock tick -> due steps -> Simulator.step(held command) -> publish; diagnostics."""

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_node", **kwargs)
        self.params = NodeParameters(self, SimNodeConfig, apply=self.on_parameters, overrides=PARAMETER_METADATA)
        self.config = cfg = self.params.config
        self.sim = Simulator(load_scenario(cfg.scenario), cfg.seed)
        state = self.restart()
        self.pacer = cfg.pacer(self.sim.dt, time.monotonic())  # the wait for the first tick goes into the stamps
        self.camera_every = cfg.camera_every(self.sim.scenario.sample_rate_hz)
        self.start_time_s = cfg.start_time_s if cfg.start_time_s >= 0 else time.time()
        self.marker_ids = np.arange(len(self.sim.robot.marker_links))
        self.counts = {"steps": 0, "frames": 0, "commands": 0, "rejected": 0, "diverged": 0}
        self.last_rejection = ""
        self.rejected_since_report = False
        self.step_ms: list[float] = []
        self.render_ms: list[float] = []
        self.last_command_stamp = -np.inf
        self.joint_pub = self.create_publisher(JointState, topics.JOINT_STATES, sensor_qos())
        self.tendon_pub = self.create_publisher(JointState, topics.SIM_TENDON_STATE, sensor_qos())
        self.marker_pub = self.create_publisher(PointCloud2, topics.SIM_MARKERS, sensor_qos())
        self.image_pub = self.create_publisher(Image, topics.CAMERA_IMAGE, sensor_qos(10)) if cfg.publish_camera else None
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10) if cfg.publish_clock else None
        self.diag_pub = diagnostics_publisher(self)
        self.create_subscription(JointState, topics.TENDON_COMMAND, self.on_command, command_qos())
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)  # pacing never follows /clock, which we publish
        self.tick_timer = self.create_timer(self.pacer.tick_period_s, self.on_tick, clock=self.steady)
        self.diagnostics_timer = self.create_timer(cfg.diagnostics_period_s, self.on_diagnostics,
                                                   clock=self.steady)  # periodic
        self.publish_state(state)
        self.get_logger().info(f"scenario {self.sim.scenario.name} seed {cfg.seed}: {1 / self.sim.dt:g} Hz, "
                               f"real_time_factor {cfg.real_time_factor:g}, clock={cfg.publish_clock}, "
                               f"camera={cfg.publish_camera}, t = 0 at stamp {self.start_time_s:.3f}")

    def restart(self) -> SimState:
        """Settle into the initial configuration (t = 0); the initial tensions hold until a command."""
        cfg = self.config
        state = self.sim.reset(cfg.initial_q or None, cfg.initial_tensions or None,
                               cfg.settle_time_s(self.sim.scenario.settle_s))
        self.hold = CommandHold(CommandHoldConfig(self.sim.mechanics.pretension_n, cfg.command_timeout_s,
                                                  cfg.decay_time_s), state.command_tension_n)
        self.last_report = (time.monotonic(), 0.0)
        self.achieved_rtf = float("nan")
        return state

    def on_parameters(self, new: SimNodeConfig, changed: set[str]) -> None:
        """Apply a LIVE change (validated by NodeParameters); ValueError refuses it."""
        if "camera_rate_hz" in changed:
            camera_every = new.camera_every(self.sim.scenario.sample_rate_hz)  # ValueError above 60 Hz
        hold = CommandHoldConfig(self.sim.mechanics.pretension_n, new.command_timeout_s, new.decay_time_s)
        if "real_time_factor" in changed:
            self.pacer = self.pacer.retimed(new.real_time_factor)
            self.destroy_timer(self.tick_timer)
            self.tick_timer = self.create_timer(self.pacer.tick_period_s, self.on_tick, clock=self.steady)
            self.last_report = (time.monotonic(), self.sim.time)
            self.achieved_rtf = float("nan")
        if "camera_rate_hz" in changed:
            self.camera_every = camera_every
        if "diagnostics_period_s" in changed:
            self.destroy_timer(self.diagnostics_timer)
            self.diagnostics_timer = self.create_timer(new.diagnostics_period_s, self.on_diagnostics,
                                                       clock=self.steady)
        self.hold.config = hold
        self.config = new

    # ------------------------------------------------------------------ input
    def on_command(self, msg: JointState) -> None:
        try:
            stamp, tensions = decode_tendon_command(msg)
            tensions = self.sim.check_tensions(tensions)
            if stamp < self.last_command_stamp:
                raise ValueError(f"out-of-order stamp {stamp:.6f} s < previous {self.last_command_stamp:.6f} s")
        except ValueError as err:  # CodecError included
            self.counts["rejected"] += 1
            self.last_rejection = f"tendon_command rejected: {err}"
            self.rejected_since_report = True
            self.get_logger().warn(self.last_rejection, throttle_duration_sec=2.0)
            self.on_diagnostics(periodic=False)
            return
        self.last_command_stamp = stamp
        self.hold.receive(self.sim.time, tensions)
        self.counts["commands"] += 1

    # ------------------------------------------------------------------ stepping
    def on_tick(self) -> None:
        self.pacer.run_tick(time.monotonic, self.step_once)

    def step_once(self) -> None:
        t_s = self.sim.time
        started = time.perf_counter()
        try:
            state = self.sim.step(self.hold.at(t_s).tensions_n)
        except FloatingPointError as err:
            self.counts["diverged"] += 1
            self.last_rejection = f"{err}; restarted from the initial configuration"
            self.get_logger().error(self.last_rejection)
            state = self.restart()
            self.start_time_s += t_s + self.sim.dt  # stamps keep increasing across the restart
        self.step_ms.append((time.perf_counter() - started) * 1e3)
        self.counts["steps"] += 1
        self.publish_state(state)

    def publish_state(self, state: SimState) -> None:
        stamp = self.pacer.stamp(self.start_time_s, state.t_s)  # + skipped time: never behind the wall clock
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=_time_msg(stamp)))
        robot = self.sim.robot
        self.joint_pub.publish(encode_joint_state(stamp, robot.joint_names, state.q, state.qdot))
        self.tendon_pub.publish(encode_joint_state(stamp, TENDON_NAMES, state.tendon_length_m,
                                                   state.tendon_velocity_mps, state.command_tension_n))
        self.marker_pub.publish(encode_markers(stamp, state.marker_xy_m, self.marker_ids,
                                               np.ones(len(self.marker_ids), bool), self.config.frame_id))
        if self.image_pub is not None and self.counts["steps"] % self.camera_every == 0:
            started = time.perf_counter()
            rgb = self.sim.render()
            self.render_ms.append((time.perf_counter() - started) * 1e3)
            height, width = rgb.shape[:2]
            self.image_pub.publish(Image(header=Header(stamp=_time_msg(stamp), frame_id=self.config.frame_id),
                                         height=height, width=width, encoding="rgb8", is_bigendian=0,
                                         step=3 * width, data=RCLPY.uint8s(rgb.tobytes())))
            self.counts["frames"] += 1

    # ------------------------------------------------------------------ diagnostics
    def on_diagnostics(self, periodic: bool = True) -> None:
        """Report now; the real-time factor is measured over the periods between periodic reports."""
        wall, sim_t = time.monotonic(), self.sim.time
        if periodic:
            elapsed = wall - self.last_report[0]
            self.achieved_rtf = (sim_t - self.last_report[1]) / elapsed if elapsed > 0 else float("nan")
            self.last_report = (wall, sim_t)
        achieved = self.achieved_rtf
        hold = self.hold.at(sim_t)
        requested = self.config.real_time_factor
        problems = []
        if self.rejected_since_report:
            problems.append(self.last_rejection)
        if hold.state == DECAYING and self.hold.received:  # a command stream broke off
            problems.append(f"no command for {hold.age_s:.2f} s (timeout {self.config.command_timeout_s:g} s): "
                            "decaying to the pretension")
        if requested > 0 and achieved < 0.8 * requested:  # False while NaN (not measured yet)
            problems.append(f"real-time factor {achieved:.2f} below the requested {requested:g}")
        if periodic and (behind := self.pacer.report()):
            problems.append(behind)
        level = DiagnosticStatus.WARN if problems else DiagnosticStatus.OK
        if problems:
            message = "; ".join(problems)
        elif hold.state == "commanded":
            message = "tendon_command fresh"
        elif not self.hold.received:
            message = "idle: no tendon_command yet, " + ("holding the initial tensions" if not hold.stale
                                                           else "at the pretension")
        else:
            message = f"idle at the pretension: last tendon_command {hold.age_s:.2f} s ago"
        self.rejected_since_report = False
        stamp = self.pacer.stamp(self.start_time_s, sim_t)
        values = {"sim_time_s": f"{sim_t:.6f}", "stamp_s": f"{stamp:.6f}",
                  "skipped_s": f"{self.pacer.skipped_s:.3f}", "stamp_lag_behind_wall_s": f"{time.time() - stamp:.3f}",
                  "real_time_factor": f"{achieved:.3f}", "real_time_factor_requested": f"{requested:g}",
                  "step_ms_mean": _mean(self.step_ms), "step_ms_max": _mean(self.step_ms, np.max),
                  "render_ms_mean": _mean(self.render_ms), "command_state": hold.state,
                  "command_age_s": f"{hold.age_s:.3f}", "tension_1_n": f"{hold.tensions_n[0]:.4f}",
                  "tension_2_n": f"{hold.tensions_n[1]:.4f}", "steps_dropped": str(self.pacer.dropped),
                  "last_rejection": self.last_rejection, **{k: str(v) for k, v in self.counts.items()}}
        if periodic:
            self.step_ms.clear()
            self.render_ms.clear()
        self.diag_pub.publish(diagnostic_array(self, "simulation", level, message, values,
                                               stamp=_time_msg(stamp)))

    def destroy_node(self) -> None:
        self.sim.close()
        super().destroy_node()


def _time_msg(seconds: float) -> Time:
    sec, nanosec = divmod(seconds_to_nanoseconds(seconds), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _mean(values: list[float], reduce=np.mean) -> str:
    return f"{float(reduce(values)):.3f}" if values else "nan"


def main(args=None) -> int:
    return spin_node("sim_node", SimNode, args)


if __name__ == "__main__":
    sys.exit(main())
