"""Bring nodes up as subprocesses and watch them (no ros2 CLI, no launch here): shared by the
online demo (`spirob_predictor.apps.demo`) and the lab session (`spirob_predictor.apps.lab_session`).

Nodes of other packages (sim_node, camera_node, command_player) are started by name
(`node_command`: their console script, else `python -m <module>`): spirob_predictor never
imports them. The tests start nodes through the same `node_command`. Every node gets a
parameter file, the namespace /spirob, a log file, and an environment on loopback with its
own ROS_DOMAIN_ID. `NodeGroup.stop()` ends them in reverse start order with SIGINT (so a
recorder started first closes its bag last), killing only a node that hangs; use it in a
`finally`, and call `interrupt_on_sigterm()` first so that a SIGTERM runs it too. `Watcher` is
the caller's own rclpy node: robot time from joint_states and the
latest diagnostics of each node.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

import yaml

#: console script -> module of every SpiRob node (`python -m module` where no script is installed).
NODES = {"sim_node": "spirob_sim.sim_node", "camera_node": "spirob_hardware.camera_node",
         "command_player": "spirob_hardware.command_player",
         "j60_driver_node": "spirob_hardware.j60_driver_node",
         "predictor_node": "spirob_predictor.runtime.nodes.predictor_node",
         "recorder_node": "spirob_predictor.runtime.nodes.recorder_node",
         "player_node": "spirob_predictor.runtime.nodes.player_node",
         "ensemble_monitor": "spirob_predictor.runtime.nodes.ensemble_monitor_node"}


def node_command(executable: str, argv: Sequence[str] = ()) -> list[str]:
    """The command line that starts node `executable` with `argv` (its `--ros-args ...`): the
    console script installed beside this interpreter (what `ros2 run` runs), else `python -m`
    its module. The one way the tools here and the tests start a node process."""
    script = Path(sys.executable).parent / executable
    if script.is_file():
        return [str(script), *argv]
    if executable not in NODES:
        raise ValueError(f"unknown node {executable!r}; known: {sorted(NODES)}")
    return [sys.executable, "-m", NODES[executable], *argv]


def write_parameter_file(path: Path, params: dict) -> Path:
    """ROS parameters for any node name (`/**: ros__parameters:`), as `--params-file` reads them."""
    Path(path).write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
    return Path(path)


def ros_args(param_file: Path, namespace: str = "/spirob", extra: Sequence[str] = ()) -> list[str]:
    """`--ros-args` of a node started with a parameter file in `namespace`."""
    return ["--ros-args", "--params-file", str(param_file), "-r", f"__ns:={namespace}", *extra]


class BringupError(RuntimeError):
    """Something the user can fix (a node that failed to start or stalled); the message says which."""


def node_env(domain_id: int) -> dict[str, str]:
    """This process's environment on loopback in ROS domain `domain_id` (0..232)."""
    if not 0 <= int(domain_id) <= 232:
        raise ValueError(f"ROS domain id must be in 0..232, got {domain_id}")
    env = dict(os.environ)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(int(domain_id)), PYTHONUNBUFFERED="1")
    env.setdefault("MUJOCO_GL", "egl")
    return env


class NodeGroup:
    """Node subprocesses with their logs (`<log_dir>/<name>.log`); `stop()` ends them in reverse start order."""

    def __init__(self, log_dir: Path, env: dict[str, str]) -> None:
        self.log_dir, self.env = Path(log_dir), env
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: list[tuple[str, subprocess.Popen, object]] = []
        self._params = tempfile.TemporaryDirectory(prefix="spirob_nodes_")

    def start(self, name: str, params: dict, extra: Sequence[str] = ()) -> subprocess.Popen:
        """Start node `name` (a key of NODES) with ROS parameters `params` and more `--ros-args`."""
        if name not in NODES:
            raise ValueError(f"unknown node {name!r}; known: {sorted(NODES)}")
        param_file = write_parameter_file(Path(self._params.name) / f"{name}.yaml", params)
        log = (self.log_dir / f"{name}.log").open("w")
        cmd = node_command(name, ros_args(param_file, "/spirob", extra))
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env)
        self.procs.append((name, proc, log))
        return proc

    def log_tail(self, name: str, chars: int = 2000) -> str:
        path = self.log_dir / f"{name}.log"
        return path.read_text()[-chars:] if path.is_file() else ""

    def check_running(self) -> None:
        """BringupError with the log tail of the first node that exited."""
        for name, proc, _ in self.procs:
            if proc.poll() is not None:
                raise BringupError(f"{name} exited with code {proc.returncode}:\n{self.log_tail(name)}")

    def stop(self, timeout_s: float = 20.0) -> dict[str, int]:
        """SIGINT each node (last started first), kill one that hangs; exit codes by name."""
        codes = {}
        for name, proc, log in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout_s)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            codes[name] = proc.returncode
            log.close()
        self.procs.clear()
        self._params.cleanup()
        return codes


def interrupt_on_sigterm() -> None:
    """From now on SIGTERM (`kill`, `timeout`, a job scheduler) raises KeyboardInterrupt like
    Ctrl-C, so the `finally` that stops a NodeGroup runs: Python's default would end this process
    at once and leave its nodes running (a stale sim_node kept publishing into the domain of the
    next session)."""
    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    signal.signal(signal.SIGTERM, interrupt)


def bad_exit_codes(codes: dict[str, int]) -> dict[str, int]:
    """The nodes that did not end cleanly (0, or killed by the SIGINT we sent)."""
    return {name: code for name, code in codes.items() if code not in (0, -signal.SIGINT)}


class Watcher:
    """The caller's own rclpy node in `domain_id`: joint_states stamps and the latest diagnostics
    per node (status name up to its ':')."""

    def __init__(self, domain_id: int, name: str = "bringup_watcher") -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        from spirob_msgs_py.codecs import stamp_to_seconds
        from spirob_msgs_py.qos import sensor_qos

        self._stamp = stamp_to_seconds
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # read by rclpy.init: never off the machine
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, namespace="/spirob", context=self.context)
        self.first_stamp: float | None = None
        self.last_stamp: float | None = None
        self.joint_states = 0
        self._diagnostics: dict[str, dict[str, str]] = {}
        self.node.create_subscription(JointState, "joint_states", self.on_joint_state, sensor_qos())
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 10)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def on_joint_state(self, msg) -> None:
        self.last_stamp = self._stamp(msg.header.stamp)
        self.joint_states += 1
        if self.first_stamp is None:
            self.first_stamp = self.last_stamp

    def on_diagnostics(self, msg) -> None:
        for status in msg.status:
            node = status.name.split(":")[0]
            self._diagnostics[node] = {"message": status.message, **{kv.key: kv.value for kv in status.values}}

    def diagnostics(self, node: str) -> dict[str, str]:
        """The latest diagnostics of `node` (message and key-values); {} before its first report."""
        return dict(self._diagnostics.get(node, {}))

    def robot_time_s(self) -> float:
        """Joint-state time covered so far (s)."""
        return 0.0 if self.first_stamp is None else self.last_stamp - self.first_stamp

    def subscribers(self, topic: str) -> set[str]:
        """Names of the nodes subscribed to `topic` (absolute name)."""
        return {info.node_name for info in self.node.get_subscriptions_info_by_topic(topic)}

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def spin_until(self, done: Callable[[], bool], group: NodeGroup, timeout_s: float, what: str,
                   on_poll: Callable[[], None] | None = None, poll_s: float = 0.5) -> None:
        """Spin until done(); BringupError naming `what` when a node exits or after `timeout_s`."""
        deadline = time.monotonic() + timeout_s
        while not done():
            self.spin_for(poll_s)
            group.check_running()
            if on_poll is not None:
                on_poll()
            if time.monotonic() > deadline:
                raise BringupError(f"timed out after {timeout_s:.0f} s waiting for {what} (logs in {group.log_dir})")

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
