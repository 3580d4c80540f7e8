"""`ros2 run spirob_hardware command_player`: plays a tension profile on `tendon_command`.

Publishes at `rate_hz` the command for now (stamp = now, the time it applies from) and the
plan for the coming `horizon_s` on `tendon_command_plan`, from a named profile of
spirob_description or a CSV file (see command_source.py). With `use_sim_time` it follows
/clock. With `wait_for_subscribers` it starts (clock, hold and profile) only once that many
subscriptions have matched its command publisher, so a recorder started just before it records
the profile from its first value. Diagnostics say what is played, its start time and the profile time. Parameters:
CommandPlayerConfig, all read once at start (read-only; `ros2 param describe`).
"""
from __future__ import annotations

from spirob_msgs_py.node_main import stop_early

stop_early(__name__, "command_player")  # clean SIGINT/SIGTERM also while the imports below load

import sys
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from spirob_msgs_py import topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.node_support import NodeParameters, diagnostic_array, diagnostics_publisher, param
from spirob_msgs_py.codecs import encode_command_plan, encode_tendon_command
from spirob_msgs_py.qos import command_qos, latched_qos

from .command_source import CommandSchedule, CommandScheduleConfig

NS_PER_S = 1e9


@dataclass(frozen=True)
class CommandPlayerConfig:
    """The command player's parameters (config/command_player.yaml), read once at start."""

    profile: str = param("curl", "name of a spirob_description command profile (used when csv is '')")
    csv: str = param("", "CSV file with header t,tension_1,tension_2 (replaces the profile when set)")
    rate_hz: float = param(60.0, "command publish rate (Hz); also the plan's point spacing", range=(0.1, 1000.0))
    horizon_s: float = param(5.0, "how far ahead tendon_command_plan reaches (s)", range=(0.0, 600.0))
    loop: bool = param(False, "restart the profile at its end (else hold its last value)")
    start_delay_s: float = param(0.0, "hold the first value this long before profile time 0 (s)",
                                 range=(0.0, 3600.0))
    plan_rate_hz: float = param(10.0, "plan publish rate (Hz), rounded to every n-th command", range=(0.01, 1000.0))
    wait_for_subscribers: int = param(0, "publish nothing and start no clock until tendon_command has this many "
                                      "matched subscriptions (e.g. 2: the robot and a recorder)", range=(0, 1000))

    def __post_init__(self) -> None:
        if not 0 < self.plan_rate_hz <= self.rate_hz:
            raise ValueError(f"plan_rate_hz must be in (0, rate_hz={self.rate_hz}], got {self.plan_rate_hz}")

    def schedule_config(self) -> CommandScheduleConfig:
        return CommandScheduleConfig(rate_hz=self.rate_hz, horizon_s=self.horizon_s, loop=self.loop,
                                     start_delay_s=self.start_delay_s)


class CommandPlayer(Node):
    """Timer -> schedule(now - start) -> command + plan; diagnostics every second."""

    def __init__(self, **kwargs) -> None:
        super().__init__("command_player", **kwargs)
        cfg = NodeParameters(self, CommandPlayerConfig).config
        config = cfg.schedule_config()
        self.schedule = CommandSchedule.from_params("" if cfg.csv else cfg.profile, cfg.csv, config)
        self.plan_every = max(1, round(config.rate_hz / cfg.plan_rate_hz))
        self.wait_for_subscribers = cfg.wait_for_subscribers
        self.start_ns: int | None = None
        self.ticks = 0
        self.command_pub = self.create_publisher(JointState, topics.TENDON_COMMAND, command_qos())
        # Latched: a predictor that starts late still gets the current plan.
        self.plan_pub = self.create_publisher(JointTrajectory, topics.TENDON_COMMAND_PLAN, latched_qos())
        self.diag_pub = diagnostics_publisher(self)
        self.create_timer(1.0 / config.rate_hz, self.on_tick)
        self.create_timer(1.0, self.on_diagnostics)
        self.get_logger().info(f"playing {self.schedule.name} ({self.schedule.duration_s:.2f} s) at "
                               f"{config.rate_hz:g} Hz, plan {config.horizon_s:g} s, loop={config.loop}")

    def on_tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns == 0:  # use_sim_time and no /clock yet
            return
        if self.start_ns is None:
            if self.command_pub.get_subscription_count() < self.wait_for_subscribers:
                return  # a recording that starts before its recorder matched would miss the profile's start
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
        if self.start_ns is None:
            matched = self.command_pub.get_subscription_count()
            level = DiagnosticStatus.WARN
            message = (f"waiting for {self.wait_for_subscribers} subscriber(s) on tendon_command ({matched} matched)"
                       if matched < self.wait_for_subscribers else "waiting for the clock")
            values = {"subscribers_matched": str(matched)}
        else:
            elapsed = (self.get_clock().now().nanoseconds - self.start_ns) / NS_PER_S
            finished = self.schedule.finished(elapsed)
            level = DiagnosticStatus.OK
            message = "finished, holding the last value" if finished else "playing"
            values = {"start_stamp_s": f"{self.start_ns / NS_PER_S:.9f}",
                      "start_delay_s": f"{self.schedule.config.start_delay_s:.9f}",
                      "profile_time_s": f"{float(self.schedule.profile_time(elapsed)[0]):.6f}",
                      "commands_published": str(self.ticks)}
        self.diag_pub.publish(diagnostic_array(self, self.schedule.name, level, message, values))


def main(args=None) -> int:
    return spin_node("command_player", CommandPlayer, args)


if __name__ == "__main__":
    sys.exit(main())
