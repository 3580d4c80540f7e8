"""node_support: parameters from dataclass field metadata (descriptors, type and range checks,
the on-set callback applying or refusing with a reason) on a real rclpy node in its own
context, and the one diagnostics builder."""
from __future__ import annotations

from dataclasses import dataclass

import pytest
import rclpy
from rclpy.parameter import Parameter

from spirob_msgs_py.node_support import CONFIGURE, LIVE, NodeParameters, diagnostic_statuses, param, param_specs


@dataclass(frozen=True)
class Demo:
    rate_hz: float = param(10.0, "a rate", range=(0.1, 100.0), when=LIVE)
    count: int = param(3, "a count", range=(1, None), when=LIVE)
    mode: str = param("a", "a mode", choices=("a", "b"), when=CONFIGURE)
    names: list = param([], "some names", item=str)
    gains: tuple = param((1.0, 2.0), "two gains", when=LIVE)

    def __post_init__(self) -> None:
        if self.count > 10 * self.rate_hz:
            raise ValueError(f"count ({self.count}) must be at most 10 x rate_hz ({self.rate_hz})")


@pytest.fixture
def node():
    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node("demo", namespace="/x", context=context)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=context)


def test_specs_come_from_field_metadata():
    specs = {s.name: s for s in param_specs(Demo, prefix="p.")}
    assert specs["p.rate_hz"].description == "a rate" and specs["p.rate_hz"].field == "rate_hz"
    assert specs["p.names"].coerce(None) == [] and specs["p.gains"].coerce([3, 4]) == (3.0, 4.0)
    with pytest.raises(ValueError, match=r"p.rate_hz: 200.0 is outside \[0.1, 100.0\]"):
        specs["p.rate_hz"].coerce(200.0)
    with pytest.raises(ValueError, match="p.count: expected an integer, got 2.5"):
        specs["p.count"].coerce(2.5)
    with pytest.raises(ValueError, match=r"p.mode: 'c' is not one of \['a', 'b'\]"):
        specs["p.mode"].coerce("c")
    with pytest.raises(ValueError, match="must be finite"):
        specs["p.rate_hz"].coerce(float("nan"))


def test_declared_with_descriptors_and_changed_live_or_refused(node):
    applied = []
    configured = [False]
    params = NodeParameters(node, Demo, apply=lambda new, changed: applied.append((new, changed)),
                            configured=lambda: configured[0])
    d = node.describe_parameter("rate_hz")
    assert d.description == "a rate" and d.floating_point_range[0].to_value == 100.0 and not d.read_only
    assert node.describe_parameter("names").read_only  # read once
    assert node.describe_parameter("count").integer_range[0].from_value == 1

    assert node.set_parameters([Parameter("rate_hz", value=5)])[0].successful  # an int is a number
    assert params.config.rate_hz == 5.0 and applied[-1][1] == {"rate_hz"}
    result = node.set_parameters([Parameter("count", value=60)])[0]  # the dataclass's own check
    assert not result.successful and "at most 10 x rate_hz" in result.reason and params.config.count == 3
    result = node.set_parameters([Parameter("rate_hz", value="fast")])[0]
    assert not result.successful and result.reason == "rate_hz: expected a number, got 'fast'"
    assert node.get_parameter("rate_hz").value == 5  # nothing of a refused change is stored
    assert not node.set_parameters([Parameter("names", value=["x"])])[0].successful  # read-only
    assert node.set_parameters([Parameter("mode", value="b")])[0].successful  # not configured yet
    configured[0] = True
    result = node.set_parameters([Parameter("mode", value="a")])[0]
    assert not result.successful and "read at configure" in result.reason


def test_an_apply_callback_can_refuse(node):
    def apply(new, changed):
        raise ValueError("not now")

    NodeParameters(node, Demo, apply=apply)
    result = node.set_parameters([Parameter("count", value=4)])[0]
    assert not result.successful and result.reason == "not now" and node.get_parameter("count").value == 3


def test_diagnostics_name_the_node(node):
    msg = diagnostic_statuses(node, [("a", 0, "fine", {"k": 1}), ("b", 1, "hmm", {})])
    assert [s.name for s in msg.status] == ["demo: a", "demo: b"]
    assert {s.hardware_id for s in msg.status} == {"/x/demo"} and msg.status[1].level == b"\x01"
    assert msg.status[0].values[0].key == "k" and msg.status[0].values[0].value == "1"
