"""Run a launch file's node set here, where launch and launch_ros do not exist (not on PyPI).

`describe(path, **arguments)` executes the real launch file's generate_launch_description()
against minimal stand-ins of the launch / launch_ros / ament_index_python APIs the SpiRob
launch files use, and resolves it with the given launch arguments (`emulate="true"`) over the
declared defaults: which nodes start (conditions applied), with which parameter files,
parameters, remappings and namespace, and which lifecycle transitions the file's events and
handlers request. `BringUp(description)` then starts those nodes as the installed console
scripts (`.venv/bin/<executable> --ros-args ...`, what `ros2 launch` runs) and performs the
lifecycle transitions through ChangeState, as launch_ros's event handlers would.

Stand-ins only resolve what the shipped files use (LaunchConfiguration, PythonExpression,
ParameterValue, IfCondition/UnlessCondition, EmitEvent(ChangeState), OnStateTransition); an
unknown construct is an AttributeError/ImportError, never silently skipped.
"""
from __future__ import annotations

import importlib.util
import sys
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------- stand-ins
class LaunchConfiguration:
    def __init__(self, name: str) -> None:
        self.name = name


class PythonExpression:
    def __init__(self, parts: list) -> None:
        self.parts = parts


class ParameterValue:
    def __init__(self, value: Any, value_type: type = str) -> None:
        self.value, self.value_type = value, value_type


class IfCondition:
    def __init__(self, predicate: Any) -> None:
        self.predicate, self.negate = predicate, False


class UnlessCondition(IfCondition):
    def __init__(self, predicate: Any) -> None:
        super().__init__(predicate)
        self.negate = True


@dataclass
class DeclareLaunchArgument:
    name: str
    default_value: Any = None
    description: str = ""


@dataclass
class NodeAction:
    package: str
    executable: str
    name: str
    namespace: Any = ""
    parameters: list = field(default_factory=list)
    remappings: list = field(default_factory=list)
    condition: Any = None
    output: str = "screen"
    lifecycle: bool = False
    arguments: list = field(default_factory=list)


def _node(lifecycle: bool):
    def make(**kwargs: Any) -> NodeAction:
        return NodeAction(lifecycle=lifecycle, **kwargs)
    return make


@dataclass
class ChangeStateEvent:
    lifecycle_node_matcher: Any
    transition_id: int


@dataclass
class EmitEvent:
    event: Any


@dataclass
class OnStateTransition:
    target_lifecycle_node: Any
    goal_state: str
    entities: list


@dataclass
class RegisterEventHandler:
    event_handler: Any


class LaunchDescription(list):
    pass


def _install_stand_ins() -> dict[str, types.ModuleType]:
    def module(name: str, **attrs: Any) -> types.ModuleType:
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        return m

    events = module("launch.events", matches_action=lambda action: action)
    mods = {
        "launch": module("launch", LaunchDescription=LaunchDescription, events=events),
        "launch.events": events,
        "launch.actions": module("launch.actions", DeclareLaunchArgument=DeclareLaunchArgument, EmitEvent=EmitEvent,
                                 RegisterEventHandler=RegisterEventHandler),
        "launch.conditions": module("launch.conditions", IfCondition=IfCondition, UnlessCondition=UnlessCondition),
        "launch.substitutions": module("launch.substitutions", LaunchConfiguration=LaunchConfiguration,
                                       PythonExpression=PythonExpression),
        "launch_ros": module("launch_ros"),
        "launch_ros.actions": module("launch_ros.actions", Node=_node(False), LifecycleNode=_node(True)),
        "launch_ros.event_handlers": module("launch_ros.event_handlers", OnStateTransition=OnStateTransition),
        "launch_ros.events": module("launch_ros.events"),
        "launch_ros.events.lifecycle": module("launch_ros.events.lifecycle", ChangeState=ChangeStateEvent),
        "launch_ros.parameter_descriptions": module("launch_ros.parameter_descriptions",
                                                    ParameterValue=ParameterValue),
        "ament_index_python": module("ament_index_python"),
        # The source tree stands in for share/<package> (setup.py installs config/ and launch/ there).
        "ament_index_python.packages": module("ament_index_python.packages",
                                              get_package_share_directory=lambda p: str(ROOT / "src" / p)),
    }
    saved = {name: sys.modules.get(name) for name in mods}
    sys.modules.update(mods)
    return saved


# ---------------------------------------------------------------------- resolution
@dataclass
class LaunchedNode:
    """One node as `ros2 launch` would start it."""

    package: str
    executable: str
    name: str
    namespace: str
    param_files: list[str]
    params: dict[str, Any]
    remappings: list[tuple[str, str]]
    lifecycle: bool
    transitions: list[str] = field(default_factory=list)  # requested in order (configure, activate ...)

    def argv(self, param_file: str | None) -> list[str]:
        args = ["--ros-args", "-r", f"__node:={self.name}", "-r", f"__ns:={self.namespace}"]
        for path in self.param_files + ([param_file] if param_file else []):
            args += ["--params-file", path]
        for src, dst in self.remappings:
            args += ["-r", f"{src}:={dst}"]
        return args


@dataclass
class Description:
    path: Path
    arguments: dict[str, str]
    nodes: list[LaunchedNode]
    declared: dict[str, DeclareLaunchArgument]


def describe(path: str | Path, **arguments: str) -> Description:
    """The node set of launch file `path` under launch arguments `arguments` (see the module doc)."""
    path = Path(path)
    saved = _install_stand_ins()
    try:
        spec = importlib.util.spec_from_file_location(f"launch_file_{path.stem.replace('.', '_')}", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        entities = mod.generate_launch_description()
    finally:
        for name, old in saved.items():
            if old is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = old
    declared = {e.name: e for e in entities if isinstance(e, DeclareLaunchArgument)}
    unknown = set(arguments) - set(declared)
    if unknown:
        raise KeyError(f"{path.name} declares no argument(s) {sorted(unknown)}; it has {sorted(declared)}")
    values: dict[str, str] = {}
    for name, decl in declared.items():  # in order: a default may use an earlier argument
        values[name] = str(arguments[name]) if name in arguments else _text(decl.default_value, values)
    nodes: dict[int, LaunchedNode] = {}
    for e in entities:
        if isinstance(e, NodeAction) and _enabled(e.condition, values):
            files = [p for p in e.parameters if isinstance(p, str)]
            params: dict[str, Any] = {}
            for p in e.parameters:
                if isinstance(p, dict):
                    params.update({k: _value(v, values) for k, v in p.items()})
            ns = _text(e.namespace, values)
            nodes[id(e)] = LaunchedNode(e.package, e.executable, e.name, "/" + ns.strip("/"), files, params,
                                        [(_text(a, values), _text(b, values)) for a, b in e.remappings], e.lifecycle)
    handlers = [e.event_handler for e in entities if isinstance(e, RegisterEventHandler)]
    for e in entities:  # top-level transitions, then what the handlers chain on their goal states
        if isinstance(e, EmitEvent) and id(e.event.lifecycle_node_matcher) in nodes:
            _request(nodes, e.event.lifecycle_node_matcher, e.event.transition_id, handlers)
    return Description(path, values, list(nodes.values()), declared)


def _request(nodes: dict[int, LaunchedNode], action: NodeAction, transition_id: int, handlers: list) -> None:
    from lifecycle_msgs.msg import Transition

    node = nodes[id(action)]
    label, goal = {Transition.TRANSITION_CONFIGURE: ("configure", "inactive"),
                   Transition.TRANSITION_ACTIVATE: ("activate", "active"),
                   Transition.TRANSITION_DEACTIVATE: ("deactivate", "inactive"),
                   Transition.TRANSITION_CLEANUP: ("cleanup", "unconfigured")}[transition_id]
    node.transitions.append(label)
    for h in handlers:
        if isinstance(h, OnStateTransition) and h.goal_state == goal and h.target_lifecycle_node is action:
            for entity in h.entities:
                _request(nodes, entity.event.lifecycle_node_matcher, entity.event.transition_id,
                         [x for x in handlers if x is not h])


def _text(x: Any, values: dict[str, str]) -> str:
    if isinstance(x, str):
        return x
    if isinstance(x, LaunchConfiguration):
        return values[x.name]
    if isinstance(x, PythonExpression):
        return str(eval(_text(x.parts, values), {}))  # noqa: S307 - the launch file's own expression
    if isinstance(x, (list, tuple)):
        return "".join(_text(p, values) for p in x)
    raise TypeError(f"cannot resolve {x!r} here")


def _value(x: Any, values: dict[str, str]) -> Any:
    if isinstance(x, ParameterValue):
        text = _text(x.value, values)
        if x.value_type is bool:
            if text.lower() not in ("true", "false"):
                raise ValueError(f"not a bool launch argument: {text!r}")
            return text.lower() == "true"
        return x.value_type(text)
    if isinstance(x, (LaunchConfiguration, PythonExpression)):
        import yaml

        return yaml.safe_load(_text(x, values))  # launch_ros reads an untyped substitution as YAML
    return x


def _enabled(condition: Any, values: dict[str, str]) -> bool:
    if condition is None:
        return True
    on = _text(condition.predicate, values).lower() in ("true", "1")
    return on != condition.negate



class BringUp:
    """A Description's SpiRob nodes as subprocesses (NodeProcess), lifecycle transitions done
    through ChangeState by `test` (a ros_helpers.TestNode). Third-party nodes (v4l2_camera)
    are listed in `skipped`: they come from a lab machine's ROS install."""

    def __init__(self, description: Description, test: Any, cwd: str | Path | None = None) -> None:
        import tempfile

        import yaml
        from ros_helpers import NodeProcess

        self.description, self.test = description, test
        self._dir = tempfile.TemporaryDirectory(prefix="launch_shim_")
        self.procs: dict[str, Any] = {}
        self.skipped = [n for n in description.nodes if not n.package.startswith("spirob_")]
        try:
            for node in description.nodes:
                if node in self.skipped:
                    continue
                param_file = Path(self._dir.name) / f"{node.name}.yaml"
                param_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": node.params}}))
                self.procs[node.name] = NodeProcess(node.executable, argv=node.argv(str(param_file)), cwd=cwd,
                                                    stderr_apart=True)
        except BaseException:
            self.close()
            raise

    def fqn(self, node: LaunchedNode) -> str:
        return f"{node.namespace.rstrip('/')}/{node.name}"

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        """Until every started node is in the graph (its process is past its imports)."""
        wanted = {(n.name, n.namespace) for n in self.description.nodes if n.name in self.procs}
        first = next(iter(self.procs.values()), None)
        self.test.spin_until(lambda: wanted <= set(self.test.node.get_node_names_and_namespaces()), timeout_s,
                             f"nodes {sorted(wanted)} in the graph", first)
        self.check_running()

    def run_transitions(self) -> dict[str, str]:
        """Every lifecycle transition the launch file asks for, in order (once every node is
        up, as launch_ros's events wait for the node's services); the final states."""
        self.wait_ready()
        states = {}
        for node in self.description.nodes:
            if node.lifecycle and node.name in self.procs:
                for transition in node.transitions:
                    if not self.test.lifecycle(self.fqn(node), transition, self.procs[node.name]):
                        raise AssertionError(f"{self.fqn(node)}: {transition} failed:\n"
                                             f"{self.procs[node.name].output()}")
                states[node.name] = self.test.lifecycle_state(self.fqn(node), self.procs[node.name])
        return states

    def check_running(self) -> None:
        for name, proc in self.procs.items():
            if not proc.running():
                raise AssertionError(f"{name} exited ({proc.proc.returncode}):\n{proc.output()}")

    def stop(self) -> dict[str, int]:
        """SIGINT each node, last started first (as ros2 launch does on Ctrl-C): exit codes."""
        return {name: proc.stop(20.0) for name, proc in reversed(list(self.procs.items()))}

    def close(self) -> None:
        for proc in self.procs.values():
            proc.close()
        self._dir.cleanup()

    def __enter__(self) -> "BringUp":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
