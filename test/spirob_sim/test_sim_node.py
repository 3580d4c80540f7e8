"""sim_node over DDS (real node in a subprocess, real MuJoCo): the streams it publishes and their
stamps, a tendon_1 command curls the robot toward +y, /clock, a stale command holds then decays
to the pretension, bad commands are rejected with a diagnostic, SIGINT exits 0, bad
parameters exit 2."""
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from ros_helpers import NodeProcess, TestNode, diagnostic_values, run_node, status_values
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState, PointCloud2

from spirob_description import NominalMechanics, default_robot, marker_positions
from spirob_msgs_py.codecs import (decode_joint_state, decode_markers, encode_joint_state, encode_tendon_command,
                                   stamp_to_seconds)
from spirob_msgs_py.qos import command_qos, sensor_qos

DT = 1 / 60
SHIPPED_PARAMS = Path(__file__).resolve().parents[2] / "src/spirob_sim/config/sim_node.yaml"
ROBOT = default_robot()
PRETENSION = NominalMechanics.load().pretension_n
TIMEOUT_S = 20.0  # generous: the machine is shared and overloaded
OK, WARN = DiagnosticStatus.OK[0], DiagnosticStatus.WARN[0]  # levels are bytes in rclpy


def statuses(diagnostics):
    """(level, message, values) of every sim_node status received."""
    return [(s.level[0], s.message, status_values(s))
            for array in diagnostics for s in array.status]


def lagging(message: str) -> bool:
    """A diagnostic saying the sim fell behind real time (it may, on this loaded machine)."""
    return "real-time factor" in message or "behind real time" in message


def tendon_efforts(messages):
    """(stamps [N], efforts [N, 2]) of tendon_state messages."""
    return (np.array([stamp_to_seconds(m.header.stamp) for m in messages]),
            np.array([list(m.effort) for m in messages]))


def wait_for_command_subscription(test, node):
    test.spin_until(lambda: bool(test.node.get_subscriptions_info_by_topic("/spirob/tendon_command")),
                    TIMEOUT_S, "sim_node's tendon_command subscription", node)


def test_sim_node_publishes_joint_states_tendon_state_markers_and_camera_then_exits_0_on_sigint():
    with TestNode() as test:
        joints = test.collect(JointState, "joint_states", sensor_qos())
        tendons = test.collect(JointState, "sim/tendon_state", sensor_qos())
        markers = test.collect(PointCloud2, "sim/markers", sensor_qos())
        images = test.collect(Image, "camera/image_raw", sensor_qos(10))
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)
        with NodeProcess("sim_node", {"publish_camera": True, "camera_rate_hz": 20.0,
                                      "diagnostics_period_s": 0.2}) as node:
            test.spin_until(lambda: len(joints) >= 45 and len(images) >= 3 and len(markers) >= 10, TIMEOUT_S,
                            "45 joint states, 10 marker clouds and 3 images", node)
            seen = stamp_to_seconds(joints[44].header.stamp)
            reports = lambda: [v for v in diagnostic_values(diagnostics, "sim_node")  # noqa: E731
                               if "steps_dropped" in v and float(v["stamp_s"]) >= seen]
            test.spin_until(lambda: reports(), TIMEOUT_S, "a diagnostics report after 45 joint states", node)
            assert node.stop() == 0, node.output()
    samples = [decode_joint_state(m, ROBOT.joint_names) for m in joints]  # 23 names (raises otherwise)
    assert all(list(m.name) == ROBOT.joint_names for m in joints)
    q = np.stack([s.position for s in samples])
    assert q.shape[1] == 23 and np.all(np.isfinite(q)) and all(np.all(np.isfinite(s.velocity)) for s in samples)
    stamps = np.array([s.stamp_s for s in samples])
    # One message per 1/60 s of sim time, none lost; a stall longer than the pacer's catch-up
    # limit (the first EGL frames on a loaded machine) skips whole steps and the stamps jump by
    # them (the time base: they keep following the wall clock), so intervals are k x DT.
    # The first interval also holds the wait between the stamp origin and the first tick.
    # Every skipped step is reported (steps_dropped), never silent; none reported, none skipped.
    steps = np.diff(stamps)[1:] / DT
    np.testing.assert_allclose(steps, np.round(steps), atol=2e-4)
    assert np.all(np.round(steps) >= 1) and stamps[1] - stamps[0] >= DT - 2e-6
    report = reports()[0]  # the first report after the 45th joint state: what it covers is known
    covered = np.round(steps[stamps[2:] <= float(report["stamp_s"]) + 1e-6])
    assert int(report["steps_dropped"]) >= int(covered.sum() - covered.size), (report, covered)
    if int(report["steps_dropped"]) == 0:
        assert np.all(covered == 1), covered
    # tendon_state: lengths, velocities, the nominal tension (the pretension: no command was sent)
    assert all(list(m.name) == ["tendon_1", "tendon_2"] for m in tendons)
    _, efforts = tendon_efforts(tendons)
    np.testing.assert_allclose(efforts, PRETENSION)
    assert all(len(m.position) == 2 and 0.05 < min(m.position) for m in tendons)
    # ground-truth markers: all valid and where the description puts them for the joint angles
    by_stamp = dict(zip(np.round(stamps, 6), q))
    checked = 0
    for msg in markers:
        cloud = decode_markers(msg)
        assert cloud.xy.shape == (len(ROBOT.marker_links), 2) and cloud.valid.all()
        assert cloud.ids.tolist() == list(range(len(ROBOT.marker_links)))
        q_same = by_stamp.get(round(cloud.stamp_s, 6))
        if q_same is not None:
            np.testing.assert_allclose(cloud.xy, marker_positions(q_same, ROBOT), atol=2e-3)
            checked += 1
    assert checked >= 5
    # camera: rgb8 640x480 with white marker discs, stamped like the joint states
    for image in images:
        assert (image.width, image.height, image.encoding, image.step) == (640, 480, "rgb8", 3 * 640)
        rgb = np.frombuffer(bytes(image.data), np.uint8).reshape(480, 640, 3)
        white = np.all(rgb > 220, axis=2)
        assert white.sum() > 10 * len(ROBOT.marker_links)
    image_stamps = np.array([stamp_to_seconds(i.header.stamp) for i in images])
    frames = np.diff(image_stamps)[1:] / DT  # every 3rd step: 20 Hz (plus the skipped steps after a stall)
    np.testing.assert_allclose(frames, np.round(frames), atol=2e-4)
    assert np.all(np.round(frames) >= 3), frames  # never faster than 20 Hz; slower only where steps were dropped
    if int(report["steps_dropped"]) == 0:
        assert np.all(np.round(frames[image_stamps[2:] <= float(report["stamp_s"]) + 1e-6]) == 3), frames


def test_sim_node_tendon_1_command_curls_toward_plus_y_and_publishes_clock():
    params = {"real_time_factor": 0.0, "publish_clock": True, "command_timeout_s": 1000.0}
    with TestNode() as test:
        joints = test.collect(JointState, "joint_states", sensor_qos())
        tendons = test.collect(JointState, "sim/tendon_state", sensor_qos())
        clocks = test.collect(Clock, "/clock", 1000)
        command_pub = test.node.create_publisher(JointState, "tendon_command", command_qos())
        with NodeProcess("sim_node", params) as node:
            wait_for_command_subscription(test, node)
            test.spin_until(lambda: len(joints) > 0, TIMEOUT_S, "a first joint state", node)
            q_start = decode_joint_state(joints[-1], ROBOT.joint_names).position
            command_pub.publish(encode_tendon_command(1.0, [4.0, PRETENSION]))
            curled = lambda: decode_joint_state(joints[-1], ROBOT.joint_names).position.sum() > q_start.sum() + 1.0
            # the command reported: at real_time_factor 0 a tick publishes 30 steps at once, and the curl can
            # show in a joint state taken before any of that burst's tendon states (a race on a loaded host)
            reported = lambda: any(list(m.effort) == [4.0, PRETENSION] for m in tendons)
            test.spin_until(lambda: curled() and len(clocks) >= 30 and reported(), TIMEOUT_S,
                            "the joint angles to sum > 1 rad more (curl), 30 /clock messages and a tendon_state "
                            "reporting the command", node)
            assert node.stop() == 0, node.output()
    q_end = decode_joint_state(joints[-1], ROBOT.joint_names).position
    assert q_end.sum() > q_start.sum() + 1.0 and np.mean(q_end > q_start) > 0.5  # most joints bend positive
    assert marker_positions(q_end, ROBOT)[-1, 1] > 0.02  # the tip moved toward +y
    _, efforts = tendon_efforts(tendons)
    assert np.any(np.all(efforts == [4.0, PRETENSION], axis=1))  # tendon_state reports the nominal command
    clock_s = np.array([c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks])
    assert len(clock_s) >= 30 and np.all(np.diff(clock_s) > 0)
    joint_stamps = {round(stamp_to_seconds(m.header.stamp), 6) for m in joints}
    assert len(joint_stamps & set(np.round(clock_s, 6))) > 10  # /clock = the joint states' sim-time stamps


def test_sim_node_starts_curled_under_initial_tensions_in_a_named_scenario():
    params = {"scenario": "actuation_disturbance", "seed": 3, "initial_tensions": [4.0, PRETENSION],
              "command_timeout_s": 30.0}
    with TestNode() as test:
        joints = test.collect(JointState, "joint_states", sensor_qos())
        tendons = test.collect(JointState, "sim/tendon_state", sensor_qos())
        with NodeProcess("sim_node", params) as node:
            test.spin_until(lambda: len(joints) >= 10 and len(tendons) >= 10, TIMEOUT_S, "10 joint and tendon states",
                            node)
            assert node.stop() == 0, node.output()
    q = np.stack([decode_joint_state(m, ROBOT.joint_names).position for m in joints])
    assert np.all(q.sum(axis=1) > 1.0) and np.all(marker_positions(q, ROBOT)[:, -1, 1] > 0.02)  # curled to +y
    _, efforts = tendon_efforts(tendons)
    np.testing.assert_array_equal(efforts, np.tile([4.0, PRETENSION], (len(efforts), 1)))  # held until a command


def test_sim_node_stale_command_holds_then_decays_to_the_pretension_and_says_so():
    timeout_s, decay_s, tension = 0.3, 0.6, 3.0
    params = {"command_timeout_s": timeout_s, "decay_time_s": decay_s, "diagnostics_period_s": 0.1}
    with TestNode() as test:
        tendons = test.collect(JointState, "sim/tendon_state", sensor_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 100)
        command_pub = test.node.create_publisher(JointState, "tendon_command", command_qos())
        with NodeProcess("sim_node", params) as node:
            wait_for_command_subscription(test, node)
            test.spin_until(lambda: len(tendons) > 0, TIMEOUT_S, "a first tendon state", node)
            command_pub.publish(encode_tendon_command(1.0, [tension, tension]))

            def released():
                stamps, efforts = tendon_efforts(tendons)
                sent = np.flatnonzero(efforts[:, 0] == tension)
                return sent.size > 0 and np.any(efforts[sent[0]:, 0] == PRETENSION)

            test.spin_until(released, TIMEOUT_S, "the command, then the pretension on tendon_state", node)
            def idle_after_the_command() -> bool:  # the start is at the pretension too: wait for the one after
                states = [v.get("command_state") for _, _, v in statuses(diagnostics)]
                return "commanded" in states and "pretension" in states[states.index("commanded"):]

            test.spin_until(idle_after_the_command, TIMEOUT_S, "a diagnostic at the pretension after the command", node)
            assert node.stop() == 0, node.output()
    stamps, efforts = tendon_efforts(tendons)
    first = np.flatnonzero(efforts[:, 0] == tension)[0]
    stamps, efforts = stamps[first:], efforts[first:, 0]
    held = stamps[efforts == tension]
    decaying = (efforts < tension) & (efforts > PRETENSION)
    released_at = stamps[efforts == PRETENSION][0]
    assert held[-1] - held[0] == pytest.approx(timeout_s, abs=1.5 * DT)  # hold for the timeout
    assert np.all(stamps[decaying] > held[-1]) and np.all(stamps[decaying] < released_at)
    assert np.all(np.diff(efforts[stamps <= released_at]) <= 0)  # then down, monotonically
    slope = np.polyfit(stamps[decaying], efforts[decaying], 1)[0]
    assert slope == pytest.approx((PRETENSION - tension) / decay_s, rel=0.03)  # a linear ramp
    assert released_at - held[-1] == pytest.approx(decay_s, abs=1.5 * DT)
    assert np.all(efforts[stamps >= released_at] == PRETENSION)
    seen = statuses(diagnostics)
    commanded = [i for i, (_, _, v) in enumerate(seen) if v["command_state"] == "commanded"]
    assert commanded and all("no command for" not in seen[i][1] for i in commanded)
    # OK while fresh (unless this overloaded machine made the node lag behind real time: it says so)
    assert all(seen[i][0] == OK or seen[i][1].startswith("real-time factor") for i in commanded)
    decaying = [i for i, (_, _, v) in enumerate(seen) if v["command_state"] == "decaying" and i > commanded[0]]
    assert decaying and all(seen[i][0] == WARN and "no command for" in seen[i][1] for i in decaying)  # broke off
    idle = [i for i, (_, _, v) in enumerate(seen) if v["command_state"] == "pretension" and i > commanded[0]]
    # then idle: OK (unless this loaded machine made the sim lag: then it says so, WARN)
    assert idle and all(seen[i][1].startswith("idle at the pretension") or lagging(seen[i][1]) for i in idle)
    assert all(seen[i][0] == OK or lagging(seen[i][1]) for i in idle)
    assert all(float(seen[i][2]["command_age_s"]) > timeout_s for i in decaying + idle)
    before = [i for i in range(len(seen)) if i < commanded[0]]  # never commanded: idle, OK
    assert all(seen[i][1].startswith("idle: no tendon_command yet") or lagging(seen[i][1]) for i in before), \
        [seen[i][1] for i in before]
    assert all(seen[i][0] == OK or lagging(seen[i][1]) for i in before)


def test_sim_node_rejects_bad_commands_with_a_diagnostic_and_keeps_running():
    bad_commands = {
        "NaN": encode_joint_state(1.0, ["tendon_1", "tendon_2"], None, effort=[1.0, 1.0]),
        "negative": encode_tendon_command(2.0, [-1.0, 1.0]),
        "tendon_3": encode_joint_state(3.0, ["tendon_1", "tendon_3"], None, effort=[1.0, 1.0]),
        "too strong": encode_tendon_command(4.0, [1.0, 1e4]),
    }
    bad_commands["NaN"].effort[0] = float("nan")  # the encoder refuses NaN: put it in afterwards
    with TestNode() as test:
        joints = test.collect(JointState, "joint_states", sensor_qos())
        tendons = test.collect(JointState, "sim/tendon_state", sensor_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 100)
        command_pub = test.node.create_publisher(JointState, "tendon_command", command_qos())
        # the shipped parameter file (real time): rejections are reported at once, not at the next period
        with NodeProcess("sim_node", extra_args=["--params-file", str(SHIPPED_PARAMS)]) as node:
            wait_for_command_subscription(test, node)
            for count, msg in enumerate(bad_commands.values(), start=1):
                command_pub.publish(msg)
                test.spin_until(lambda: any(v["rejected"] == str(count) for _, _, v in statuses(diagnostics)),
                                TIMEOUT_S, f"{count} rejected commands in diagnostics", node)
            n_before = len(joints)
            test.spin_until(lambda: len(joints) > n_before + 30, TIMEOUT_S, "joint states after the rejections", node)
            assert node.running()
            assert node.stop() == 0, node.output()
    rejections = [(level, message) for level, message, v in statuses(diagnostics) if "rejected" in message]
    assert len(rejections) >= len(bad_commands) and all(level == WARN for level, _ in rejections)
    text = " ".join(message for _, message in rejections)
    for shown in ("nan", "-1.0", "tendon_3", "10000.0"):
        assert shown in text.lower(), text
    _, efforts = tendon_efforts(tendons)
    np.testing.assert_allclose(efforts, PRETENSION)  # nothing of the bad commands was applied


@pytest.mark.parametrize("params, shown", [({"scenario": "no_such_scenario"}, "unknown scenario"),
                                           ({"initial_tensions": [1.0, 2.0, 3.0]}, "initial_tensions")])
def test_sim_node_refuses_bad_parameters_with_exit_code_2(params, shown):
    code, output = run_node("sim_node", params)
    assert code == 2 and shown in output, output


def stamp_rate(joints, since_wall_s, wall_times) -> float:
    """Simulated seconds per wall second of the joint states received after `since_wall_s`."""
    pairs = [(w, stamp_to_seconds(m.header.stamp)) for w, m in zip(wall_times, joints) if w >= since_wall_s]
    (w0, s0), (w1, s1) = pairs[0], pairs[-1]
    return (s1 - s0) / (w1 - w0)


def test_sim_node_parameters_described_set_live_or_refused_with_a_reason():
    """As `ros2 param describe/set` would: real_time_factor applies live (the stamps slow down);
    a string, an out-of-range value and a read-once parameter are refused with their reasons."""
    import time

    with TestNode() as test, NodeProcess("sim_node", {"diagnostics_period_s": 0.2}) as node:
        joints, wall = [], []
        test.node.create_subscription(JointState, "joint_states",
                                      lambda m: (joints.append(m), wall.append(time.monotonic())), sensor_qos())
        test.spin_until(lambda: len(joints) > 30, TIMEOUT_S, "joint states", node)
        rtf, scenario = test.describe_parameters("/spirob/sim_node", ["real_time_factor", "scenario"], node)
        assert rtf.description and not rtf.read_only and rtf.floating_point_range[0].to_value == 1000.0
        assert "applies live" in rtf.additional_constraints
        assert scenario.read_only and scenario.description.startswith("scenario name")
        changed_at = time.monotonic()
        [result] = test.set_parameters("/spirob/sim_node", {"real_time_factor": 0.25}, node)
        assert result.successful, result.reason
        test.spin_for(2.0)
        slow = stamp_rate(joints, changed_at + 0.3, wall)
        assert 0.1 < slow < 0.4, f"stamps advance {slow:.2f} s per wall second at real_time_factor 0.25"
        refused = test.set_parameters("/spirob/sim_node", {"real_time_factor": "abc"}, node)
        refused += test.set_parameters("/spirob/sim_node", {"real_time_factor": -1.0}, node)
        refused += test.set_parameters("/spirob/sim_node", {"scenario": "friction_variation"}, node)
        refused += test.set_parameters("/spirob/sim_node", {"camera_rate_hz": 120.0}, node)
        assert not any(r.successful for r in refused)
        reasons = [r.reason for r in refused]
        assert "real_time_factor: expected a number, got 'abc'" in reasons[0]
        assert "out of range" in reasons[1] and "read-only" in reasons[2] and "out of range" in reasons[3], reasons
        assert test.get_parameter("/spirob/sim_node", "real_time_factor", node) == 0.25  # type and value kept
        [result] = test.set_parameters("/spirob/sim_node", {"real_time_factor": 2}, node)  # an int is a number
        assert result.successful, result.reason
        diag = test.collect(DiagnosticArray, "/diagnostics", 20)
        test.spin_until(lambda: any(v.get("real_time_factor_requested") == "2" for _, _, v in statuses(diag)),
                        TIMEOUT_S, "diagnostics with the requested factor 2", node)
        assert node.stop() == 0, node.output()
