"""The predictor node's ROS-free core (spirob_predictor.runtime.online): history on the checkpoint's
grid with resampling, validation, commands and plans, the prediction step, RViz markers.
The forecaster here is a stand-in that records its inputs (the code around it is under test);
the real-node tests use real checkpoints."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from spirob_description import default_robot, forward_kinematics, joint_names
from spirob_msgs_py.codecs import CodecError, decode_joint_state, encode_joint_state
from spirob_predictor.runtime.online import (OnlineConfig, OnlinePredictor, PredictionError, marker_specs,
                                     rejection_reason)

DT = 1.0 / 60.0
L = 4
N = 23


class RecordingForecaster:
    """dt, history_length, robot, steps/solver like a GenerativeForecaster; rollout returns the
    last configuration plus 0.001 * (sample + step), or NaN when told to."""

    def __init__(self, dt: float = DT, nan: bool = False) -> None:
        self.dt, self.history_length, self.robot = dt, L, default_robot()
        self.steps, self.solver, self.nan = 4, "euler", nan
        self.calls: list[dict] = []

    def rollout(self, q_hist, u_hist, u_future, n_samples, generator=None, steps=None, solver=None):
        self.calls.append({"q_hist": q_hist.clone(), "u_hist": u_hist.clone(), "u_future": u_future.clone(),
                           "steps": steps, "solver": solver})
        k, h = torch.arange(n_samples)[:, None, None], torch.arange(u_future.shape[0])[None, :, None]
        out = q_hist[-1].expand(n_samples, u_future.shape[0], N) + 0.001 * (k + h)
        return out * float("nan") if self.nan else out


def predictor(dt_input: float = DT, **config) -> OnlinePredictor:
    return OnlinePredictor(RecordingForecaster(), OnlineConfig(horizon_s=0.5, n_samples=3, **config))


def ramp(t: float) -> np.ndarray:
    """A configuration linear in time, so linear resampling must reproduce it exactly."""
    return 0.1 * t + 0.01 * np.arange(N)


def feed(core: OnlinePredictor, stamps) -> list:
    return [core.add_joint_state(float(s), ramp(float(s)), received_s=float(s)) for s in stamps]


@pytest.mark.parametrize("rate_hz, resampled", [(60.0, False), (20.0, True), (1000.0, True), (61.0, False)])
def test_history_lies_on_the_checkpoint_grid_whatever_the_input_rate(rate_hz, resampled):
    core = predictor()
    stamps = 100.0 + np.arange(int(rate_hz)) / rate_hz  # one second
    assert all(r is None for r in feed(core, stamps))
    h = core.history
    times = np.array(h.times)
    assert len(times) == L and h.ready  # bounded: only the newest L grid points
    # On the grid, but a grid point within 0.1 input interval of a sample is that sample.
    jitter_s = 0.1 * min(DT, 1.0 / rate_hz)
    np.testing.assert_allclose(np.diff(times), DT, atol=2 * jitter_s + 1e-9)
    assert times[-1] <= stamps[-1] and times[-1] > stamps[-1] - DT
    np.testing.assert_allclose(np.stack(h.positions), np.stack([ramp(t) for t in times]), atol=1e-9)
    assert h.resampling() == resampled
    assert ("resampling input at" in h.note()) == resampled
    if resampled:
        assert f"{rate_hz:.1f} Hz" in h.note()


def test_same_rate_input_passes_through_unchanged():
    core = predictor()
    stamps = 5.0 + np.arange(10) * DT
    feed(core, stamps)
    np.testing.assert_allclose(np.array(core.history.times), stamps[-L:], atol=1e-12)


def test_a_gap_after_the_first_sample_is_no_input_rate():
    """A camera's first frame, a pause, then frames at the checkpoint's rate whose phase moved
    (a sim that skipped part of a step): one long interval is no rate to resample at, so the
    newest history point is still an observation (the e2e camera test's case)."""
    core = predictor()
    stamps = np.concatenate([[5.0], 5.0 + 18 * DT + DT / 3 + np.arange(L + 2) * DT])
    for stamp in stamps:
        assert feed(core, [stamp]) == [None]
        assert core.history.times[-1] == pytest.approx(stamp, abs=1e-12)  # the newest point is the sample
    assert not core.history.resampling() and core.history.ready
    np.testing.assert_allclose(np.array(core.history.times)[-L:], stamps[-L:], atol=1e-12)


@pytest.mark.parametrize("jump", [DT / 3, -DT / 3, 2 * DT + DT / 3])
def test_same_rate_input_whose_phase_jumps_keeps_its_newest_sample_on_a_uniform_grid(jump):
    """A source that skips part of a step (a sim catching up under load): the grid moves onto
    the new samples, so the newest history point (the ensemble's stamp) is an observation."""
    core = predictor()
    stamps = np.concatenate([5.0 + np.arange(8) * DT, 5.0 + 7 * DT + jump + np.arange(1, 4) * DT])
    assert all(r is None for r in feed(core, stamps))
    times = np.array(core.history.times)
    assert core.history.ready and core.history.rephased == 1
    np.testing.assert_allclose(times, stamps[-1] - DT * np.arange(L - 1, -1, -1), atol=1e-12)  # the new phase
    np.testing.assert_allclose(times[-3:], stamps[-3:], atol=1e-12)  # the samples after the jump, unchanged
    np.testing.assert_allclose(np.stack(core.history.positions), np.stack([ramp(t) for t in times]), atol=1e-9)


def test_out_of_order_and_repeated_stamps_are_rejected_and_leave_the_history_alone():
    core = predictor()
    feed(core, 1.0 + np.arange(6) * DT)
    before = (list(core.history.times), [p.copy() for p in core.history.positions])
    assert core.add_joint_state(1.0 + 5 * DT, ramp(0.0) + 1.0, 0.0) == "repeated_stamp"
    assert core.add_joint_state(1.0 + 2 * DT, ramp(0.0) + 1.0, 0.0) == "out_of_order"
    assert list(core.history.times) == before[0]
    assert all(np.array_equal(a, b) for a, b in zip(core.history.positions, before[1]))
    assert core.status().rejected == {"repeated_stamp": 1, "out_of_order": 1}


def test_a_gap_resets_the_history_and_it_refills_from_the_new_samples_only():
    core = predictor()
    feed(core, 1.0 + np.arange(6) * DT)
    feed(core, [1.0 + 5 * DT + 0.5])  # 0.5 s pause > 2.5 dt
    status = core.status()
    assert status.resets == {"gap": 1} and "0.500 s" in status.last_reset
    assert status.history == f"filling 1/{L}" and core.query() is None
    feed(core, 1.0 + 5 * DT + 0.5 + np.arange(1, L) * DT)
    assert core.history.ready and min(core.history.times) >= 1.0 + 5 * DT + 0.5 - 1e-9


def test_a_jump_back_in_time_restarts_the_history():
    core = predictor()
    feed(core, 50.0 + np.arange(6) * DT)
    assert feed(core, [10.0]) == [None]
    assert core.status().resets == {"clock_jump_back": 1} and list(core.history.times) == [10.0]


def test_an_explicit_max_gap_is_used():
    core = predictor(max_gap_s=0.1)
    feed(core, [0.0, 0.09, 0.2])
    assert core.status().resets == {"gap": 1}


def test_invalid_values_never_enter_the_history():
    core = predictor()
    feed(core, 1.0 + np.arange(3) * DT)
    bad = ramp(0.0)
    bad[3] = np.nan
    assert core.add_joint_state(2.0, bad, 0.0) == "non_finite"
    assert core.add_joint_state(2.0, ramp(0.0)[:5], 0.0) == "wrong_count"
    assert core.add_joint_state(float("inf"), ramp(0.0), 0.0) == "non_finite"
    assert len(core.history.times) == 3 and core.status().rejected == {"non_finite": 2, "wrong_count": 1}


@pytest.mark.parametrize("names, values, reason", [
    (joint_names(23), [0.0] * 22 + [float("nan")], "non_finite"),
    (joint_names(23), [0.0] * 23 + [float("inf")], "malformed"),  # 24 values for 23 names
    (joint_names(22), [0.0] * 22, "wrong_count"),
    (joint_names(22) + ["elbow"], [0.0] * 23, "unknown_names"),
])
def test_codec_refusals_are_classified(names, values, reason):
    class Msg:  # a JointState-shaped object; encode_joint_state refuses such content
        name, position, velocity = names, values, []

        class header:
            class stamp:
                sec, nanosec = 1, 0

    with pytest.raises(CodecError) as err:
        decode_joint_state(Msg, joint_names(23))
    assert rejection_reason(Msg.name, joint_names(23), err.value) == reason
    assert decode_joint_state(encode_joint_state(1.0, joint_names(23), [0.0] * 23), joint_names(23)).stamp_s == 1.0


def ready_core(**config) -> tuple[OnlinePredictor, np.ndarray]:
    core = predictor(**config)
    stamps = 10.0 + np.arange(8) * DT
    feed(core, stamps)
    return core, np.array(core.history.times)


def test_without_commands_there_is_no_query_and_status_says_why():
    core, _ = ready_core()
    assert core.query() is None
    assert "no tendon_command" in core.status().waiting_for
    core.add_command(100.0, np.array([1.0, 1.0]))  # only after the history: none in force at its start
    assert core.query() is None and "start of the history" in core.status().waiting_for


def test_commands_are_held_zero_order_and_the_last_one_over_a_horizon_without_plan():
    core, grid = ready_core()
    for i, stamp in enumerate(9.0 + np.arange(200) * DT / 2):  # 120 Hz commands, value = index / 10 N
        if stamp <= grid[-1] + 1e-9:
            core.add_command(float(stamp), np.array([i, 2 * i], float) / 10)
    query = core.query()
    stamps = 9.0 + np.arange(200) * DT / 2
    expected = [np.searchsorted(stamps, t + 1e-9, side="right") - 1 for t in grid - DT]  # stamps within 1 ns are equal
    np.testing.assert_allclose(query.u_hist[:, 0], np.array(expected) / 10)
    last = np.searchsorted(stamps, grid[-1] + 1e-9, side="right") - 1
    np.testing.assert_allclose(query.u_future[:, 0], last / 10)  # held over the whole horizon
    assert query.plan_steps == 0 and query.u_future.shape == (core.horizon_steps, 2)
    assert query.stamp_s == grid[-1] and "holding the last command" in core.status().plan


def test_the_plan_supplies_the_future_and_its_last_value_is_held_past_its_end():
    core, grid = ready_core()
    core.add_command(9.0, np.array([1.0, 1.0]))
    core.add_plan(grid[-1], np.array([0.0, 0.1, 0.2]), np.array([[2.0, 0.0], [3.0, 0.0], [4.0, 0.0]]))
    query = core.query()
    offsets = np.arange(core.horizon_steps) * DT
    expected = np.select([offsets < 0.1 - 1e-9, offsets < 0.2 - 1e-9], [2.0, 3.0], 4.0)
    np.testing.assert_allclose(query.u_future[:, 0], expected)
    assert query.plan_steps == core.horizon_steps


def test_a_stale_plan_is_ignored():
    core, grid = ready_core()
    core.add_plan(5.0, np.array([0.0, 0.1]), np.array([[9.0, 9.0], [9.0, 9.0]]))
    core.add_command(9.0, np.array([1.0, 2.0]))
    query = core.query()
    assert query.plan_steps == 0 and (query.u_future == [1.0, 2.0]).all()


def test_command_buffers_stay_bounded_under_a_flood():
    core, grid = ready_core()
    for stamp in 9.0 + np.arange(20000) * 1e-3:
        core.add_command(float(stamp), np.array([1.0, 1.0]))
    assert len(core.commands.stamps) <= 1.0 * 1000 + (L + 2) * DT * 1000 + 2
    assert core.add_command(28.5, np.array([0.0, 0.0])) == "command_out_of_order"


def test_predict_conditions_on_the_query_and_returns_positions_by_forward_kinematics():
    core, grid = ready_core()
    core.add_command(9.0, np.array([1.0, 1.0]))
    query = core.query()
    prediction = core.predict(query)
    h = core.horizon_steps
    assert h == 30 and prediction.angles.shape == (3, h, N) and prediction.positions.shape == (3, h, N, 2)
    np.testing.assert_allclose(prediction.times, np.arange(1, h + 1) * DT)
    np.testing.assert_allclose(prediction.positions, forward_kinematics(prediction.angles.astype(float)), atol=1e-6)
    call = core.forecaster.calls[-1]
    np.testing.assert_allclose(call["q_hist"].numpy(), np.stack([ramp(t) for t in grid]), atol=1e-6)
    assert (call["steps"], call["solver"]) == (4, "euler") and prediction.stamp_s == grid[-1]


def test_steps_and_solver_override_the_checkpoint():
    core = OnlinePredictor(RecordingForecaster(), OnlineConfig(horizon_s=0.1, n_samples=2), steps=8, solver="midpoint")
    assert core.sampling == {"steps": 8, "solver": "midpoint"}
    with pytest.raises(ValueError, match="'rk4'"):
        OnlinePredictor(RecordingForecaster(), OnlineConfig(), solver="rk4")


def test_non_finite_samples_are_refused():
    core = OnlinePredictor(RecordingForecaster(nan=True), OnlineConfig(horizon_s=0.1, n_samples=2))
    feed(core, 1.0 + np.arange(L) * DT)
    core.add_command(0.0, np.array([1.0, 1.0]))
    with pytest.raises(PredictionError, match="non-finite"):
        core.predict(core.query())


@pytest.mark.parametrize("field, value", [("horizon_s", 0.0), ("n_samples", 1), ("max_gap_s", -1.0),
                                          ("rate_tolerance", 0.7)])
def test_config_refuses_bad_values_and_names_them(field, value):
    with pytest.raises(ValueError, match=str(value)):
        OnlineConfig(**{field: value})


def test_markers_show_tip_paths_mean_bodies_and_the_tip_spread():
    core, _ = ready_core()
    core.add_command(9.0, np.array([1.0, 1.0]))
    prediction = core.predict(core.query())
    specs = marker_specs(prediction, at_s=(0.1, 0.5, 9.0), n_paths=2)
    by_ns = {ns: [s for s in specs if s.ns == ns] for ns in ("tip_paths", "mean_body", "tip_spread")}
    assert [len(v) for v in by_ns.values()] == [2, 2, 2]  # 9 s means the horizon's end (0.5 s)
    np.testing.assert_allclose(by_ns["tip_paths"][0].points, prediction.positions[0, :, -1])
    step = int(np.argmin(np.abs(prediction.times - 0.5)))
    np.testing.assert_allclose(by_ns["mean_body"][1].points, prediction.positions[:, step].mean(0), atol=1e-6)
    tip = prediction.positions[:, step, -1].astype(float)
    ellipse = by_ns["tip_spread"][1]
    eig = np.linalg.eigvalsh(np.cov(tip, rowvar=False))
    np.testing.assert_allclose(sorted(ellipse.axes), 2 * np.sqrt(4.605 * np.maximum(eig, 0) + 4.605e-8), rtol=1e-5)
    np.testing.assert_allclose(ellipse.center, tip.mean(0), atol=1e-7)


def test_commands_outside_the_tension_limits_are_rejected_by_reason():
    """0 to tension_max_n of the description's mechanics (40 N), as the sim enforces; NaN is the codec's."""
    core, grid = ready_core()
    assert core.tension_max_n == 40.0
    assert core.add_command(9.0, np.array([-5.0, 1.0])) == "command_out_of_range"
    assert core.add_command(9.0, np.array([1.0, 100.0])) == "command_out_of_range"
    assert core.add_plan(9.0, np.array([0.0, 0.1]), np.array([[1.0, 1.0], [41.0, 1.0]])) == "plan_out_of_range"
    assert core.query() is None and not core.commands.stamps and core.commands.plan is None
    assert core.add_command(9.0, np.array([0.0, 40.0])) is None  # the limits themselves are valid
    assert core.status().rejected == {"command_out_of_range": 2, "plan_out_of_range": 1}
    assert core.query() is not None


def clocked_core(joint_lag_s: float, command_lag_s: float, seconds: float = 3.0, start: float = 1000.0):
    """Joint states and commands at 60 Hz for `seconds`, received on the node's clock `now`;
    each stream's stamps lag `now` by its own amount (clocks of two publishers that disagree)."""
    core = predictor()
    for i in range(int(seconds * 60)):
        now = start + i * DT
        core.add_command(now - command_lag_s, np.array([(1.0 + i) / 10, 0.0]), clock_s=now)  # value = index / 10
        stamp = now - joint_lag_s
        core.add_joint_state(stamp, ramp(stamp), received_s=now, clock_s=now)
    return core


def test_a_clock_offset_between_the_publishers_is_measured_and_applied():
    """The issue's stall: sim stamps 1.3 s behind the wall clock, commands on it. Without the
    offset no command is in force at the start of the history (commands are kept ~1 s)."""
    core = clocked_core(joint_lag_s=1.3, command_lag_s=0.002)
    status = core.status()
    assert status.waiting_for == "" and status.offset_s == pytest.approx(1.298, abs=1e-6)
    assert "offset +1.298 s applied" in status.clock
    query = core.query()
    # The command sent at wall time W applies at joint-state time W - 1.3: the one sent with the
    # newest joint state is the newest in force (index 179 -> value 18 N).
    assert query.u_future[0, 0] == pytest.approx(18.0)
    np.testing.assert_allclose(query.u_hist[:, 0], (180.0 - np.arange(L, 0, -1)) / 10)


def test_streams_on_one_clock_are_aligned_as_stamped():
    core = clocked_core(joint_lag_s=0.004, command_lag_s=0.001)
    status = core.status()
    assert status.offset_s == 0.0 and "aligned as stamped" in status.clock
    # As stamped: the newest command (stamped 3 ms after the newest joint state) is not yet in force.
    assert core.query().u_future[0, 0] == pytest.approx(17.9)


def test_without_clock_measurements_nothing_is_applied_and_the_stall_is_explained():
    core = predictor()
    for i in range(180):
        stamp = 1000.0 + i * DT
        core.add_command(stamp, np.array([1.0, 0.0]))
        core.add_joint_state(stamp - 1.3, ramp(stamp), received_s=stamp)
    status = core.status()
    assert core.query() is None and status.clock == "not measured yet"
    assert status.waiting_for.startswith("no tendon_command in force at the start of the history (the oldest kept")


def test_predicts_again_within_one_history_length_once_the_inputs_are_consistent():
    """Commands with absurd stamps (1000 s ahead) first; once they are sent on the joint states'
    clock, the new lag replaces the old within a window and the query comes back."""
    core = predictor(offset_window=16)
    now, resumed_after = 1000.0, None
    for i in range(240):
        now += DT
        ahead = 1000.0 if i < 120 else 0.0
        core.add_command(now + ahead, np.array([2.0, 2.0]), clock_s=now)
        core.add_joint_state(now, ramp(now), received_s=now, clock_s=now)
        if i >= 120 and resumed_after is None and core.query() is not None:
            resumed_after = (i - 120) * DT
    # The track restarts on the jump back (> clock_jump_s); then L grid points of new commands.
    assert resumed_after is not None and resumed_after <= L * DT + 1e-9


def test_state_changes_are_logged_once_and_throttled():
    core = predictor(log_interval_s=2.0)
    assert core.events(0.0) == ["state: not predicting: waiting for joint states"]
    assert core.events(0.5) == []  # unchanged
    feed(core, 10.0 + np.arange(2) * DT)
    assert core.events(1.0) == []  # "filling 2/4": changed, but within the interval: held back
    assert core.events(2.5) == ["state: not predicting: filling 2/4"]
    feed(core, 10.0 + np.arange(2, 8) * DT)
    core.add_command(9.0, np.array([1.0, 1.0]))
    assert core.events(2.6) == []
    assert core.events(5.0) == ["state: predicting"]
    feed(core, [20.0])  # a gap: reset, filling again
    lines = core.events(7.5)
    assert lines[0].startswith("history reset (1 since the last line; the last: gap: ")
    assert lines[1] == "state: not predicting: filling 1/4"
    assert core.events(9.9) == [] and core.events(20.0) == []


def test_ensembles_made_between_two_samples_of_the_state_are_logged():
    """A loaded host: the inputs resume, the predictor samples, and they stall again before the
    next diagnostics update; the log still says the predictor resumed, and how often."""
    core = predictor(log_interval_s=0.0)
    feed(core, 10.0 + np.arange(2) * DT)
    assert core.events(10.0) == ["state: not predicting: filling 2/4"]
    feed(core, 10.0 + np.arange(2, 8) * DT)
    core.add_command(9.0, np.array([1.0, 1.0]))
    core.predict(core.query())
    core.predict(core.query())
    stalled = core.history.received[-1] + 3.0
    assert core.events(stalled) == ["state: predicting (2 ensemble(s) since the last line)",
                                    "state: not predicting: no joint states for 3.0 s"]
    core.predict(core.query())  # the same stall on both samples of the state: still logged
    assert core.events(stalled + 1.0) == ["state: predicting (1 ensemble(s) since the last line)",
                                          "state: not predicting: no joint states for 4.0 s"]
    assert core.events(stalled + 2.0) == []


def test_ensembles_while_the_log_says_predicting_need_no_line():
    core = predictor(log_interval_s=0.0)
    feed(core, 10.0 + np.arange(8) * DT)
    core.add_command(9.0, np.array([1.0, 1.0]))
    now = core.history.received[-1]
    assert core.events(now) == ["state: predicting"]
    core.predict(core.query())
    assert core.events(now + 0.01) == []
    assert core.events(now + 3.0) == ["state: not predicting: no joint states for 3.0 s"]


def test_late_bursts_of_a_busy_node_are_not_read_as_a_clock_offset():
    """While the node samples (0.7 s), messages wait; joint states (deep queue) then arrive all
    at once with lags from 0.7 s down to 0, commands (shallow queue) only the newest few: the
    transport floor of both is ~0, so no offset."""
    core = predictor()
    now = 1000.0
    for cycle in range(8):
        stall = [now + i * DT for i in range(42)]  # 0.7 s of messages sent during a stall
        now = stall[-1] + DT
        for stamp in stall:  # all taken at `now`
            core.add_joint_state(stamp, ramp(stamp), received_s=now, clock_s=now)
        for stamp in stall[-10:]:
            core.add_command(stamp, np.array([1.0, 1.0]), clock_s=now)
    status = core.status()
    assert status.offset_s == 0.0 and "aligned as stamped" in status.clock, status.clock


def test_a_few_lost_samples_are_bridged_not_a_reset():
    """Under load DDS can lose a few joint states: up to bridge_s (0.2 s) is interpolated over
    and counted; a longer pause still resets."""
    core = predictor()
    feed(core, 1.0 + np.arange(10) * DT)
    feed(core, 1.0 + np.arange(16, 20) * DT)  # 6 samples (0.1 s) lost
    status = core.status()
    assert status.resets == {} and status.bridged == 1 and core.history.ready
    np.testing.assert_allclose(np.stack(core.history.positions), np.stack([ramp(t) for t in core.history.times]),
                               atol=1e-12)  # the ramp is linear: the interpolation is exact
    feed(core, [1.0 + 19 * DT + 0.25])
    assert core.status().resets == {"gap": 1}


def test_a_queueing_lag_below_the_tolerance_is_no_clock_offset():
    """A node that cannot keep up reads its deep joint-state queue ~0.3 s late, its shallow
    command queue fresh: the stamps (one clock) stay authoritative."""
    status = clocked_core(joint_lag_s=0.3, command_lag_s=0.002).status()
    assert status.offset_s == 0.0 and "aligned as stamped" in status.clock and status.waiting_for == ""


def test_joint_states_that_stop_are_named_as_the_reason():
    core, grid = ready_core()
    core.add_command(9.0, np.array([1.0, 1.0]))
    received = core.history.received[-1]
    assert core.status(received + 0.01).waiting_for == ""
    assert core.status(received + 3.0).waiting_for == "no joint states for 3.0 s"
    assert core.events(received + 3.0) == ["state: not predicting: no joint states for 3.0 s"]
