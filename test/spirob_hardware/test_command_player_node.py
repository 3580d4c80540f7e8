"""The command_player node over DDS: the commands are the profile's values on the node's clock,
the plans agree with the commands that follow, bad parameters exit with code 2."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from ros_helpers import NodeProcess, TestNode, run_node, status_values
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from spirob_description import get_profile
from spirob_msgs_py.codecs import decode_command_plan, decode_tendon_command
from spirob_msgs_py.qos import command_qos, latched_qos

RATE_HZ, HORIZON_S = 50.0, 2.0


def start_stamp(diagnostics):
    for array in diagnostics:
        for status in array.status:
            values = status_values(status)
            if "start_stamp_s" in values:
                return float(values["start_stamp_s"]) + float(values["start_delay_s"])
    return None


def test_command_player_publishes_the_profile_and_a_consistent_plan():
    profile = get_profile("hw_test_2")  # ramps and a chirp: values change every tick
    with TestNode() as test:
        commands = test.collect(JointState, "tendon_command", command_qos(1000))
        plans = test.collect(JointTrajectory, "tendon_command_plan", latched_qos(100))
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 10)
        params = {"profile": "hw_test_2", "rate_hz": RATE_HZ, "horizon_s": HORIZON_S, "plan_rate_hz": 10.0,
                  "start_delay_s": 0.5}
        with NodeProcess("command_player", params) as node:
            test.spin_until(lambda: len(commands) >= 75 and start_stamp(diagnostics) is not None, 15.0,
                            "75 commands and a diagnostics message", node)
            assert node.stop() == 0, node.output()
    start = start_stamp(diagnostics)
    decoded = [decode_tendon_command(m) for m in commands]
    stamps = np.array([s for s, _ in decoded])
    tensions = np.stack([u for _, u in decoded])
    assert len(stamps) >= 60 and np.all(np.diff(stamps) > 0)
    tau = np.clip(stamps - start, 0.0, None)
    np.testing.assert_allclose(tensions, profile(tau), atol=1e-4)
    assert tensions[:, 0].max() - tensions[:, 0].min() > 0.5  # it really moved
    # Plans stamped while the test was subscribed (the first, latched one may be older).
    plans = [p for p in map(decode_command_plan, plans) if stamps[0] <= p.stamp_s <= stamps[-1] - HORIZON_S / 4]
    assert len(plans) >= 5
    for plan in plans:
        np.testing.assert_allclose(plan.times, np.arange(plan.times.size) / RATE_HZ, atol=1e-9)
        assert plan.times[-1] == HORIZON_S
        np.testing.assert_allclose(plan.tensions, profile(np.clip(plan.stamp_s - start + plan.times, 0, None)),
                                   atol=1e-4)
        # The plan starts with the command of its own stamp, and later commands follow it.
        now = np.flatnonzero(np.isclose(stamps, plan.stamp_s, atol=1e-9, rtol=0))
        assert now.size == 1
        np.testing.assert_allclose(plan.tensions[0], tensions[now[0]], atol=1e-9)
        later = (stamps > plan.stamp_s) & (stamps <= plan.stamp_s + HORIZON_S)
        planned = np.stack([np.interp(stamps[later] - plan.stamp_s, plan.times, plan.tensions[:, c])
                            for c in range(2)], -1)
        np.testing.assert_allclose(planned, tensions[later], atol=0.05)  # linear interpolation between ticks


def test_command_player_plays_a_csv_file(tmp_path):
    csv = tmp_path / "steps.csv"
    csv.write_text("t,tension_1,tension_2\n0,1.0,2.0\n0.5,3.0,2.0\n1.0,3.0,4.0\n")
    with TestNode() as test:
        commands = test.collect(JointState, "tendon_command", command_qos(1000))
        with NodeProcess("command_player", {"csv": str(csv), "rate_hz": 40.0, "loop": True}) as node:
            test.spin_until(lambda: len(commands) >= 80, 15.0, "80 commands", node)
            assert node.stop() == 0, node.output()
    tensions = np.stack([decode_tendon_command(m)[1] for m in commands])
    assert tensions.min() >= 1.0 - 1e-9 and tensions.max() <= 4.0 + 1e-9
    # Looping: the ramp of tendon 1 restarts (a drop from 3 N back towards 1 N).
    assert np.any(np.diff(tensions[:, 0]) < -1.0)


def test_command_player_refuses_a_bad_csv_with_exit_code_2(tmp_path):
    csv = tmp_path / "bad.csv"
    csv.write_text("t,tension_1,tension_2\n0,1,1\n1,-3,1\n")
    code, output = run_node("command_player", {"csv": str(csv)})
    assert code == 2
    assert "row 3" in output or "row 2" in output
    assert ">= 0 N" in output


def test_command_player_follows_sim_time():
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    profile = get_profile("curl")
    with TestNode() as test:
        clock_pub = test.node.create_publisher(Clock, "/clock", 10)
        commands = test.collect(JointState, "tendon_command", command_qos(1000))
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 10)
        sim_ns = 500 * 10**9  # the simulated clock starts at 500 s
        with NodeProcess("command_player", {"profile": "curl", "use_sim_time": True, "rate_hz": 50.0}) as node:
            def tick():
                nonlocal sim_ns
                sim_ns += 10_000_000
                clock_pub.publish(Clock(clock=Time(sec=sim_ns // 10**9, nanosec=sim_ns % 10**9)))
                test.spin_for(0.01)
                return len(commands) >= 20 and start_stamp(diagnostics) is not None
            test.spin_until(tick, 20.0, "20 commands on sim time", node)
            assert node.stop() == 0, node.output()
    stamps = np.array([decode_tendon_command(m)[0] for m in commands])
    assert stamps.min() >= 500.0 and stamps.max() <= sim_ns * 1e-9 + 1e-9  # sim time, not wall time
    start = start_stamp(diagnostics)
    tensions = np.stack([decode_tendon_command(m)[1] for m in commands])
    np.testing.assert_allclose(tensions, profile(np.clip(stamps - start, 0, None)), atol=1e-4)


def test_command_player_waits_for_its_subscribers_before_starting():
    """wait_for_subscribers: nothing is published and no clock starts until that many
    subscriptions matched; then the profile plays from its first value (a recorder started just
    before the player records the whole profile)."""
    profile = get_profile("hw_test_2")
    with TestNode() as test:
        commands = test.collect(JointState, "tendon_command", command_qos(1000))
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 10)
        with NodeProcess("command_player", {"profile": "hw_test_2", "rate_hz": 50.0,
                                            "wait_for_subscribers": 2}) as node:
            def waiting() -> bool:
                return any("waiting for 2 subscriber(s) on tendon_command (1 matched)" in s.message
                           for a in diagnostics for s in a.status)
            test.spin_until(waiting, 15.0, "diagnostics saying the player waits for a second subscriber", node)
            test.spin_for(0.5)
            assert commands == [] and start_stamp(diagnostics) is None
            second = test.collect(JointState, "tendon_command", command_qos(1000))
            test.spin_until(lambda: len(second) >= 20 and start_stamp(diagnostics) is not None, 15.0,
                            "commands once a second subscriber matched", node)
            assert node.stop() == 0, node.output()
    decoded = [decode_tendon_command(m) for m in commands]
    stamps = np.array([s for s, _ in decoded])
    tensions = np.stack([u for _, u in decoded])
    start = start_stamp(diagnostics)
    assert stamps[0] >= start - 1e-6  # the first command published is the profile's start
    np.testing.assert_allclose(tensions, profile(np.clip(stamps - start, 0, None)), atol=1e-4)
    np.testing.assert_allclose(tensions[0], profile(np.zeros(1))[0], atol=1e-4)


def test_command_player_refuses_bad_parameters_with_exit_code_2():
    code, output = run_node("command_player", {"rate_hz": "fast"})  # a string where a number is declared
    assert code == 2 and "rate_hz: expected a number, got 'fast'" in output
    code, output = run_node("command_player", {"rate_hz": 5000.0})
    assert code == 2 and "rate_hz out of range" in output
    code, output = run_node("command_player", {"profile": "no_such_profile"})
    assert code == 2 and "unknown command profile 'no_such_profile'" in output
    code, output = run_node("command_player", {"plan_rate_hz": 500.0})
    assert code == 2 and "plan_rate_hz" in output
