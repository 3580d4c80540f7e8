"""What every SpiRob node shares on the ROS side: parameters from a config dataclass, diagnostics.

Parameters. A node's config is a dataclass; each field is one ROS parameter, described by its
metadata (``param(...)`` builds such a field; any field with a ``description`` works):
- ``description``: what ``ros2 param describe`` shows;
- ``range``: (low, high), either end None = open; becomes the descriptor's integer or
  floating-point range and is checked here too (rclpy skips a float range for an int value);
- ``choices``: allowed string values;
- ``when``: STARTUP (read once: ``read_only``, ``ros2 param set`` is refused), CONFIGURE (a
  lifecycle node reads it at configure: refused while configured) or LIVE (applied at once).
`NodeParameters` declares the fields, builds the config (a bad value: ValueError, which
node_main turns into one line and exit code 2), and installs the on-set callback: every
change is validated through the dataclass (its __post_init__ included), then applied by the
node's `apply` callback or refused with the reason. There is no silent success: a value the
node does not use live is refused with the reason, never stored and ignored.

Types: declared with dynamic typing so that `period: 1` (an int in YAML or on the CLI) is a
valid float; the type is checked here instead, with a message naming the parameter.

rclpy is imported inside the functions: importing this module needs no ROS.
"""
from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any, Callable, Generic, Iterable, Mapping, TypeVar

STARTUP, CONFIGURE, LIVE = "startup", "configure", "live"
_WHEN_TEXT = {STARTUP: "read once at start (read-only)",
              CONFIGURE: "read at configure; change it while unconfigured",
              LIVE: "applies live"}
_INT_MAX = 2**63 - 1

ConfigT = TypeVar("ConfigT")


def param(default: Any, description: str, *, range: tuple[Any, Any] | None = None,
          choices: tuple[str, ...] | None = None, when: str = STARTUP, item: type | None = None) -> Any:
    """A dataclass field that is one ROS parameter (see the module doc). `item` is the element
    type of a list field whose default is empty."""
    if when not in _WHEN_TEXT:
        raise ValueError(f"when must be one of {tuple(_WHEN_TEXT)}, got {when!r}")
    metadata = {"description": description, "range": range, "choices": choices, "when": when, "item": item}
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default (as declared), its kind and metadata."""

    name: str  # the ROS parameter's name (prefix + field)
    default: Any
    description: str
    range: tuple[Any, Any] | None = None
    choices: tuple[str, ...] | None = None
    when: str = STARTUP
    item: type | None = None
    field: str = ""  # the dataclass field ('' = name)

    @property
    def kind(self) -> type:
        return list if isinstance(self.default, (list, tuple)) else type(self.default)

    @property
    def item_kind(self) -> type:
        if self.item is not None:
            return self.item
        return type(self.default[0]) if self.default else float

    def coerce(self, value: Any) -> Any:
        """The value as the dataclass takes it, or ValueError naming the parameter."""
        kind = self.kind
        if value is None and kind is list:
            return self.default  # a YAML `[]` arrives as "not set"
        if kind is list:
            if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
                raise ValueError(f"{self.name}: expected a list, got {value!r}")
            value = [self._scalar(self.item_kind, v) for v in value]
            return tuple(value) if isinstance(self.default, tuple) else value
        value = self._scalar(kind, value)
        if self.range is not None and kind in (int, float):
            low, high = self.range
            if (low is not None and value < low) or (high is not None and value > high):
                raise ValueError(f"{self.name}: {value!r} is outside [{_end(low)}, {_end(high)}]")
        if self.choices is not None and value not in self.choices:
            raise ValueError(f"{self.name}: {value!r} is not one of {list(self.choices)}")
        return value

    def _scalar(self, kind: type, value: Any) -> Any:
        ok = {bool: lambda v: isinstance(v, bool),
              int: lambda v: isinstance(v, int) and not isinstance(v, bool),
              float: lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
              str: lambda v: isinstance(v, str)}[kind]
        if not ok(value):
            expected = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}[kind]
            raise ValueError(f"{self.name}: expected {expected}, got {value!r}")
        if kind is float:
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"{self.name}: must be finite, got {value}")
        return value

    def descriptor(self) -> Any:
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        constraints = [_WHEN_TEXT[self.when]]
        if self.choices is not None:
            constraints.append("one of " + ", ".join(self.choices))
        d = ParameterDescriptor(description=self.description, read_only=self.when == STARTUP, dynamic_typing=True,
                                additional_constraints="; ".join(constraints))
        if self.range is not None and self.kind is float:
            low, high = self.range
            d.floating_point_range = [FloatingPointRange(from_value=-math.inf if low is None else float(low),
                                                         to_value=math.inf if high is None else float(high))]
        elif self.range is not None and self.kind is int:
            low, high = self.range
            d.integer_range = [IntegerRange(from_value=-_INT_MAX if low is None else int(low),
                                            to_value=_INT_MAX if high is None else int(high), step=0)]
        return d


def _end(value: Any) -> str:
    return "inf" if value is None else str(value)


def param_specs(config_cls: type, defaults: Any = None, prefix: str = "",
                **overrides: Mapping[str, Any]) -> list[ParamSpec]:
    """The ParamSpecs of a config dataclass: every field with a description (in its metadata or
    in `overrides[name]`, which updates a field's metadata: a node may say, for a config it
    shares, which fields it applies live). Defaults from `defaults` (an instance) or the fields;
    an Enum default becomes its value, a string parameter. Parameter names are prefix + field."""
    specs = []
    for f in dataclasses.fields(config_cls):
        meta = {k: f.metadata.get(k) for k in ("description", "range", "choices", "item")}
        meta["when"] = f.metadata.get("when") or STARTUP
        meta.update(overrides.get(f.name, {}))
        if not meta["description"]:
            continue
        if defaults is not None:
            default = getattr(defaults, f.name)
        else:
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if isinstance(default, enum.Enum):
            default = default.value
        specs.append(ParamSpec(prefix + f.name, default, field=f.name, **meta))
    return specs


class NodeParameters(Generic[ConfigT]):
    """A config dataclass as the node's ROS parameters (see the module doc).

    Args:
        node: the rclpy Node (or LifecycleNode).
        config_cls: the dataclass; its constructor (and __post_init__) validates.
        apply: called with (new config, names changed) for an accepted change; it applies the
            change or raises ValueError with the reason (then nothing changes).
        configured: for CONFIGURE fields: returns True while the node is configured (refused).
        defaults: an instance whose values are the defaults (else the fields' defaults).
        prefix: parameter names are prefix + field name (e.g. 'detector.' for a section).
        overrides: per-field metadata updates (see param_specs).
    """

    def __init__(self, node: Any, config_cls: type[ConfigT],
                 apply: Callable[[ConfigT, set[str]], None] | None = None,
                 configured: Callable[[], bool] | None = None, defaults: ConfigT | None = None,
                 prefix: str = "", overrides: Mapping[str, Mapping[str, Any]] | None = None) -> None:
        self.node, self.config_cls, self.apply, self.configured = node, config_cls, apply, configured
        self.specs = {s.name: s for s in param_specs(config_cls, defaults, prefix, **(overrides or {}))}
        values = {}
        for spec in self.specs.values():
            declared = list(spec.default) if isinstance(spec.default, tuple) else spec.default
            values[spec.name] = node.declare_parameter(spec.name, declared, spec.descriptor()).value
        self.config: ConfigT = self.build(values)
        node.add_on_set_parameters_callback(self._on_set)

    def build(self, values: Mapping[str, Any]) -> ConfigT:
        """The config from parameter values; ValueError with the reason."""
        coerced = {self.specs[name].field: self.specs[name].coerce(value) for name, value in values.items()}
        try:
            return self.config_cls(**coerced)
        except (TypeError, ValueError) as err:
            raise ValueError(str(err)) from None

    def _on_set(self, params: list) -> Any:
        from rcl_interfaces.msg import SetParametersResult

        changes = {p.name: p.value for p in params if p.name in self.specs}
        if not changes:
            return SetParametersResult(successful=True)  # not ours (use_sim_time, ...)
        try:
            for name in changes:
                when = self.specs[name].when
                if when == STARTUP:
                    raise ValueError(f"{name} is read once at start: restart the node to change it")
                if when == CONFIGURE and self.configured is not None and self.configured():
                    raise ValueError(f"{name} is read at configure: deactivate and cleanup first, then set it")
            current = {name: self.node.get_parameter(name).value for name in self.specs}
            new = self.build({**current, **changes})
            if self.apply is not None:
                self.apply(new, set(changes))
        except ValueError as err:
            self.node.get_logger().warning(f"parameter change refused: {err}")
            return SetParametersResult(successful=False, reason=str(err))
        self.config = new
        self.node.get_logger().info("parameters set: " + ", ".join(f"{k}={v!r}" for k, v in changes.items()))
        return SetParametersResult(successful=True)


# ---------------------------------------------------------------------- diagnostics
def diagnostic_array(node: Any, name: str, level: Any, message: str, values: Mapping[str, Any],
                     stamp: Any = None) -> Any:
    """DiagnosticArray with one status `<node name>: <name>` (see diagnostic_statuses)."""
    return diagnostic_statuses(node, [(name, level, message, values)], stamp)


def diagnostic_statuses(node: Any, reports: Iterable[tuple[str, Any, str, Mapping[str, Any]]],
                        stamp: Any = None) -> Any:
    """DiagnosticArray of (name, level, message, values) reports, each status named
    `<node name>: <name>` with hardware_id = the node's fully qualified name (diagnostic_aggregator
    groups by it), stamped with the node's clock unless `stamp` (a builtin_interfaces Time).

    `level` is a DiagnosticStatus constant (OK, WARN, ERROR, STALE: bytes in rclpy) or an int."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from std_msgs.msg import Header

    statuses = [DiagnosticStatus(level=bytes([level]) if isinstance(level, int) else level,
                                 name=f"{node.get_name()}: {name}", message=message,
                                 hardware_id=node.get_fully_qualified_name(),
                                 values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])
                for name, level, message, values in reports]
    return DiagnosticArray(header=Header(stamp=stamp if stamp is not None else node.get_clock().now().to_msg()),
                           status=statuses)


def diagnostics_publisher(node: Any) -> Any:
    """The node's publisher on the absolute /diagnostics (what diagnostic_aggregator and
    rqt_robot_monitor read, whatever the node's namespace)."""
    from diagnostic_msgs.msg import DiagnosticArray

    from .topics import DIAGNOSTICS

    return node.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)


class ReleasingTransitions:
    """The end transitions every SpiRob lifecycle node shares: cleanup (-> unconfigured),
    shutdown (from any state -> finalized) and error all free what configure built through the
    node's own idempotent `release()` and succeed. Mix in before LifecycleNode."""

    def release(self) -> None:
        raise NotImplementedError

    def _released(self):
        from rclpy.lifecycle import TransitionCallbackReturn

        self.release()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state):
        return self._released()

    def on_shutdown(self, state):
        return self._released()

    def on_error(self, state):
        return self._released()


__all__ = ["STARTUP", "CONFIGURE", "LIVE", "param", "ParamSpec", "param_specs", "NodeParameters",
           "diagnostic_array", "diagnostic_statuses", "diagnostics_publisher", "ReleasingTransitions"]
