"""J60 wire format against frames computed by hand from the reference tables."""
import math

import numpy as np
import pytest

from spirob_hardware.j60 import protocol as p
from spirob_hardware.j60.protocol import Command, ProtocolError, StatusFlag, StatusLayout

TORQUE_LSB = 80.0 / 65535


def test_ids_match_the_reference_example_and_every_command():
    assert p.request_id(Command.CONTROL_MOTOR, 1) == 0x81
    assert p.reply_id(Command.CONTROL_MOTOR, 1) == 0x91
    assert p.request_id(Command.GET_STATUS_WORD, 2) == (23 << 5) | 2
    for cmd in Command:
        for motor in (0, 7, 15):
            rid = p.reply_id(cmd, motor)
            assert rid <= 0x7FF
            assert p.parse_id(rid) == p.FrameId(cmd, motor, True)
            assert p.parse_id(p.request_id(cmd, motor)) == p.FrameId(cmd, motor, False)
        assert cmd in p.REQUEST_LENGTH and cmd in p.REPLY_LENGTH
    assert [int(c) for c in Command] == list(range(1, 18)) + [22, 23, 24]


@pytest.mark.parametrize("bad", [(Command.CONTROL_MOTOR, 16), (Command.CONTROL_MOTOR, -1), (18, 1), (0, 1)])
def test_bad_ids_raise(bad):
    with pytest.raises(ProtocolError):
        p.request_id(*bad)


def test_parse_id_rejects_unknown_commands_and_extended_ids():
    with pytest.raises(ProtocolError, match="unknown J60 command"):
        p.parse_id((18 << 5) | 1)
    with pytest.raises(ProtocolError, match="11-bit"):
        p.parse_id(0x800)


def test_control_request_hand_computed_frames():
    # Zero: position/torque code 0x8000 (32767.5 rounded half up), velocity 0x2000.
    assert p.encode_control(0, 0, 0, 0, 0) == bytes([0x00, 0x80, 0x00, 0x20, 0x00, 0x00, 0x00, 0x80])
    assert p.encode_control(40, 40, 1023, 51, 40) == b"\xff" * 8
    assert p.encode_control(-40, -40, 0, 0, -40) == b"\x00" * 8
    # p=1.0 -> 33587=0x8333, v=2.0 -> 8601=0x2199, kp=5, kd=1.0 -> 5, t=-1.5 -> 31539=0x7B33;
    # d3 = (0x21 & 0x3F) | ((5 & 3) << 6) = 0x61, d4 = 5 >> 2 = 1.
    assert p.encode_control(1.0, 2.0, 5, 1.0, -1.5) == bytes([0x33, 0x83, 0x99, 0x61, 0x01, 0x05, 0x33, 0x7B])


def test_out_of_range_values_clamp_never_wrap():
    assert p.encode_control(0, 0, 0, 0, 41.0) == p.encode_control(0, 0, 0, 0, 40.0)
    assert p.decode_control_request(p.encode_control(0, 0, 0, 0, 41.0)).torque == 40.0
    assert p.decode_control_request(p.encode_control(0, 0, 0, 0, -1e9)).torque == -40.0
    assert p.decode_control_request(p.encode_control(0, 0, 0, 0, math.inf)).torque == 40.0
    big = p.decode_control_request(p.encode_control(99, -99, 5000, -3, 0))
    assert (big.position, big.velocity, big.kp, big.kd) == (40.0, -40.0, 1023.0, 0.0)


def test_nan_raises():
    with pytest.raises(ProtocolError, match="NaN"):
        p.encode_control(0, 0, 0, 0, math.nan)
    with pytest.raises(ProtocolError, match="NaN"):
        p.encode_feedback(math.nan, 0, 0, 25)


def test_zero_torque_rounds_to_the_nearest_code():
    t = p.decode_control_request(p.encode_torque_control(0.0)).torque
    assert 0 < t <= TORQUE_LSB / 2  # truncation would give -0.6 mN m


def test_control_request_round_trip_over_whole_ranges():
    rng = np.random.default_rng(0)
    n = 4000
    cols = {"position": (-40, 40, 16), "velocity": (-40, 40, 14), "kp": (0, 1023, 10),
            "kd": (0, 51, 8), "torque": (-40, 40, 16)}
    samples = {k: np.concatenate([[lo, hi, (lo + hi) / 2], rng.uniform(lo, hi, n)]) for k, (lo, hi, _) in cols.items()}
    for i in range(n + 3):
        values = {k: float(v[i]) for k, v in samples.items()}
        back = p.decode_control_request(p.encode_control(**values))
        for k, (lo, hi, bits) in cols.items():
            assert abs(getattr(back, k) - values[k]) <= p.resolution(lo, hi, bits) / 2 + 1e-12, (k, values[k])


def test_every_torque_code_survives_decode_encode():
    for code in range(0, 65536, 7):
        t = p.uint_to_float(code, -40, 40, 16)
        assert p.float_to_uint(t, -40, 40, 16) == code


def test_feedback_hand_computed_frame():
    # position code 0x80000, velocity 0x40000, torque 0x8000, motor source, temperature code 26.
    frame = bytes([0x00, 0x00, 0x08, 0x00, 0x40, 0x00, 0x80, 0x35])
    fb = p.decode_feedback(frame)
    assert fb.position == pytest.approx(0x80000 * 80 / (2**20 - 1) - 40)
    assert fb.velocity == pytest.approx(0x40000 * 80 / (2**20 - 1) - 40)
    assert fb.torque == pytest.approx(0x8000 * 80 / 65535 - 40)
    assert fb.temperature == pytest.approx(26 * 220 / 127 - 20)
    assert fb.temperature_source is p.TemperatureSource.MOTOR
    # The vendor example's velocity bug (no >> 4) would read 0x40008 here; we must not.
    assert p.encode_feedback(fb.position, fb.velocity, fb.torque, fb.temperature, 1) == frame


def test_feedback_round_trip_and_edges():
    rng = np.random.default_rng(1)
    for source in p.TemperatureSource:
        for _ in range(2000):
            pos, vel, tq = rng.uniform(-40, 40, 3)
            temp = rng.uniform(-20, 200)
            fb = p.decode_feedback(p.encode_feedback(pos, vel, tq, temp, source))
            assert abs(fb.position - pos) <= p.resolution(-40, 40, 20) / 2 + 1e-12
            assert abs(fb.velocity - vel) <= p.resolution(-40, 40, 20) / 2 + 1e-12
            assert abs(fb.torque - tq) <= TORQUE_LSB / 2 + 1e-12
            assert abs(fb.temperature - temp) <= p.resolution(-20, 200, 7) / 2 + 1e-12
            assert fb.temperature_source is source
    edge = p.decode_feedback(p.encode_feedback(40, -40, 45, 250))
    assert (edge.position, edge.velocity, edge.torque, edge.temperature) == (40.0, -40.0, 40.0, 200.0)


@pytest.mark.parametrize("length", [0, 7, 9])
def test_wrong_lengths_raise(length):
    with pytest.raises(ProtocolError, match="8 bytes"):
        p.decode_feedback(bytes(length))
    with pytest.raises(ProtocolError, match="8 bytes"):
        p.decode_control_request(bytes(length))


def test_status_word_layouts_keep_raw_bytes():
    sdk = p.decode_status_word(bytes([0x00, 0x20, 0xAA, 0, 0]), StatusLayout.SDK_BE16)
    assert sdk.flags == (StatusFlag.CAN_TIMEOUT,) and sdk.raw == bytes([0x00, 0x20, 0xAA, 0, 0])
    first = p.decode_status_word(bytes([0x28, 0, 0, 0, 0]), StatusLayout.FIRST_BYTE)
    assert first.flags == (StatusFlag.MOTOR_OVER_TEMPERATURE, StatusFlag.CAN_TIMEOUT)
    assert "raw 2800000000" in first.describe()
    assert not p.decode_status_word(bytes(5)).fault
    for layout in StatusLayout:
        for flag in StatusFlag:
            word = p.decode_status_word(p.encode_status_word((flag,), layout), layout)
            assert word.flags == (flag,)
    with pytest.raises(ProtocolError, match="5 bytes"):
        p.decode_status_word(bytes(2))


def test_acks_and_settings():
    assert p.decode_ack(b"\x00") and not p.decode_ack(b"\x01")
    assert p.encode_ack(True) == b"\x00" and p.encode_ack(False) == b"\x01"
    with pytest.raises(ProtocolError, match="1 byte"):
        p.decode_ack(b"")
    assert p.encode_setting(Command.SET_CAN_TIMEOUT, 50) == b"\x32"
    assert p.encode_setting(Command.SET_BANDWIDTH, 1000) == b"\xe8\x03"
    assert p.decode_setting(Command.SET_GEAR, p.encode_setting(Command.SET_GEAR, 50)) == 50
    for bad in (256, -1, 2.5, True):
        with pytest.raises(ProtocolError, match="SET_CAN_TIMEOUT"):
            p.encode_setting(Command.SET_CAN_TIMEOUT, bad)
    with pytest.raises(ProtocolError, match="0..40"):
        p.encode_setting(Command.SET_LIMIT_CURRENT, 41)
    with pytest.raises(ProtocolError, match="takes no value"):
        p.encode_request(Command.ENABLE_MOTOR, 1)
    assert p.encode_request(Command.ENABLE_MOTOR) == b""
    for cmd in Command:
        if cmd is not Command.CONTROL_MOTOR:
            value = p.SETTING_RANGE[cmd][2] if cmd in p.SETTING_RANGE else None
            assert len(p.encode_request(cmd, value)) == p.REQUEST_LENGTH[cmd]
