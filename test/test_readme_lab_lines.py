"""README.md's "On a lab machine" commands, run as a lab user would: `ros2 run <pkg> <exe> ARGS`
is `.venv/bin/<exe> ARGS` here (the same console script colcon installs), nothing added (no
namespace, no parameters), from a folder that looks like the workspace (its `src/`). The live
chain's ensembles arrive, the recording replays into a predictor that predicts again, the
hardware lines (with `ros2 lifecycle set` done through ChangeState) end with an active J60
driver; every launch line's arguments are declared by its launch file (the node sets
themselves run in test_launch_bringups.py)."""
from __future__ import annotations

import re
import shlex
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from launch_shim import describe
from rclpy.qos import qos_profile_sensor_data
from ros_helpers import NodeProcess, TestNode, diagnostic_values
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray
from visualization_msgs.msg import MarkerArray

from spirob_msgs_py.codecs import decode_ensemble
from spirob_msgs_py.qos import ensemble_qos, sensor_qos
from spirob_predictor.runtime.recording import BagPlayback

ROOT = Path(__file__).resolve().parents[1]


def lab_blocks() -> list[list[list[str]]]:
    """The section's bash blocks, each a list of ros2 command lines (argv, comment dropped)."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## On a lab machine (ROS 2 Jazzy)", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", section, re.S)
    return [[shlex.split(line, comments=True) for line in block.splitlines() if line.startswith("ros2 ")]
            for block in blocks]


def start(argv: list[str], cwd: Path) -> NodeProcess:
    assert argv[:2] == ["ros2", "run"], argv
    return NodeProcess(argv[3], argv=argv[4:], cwd=cwd, stderr_apart=True)


def workspace(tmp_path: Path) -> Path:
    (tmp_path / "src").symlink_to(ROOT / "src")
    return tmp_path


def test_readme_has_the_expected_blocks():
    launch, live, replay, hardware = lab_blocks()
    assert all(a[1] == "launch" for a in launch) and all(a[1] == "run" for a in live + replay)
    assert {a[3] for a in live} == {"sim_node", "command_player", "predictor_node", "ensemble_monitor",
                                    "recorder_node"}
    assert [a[3] for a in replay] == ["predictor_node", "player_node"]
    assert [a[1] for a in hardware] == ["run", "lifecycle", "lifecycle", "run"]


def test_readme_launch_lines_use_declared_arguments():
    launch = lab_blocks()[0]
    for argv in launch:
        package, file, *args = argv[2:]
        path = ROOT / "src" / package / "launch" / file
        arguments = dict(a.split(":=", 1) for a in args)
        description = describe(path, **arguments)  # KeyError for an undeclared argument
        assert description.nodes and all(n.namespace == "/spirob" for n in description.nodes)


def test_readme_run_lines_connect_record_and_replay(tmp_path):
    _, live, replay, _ = lab_blocks()
    cwd = workspace(tmp_path)
    with TestNode("lab_user", namespace="/") as test:
        ensembles = test.collect(Float32MultiArray, "/prediction/ensemble", ensemble_qos())
        watched = test.collect(MarkerArray, "/prediction/markers", qos_profile_sensor_data)  # as `ros2 topic hz`
        procs = [start(argv, cwd) for argv in live]
        try:
            test.spin_until(lambda: len(ensembles) >= 2, 120.0, "ensembles from the README's ros2 run lines", procs[2])
            test.spin_until(lambda: len(watched) >= 2, 10.0, "markers at the QoS of `ros2 topic hz` (the README's "
                            "way to watch the rate)", procs[2])
            assert all(p.running() for p in procs), [p.output() for p in procs if not p.running()]
            shape = decode_ensemble(ensembles[-1]).angles.shape
            assert shape == (64, 300, 23), shape
            test.spin_for(1.0)  # the recorder has a few more seconds of the chain
            codes = [p.stop(30.0) for p in reversed(procs)]
            errors = [p.errors() for p in procs]
        finally:
            for p in procs:
                p.close()
        assert codes == [0] * len(procs) and not any("Traceback" in e for e in errors), (codes, errors)
        assert (cwd / "bags/session_1/metadata.yaml").is_file()

        test.spin_for(1.0)  # take what the live chain still had in flight before counting
        count = len(ensembles)
        joints = test.collect(JointState, "/joint_states", sensor_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 100)
        recorded = BagPlayback(cwd / "bags/session_1", ["/joint_states"]).topics[0].count
        procs = [start(argv, cwd) for argv in replay]
        try:
            try:
                test.spin_until(lambda: len(ensembles) > count and joints, 120.0,
                                "ensembles from the replayed recording", procs[0])
            except AssertionError as err:
                raise AssertionError(f"{err}\nplayer_node:\n{procs[1].output()}{procs[1].stderr_tail()}") from None
            assert joints, "the player replays /joint_states"
            publishers = {i.node_name for i in test.node.get_publishers_info_by_topic("/prediction/ensemble")}
            assert publishers == {"predictor_node"}, publishers  # the recorded ensembles are not replayed
            codes = [procs[1].wait(60.0)]  # the player ends by itself at the bag's end

            def accepted() -> int:  # the predictor's count of joint states taken into its history
                return max((int(v["accepted_joint_states"]) for v in diagnostic_values(diagnostics, "predictor_node")
                            if "accepted_joint_states" in v), default=0)
            # the player waited for the predictor: every recorded joint state reaches its history
            try:
                test.spin_until(lambda: accepted() >= recorded, 15.0,
                                f"the predictor to accept all {recorded} recorded joint states", procs[0])
            except AssertionError as err:  # say where they went: the predictor's own counts
                report = [v for v in diagnostic_values(diagnostics, "predictor_node") if "accepted_joint_states" in v]
                raise AssertionError(f"{err}\npredictor's last diagnostics: {report[-1] if report else None}") from None
            codes.append(procs[0].stop(30.0))
        finally:
            for p in procs:
                p.close()
        assert codes == [0, 0], codes


def test_readme_hardware_lines_bring_the_j60_driver_up(tmp_path):
    hardware = lab_blocks()[3]
    cwd = workspace(tmp_path)
    with TestNode("lab_user", namespace="/") as test:
        driver, camera = start(hardware[0], cwd), start(hardware[3], cwd)
        try:
            for argv in hardware[1:3]:
                assert argv[:3] == ["ros2", "lifecycle", "set"]
                assert test.lifecycle(argv[3], argv[4], driver), (argv, driver.output())
            assert test.lifecycle_state("/j60_driver", driver) == "active"
            states = test.collect(JointState, "/tendon_state", sensor_qos())
            test.spin_until(lambda: len(states) >= 5, 30.0, "tendon_state from the emulated motors", driver)
            test.spin_until(lambda: test.node.count_subscribers("/camera/image_raw") == 1, 30.0,
                            "camera_node's image subscription in /", camera)
            codes = [camera.stop(30.0), driver.stop(30.0)]
            errors = [camera.errors(), driver.errors()]
        finally:
            driver.close()
            camera.close()
    assert codes == [0, 0] and not any("Traceback" in e for e in errors), (codes, errors)
