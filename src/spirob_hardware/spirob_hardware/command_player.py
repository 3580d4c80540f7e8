"""`ros2 run spirob_hardware command_player`: plays a tension profile on `tendon_command`.

Publishes at `rate_hz` the command for now (stamp = now, the time it applies from) and the
plan for the coming `horizon_s` on `tendon_command_plan`, from a named profile of
spirob_description or a CSV file (see command_source.py). With `use_sim_time` it follows
/clock. Diagnostics say what is played, its start time and the profile time.
"""
from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from spirob_msgs_py import topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.codecs import encode_command_plan, encode_tendon_command
from spirob_msgs_py.qos import command_qos, latched_qos

from .command_source import CommandSchedule, CommandScheduleConfig

NS_PER_S = 1e9


class CommandPlayer(Node):
    """Timer -> schedule(now - start) -> command + plan; diagnostics every second."""

    def __init__(self) -> None:
        super().__init__("command_player")
        p = self._param
        profile = p("profile", "curl", "name of a spirob_description command profile (used when csv is '')")
        csv_path = p("csv", "", "CSV file with header t,tension_1,tension_2 (replaces the profile when set)")
        config = CommandScheduleConfig(
            rate_hz=p("rate_hz", 60.0, "command publish rate (Hz); also the plan's point spacing"),
            horizon_s=p("horizon_s", 5.0, "how far ahead tendon_command_plan reaches (s)"),
            loop=p("loop", False, "restart the profile at its end (else hold its last value)"),
            start_delay_s=p("start_delay_s", 0.0, "hold the first value this long before profile time 0 (s)"),
        )
        plan_rate_hz = p("plan_rate_hz", 10.0, "plan publish rate (Hz), rounded to every n-th command")
        if not 0 < plan_rate_hz <= config.rate_hz:
            raise ValueError(f"plan_rate_hz must be in (0, rate_hz={config.rate_hz}], got {plan_rate_hz}")
        self.schedule = CommandSchedule.from_params("" if csv_path else profile, csv_path, config)
        self.plan_every = max(1, round(config.rate_hz / plan_rate_hz))
        self.start_ns: int | None = None
        self.ticks = 0
        self.command_pub = self.create_publisher(JointState, topics.TENDON_COMMAND, command_qos())
        # Latched: a predictor that starts late still gets the current plan.
        self.plan_pub = self.create_publisher(JointTrajectory, topics.TENDON_COMMAND_PLAN, latched_qos())
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_timer(1.0 / config.rate_hz, self.on_tick)
        self.create_timer(1.0, self.on_diagnostics)
        self.get_logger().info(f"playing {self.schedule.name} ({self.schedule.duration_s:.2f} s) at "
                               f"{config.rate_hz:g} Hz, plan {config.horizon_s:g} s, loop={config.loop}")

    def _param(self, name: str, default, description: str):
        return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

    def on_tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns == 0:  # use_sim_time and no /clock yet
            return
        if self.start_ns is None:
            self.start_ns = now_ns
        elapsed = (now_ns - self.start_ns) / NS_PER_S
        stamp = now_ns / NS_PER_S
        if self.ticks % self.plan_every == 0:
            times, tensions = self.schedule.plan(elapsed)
            self.command_pub.publish(encode_tendon_command(stamp, tensions[0]))
            self.plan_pub.publish(encode_command_plan(stamp, times, tensions))
        else:
            self.command_pub.publish(encode_tendon_command(stamp, self.schedule.tensions(elapsed)[0]))
        self.ticks += 1

    def on_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f"{self.get_name()}: {self.schedule.name}", hardware_id="spirob")
        if self.start_ns is None:
            status.level, status.message = DiagnosticStatus.WARN, "waiting for the clock"
            values = {}
        else:
            elapsed = (self.get_clock().now().nanoseconds - self.start_ns) / NS_PER_S
            finished = self.schedule.finished(elapsed)
            status.level = DiagnosticStatus.OK
            status.message = "finished, holding the last value" if finished else "playing"
            values = {"start_stamp_s": f"{self.start_ns / NS_PER_S:.9f}",
                      "start_delay_s": f"{self.schedule.config.start_delay_s:.9f}",
                      "profile_time_s": f"{float(self.schedule.profile_time(elapsed)[0]):.6f}",
                      "commands_published": str(self.ticks)}
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        header = Header(stamp=self.get_clock().now().to_msg())
        self.diag_pub.publish(DiagnosticArray(header=header, status=[status]))


def main(args=None) -> int:
    return spin_node("command_player", CommandPlayer, args)


if __name__ == "__main__":
    sys.exit(main())
