"""The sim node's ROS-free policies: command hold then linear decay to the pretension, wall-clock
step pacing with a catch-up limit, and the parameter config's checks."""
import numpy as np
import pytest

from spirob_sim.sim_runtime import (COMMANDED, DECAYING, PRETENSION, WAITING, CommandHold, CommandHoldConfig,
                                    SimNodeConfig, StepPacer)

PRE = 0.5


def make_hold(timeout_s=0.5, decay_time_s=1.0, initial=(PRE, PRE)):
    return CommandHold(CommandHoldConfig(PRE, timeout_s, decay_time_s), initial)


def test_initial_tensions_hold_until_a_command_then_the_command_holds_until_the_timeout():
    hold = make_hold(initial=(3.0, PRE))
    out = hold.at(0.2)
    assert out.state == WAITING and not out.stale and np.array_equal(out.tensions_n, [3.0, PRE])
    hold.receive(1.0, [4.0, 1.0])
    for t in (1.0, 1.25, 1.5):  # zero-order hold up to and including the timeout
        out = hold.at(t)
        assert out.state == COMMANDED and not out.stale
        assert np.array_equal(out.tensions_n, [4.0, 1.0])
        assert out.age_s == pytest.approx(t - 1.0)


def test_a_stale_command_ramps_linearly_to_the_pretension_then_stays_there():
    hold = make_hold(timeout_s=0.5, decay_time_s=1.0)
    hold.receive(2.0, [4.5, 0.0])  # one above, one below the pretension
    quarter = hold.at(2.0 + 0.5 + 0.25)
    assert quarter.state == DECAYING and quarter.stale
    np.testing.assert_allclose(quarter.tensions_n, [4.5 - 4.0 * 0.25, 0.0 + 0.5 * 0.25])
    later = hold.at(2.0 + 0.5 + 0.75)
    assert np.all(np.abs(later.tensions_n - PRE) < np.abs(quarter.tensions_n - PRE))  # monotone approach
    for t in (3.5, 10.0):
        out = hold.at(t)
        assert out.state == PRETENSION and out.stale and np.array_equal(out.tensions_n, [PRE, PRE])
    hold.receive(10.0, [2.0, 2.0])  # a fresh command ends the decay at once
    assert hold.at(10.1).state == COMMANDED and np.array_equal(hold.at(10.1).tensions_n, [2.0, 2.0])
    assert hold.received == 2


def test_without_waiting_commands_the_initial_curl_tensions_decay_too_and_zero_decay_jumps():
    waiting = make_hold(initial=(3.0, PRE)).at(0.9)
    assert waiting.state == DECAYING and 0.5 < waiting.tensions_n[0] < 3.0
    jump = make_hold(decay_time_s=0.0)
    jump.receive(0.0, [3.0, 3.0])
    assert jump.at(0.5).state == COMMANDED and jump.at(0.5 + 1e-9).state == PRETENSION


@pytest.mark.parametrize("kwargs, shown", [({"timeout_s": 0.0}, "0.0"), ({"decay_time_s": -1.0}, "-1.0"),
                                           ({"pretension_n": float("nan")}, "nan")])
def test_hold_config_refuses_bad_values_and_shows_them(kwargs, shown):
    with pytest.raises(ValueError, match=shown):
        CommandHoldConfig(**{"pretension_n": PRE, **kwargs})


def test_hold_refuses_non_finite_or_misshaped_tensions():
    hold = make_hold()
    for bad in ([np.nan, 1.0], [1.0], [1.0, 2.0, 3.0]):
        with pytest.raises(ValueError, match="2 finite values"):
            hold.receive(0.0, bad)
    assert hold.received == 0


def test_pacer_follows_the_wall_clock_times_the_real_time_factor():
    dt = 1 / 60
    pacer = StepPacer(dt, 1.0)
    assert pacer.due(100.0) == 0  # starts the clock
    assert pacer.due(100.0 + 2.5 * dt) == 2
    assert pacer.due(100.0 + 3.0 * dt) == 1
    assert pacer.due(100.0 + 3.5 * dt) == 0
    assert pacer.steps == 3 and pacer.dropped == 0
    double = StepPacer(dt, 2.0)
    double.due(0.0)
    assert double.due(dt) == 2 and double.tick_period_s == pytest.approx(dt / 2)


def test_pacer_drops_a_backlog_beyond_the_catch_up_limit_and_re_anchors():
    dt = 0.01
    pacer = StepPacer(dt, 1.0, max_steps_per_tick=4)
    pacer.due(0.0)
    assert pacer.due(0.105) == 4 and pacer.dropped == 6  # 10 due, 4 run
    assert pacer.due(0.105 + 0.0201) == 2  # follows the wall clock again from the late tick
    assert pacer.steps == 6


def test_pacer_catches_up_a_stall_and_stamps_follow_the_wall_clock_after_a_longer_one():
    """Issue 11: stamps of a sim that cannot keep up must not drift behind the wall clock."""
    dt = 1 / 60
    pacer = SimNodeConfig().pacer(dt)
    assert pacer.max_steps_per_tick == 30 and pacer.stamps_follow_wall
    pacer.due(1000.0)
    assert pacer.due(1000.0 + 0.4) == 24 and pacer.dropped == 0  # a 0.4-s stall: every step run
    assert pacer.stamp(1000.0, 24 * dt) == pytest.approx(1000.4)
    wall = 1000.0 + 2.4  # a 2-s stall: 0.5 s run, 1.5 s skipped
    assert pacer.due(wall) == 30 and pacer.skipped_s == pytest.approx(90 * dt)
    assert pacer.report().startswith("behind real time: 1.500 s of simulation skipped since the last report (stamps")
    assert pacer.report() == ""
    t = pacer.steps * dt
    assert pacer.stamp(1000.0, t) == pytest.approx(wall, abs=dt)  # on the wall clock, not 1.5 s behind
    for k in range(1, 61):  # and it stays there
        pacer.due(wall + k * dt + 1e-6)
    assert pacer.stamp(1000.0, pacer.steps * dt) == pytest.approx(wall + 1.0, abs=dt)
    clock = SimNodeConfig(publish_clock=True).pacer(dt)  # /clock: the time reached
    clock.due(0.0)
    clock.due(2.0)
    assert clock.stamp(0.0, clock.steps * dt) == pytest.approx(0.5) and clock.skipped_s == pytest.approx(1.5)


def test_pacer_as_fast_as_possible_runs_a_full_batch_every_tick():
    pacer = StepPacer(1 / 60, 0.0, max_steps_per_tick=3)
    assert [pacer.due(0.0), pacer.due(0.0)] == [3, 3] and pacer.tick_period_s == pytest.approx(1e-3)


@pytest.mark.parametrize("args, shown", [((0.0, 1.0), "dt_s"), ((0.01, -1.0), "-1.0"), ((0.01, 1.0, 0), "0")])
def test_pacer_refuses_bad_arguments(args, shown):
    with pytest.raises(ValueError, match=shown):
        StepPacer(*args)


def test_sim_node_config_checks_and_camera_decimation():
    config = SimNodeConfig(initial_q=None, initial_tensions=[3, 0.5])  # YAML [] -> None; ints -> floats
    assert config.initial_q == () and config.initial_tensions == (3.0, 0.5)
    assert config.settle_time_s(0.25) == 3.0 and SimNodeConfig().settle_time_s(0.25) == 0.25  # curl needs time
    assert SimNodeConfig(settle_s=1.0, initial_tensions=[3, 0.5]).settle_time_s(0.25) == 1.0
    assert config.camera_every(60.0) == 3 and SimNodeConfig(camera_rate_hz=60.0).camera_every(60.0) == 1
    with pytest.raises(ValueError, match="120"):
        SimNodeConfig(camera_rate_hz=120.0).camera_every(60.0)
    for bad, shown in (({"initial_tensions": [1.0, 2.0, 3.0]}, "initial_tensions"),
                       ({"real_time_factor": -0.5}, "-0.5"), ({"diagnostics_period_s": 0.0}, "diagnostics"),
                       ({"settle_s": float("inf")}, "inf"), ({"max_catch_up_s": 0.0}, "max_catch_up_s")):
        with pytest.raises(ValueError, match=shown):
            SimNodeConfig(**bad)


def test_a_retimed_pacer_carries_on_from_the_old_one():
    """A live real_time_factor change: counts, skipped and start-up time carry over."""
    dt = 1 / 60
    old = SimNodeConfig().pacer(dt, created_wall_s=9.5)
    old.due(10.0)
    old.steps, old.dropped = 600, 90
    pacer = old.retimed(2.0)
    assert pacer.due(50.0) == 0 and pacer.due(50.0 + dt) == 2
    assert pacer.stamp(0.0, pacer.steps * dt) == pytest.approx((602 + 90) * dt + 0.5) and pacer.report() == ""


def test_stamps_include_the_wait_before_the_first_tick():
    """The node takes its stamp origin (system time) at start; its first tick may come seconds
    later under load: stamps must not lag the wall clock by that wait for the whole run."""
    dt = 1 / 60
    pacer = SimNodeConfig().pacer(dt, created_wall_s=100.0)
    pacer.due(100.8)  # first tick 0.8 s after the origin
    pacer.due(100.8 + 6 * dt + 1e-9)
    assert pacer.stamp(5000.0, pacer.steps * dt) == pytest.approx(5000.0 + 0.8 + 6 * dt)
    fixed = SimNodeConfig(start_time_s=5000.0).pacer(dt, created_wall_s=100.0)  # explicit stamps: as given
    fixed.due(100.8)
    assert not fixed.stamps_follow_wall and fixed.stamp(5000.0, 0.1) == 5000.1


@pytest.mark.parametrize("slowdown", [0.5, 2.5, 8.0])
def test_a_starved_sim_publishes_stamps_near_the_wall_clock(slowdown):
    """Each step takes `slowdown` x its interval of wall time (above 1: a starved process, 13 ms a
    step seen under load against 1.7 ms idle). The steps are asked for one at a time, so what is
    published is never stamped more than the catch-up limit and one step behind its wall time
    (asked for per tick, a 30-step tick of 8x steps ends 4.5 s behind)."""
    dt = 1 / 60
    pacer = SimNodeConfig().pacer(dt)
    wall, sim_t, lags = [1000.0], [0.0], []

    def step():
        wall[0] += slowdown * dt
        sim_t[0] += dt
        lags.append(wall[0] - pacer.stamp(1000.0, sim_t[0]))

    pacer.due(wall[0])
    while wall[0] < 1030.0:
        assert pacer.run_tick(lambda: wall[0], step) <= pacer.max_steps_per_tick
        wall[0] += 1e-3  # the executor's turn-around between ticks
    assert pacer.steps * dt == pytest.approx(sim_t[0])
    assert max(lags[-200:]) <= 0.5 + slowdown * dt + 2e-3
    if slowdown > 1:
        assert pacer.dropped > 0  # skipped, not lagging
        assert pacer.skipped_s + sim_t[0] == pytest.approx(wall[0] - 1000.0, abs=0.5 + slowdown * dt)
    else:
        assert pacer.dropped == 0 and max(lags) <= slowdown * dt + 2e-3  # keeps real time, no lag
