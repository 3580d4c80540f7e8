"""Small helpers for tests of real nodes over DDS (no ros2 CLI, no launch here).

- `NodeProcess`: run a console-script node in a subprocess with a parameter YAML file, in the
  test's ROS env (conftest sets ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE); stop it with
  SIGINT and get its exit code and output.
- `TestNode`: an rclpy context + node + executor owned by the test: wait for topics and
  matched endpoints, collect messages; call a node's parameter and lifecycle services as
  `ros2 param set` and `ros2 lifecycle set` do.
Import from any test as `from ros_helpers import NodeProcess, TestNode` (test/ is on sys.path
through conftest.py).
"""
from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

from spirob_predictor.apps.bringup import node_command, ros_args, write_parameter_file


def ros_env(**extra: str) -> dict[str, str]:
    """The environment of a test node: this process's env (domain, loopback) plus `extra`."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


class NodeProcess:
    """A node executable in a subprocess, started as the tools start it
    (spirob_predictor.apps.bringup.node_command: the installed console script).

    Args:
        executable: console-script name, e.g. 'recorder_node'.
        params: ROS parameters, written to a YAML file under `/**: ros__parameters`.
        namespace: node namespace (`-r __ns:=...`).
        extra_args: more arguments after `--ros-args`.
        argv: instead of all the above, the exact arguments after the executable (a README
            line as a lab user types it: nothing added).
        stderr_apart: keep stderr in its own log (`errors()`), to check it for tracebacks.
    """

    def __init__(self, executable: str, params: dict[str, Any] | None = None, namespace: str = "/spirob",
                 extra_args: list[str] | None = None, cwd: str | Path | None = None,
                 argv: list[str] | None = None, stderr_apart: bool = False) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix=f"{executable}_")
        param_file = write_parameter_file(Path(self._dir.name) / "params.yaml", params or {})
        self.log_path = Path(self._dir.name) / "output.log"
        self.err_path = Path(self._dir.name) / "stderr.log"
        self._final_output: str | None = None
        self._final_errors: str | None = None
        self._log = self.log_path.open("w")
        self._err = self.err_path.open("w") if stderr_apart else None
        if argv is None:
            argv = ros_args(param_file, namespace, extra_args or [])
        self.proc = subprocess.Popen(node_command(executable, argv), stdout=self._log,
                                     stderr=self._err if stderr_apart else subprocess.STDOUT, env=ros_env(), cwd=cwd)

    def output(self) -> str:
        """Everything the node printed so far (also after close())."""
        if self._final_output is not None:
            return self._final_output
        self._log.flush()
        return self.log_path.read_text()

    def errors(self) -> str:
        """What the node wrote to stderr (with stderr_apart; else everything, as output())."""
        if self._err is None:
            return self.output()
        if self._final_errors is not None:
            return self._final_errors
        self._err.flush()
        return self.err_path.read_text()

    def stderr_tail(self) -> str:
        """The node's stderr (its log lines) for a failure message, when kept apart from output()."""
        return f"\nnode stderr:\n{self.errors()[-4000:]}" if self._err is not None else ""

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

    def stop(self, timeout_s: float = 15.0, signum: int = signal.SIGINT) -> int:
        """SIGINT (as Ctrl-C; or `signum`) and wait; returns the exit code (kills and fails if it hangs)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signum)
        return self.wait(timeout_s)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self._final_output is None:
            self._final_output = self.output()
        if self._err is not None and self._final_errors is None:
            self._final_errors = self.errors()
            self._err.close()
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


def status_values(status) -> dict[str, str]:
    """A DiagnosticStatus's key-value pairs as a dict."""
    return {kv.key: kv.value for kv in status.values}


def diagnostic_values(messages: list, node: str) -> list[dict[str, str]]:
    """The key-value pairs of each status named after `node` in collected DiagnosticArrays, oldest first."""
    return [status_values(s) for m in messages for s in m.status if s.name.startswith(node)]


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

    def spin_until_quiet(self, messages: list, quiet_s: float = 0.5, timeout_s: float = 10.0, what: str = "messages",
                         process: NodeProcess | None = None) -> None:
        """Spin until ``messages`` (a list a subscription appends to) has not grown for ``quiet_s``:
        what was published before, and is still in transit or in the executor's queue on a loaded
        host, has arrived. AssertionError naming `what` if it keeps growing for ``timeout_s``."""
        count, since = len(messages), time.monotonic()

        def quiet() -> bool:
            nonlocal count, since
            if len(messages) != count:
                count, since = len(messages), time.monotonic()
            return time.monotonic() - since >= quiet_s

        self.spin_until(quiet, timeout_s, f"no more {what} for {quiet_s} s", process)

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float = 10.0, what: str = "condition",
                   process: NodeProcess | None = None) -> None:
        """Spin until predicate(); AssertionError naming `what` (and the node's output) on timeout."""
        end = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > end:
                tail = f"\nnode output:\n{process.output()}{process.stderr_tail()}" if process is not None else ""
                raise AssertionError(f"timed out after {timeout_s} s waiting for {what}{tail}")
            if process is not None and not process.running():
                raise AssertionError(f"node exited ({process.proc.returncode}) while waiting for {what}:\n"
                                     f"{process.output()}{process.stderr_tail()}")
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

    def call(self, srv_type: type, service: str, request: Any, timeout_s: float = 10.0,
             process: NodeProcess | None = None, resend_s: float | None = None) -> Any:
        """Call a service (as the ros2 CLI does) and return its response. ``resend_s``, for
        queries only (asking twice changes nothing): send the request again when no response has
        come in that long. A new client's first response can be lost in DDS when the server has not
        yet matched the client's response reader (the server logs "failed to send response
        (timeout)"; seen on a loaded host, 2026-12-20): a node's fault it is not."""
        client = self.node.create_client(srv_type, service)
        try:
            self.spin_until(client.service_is_ready, timeout_s, f"service {service}", process)
            end = time.monotonic() + timeout_s
            while True:
                future = client.call_async(request)
                wait = end - time.monotonic() if resend_s is None else min(resend_s, end - time.monotonic())
                try:
                    self.spin_until(future.done, max(wait, 0.0), f"a response from {service}", process)
                    return future.result()
                except AssertionError:
                    if resend_s is None or time.monotonic() >= end:
                        raise
                    client.remove_pending_request(future)
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node: str, values: dict[str, Any], process: NodeProcess | None = None) -> list:
        """`ros2 param set <node> <name> <value>` for each item (one request each, as the CLI
        does): the SetParametersResults (successful, reason)."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        results = []
        for name, value in values.items():
            request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
            results += self.call(SetParameters, f"{node}/set_parameters", request, process=process).results
        return results

    def get_parameter(self, node: str, name: str, process: NodeProcess | None = None) -> Any:
        """`ros2 param get`: the value (Python)."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        response = self.call(GetParameters, f"{node}/get_parameters", GetParameters.Request(names=[name]),
                             process=process, resend_s=3.0)
        return parameter_value_to_python(response.values[0])

    def describe_parameters(self, node: str, names: list[str], process: NodeProcess | None = None) -> list:
        """`ros2 param describe`: the ParameterDescriptors."""
        from rcl_interfaces.srv import DescribeParameters

        return self.call(DescribeParameters, f"{node}/describe_parameters", DescribeParameters.Request(names=names),
                         process=process, resend_s=3.0).descriptors

    def lifecycle(self, node: str, transition: str, process: NodeProcess | None = None) -> bool:
        """`ros2 lifecycle set <node> <transition>` through ChangeState; True if it succeeded."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        ids = {"configure": Transition.TRANSITION_CONFIGURE, "activate": Transition.TRANSITION_ACTIVATE,
               "deactivate": Transition.TRANSITION_DEACTIVATE, "cleanup": Transition.TRANSITION_CLEANUP,
               "shutdown": Transition.TRANSITION_UNCONFIGURED_SHUTDOWN}
        request = ChangeState.Request(transition=Transition(id=ids[transition]))
        return self.call(ChangeState, f"{node}/change_state", request, timeout_s=60.0, process=process).success

    def lifecycle_state(self, node: str, process: NodeProcess | None = None) -> str:
        """`ros2 lifecycle get <node>`: the state's label."""
        from lifecycle_msgs.srv import GetState

        return self.call(GetState, f"{node}/get_state", GetState.Request(), process=process,
                         resend_s=3.0).current_state.label

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> "TestNode":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
