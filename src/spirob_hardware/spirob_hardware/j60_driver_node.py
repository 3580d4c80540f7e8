"""`ros2 run spirob_hardware j60_driver_node`: lifecycle shell around spirob_hardware.j60.

Starts in the namespace it is given (topics are relative). Parameters are the fields of
J60DriverConfig (defaults from the description's nominal mechanics) plus `diagnostics_rate_hz`,
`emulate` and `autostart`, each with a description and range (`ros2 param describe`). All are
read at configure: a change is validated at once and refused while configured ("cleanup
first"). `emulate: true` starts the J60 emulator inside this process on the same `virtual`
channel: python-can virtual buses connect only inside one process, so this is the stand-in for
the motors wherever no CAN hardware exists. `autostart` (default false: a real robot's motors
are enabled only on request) configures and activates at start.
"""
from __future__ import annotations

from spirob_msgs_py.node_main import stop_early

stop_early(__name__, "j60_driver_node")  # clean SIGINT/SIGTERM also while the imports below load

import sys
from dataclasses import dataclass

import rclpy
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState

from spirob_msgs_py import codecs, qos, topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.node_support import (CONFIGURE, STARTUP, NodeParameters, ReleasingTransitions, diagnostic_statuses,
                                        diagnostics_publisher, param)

from .j60.config import J60DriverConfig
from .j60.driver import CycleReport, J60Driver, J60DriverError
from .j60.emulator import J60Emulator, MotorModelConfig
from .j60.protocol import StatusLayout

#: J60DriverConfig's fields as parameters: description and range (J60DriverConfig checks the rest).
CONFIG_PARAMETERS = {name: {"description": text, "when": CONFIGURE, **({"range": r} if r else {})}
                     for name, text, r in [
    ("interface", "python-can interface: virtual here, socketcan on the lab PC", None),
    ("channel", "python-can channel (can0 on the lab PC)", None),
    ("bitrate", "CAN bit rate (bit/s)", (10_000, 1_000_000)),
    ("motor_ids", "CAN ids (0-15) of the motors pulling tendon_1, tendon_2", None),
    ("directions", "+1 if positive motor torque pulls that tendon, -1 if the motor is mirrored", None),
    ("winch_radius_m", "drum radius (m); torque = direction * tension * radius", (0.0, 1.0)),
    ("pretension_n", "tension never goes below this (N): a slack tendon jumps off its pulleys", (0.0, 1000.0)),
    ("tension_max_n", "tension limit (N); the tighter of this and torque_max_nm / winch_radius_m applies",
     (0.0, 1000.0)),
    ("torque_max_nm", "motor torque limit (N m)", (0.0, 40.0)),
    ("loop_rate_hz", "request/reply cycles per second (both motors each cycle)", (500.0, 1000.0)),
    ("reply_timeout_s", "how long a cycle waits for the replies (s)", (0.0, 0.05)),
    ("missed_reply_limit", "consecutive missed replies of one motor that mean 'lost': fault", (1, 100_000)),
    ("command_timeout_s", "a command older than this is stale -> ramp to the pretension (s)", (0.0, 3600.0)),
    ("ramp_rate_n_per_s", "tension slope of ramps to the pretension (N/s)", (0.0, 10_000.0)),
    ("can_timeout_ms", "the motors' own CAN watchdog (ms); 0 disables it", (0, 255)),
    ("status_poll_hz", "GET_STATUS_WORD rate per motor (Hz)", (0.0, 1000.0)),
    ("publish_rate_hz", "rate of tendon_state and tendon_command_applied (Hz)", (0.0, 1000.0)),
]}
CONFIG_PARAMETERS["status_layout"] = {"description": "where the status bits sit in the reply (protocol.StatusLayout)",
                                      "when": CONFIGURE, "choices": tuple(s.value for s in StatusLayout)}
CONFIG_PARAMETERS["motor_ids"]["item"] = CONFIG_PARAMETERS["directions"]["item"] = int


@dataclass(frozen=True)
class J60NodeSettings:
    """The node's own parameters beside J60DriverConfig."""

    diagnostics_rate_hz: float = param(1.0, "diagnostics rate (Hz)", range=(0.01, 100.0), when=CONFIGURE)
    emulate: bool = param(False, "start the J60 emulator in this process on the same virtual channel",
                          when=CONFIGURE)
    autostart: bool = param(False, "configure and activate at start (false: wait for `ros2 lifecycle set`)",
                            when=STARTUP)


class J60DriverNode(ReleasingTransitions, LifecycleNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("j60_driver", **kwargs)
        configured = lambda: self.driver is not None  # noqa: E731
        self.driver: J60Driver | None = None
        self.emulator: J60Emulator | None = None
        self.applied_pub = self.state_pub = self.diagnostics_pub = None
        self.command_sub = self.diagnostics_timer = None
        self.config_params = NodeParameters(self, J60DriverConfig, configured=configured,
                                            defaults=J60DriverConfig.from_mechanics(), overrides=CONFIG_PARAMETERS)
        self.settings = NodeParameters(self, J60NodeSettings, configured=configured)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the bus (starting the emulator first if `emulate`), check both motors answer.
        SUCCESS -> inactive; FAILURE (bad parameters, no bus, a silent motor) -> unconfigured."""
        try:
            config = self.config_params.config
            if self.settings.config.emulate:
                models = {m: MotorModelConfig(winch_radius_m=config.winch_radius_m, pulling_direction=d)
                          for m, d in zip(config.motor_ids, config.directions)}
                self.emulator = J60Emulator(config.channel, config.motor_ids, config.interface, models,
                                            config.status_layout).start()
            self.driver = J60Driver(config, clock=lambda: self.get_clock().now().nanoseconds * 1e-9)
            self.driver.open()
        except (ValueError, TypeError, J60DriverError) as exc:
            self.get_logger().error(f"configure failed: {exc}")
            self.release()
            return TransitionCallbackReturn.FAILURE
        self.applied_pub = self.create_lifecycle_publisher(JointState, topics.TENDON_COMMAND_APPLIED, qos.sensor_qos())
        self.state_pub = self.create_lifecycle_publisher(JointState, topics.TENDON_STATE, qos.sensor_qos())
        self.diagnostics_pub = diagnostics_publisher(self)
        self.command_sub = self.create_subscription(JointState, topics.TENDON_COMMAND, self.on_tendon_command,
                                                    qos.command_qos())
        self.diagnostics_timer = self.create_timer(1.0 / self.settings.config.diagnostics_rate_hz,
                                                   self.publish_diagnostics)
        self.get_logger().info(f"J60 motors {config.motor_ids} answer on {config.interface}:{config.channel}"
                               + (" (emulated)" if self.emulator else ""))
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Arm the motors' CAN timeout, clear latched errors, enable, start the loop.
        FAILURE (a motor refuses or still reports a fault; both stay disabled) -> inactive."""
        try:
            self.driver.activate()
        except J60DriverError as exc:
            self.get_logger().error(f"activate failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.driver.start_loop(self.publish_cycle)
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Ramp both tendons to pretension, disable the motors -> inactive."""
        self.driver.deactivate()
        return super().on_deactivate(state)

    def release(self) -> None:
        """cleanup, shutdown, error (ReleasingTransitions): ramp down and disable if active,
        close the bus (and the emulator), drop the publishers."""
        if self.driver is not None:
            self.driver.close()
            self.driver = None
        if self.emulator is not None:
            self.emulator.stop()
            self.emulator = None
        for pub in (self.applied_pub, self.state_pub):
            if pub is not None:
                self.destroy_lifecycle_publisher(pub)
        for entity, destroy in ((self.diagnostics_pub, self.destroy_publisher),
                                (self.command_sub, self.destroy_subscription),
                                (self.diagnostics_timer, self.destroy_timer)):
            if entity is not None:
                destroy(entity)
        self.applied_pub = self.state_pub = self.diagnostics_pub = self.command_sub = self.diagnostics_timer = None

    def on_tendon_command(self, msg: JointState) -> None:
        try:
            stamp_s, tensions = codecs.decode_tendon_command(msg)
            self.driver.set_command(tensions, stamp_s)
        except ValueError as exc:  # CodecError is a ValueError
            if isinstance(exc, codecs.CodecError):
                self.driver.reject_command(str(exc))
            self.get_logger().warning(f"tendon_command rejected: {exc}", throttle_duration_sec=1.0)

    def publish_cycle(self, report: CycleReport) -> None:
        """From the driver's loop thread: what went on the bus, and what came back."""
        if not report.publish or not rclpy.ok(context=self.context):
            return
        self.applied_pub.publish(codecs.encode_tendon_command(report.stamp_s, report.applied_n))
        if all(fb is not None for fb in report.feedback):
            dirs = self.driver.config.directions
            self.state_pub.publish(codecs.encode_joint_state(
                report.stamp_s, self.driver.config.tendon_names,
                [d * fb.position for d, fb in zip(dirs, report.feedback)],
                [d * fb.velocity for d, fb in zip(dirs, report.feedback)], report.tension_n))

    def publish_diagnostics(self) -> None:
        if self.driver is None:
            return
        bus = f"{self.driver.config.interface}:{self.driver.config.channel}"
        self.diagnostics_pub.publish(diagnostic_statuses(
            self, [(r.name, r.level, r.message, {"bus": bus, **r.values}) for r in self.driver.diagnostics()]))

    def destroy_node(self) -> None:
        self.release()  # Ctrl-C while active still ramps down and disables the motors
        super().destroy_node()


def autostart(node: J60DriverNode) -> bool:
    """With `autostart`, configure and activate now; False (exit code 2) if either fails."""
    if not node.settings.config.autostart:
        return True
    return (node.trigger_configure() == TransitionCallbackReturn.SUCCESS
            and node.trigger_activate() == TransitionCallbackReturn.SUCCESS)


def main(args=None) -> int:
    return spin_node("j60_driver_node", J60DriverNode, args, start=autostart)


if __name__ == "__main__":
    sys.exit(main())
