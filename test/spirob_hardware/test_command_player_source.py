"""The command player's ROS-free core: CSV validation, schedule timing, plans."""
import numpy as np
import pytest

from spirob_description import get_profile
from spirob_hardware.command_source import (CommandSchedule, CommandScheduleConfig, TensionTable,
                                            load_tension_csv)


def write_csv(tmp_path, text):
    path = tmp_path / "cmd.csv"
    path.write_text(text)
    return path


def test_csv_is_read_and_interpolated_linearly(tmp_path):
    table = load_tension_csv(write_csv(tmp_path, "t,tension_1,tension_2\n# comment\n0,1,1\n2,5,1\n4,5,3\n"))
    assert table.duration_s == 4.0
    np.testing.assert_allclose(table([0.0, 1.0, 3.0, 9.0]), [[1, 1], [3, 1], [5, 2], [5, 3]])


@pytest.mark.parametrize("text, words", [
    ("", "empty file"),
    ("time,a,b\n0,1,1\n1,1,1\n", "header must be"),
    ("t,tension_1,tension_2\n0,1,1\n1,1\n", "row 3 has 2 columns"),
    ("t,tension_1,tension_2\n0,1,1\n1,x,1\n", "row 3 is not numeric"),
    ("t,tension_1,tension_2\n0,1,1\n1,nan,1\n", "non-finite value in row 2"),
    ("t,tension_1,tension_2\n0,1,1\n0,2,1\n", "times must increase strictly"),
    ("t,tension_1,tension_2\n0,1,1\n1,-2,1\n", "must be >= 0 N"),
    ("t,tension_1,tension_2\n0,1,1\n", "at least 2 keyframes"),
])
def test_bad_csv_is_refused_with_the_reason(tmp_path, text, words):
    with pytest.raises(ValueError, match=words):
        load_tension_csv(write_csv(tmp_path, text))


def test_missing_csv_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_tension_csv(tmp_path / "nope.csv")


def test_schedule_holds_first_value_during_delay_then_plays_then_holds():
    profile = get_profile("hw_test_1")
    sched = CommandSchedule.from_params("hw_test_1", "", CommandScheduleConfig(start_delay_s=1.5))
    elapsed = np.array([0.0, 1.0, 1.5, 4.0, 11.5, 30.0])
    np.testing.assert_allclose(sched.tensions(elapsed), profile(np.array([0, 0, 0, 2.5, 10.0, 10.0])))
    assert not sched.finished(11.0) and sched.finished(11.5)


def test_looping_schedule_wraps_and_plan_follows_the_schedule():
    table = TensionTable(np.array([0.0, 1.0, 2.0]), np.array([[0.0, 1.0], [2.0, 1.0], [4.0, 1.0]]), "ramp")
    sched = CommandSchedule(table, table.duration_s, CommandScheduleConfig(rate_hz=10, horizon_s=1.0, loop=True), "ramp")
    times, tensions = sched.plan(1.5)
    assert times.shape == (11,) and tensions.shape == (11, 2)
    np.testing.assert_allclose(times, np.arange(11) / 10)
    np.testing.assert_allclose(tensions[:, 0], 2.0 * np.mod(1.5 + times, 2.0))
    assert not sched.finished(100.0)


@pytest.mark.parametrize("kwargs, words", [
    ({"rate_hz": 0}, "rate_hz"), ({"horizon_s": -1}, "horizon_s"), ({"start_delay_s": float("nan")}, "start_delay_s"),
])
def test_bad_schedule_config_names_the_value(kwargs, words):
    with pytest.raises(ValueError, match=words):
        CommandScheduleConfig(**kwargs)


def test_profile_or_csv_is_required():
    with pytest.raises(ValueError, match="exactly one"):
        CommandSchedule.from_params("", "", CommandScheduleConfig())
    with pytest.raises(KeyError, match="unknown command profile"):
        CommandSchedule.from_params("nope", "", CommandScheduleConfig())
