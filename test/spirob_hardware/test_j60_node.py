"""j60_driver_node over DDS against the J60 emulator through a python-can virtual bus.

The executable runs in a subprocess with `emulate: true` (the emulator in its process); the
fault cases run the same node class in this process, next to an emulator the test controls
(virtual CAN buses connect only inside one process)."""
import threading
import time
import uuid

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import NodeProcess, TestNode, status_values
from sensor_msgs.msg import JointState

from spirob_hardware.j60.emulator import J60Emulator
from spirob_hardware.j60_driver_node import J60DriverNode
from spirob_msgs_py import codecs, qos

APPLIED, STATE, COMMAND, DIAG = ("/spirob/tendon_command_applied", "/spirob/tendon_state",
                                 "/spirob/tendon_command", "/diagnostics")
LSB_N = 80.0 / 65535 / 0.015


def efforts(msgs):
    return [tuple(m.effort) for m in msgs]


def diag_values(msgs, name):
    """key -> value of the newest diagnostics status whose name ends with `name`."""
    for msg in reversed(msgs):
        for status in msg.status:
            if status.name.endswith(name):
                return status, status_values(status)
    return None, {}


class Rig:
    """A test node publishing tendon_command and collecting the driver's topics."""

    def __init__(self, test: TestNode):
        self.test = test
        self.pub = test.node.create_publisher(JointState, COMMAND, qos.command_qos())
        self.applied = test.collect(JointState, APPLIED, qos.sensor_qos())
        self.state = test.collect(JointState, STATE, qos.sensor_qos())
        self.diag = test.collect(DiagnosticArray, DIAG, qos.sensor_qos(10))

    def command(self, tensions):
        self.pub.publish(codecs.encode_tendon_command(time.time(), tensions))

    def until(self, predicate, what, timeout_s=5.0, process=None):
        self.test.spin_until(predicate, timeout_s, what, process)


def change_state(test: TestNode, transition: int, process=None) -> bool:
    client = test.node.create_client(ChangeState, "/spirob/j60_driver/change_state")
    test.spin_until(lambda: client.service_is_ready(), 10.0, "the change_state service", process)
    future = client.call_async(ChangeState.Request(transition=Transition(id=transition)))
    test.spin_until(future.done, 10.0, f"transition {transition}", process)
    test.node.destroy_client(client)
    return future.result().success


def test_executable_with_emulator_follows_commands_ramps_and_reports():
    params = dict(emulate=True, channel=f"node-{uuid.uuid4().hex[:6]}", loop_rate_hz=500.0,
                  command_timeout_s=0.4, diagnostics_rate_hz=5.0, can_timeout_ms=250)  # 250: a loaded test host
    with NodeProcess("j60_driver_node", params) as proc, TestNode("j60_test") as test:
        rig = Rig(test)
        assert change_state(test, Transition.TRANSITION_CONFIGURE, proc)
        assert change_state(test, Transition.TRANSITION_ACTIVATE, proc)
        rig.until(lambda: rig.applied and rig.pub.get_subscription_count() > 0, "first applied tensions", process=proc)
        assert efforts(rig.applied)[0] == pytest.approx((0.5, 0.5), abs=LSB_N)  # pretension before commands
        rig.command([12.0, 60.0])  # 60 N is above the limit: 40 N goes out
        rig.until(lambda: any(e[0] > 11 for e in efforts(rig.applied)), "the command applied", process=proc)
        first = next(m for m in rig.applied if m.effort[0] > 11)
        assert tuple(first.effort) == pytest.approx((12.0, 40.0), abs=LSB_N)
        assert list(first.name) == ["tendon_1", "tendon_2"] and codecs.stamp_to_seconds(first.header.stamp) > 0
        rig.until(lambda: rig.state and abs(rig.state[-1].effort[1] - 40.0) < 2.0, "tension measured", process=proc)
        assert rig.state[-1].position[1] > 0  # the winch reeled the tendon in
        # Stale: no command for 0.4 s -> ramp to pretension.
        rig.until(lambda: efforts(rig.applied)[-1][1] < 0.5 + LSB_N, "stale ramp to pretension", process=proc)
        ramp = [e[1] for e in efforts(rig.applied) if 0.5 + LSB_N < e[1] < 39.5]
        assert len(ramp) >= 5 and all(b <= a + 1e-9 for a, b in zip(ramp, ramp[1:]))
        stamps = [codecs.stamp_to_seconds(m.header.stamp) for m in rig.applied]
        assert all(b > a for a, b in zip(stamps, stamps[1:]))
        bad = codecs.encode_tendon_command(time.time(), [1.0, 1.0])
        bad.name = ["tendon_1", "tendon_9"]
        rig.pub.publish(bad)
        rig.until(lambda: diag_values(rig.diag, "j60_driver")[1].get("commands_rejected") == "1", "the rejection counted",
                  process=proc)
        status, values = diag_values(rig.diag, "j60_driver")
        assert "tendon_9" in values["last_reject_reason"] and float(values["loop_rate_hz"]) > 100
        motor = diag_values(rig.diag, "j60_motor_2")[1]
        assert motor["temperature_source"] == "MOTOR" and motor["status_raw"] == "0000000000"
        # Deactivate ramps to pretension and publishes the final zero (motors disabled).
        rig.command([20.0, 20.0])
        rig.until(lambda: efforts(rig.applied)[-1][0] > 19, "second command", process=proc)
        n = len(rig.applied)
        assert change_state(test, Transition.TRANSITION_DEACTIVATE, proc)
        rig.until(lambda: efforts(rig.applied)[-1] == (0.0, 0.0), "the disabled message", process=proc)
        down = [e[0] for e in efforts(rig.applied)[n:-1]]
        rig.until(lambda: diag_values(rig.diag, "j60_driver")[1].get("state") != "active", "state after deactivate",
                  process=proc)
        assert diag_values(rig.diag, "j60_driver")[1]["state"] == "configured", diag_values(rig.diag, "j60_driver")
        assert down[-1] < 0.5 + LSB_N and all(b <= a + 1e-9 for a, b in zip(down, down[1:]))
        assert proc.stop() == 0, proc.output()


@pytest.fixture
def in_process():
    """The node class in this process (own context and executor thread) + an emulator."""
    channel = f"inproc-{uuid.uuid4().hex[:6]}"
    emulator = J60Emulator(channel).start()
    context = rclpy.Context()
    rclpy.init(context=context)
    overrides = [Parameter(k, value=v) for k, v in dict(
        channel=channel, loop_rate_hz=500.0, diagnostics_rate_hz=10.0, missed_reply_limit=25,
        can_timeout_ms=250).items()]
    node = J60DriverNode(context=context, namespace="/spirob", parameter_overrides=overrides)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=lambda: executor.spin(), daemon=True)
    thread.start()
    with TestNode("j60_fault_test") as test:
        yield node, emulator, Rig(test)
    node.trigger_shutdown()
    end = time.monotonic() + 1.0
    while emulator.motor(1).enabled and time.monotonic() < end:
        time.sleep(0.005)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    thread.join(timeout=2.0)
    emulator.stop()
    assert emulator.error is None and not emulator.motor(1).enabled


def test_missed_replies_fault_disables_motors_and_reports(in_process):
    node, emulator, rig = in_process
    node.trigger_configure()
    node.trigger_activate()
    assert node._state_machine.current_state[1] == "active"
    rig.until(lambda: rig.pub.get_subscription_count() > 0 and rig.applied, "driver up")
    rig.command([8.0, 8.0])
    rig.until(lambda: emulator.motor(1).tension > 5.0, "tension")
    emulator.motor(1).faults.no_reply = True
    rig.until(lambda: rig.applied and efforts(rig.applied)[-1] == (0.0, 0.0), "fault: applied zero")
    rig.until(lambda: not emulator.motor(1).enabled and not emulator.motor(2).enabled, "motors disabled")
    rig.until(lambda: diag_values(rig.diag, "j60_driver")[0] is not None
              and diag_values(rig.diag, "j60_driver")[0].level == b"\x02", "ERROR diagnostics")
    status, values = diag_values(rig.diag, "j60_driver")
    assert "motor 1 (tendon_1) missed" in status.message and values["state"] == "fault"
    # Recovery through the lifecycle: deactivate, fix, activate.
    emulator.motor(1).faults.no_reply = False
    node.trigger_deactivate()
    node.trigger_activate()
    assert emulator.motor(1).enabled and node.driver.state.value == "active"


def test_foreign_and_malformed_frames_counted_over_temperature_faults(in_process):
    node, emulator, rig = in_process
    node.trigger_configure()
    node.trigger_activate()
    rig.until(lambda: rig.pub.get_subscription_count() > 0 and rig.applied, "driver up")
    rig.command([5.0, 5.0])
    for i in range(10):
        emulator.send_raw(0x555, bytes([i, i]))
    emulator.motor(2).faults.malformed_reply = True
    rig.until(lambda: node.driver.bus.counters.malformed >= 1, "a malformed reply")
    emulator.motor(2).faults.malformed_reply = False
    rig.until(lambda: int(diag_values(rig.diag, "j60_driver")[1].get("bus_foreign", 0)) >= 10
              and int(diag_values(rig.diag, "j60_driver")[1].get("bus_malformed", 0)) >= 1, "counted bad frames")
    assert diag_values(rig.diag, "j60_driver")[1]["state"] == "active"
    assert all(0.5 - 1e-9 <= t <= 40.0 + LSB_N for e in efforts(rig.applied) for t in e)
    emulator.motor(2).faults.over_temperature = True
    rig.until(lambda: "MOTOR_OVER_TEMPERATURE" in diag_values(rig.diag, "j60_driver")[0].message, "over-temp fault")
    _, motor = diag_values(rig.diag, "j60_motor_2")
    assert float(motor["temperature_c"]) > 100 and motor["status_word"] == "0x0008"
    node.trigger_deactivate()
    node.trigger_activate()  # the fault persists: activation is refused, motors stay disabled
    assert node._state_machine.current_state[1] == "inactive"
    rig.until(lambda: not emulator.motor(1).enabled and not emulator.motor(2).enabled, "motors disabled")


def test_configure_fails_without_motors_and_bad_parameters_are_refused():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = J60DriverNode(context=context, namespace="/spirob", parameter_overrides=[
            Parameter("channel", value=f"empty-{uuid.uuid4().hex[:6]}"),
            Parameter("reply_timeout_s", value=0.002)])
        node.trigger_configure()
        assert node._state_machine.current_state[1] == "unconfigured" and node.driver is None
        result = node.set_parameters([Parameter("loop_rate_hz", value=5000.0)])[0]
        assert not result.successful and "loop_rate_hz out of range" in result.reason
        result = node.set_parameters_atomically([Parameter("status_poll_hz", value=800.0),
                                                 Parameter("loop_rate_hz", value=600)])
        assert not result.successful and "must not exceed loop_rate_hz" in result.reason  # J60DriverConfig's check
        assert node.get_parameter("status_poll_hz").value == 10.0  # nothing of a refused set is kept
        result = node.set_parameters([Parameter("motor_ids", value=[1, 1])])[0]
        assert not result.successful and "distinct" in result.reason
        assert node.set_parameters([Parameter("loop_rate_hz", value=600)])[0].successful
        assert node.config_params.config.loop_rate_hz == 600.0
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
