"""`ros2 run spirob_hardware j60_driver_node`: lifecycle shell around spirob_hardware.j60.

Parameters are the fields of J60DriverConfig (defaults from the description's nominal
mechanics) plus `diagnostics_rate_hz` and `emulate`. `emulate: true` starts the J60 emulator
inside this process on the same `virtual` channel: python-can virtual buses connect only inside
one process, so this is the stand-in for the motors wherever no CAN hardware exists.
"""
from __future__ import annotations

import enum
from dataclasses import fields

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState

from spirob_msgs_py import codecs, qos, topics

from .j60.config import J60DriverConfig
from .j60.driver import CycleReport, J60Driver, J60DriverError
from .j60.emulator import J60Emulator, MotorModelConfig

_CONFIG_FIELDS = [f.name for f in fields(J60DriverConfig) if f.name != "tendon_names"]


def _param_value(value):
    return value.value if isinstance(value, enum.Enum) else list(value) if isinstance(value, tuple) else value


class J60DriverNode(LifecycleNode):
    def __init__(self, **kwargs) -> None:
        kwargs.setdefault("namespace", topics.NAMESPACE)
        super().__init__("j60_driver", **kwargs)
        defaults = J60DriverConfig.from_mechanics()
        # Dynamic typing: `loop_rate_hz: 500` (an int) must not be refused for a float default;
        # J60DriverConfig checks every value and says what is wrong.
        loose = ParameterDescriptor(dynamic_typing=True)
        for name in _CONFIG_FIELDS:
            self.declare_parameter(name, _param_value(getattr(defaults, name)), loose)
        self.declare_parameter("diagnostics_rate_hz", 1.0)
        self.declare_parameter("emulate", False)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.driver: J60Driver | None = None
        self.emulator: J60Emulator | None = None
        self.applied_pub = self.state_pub = self.diagnostics_pub = None
        self.command_sub = self.diagnostics_timer = None

    def read_config(self, overrides: dict | None = None) -> J60DriverConfig:
        values = {n: self.get_parameter(n).value for n in _CONFIG_FIELDS}
        values.update(overrides or {})
        return J60DriverConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})

    def on_set_parameters(self, params) -> SetParametersResult:
        if self.driver is not None:
            return SetParametersResult(successful=False, reason="parameters are read at configure: cleanup first")
        try:
            self.read_config({p.name: p.value for p in params if p.name in _CONFIG_FIELDS})
            for p in params:
                if p.name == "diagnostics_rate_hz" and not p.value > 0:
                    raise ValueError(f"diagnostics_rate_hz must be > 0, got {p.value}")
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the bus (starting the emulator first if `emulate`), check both motors answer.
        SUCCESS -> inactive; FAILURE (bad parameters, no bus, a silent motor) -> unconfigured."""
        try:
            config = self.read_config()
            if self.get_parameter("emulate").value:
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
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.sensor_qos(10))
        self.command_sub = self.create_subscription(JointState, topics.TENDON_COMMAND, self.on_tendon_command,
                                                    qos.command_qos())
        self.diagnostics_timer = self.create_timer(1.0 / self.get_parameter("diagnostics_rate_hz").value,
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

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the bus (and the emulator), drop publishers -> unconfigured."""
        self.release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: ramp down and disable if active, close everything -> finalized."""
        self.release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.release()
        return TransitionCallbackReturn.SUCCESS

    def release(self) -> None:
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
        hardware_id = f"{self.driver.config.interface}:{self.driver.config.channel}"
        msg = DiagnosticArray(status=[DiagnosticStatus(
            level=bytes([r.level]), name=f"{self.get_name()}: {r.name}", message=r.message, hardware_id=hardware_id,
            values=[KeyValue(key=k, value=v) for k, v in r.values.items()]) for r in self.driver.diagnostics()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(msg)

    def destroy_node(self) -> None:
        self.release()  # Ctrl-C while active still ramps down and disables the motors
        super().destroy_node()


def main(args=None) -> None:
    rclpy.init(args=args)
    node = J60DriverNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
