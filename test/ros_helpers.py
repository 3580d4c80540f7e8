"""Small helpers for tests of real nodes over DDS (no ros2 CLI, no launch here).

- `NodeProcess`: run a console-script node in a subprocess with a parameter YAML file, in the
  test's ROS env (conftest sets ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE); stop it with
  SIGINT and get its exit code and output.
- `TestNode`: an rclpy context + node + executor owned by the test: wait for topics and
  matched endpoints, collect messages.
Import from any test as `from ros_helpers import NodeProcess, TestNode` (test/ is on sys.path
through conftest.py).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import yaml

BIN = Path(sys.executable).parent


def ros_env(**extra: str) -> dict[str, str]:
    """The environment of a test node: this process's env (domain, loopback) plus `extra`."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


class NodeProcess:
    """A node executable (`<venv>/bin/<executable>`) in a subprocess.

    Args:
        executable: console-script name, e.g. 'recorder_node'.
        params: ROS parameters, written to a YAML file under `/**: ros__parameters`.
        namespace: node namespace (`-r __ns:=...`).
        extra_args: more arguments after `--ros-args`.
    """

    def __init__(self, executable: str, params: dict[str, Any] | None = None, namespace: str = "/spirob",
                 extra_args: list[str] | None = None, cwd: str | Path | None = None) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix=f"{executable}_")
        param_file = Path(self._dir.name) / "params.yaml"
        param_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params or {}}}))
        self.log_path = Path(self._dir.name) / "output.log"
        self._final_output: str | None = None
        self._log = self.log_path.open("w")
        cmd = [str(BIN / executable), "--ros-args", "--params-file", str(param_file), "-r", f"__ns:={namespace}",
               *(extra_args or [])]
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT, env=ros_env(),
                                     cwd=cwd)

    def output(self) -> str:
        """Everything the node printed so far (also after close())."""
        if self._final_output is not None:
            return self._final_output
        self._log.flush()
        return self.log_path.read_text()

    def running(self) -> bool:
        return self.proc.poll() is None

    def wait(self, timeout_s: float = 15.0) -> int:
        """Wait for the node to exit on its own; returns its exit code."""
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f"node did not exit within {timeout_s} s; output:\n{self.output()}") from None

    def stop(self, timeout_s: float = 15.0) -> int:
        """SIGINT (as Ctrl-C) and wait; returns the exit code (kills and fails if it hangs)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        return self.wait(timeout_s)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self._final_output is None:
            self._final_output = self.output()
        self._log.close()
        self._dir.cleanup()

    def __enter__(self) -> "NodeProcess":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def run_node(executable: str, params: dict[str, Any] | None = None, timeout_s: float = 15.0) -> tuple[int, str]:
    """Run a node to completion (e.g. one that must refuse bad parameters): (exit code, output)."""
    with NodeProcess(executable, params) as node:
        code = node.wait(timeout_s)
        return code, node.output()


class TestNode:
    """The test's own rclpy node in a private context, spun on demand.

    Use as a context manager; `spin_until(predicate, timeout_s)` spins until predicate() is
    true and fails with `what` otherwise."""

    __test__ = False  # not a pytest class

    def __init__(self, name: str = "test_node", namespace: str = "/spirob") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float = 10.0, what: str = "condition",
                   process: NodeProcess | None = None) -> None:
        """Spin until predicate(); AssertionError naming `what` (and the node's output) on timeout."""
        end = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > end:
                tail = f"\nnode output:\n{process.output()}" if process is not None else ""
                raise AssertionError(f"timed out after {timeout_s} s waiting for {what}{tail}")
            if process is not None and not process.running():
                raise AssertionError(f"node exited ({process.proc.returncode}) while waiting for {what}:\n"
                                     f"{process.output()}")
            self.executor.spin_once(timeout_sec=0.05)

    def topic_type(self, topic: str) -> str | None:
        """Type name of a topic in the graph (absolute name), or None."""
        for name, types in self.node.get_topic_names_and_types():
            if name == topic:
                return types[0]
        return None

    def wait_for_topic(self, topic: str, timeout_s: float = 10.0, process: NodeProcess | None = None) -> str:
        """Wait until some node publishes `topic`; returns its type name."""
        self.spin_until(lambda: bool(self.node.get_publishers_info_by_topic(topic)), timeout_s,
                        f"a publisher on {topic}", process)
        return self.topic_type(topic)

    def collect(self, msg_type: type, topic: str, qos: Any = 100) -> list:
        """Subscribe now; the returned list fills while the test spins."""
        received: list = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> "TestNode":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
