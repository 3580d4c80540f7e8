"""The J60 emulator answers on a python-can virtual bus as the protocol says, with its faults."""
import time
import uuid

import can
import pytest

from spirob_hardware.j60 import protocol as p
from spirob_hardware.j60.bus import J60Bus, Request
from spirob_hardware.j60.emulator import EmulatedMotor, J60Emulator, MotorModelConfig
from spirob_hardware.j60.protocol import Command, StatusFlag


@pytest.fixture
def rig():
    channel = f"emu-{uuid.uuid4().hex[:8]}"
    emulator = J60Emulator(channel, motor_ids=(1, 2)).start()
    bus = J60Bus(can.Bus(interface="virtual", channel=channel))
    yield emulator, bus
    bus.shutdown()
    emulator.stop()
    assert emulator.error is None


def ask(bus, cmd, motor=1, value=None, timeout=0.2):
    payload = p.encode_request(cmd, value) if cmd is not Command.CONTROL_MOTOR else value
    return bus.ask(Request(cmd, motor, payload), timeout)


def test_every_command_is_answered_with_the_table_length(rig):
    emulator, bus = rig
    for cmd in Command:
        if cmd in (Command.SET_ID, Command.RESET_MOTOR):
            continue  # would change the motor under test
        value = p.encode_torque_control(0.0) if cmd is Command.CONTROL_MOTOR else (
            p.SETTING_RANGE[cmd][1] if cmd in p.SETTING_RANGE else None)
        reply = ask(bus, cmd, value=value)
        assert reply is not None and len(reply) == p.REPLY_LENGTH[cmd], cmd
    assert bus.counters.malformed == bus.counters.foreign == 0


def test_enable_torque_pulls_the_tendon_and_disable_releases(rig):
    emulator, bus = rig
    assert p.decode_ack(ask(bus, Command.ENABLE_MOTOR, motor=2))
    radius = emulator.motor(2).model.winch_radius_m
    for _ in range(300):  # 0.3 s of 1 kHz requests
        fb = p.decode_feedback(ask(bus, Command.CONTROL_MOTOR, motor=2, value=p.encode_torque_control(10.0 * radius)))
        time.sleep(0.001)
    assert fb.torque == pytest.approx(10.0 * radius, abs=2e-3)
    assert emulator.motor(2).tension == pytest.approx(10.0, rel=0.1)
    assert emulator.motor(1).tension == 0.0  # the other motor was never enabled
    assert p.decode_ack(ask(bus, Command.DISABLE_MOTOR, motor=2))
    time.sleep(0.05)
    assert abs(p.decode_feedback(ask(bus, Command.CONTROL_MOTOR, motor=2, value=p.encode_torque_control(0.1))).torque) < 1e-2


def test_model_heats_with_torque_and_latches_over_temperature():
    motor = EmulatedMotor(1, model=MotorModelConfig(thermal_time_constant_s=1.0, over_temperature_c=40.0))
    motor.enabled = True
    motor.command = p.ControlRequest(0, 0, 0, 0, 0.6)
    motor.advance(0.5)
    warm = motor.temperature
    assert 25.0 < warm < 40.0 and motor.status == 0
    motor.command = p.ControlRequest(0, 0, 0, 0, 1.0)
    motor.advance(3.0)
    assert motor.status & (1 << StatusFlag.MOTOR_OVER_TEMPERATURE) and not motor.enabled


def test_can_timeout_watchdog_and_recovery(rig):
    emulator, bus = rig
    assert ask(bus, Command.SET_CAN_TIMEOUT, value=20) == bytes([20])
    assert p.decode_ack(ask(bus, Command.ENABLE_MOTOR))
    time.sleep(0.08)  # no request for 80 ms > 20 ms
    status = p.decode_status_word(ask(bus, Command.GET_STATUS_WORD))
    assert status.flags == (StatusFlag.CAN_TIMEOUT,)
    assert not emulator.motor(1).enabled
    assert not p.decode_ack(ask(bus, Command.ENABLE_MOTOR))  # refused while latched
    assert p.decode_ack(ask(bus, Command.ERROR_RESET))
    assert not emulator.motor(1).enabled  # error reset leaves it disabled
    assert p.decode_ack(ask(bus, Command.ENABLE_MOTOR))
    assert not p.decode_status_word(ask(bus, Command.GET_STATUS_WORD)).fault


def test_fault_injection_no_reply_late_malformed_wrong_id_over_temperature(rig):
    emulator, bus = rig
    faults = emulator.motor(1).faults
    faults.no_reply = True
    assert ask(bus, Command.GET_STATUS_WORD, timeout=0.01) is None
    faults.no_reply = False
    faults.reply_delay_s = 0.02
    assert ask(bus, Command.GET_STATUS_WORD, timeout=0.005) is None
    end = time.monotonic() + 2.0
    while emulator.pending_replies and time.monotonic() < end:
        time.sleep(0.001)
    time.sleep(0.01)  # the late frame is on the bus before the next request drains it
    faults.reply_delay_s = 0.0
    assert ask(bus, Command.GET_STATUS_WORD) is not None
    assert bus.counters.late == 1
    faults.malformed_reply = True
    assert ask(bus, Command.CONTROL_MOTOR, value=p.encode_torque_control(0.0), timeout=0.01) is None
    assert bus.counters.malformed == 1 and "CONTROL_MOTOR" in bus.counters.last_malformed
    faults.malformed_reply = False
    faults.wrong_id = True
    assert ask(bus, Command.GET_STATUS_WORD, timeout=0.01) is None
    assert bus.counters.foreign == 1 and "motor 15" in bus.counters.last_foreign
    faults.wrong_id = False
    faults.over_temperature = True
    status = p.decode_status_word(ask(bus, Command.GET_STATUS_WORD))
    assert status.has(StatusFlag.MOTOR_OVER_TEMPERATURE)
    fb = p.decode_feedback(ask(bus, Command.CONTROL_MOTOR, value=p.encode_torque_control(0.0)))
    assert fb.temperature > emulator.motor(1).model.over_temperature_c
    # Motor 2 was never touched by any of it.
    assert not p.decode_status_word(ask(bus, Command.GET_STATUS_WORD, motor=2)).fault


def test_ignores_foreign_traffic_and_malformed_requests(rig):
    emulator, bus = rig
    bus.bus.send(can.Message(arbitration_id=0x1ABCDE, data=b"\x01", is_extended_id=True))
    bus.bus.send(can.Message(arbitration_id=0x7FF, data=b"", is_extended_id=False))
    bus.bus.send(can.Message(arbitration_id=p.request_id(Command.CONTROL_MOTOR, 1), data=b"\x00" * 3,
                             is_extended_id=False))
    time.sleep(0.01)
    assert bus.bus.recv(timeout=0.02) is None  # nothing answered any of those
    assert emulator.motor(1).ignored_requests == 1
    assert emulator.running and ask(bus, Command.GET_FW_VERSION) is not None


def test_clean_stop_and_refuses_non_virtual():
    emulator = J60Emulator(f"emu-{uuid.uuid4().hex[:8]}").start()
    assert emulator.running
    emulator.stop()
    emulator.stop()
    assert not emulator.running
    with pytest.raises(ValueError, match="virtual"):
        J60Emulator("can0", interface="socketcan")
    with pytest.raises(ValueError, match="distinct"):
        J60Emulator("x", motor_ids=(1, 1))
