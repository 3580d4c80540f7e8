"""The ROS-free J60 driver core against the emulator over a python-can virtual bus."""
import math
import threading
import time
import uuid

import pytest

from spirob_hardware.j60.config import J60DriverConfig, TensionLimits
from spirob_hardware.j60.driver import DriverState, J60Driver, J60DriverError, Source
from spirob_hardware.j60.emulator import J60Emulator, MotorModelConfig

LSB_N = 80.0 / 65535 / 0.015  # one torque code in tension at the 15 mm winch


def make(channel, **overrides):
    # Generous watchdog and miss limit: the test host is shared and may stall the loop for a while.
    params = dict(channel=channel, loop_rate_hz=500.0, command_timeout_s=0.3, missed_reply_limit=25,
                  can_timeout_ms=250)
    params.update(overrides)
    return J60Driver(J60DriverConfig.from_mechanics(**params))


class Recorder:
    def __init__(self):
        self.reports = []
        self.lock = threading.Lock()

    def __call__(self, report):
        with self.lock:
            self.reports.append(report)

    def snapshot(self):
        with self.lock:
            return list(self.reports)


@pytest.fixture
def channel():
    return f"drv-{uuid.uuid4().hex[:8]}"


@pytest.fixture
def running(channel):
    """An active driver with its loop running against two emulated motors."""
    emulator = J60Emulator(channel, motor_ids=(1, 2)).start()
    driver = make(channel)
    driver.open()
    driver.activate()
    rec = Recorder()
    driver.start_loop(rec)
    yield emulator, driver, rec
    driver.close()
    emulator.stop()
    assert emulator.error is None


def wait_for(predicate, timeout=2.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


def test_config_defaults_come_from_mechanics_and_bad_values_are_named():
    cfg = J60DriverConfig.from_mechanics()
    assert (cfg.pretension_n, cfg.tension_max_n, cfg.winch_radius_m) == (0.5, 40.0, 0.015)
    assert cfg.tension_limit_n == pytest.approx(40.0)
    assert J60DriverConfig.from_mechanics(torque_max_nm=0.3).tension_limit_n == pytest.approx(20.0)
    for bad, match in [(dict(loop_rate_hz=2000.0), "500..1000"), (dict(motor_ids=(1, 1)), "distinct"),
                       (dict(directions=(1, 0)), "directions"), (dict(pretension_n=50.0), "pretension_n"),
                       (dict(can_timeout_ms=300), "can_timeout_ms"), (dict(winch_radius_m=math.nan), "winch_radius_m"),
                       (dict(status_layout="middle"), "status_layout"), (dict(bogus=1), "unknown")]:
        with pytest.raises(ValueError, match=match):
            J60DriverConfig.from_mechanics(**bad)


def test_limits_hold_on_the_wire():
    limits = TensionLimits(pretension_n=0.5, limit_n=40.0, winch_radius_m=0.015)
    assert limits.clamp(100.0) == (40.0, True) and limits.clamp(-3.0) == (0.5, True)
    assert limits.clamp(7.0) == (7.0, False)
    for direction in (1, -1):
        torque, tension = limits.on_wire(0.5, direction)
        assert tension >= 0.5 and tension - 0.5 < LSB_N and math.copysign(1, torque) == direction
        assert limits.on_wire(40.0, direction)[1] == pytest.approx(40.0, abs=LSB_N / 2)


def test_open_fails_clearly_when_a_motor_is_missing(channel):
    with J60Emulator(channel, motor_ids=(1,)):
        driver = make(channel)
        with pytest.raises(J60DriverError, match=r"motor 2 \(tendon_2\) did not answer GET_STATUS_WORD"):
            driver.open()
        assert driver.state is DriverState.CLOSED and driver.bus is None


def test_activate_arms_watchdog_enables_and_follows_commands(running):
    emulator, driver, rec = running
    assert all(emulator.motor(m).enabled and emulator.motor(m).can_timeout_ms == 250 for m in (1, 2))
    assert wait_for(lambda: len(rec.snapshot()) > 20)
    assert all(r.source is Source.HOLD for r in rec.snapshot())  # pretension before any command
    driver.set_command([12.0, 25.0], time.time())
    assert wait_for(lambda: abs(emulator.motor(2).tension - 25.0) < 1.0 and abs(emulator.motor(1).tension - 12.0) < 1.0)
    new = [r for r in rec.snapshot() if r.new_command]
    assert len(new) == 1 and new[0].publish
    assert new[0].applied_n == pytest.approx((12.0, 25.0), abs=LSB_N / 2)
    # The latest cycle with feedback (a cycle whose reply missed its slot on a loaded host reads NaN,
    # as CycleReport documents) measures the command.
    answered = [r for r in rec.snapshot() if all(math.isfinite(t) for t in r.tension_n)]
    assert answered and answered[-1].tension_n == pytest.approx((12.0, 25.0), abs=1.0)
    diag = {d.name: d for d in driver.diagnostics()}
    assert float(diag["j60_driver"].values["loop_rate_hz"]) > 0
    assert diag["j60_motor_1"].values["temperature_source"] == "MOTOR"


def test_limits_pretension_and_rejected_commands(running):
    emulator, driver, rec = running
    driver.set_command([100.0, -5.0], time.time())
    assert wait_for(lambda: any(r.new_command for r in rec.snapshot()))
    applied = next(r for r in rec.snapshot() if r.new_command).applied_n
    assert applied[0] == pytest.approx(40.0, abs=LSB_N) and 0.5 <= applied[1] < 0.5 + LSB_N
    assert driver.commands_limited == 1
    stamp = time.time()
    driver.set_command([1.0, 1.0], stamp)
    for bad, match in [([math.nan, 1.0], "non-finite"), ([1.0], "2 tensions"), ([1.0, 1.0], "out-of-order")]:
        with pytest.raises(ValueError, match=match):
            driver.set_command(bad, stamp - 1.0)
    assert driver.commands_rejected == 3 and "out-of-order" in driver.last_reject_reason
    assert wait_for(lambda: rec.snapshot()[-1].applied_n[0] < 2.0)  # the valid command still runs
    assert all(r.applied_n[0] <= 40.0 + LSB_N for r in rec.snapshot())


def test_stale_command_ramps_to_pretension(running):
    emulator, driver, rec = running
    driver.set_command([10.0, 10.0], time.time())
    assert wait_for(lambda: any(r.source is Source.STALE for r in rec.snapshot()), timeout=2.0)
    assert wait_for(lambda: rec.snapshot()[-1].applied_n[0] < 0.5 + LSB_N, timeout=2.0)
    stale = [r.applied_n[0] for r in rec.snapshot() if r.source is Source.STALE]
    assert stale[0] > 5.0 and all(b <= a + 1e-9 for a, b in zip(stale, stale[1:]))  # monotone ramp
    assert driver.state is DriverState.ACTIVE and emulator.motor(1).enabled


def test_missed_replies_fault_disables_and_reports(running):
    emulator, driver, rec = running
    driver.set_command([5.0, 5.0], time.time())
    assert wait_for(lambda: emulator.motor(2).tension > 3.0)
    emulator.motor(2).faults.no_reply = True
    assert wait_for(lambda: driver.state is DriverState.FAULT)
    assert "motor 2 (tendon_2) missed" in driver.fault_reason
    assert wait_for(lambda: not emulator.motor(1).enabled)  # the one still answering was disabled too
    assert wait_for(lambda: rec.snapshot()[-1].source is Source.DISABLED)
    assert rec.snapshot()[-1].applied_n == (0.0, 0.0) and rec.snapshot()[-1].publish
    diag = {d.name: d for d in driver.diagnostics()}
    assert diag["j60_driver"].level == 2 and "missed" in diag["j60_driver"].message
    assert int(diag["j60_motor_2"].values["missed_replies"]) > 25
    emulator.motor(2).faults.no_reply = False
    driver.deactivate()
    driver.activate()  # recovery: error reset + enable
    assert emulator.motor(2).enabled and driver.state is DriverState.ACTIVE


def test_over_temperature_status_faults(running):
    emulator, driver, rec = running
    emulator.motor(1).faults.over_temperature = True
    assert wait_for(lambda: driver.state is DriverState.FAULT)
    assert "MOTOR_OVER_TEMPERATURE" in driver.fault_reason and "raw" in driver.fault_reason
    driver.deactivate()
    with pytest.raises(J60DriverError, match="still reports MOTOR_OVER_TEMPERATURE"):
        driver.activate()
    assert wait_for(lambda: not emulator.motor(1).enabled and not emulator.motor(2).enabled)


def test_malformed_foreign_and_late_frames_are_counted_not_trusted(running):
    emulator, driver, rec = running
    driver.set_command([8.0, 8.0], time.time())
    counters = driver.bus.counters
    emulator.motor(1).faults.malformed_reply = True
    assert wait_for(lambda: counters.malformed >= 1)
    emulator.motor(1).faults.malformed_reply = False
    for i in range(20):
        emulator.send_raw(0x123, bytes([i]))
        emulator.send_raw(0x18FF50E5, b"\x00" * 8, is_extended_id=True)
    emulator.motor(2).faults.reply_delay_s = 0.004
    assert wait_for(lambda: counters.late >= 1)
    emulator.motor(2).faults.reply_delay_s = 0.0
    assert wait_for(lambda: counters.foreign >= 40)
    n = len(rec.snapshot())
    assert wait_for(lambda: len(rec.snapshot()) > n + 20 and all(fb is not None for fb in rec.snapshot()[-1].feedback))
    assert driver.state is DriverState.ACTIVE  # a few bad frames are no fault
    assert "CONTROL_MOTOR motor 1 reply" in counters.last_malformed
    assert all(abs(t) <= 40.0 for r in rec.snapshot() for t in r.tension_n if not math.isnan(t))


def test_deactivate_ramps_then_disables(running):
    emulator, driver, rec = running
    driver.set_command([20.0, 20.0], time.time())
    assert wait_for(lambda: emulator.motor(1).tension > 15.0)
    n = len(rec.snapshot())
    driver.deactivate()
    ramp = [r for r in rec.snapshot()[n:] if r.source is Source.RAMP_DOWN]
    assert ramp and ramp[0].applied_n[0] > 10.0 and ramp[-1].applied_n[0] < 0.5 + LSB_N
    assert all(b.applied_n[0] <= a.applied_n[0] + 1e-9 for a, b in zip(ramp, ramp[1:]))
    assert rec.snapshot()[-1].source is Source.DISABLED
    assert driver.state is DriverState.CONFIGURED
    assert wait_for(lambda: not emulator.motor(1).enabled and not emulator.motor(2).enabled)


def test_direction_minus_one_pulls_with_negative_torque(channel):
    models = {2: MotorModelConfig(pulling_direction=-1)}
    with J60Emulator(channel, models=models) as emulator:
        driver = make(channel, directions=(1, -1))
        driver.open()
        driver.activate()
        driver.start_loop()
        driver.set_command([3.0, 6.0], time.time())
        assert wait_for(lambda: abs(emulator.motor(2).tension - 6.0) < 0.5)
        assert emulator.motor(2).torque < 0
        driver.close()
        assert wait_for(lambda: not emulator.motor(2).enabled)


def test_motor_watchdog_trips_when_the_driver_stalls_and_activate_recovers(channel):
    with J60Emulator(channel) as emulator:
        driver = make(channel, can_timeout_ms=20)
        driver.open()
        driver.activate()
        driver.start_loop()
        time.sleep(0.05)
        driver.stop_loop()  # the host stalls: no more frames
        assert wait_for(lambda: not emulator.motor(1).enabled, timeout=0.5)
        driver.deactivate()
        driver.activate()
        assert "CAN_TIMEOUT" in driver.motors[0].cleared_at_activation
        assert emulator.motor(1).enabled and emulator.motor(2).enabled
        driver.close()
