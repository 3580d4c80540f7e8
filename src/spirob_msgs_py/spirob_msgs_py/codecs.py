"""Codecs between numpy arrays and the standard ROS 2 messages SpiRob puts on the wire.

Decoders are duck-typed: they read the same field names from rclpy messages (sequences are
`array.array`) and from rosbags-deserialized messages (sequences are numpy arrays), so one
function serves live topics and bags. Encoders take a `factory` that says where message
classes come from (`RCLPY` or `ROSBAGS`), so bag writing needs no rclpy import.
Bulk data never goes through per-element Python loops: `array.array`/`np.frombuffer` only
(assigning a numpy array to an rclpy field costs about 23 ms per 147k floats; bytes, 0.05 ms).
"""
from __future__ import annotations

import array
import importlib
import math
import struct
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from spirob_description import TENDON_NAMES

from .topics import FLOAT32_MULTI_ARRAY_TYPE, JOINT_STATE_TYPE, JOINT_TRAJECTORY_TYPE, POINT_CLOUD2_TYPE

NS_PER_S = 1_000_000_000
BASE_FRAME = "spirob_base"

# sensor_msgs/PointField datatype constants (same in every ROS 2 distribution).
_POINTFIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_UINT8, _UINT32, _FLOAT32 = 2, 6, 7


class CodecError(ValueError):
    """A message that cannot be turned into (or made from) valid arrays; says why."""


# --------------------------------------------------------------------------- factories
class RclpyFactory:
    """rclpy message classes (`sensor_msgs.msg.JointState`, ...); imported on first use."""

    name = "rclpy"

    def __init__(self) -> None:
        self._classes: dict[str, type] = {}

    def message_class(self, type_name: str) -> type:
        cls = self._classes.get(type_name)
        if cls is None:
            package, kind, cls_name = type_name.split("/")
            cls = getattr(importlib.import_module(f"{package}.{kind}"), cls_name)
            self._classes[type_name] = cls
        return cls

    def new(self, type_name: str, **fields: Any) -> Any:
        return self.message_class(type_name)(**fields)

    def float64s(self, values: np.ndarray) -> array.array:
        return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())

    def float32s(self, values: np.ndarray) -> array.array:
        """A float32[] field in one memcpy (assigning numpy checks every element: 23 ms per 147k)."""
        return array.array("f", np.ascontiguousarray(values, dtype=np.float32).tobytes())

    def uint8s(self, buffer: Any) -> array.array:
        """A uint8[] field from any buffer (one memcpy; never element by element)."""
        values = array.array("B")
        values.frombytes(buffer)
        return values

    def serialize(self, msg: Any) -> bytes:
        from rclpy.serialization import serialize_message

        return serialize_message(msg)

    def deserialize(self, data: bytes, type_name: str) -> Any:
        from rclpy.serialization import deserialize_message

        return deserialize_message(data, self.message_class(type_name))


class RosbagsFactory:
    """rosbags dataclasses of `Stores.ROS2_JAZZY` (pure Python: no ROS installation needed)."""

    name = "rosbags"

    def __init__(self) -> None:
        self._typestore: Any = None

    @property
    def typestore(self) -> Any:
        if self._typestore is None:
            from rosbags.typesys import Stores, get_typestore

            self._typestore = get_typestore(Stores.ROS2_JAZZY)
        return self._typestore

    def message_class(self, type_name: str) -> type:
        try:
            return self.typestore.types[type_name]
        except KeyError:
            raise CodecError(f"message type {type_name!r} is not in the rosbags ROS2_JAZZY typestore") from None

    def new(self, type_name: str, **fields: Any) -> Any:
        return self.message_class(type_name)(**fields)

    def float64s(self, values: np.ndarray) -> np.ndarray:
        return np.array(values, dtype=np.float64).reshape(-1)

    def float32s(self, values: np.ndarray) -> np.ndarray:
        return np.array(values, dtype=np.float32).reshape(-1)

    def uint8s(self, buffer: Any) -> np.ndarray:
        return np.frombuffer(buffer, dtype=np.uint8)

    def serialize(self, msg: Any) -> bytes:
        return bytes(self.typestore.serialize_cdr(msg, msg.__msgtype__))

    def deserialize(self, data: bytes | memoryview, type_name: str) -> Any:
        """CDR bytes -> rosbags message, tolerating trailing bytes after the message.

        rclpy's serialize_message (and so raw bytes from rclpy) can end with slack that
        rosbags' `deserialize_cdr` rejects as a size mismatch (16 bytes per JointTrajectoryPoint
        here); the fields themselves decode identically, so read them with the same generated
        deserializer and ignore what follows."""
        from rosbags.serde import SerdeError

        data = memoryview(data)
        if len(data) < 4 or bytes(data[:2]) not in (b"\x00\x00", b"\x00\x01"):
            raise CodecError(f"{type_name}: {len(data)} bytes do not start with a CDR encapsulation header")
        msgdef = self.typestore.get_msgdef(type_name)
        deserialize = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
        try:
            message, _ = deserialize(data[4:], 0, msgdef.cls, self.typestore)
        except (SerdeError, struct.error, UnicodeDecodeError, ValueError, IndexError) as err:
            raise CodecError(f"{type_name}: cannot deserialize {len(data)} bytes: {err}") from None
        return message


RCLPY = RclpyFactory()
ROSBAGS = RosbagsFactory()
MessageFactory = RclpyFactory | RosbagsFactory


# --------------------------------------------------------------------------- stamps
def seconds_to_nanoseconds(seconds: float) -> int:
    """Seconds -> integer nanoseconds (rounded), rejecting NaN/inf."""
    if not math.isfinite(seconds):
        raise CodecError(f"time must be finite, got {seconds!r}")
    return int(round(float(seconds) * NS_PER_S))


def stamp_to_nanoseconds(stamp: Any) -> int:
    """builtin_interfaces Time/Duration (`.sec`, `.nanosec`) -> integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def stamp_to_seconds(stamp: Any) -> float:
    """builtin_interfaces Time/Duration -> float seconds (within 1 ns)."""
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9


def seconds_to_stamp(seconds: float, factory: MessageFactory = RCLPY,
                     type_name: str = "builtin_interfaces/msg/Time") -> Any:
    """Float seconds -> builtin_interfaces Time (or Duration) with nanosec in [0, 1e9)."""
    sec, nanosec = divmod(seconds_to_nanoseconds(seconds), NS_PER_S)
    if not -2**31 <= sec < 2**31:
        raise CodecError(f"time {seconds!r} s does not fit a builtin_interfaces int32 sec")
    return factory.new(type_name, sec=sec, nanosec=nanosec)


def _header(stamp_s: float, frame_id: str, factory: MessageFactory) -> Any:
    return factory.new("std_msgs/msg/Header", stamp=seconds_to_stamp(stamp_s, factory), frame_id=frame_id)


# --------------------------------------------------------------------------- helpers
def _as_float64(values: Any) -> np.ndarray:
    """A message's float sequence (array.array, numpy array or list) as a new float64 array."""
    if isinstance(values, array.array):
        return np.frombuffer(values, dtype=values.typecode).astype(np.float64)
    return np.array(values, dtype=np.float64).reshape(-1)


def _as_bytes(data: Any) -> Any:
    """A message's uint8 sequence as something np.frombuffer reads without copying."""
    if isinstance(data, (bytes, bytearray, memoryview, array.array, np.ndarray)):
        return data
    return bytes(data)


def _finite_vector(values: Any, length: int, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (length,):
        raise CodecError(f"{what} must have shape ({length},), got {arr.shape}")
    _check_finite(arr, what)
    return arr


def _check_finite(arr: np.ndarray, what: str) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        first = np.argwhere(bad)[0]
        raise CodecError(f"{what} holds {int(bad.sum())} non-finite value(s), first at index "
                         f"{tuple(int(i) for i in first)}: {arr[tuple(first)]}")


def _name_order(names: Sequence[str], expected: Sequence[str], what: str) -> np.ndarray | None:
    """Index that reorders message values (by `names`) into `expected` order; None if equal."""
    names = list(names)
    expected = list(expected)
    if names == expected:
        return None
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise CodecError(f"{what}: duplicate name(s) {dup}")
    known = set(expected)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise CodecError(f"{what}: unknown name(s) {unknown}; expected {expected[0]}..{expected[-1]}"
                         if len(expected) > 3 else f"{what}: unknown name(s) {unknown}; expected {expected}")
    have = set(names)
    missing = [n for n in expected if n not in have]
    if missing:
        raise CodecError(f"{what}: missing name(s) {missing}")
    position = {n: i for i, n in enumerate(names)}
    return np.array([position[n] for n in expected], dtype=np.intp)


def _named_field(values: Any, n_names: int, order: np.ndarray | None, what: str,
                 required: bool) -> np.ndarray | None:
    """One per-name field (position, velocity, effort): length-checked, finite, reordered."""
    arr = _as_float64(values)
    if arr.size == 0 and not required:
        return None
    if arr.size != n_names:
        raise CodecError(f"{what} has {arr.size} value(s) for {n_names} name(s)")
    _check_finite(arr, what)
    return arr if order is None else arr[order]


# --------------------------------------------------------------------------- JointState
@dataclass(frozen=True)
class JointSample:
    """One decoded joint state, in the expected joint order."""

    stamp_s: float
    position: np.ndarray  # [n] rad
    velocity: np.ndarray | None  # [n] rad/s, None when the message carries none


def encode_joint_state(stamp_s: float, names: Sequence[str], position: Any, velocity: Any = None,
                       effort: Any = None, frame_id: str = "", factory: MessageFactory = RCLPY) -> Any:
    """sensor_msgs/JointState; omitted fields go out empty (ROS convention for "not measured")."""
    names = [str(n) for n in names]
    n = len(names)
    if len(set(names)) != n:
        raise CodecError(f"joint names must be unique, got {names}")
    fields = {}
    for key, values in (("position", position), ("velocity", velocity), ("effort", effort)):
        arr = np.zeros(0) if values is None else _finite_vector(values, n, key)
        fields[key] = factory.float64s(arr)
    return factory.new(JOINT_STATE_TYPE, header=_header(stamp_s, frame_id, factory), name=names, **fields)


def decode_joint_state(msg: Any, expected_names: Sequence[str]) -> JointSample:
    """JointState -> JointSample reordered to `expected_names`; CodecError on any bad field."""
    order = _name_order(msg.name, expected_names, "joint state")
    n = len(msg.name)
    position = _named_field(msg.position, n, order, "joint state position", required=True)
    velocity = _named_field(msg.velocity, n, order, "joint state velocity", required=False)
    return JointSample(stamp_to_seconds(msg.header.stamp), position, velocity)


def encode_tendon_command(stamp_s: float, tensions: Any, frame_id: str = "",
                          factory: MessageFactory = RCLPY) -> Any:
    """Tendon command as JointState: names tendon_1, tendon_2; effort = tension (N) from stamp on."""
    return encode_joint_state(stamp_s, TENDON_NAMES, None, effort=tensions, frame_id=frame_id,
                              factory=factory)


def decode_tendon_command(msg: Any) -> tuple[float, np.ndarray]:
    """JointState tendon command -> (stamp_s, tensions[2] in tendon_1, tendon_2 order)."""
    order = _name_order(msg.name, TENDON_NAMES, "tendon command")
    tensions = _named_field(msg.effort, len(msg.name), order, "tendon command effort", required=True)
    return stamp_to_seconds(msg.header.stamp), tensions


# --------------------------------------------------------------------------- plan
@dataclass(frozen=True)
class CommandPlan:
    """Nominal tensions over the coming horizon."""

    stamp_s: float
    times: np.ndarray  # [H] s after stamp (time_from_start)
    tensions: np.ndarray  # [H, 2] N


def encode_command_plan(stamp_s: float, times: Any, tensions: Any, frame_id: str = "",
                        factory: MessageFactory = RCLPY) -> Any:
    """trajectory_msgs/JointTrajectory: points[h].effort = tensions[h], time_from_start = times[h]."""
    times = np.asarray(times, dtype=np.float64)
    tensions = np.asarray(tensions, dtype=np.float64)
    if times.ndim != 1 or times.size == 0 or tensions.shape != (times.size, 2):
        raise CodecError(f"plan needs times [H>0] and tensions [H, 2], got {times.shape} and {tensions.shape}")
    _check_finite(times, "plan times")
    _check_finite(tensions, "plan tensions")
    _check_increasing(times, "plan times")
    empty = factory.float64s(np.zeros(0))
    points = [
        factory.new("trajectory_msgs/msg/JointTrajectoryPoint", positions=empty, velocities=empty,
                    accelerations=empty, effort=factory.float64s(tension),
                    time_from_start=seconds_to_stamp(t, factory, "builtin_interfaces/msg/Duration"))
        for t, tension in zip(times.tolist(), tensions)
    ]
    return factory.new(JOINT_TRAJECTORY_TYPE, header=_header(stamp_s, frame_id, factory),
                       joint_names=list(TENDON_NAMES), points=points)


def decode_command_plan(msg: Any) -> CommandPlan:
    """JointTrajectory -> CommandPlan (tensions in tendon order); CodecError on bad content."""
    order = _name_order(msg.joint_names, TENDON_NAMES, "command plan")
    if len(msg.points) == 0:
        raise CodecError("command plan has no points")
    n = len(msg.joint_names)
    efforts = [p.effort for p in msg.points]
    tensions = None
    if all(len(e) == n for e in efforts):  # one array for the whole plan (4.3 -> 0.7 ms for 300 points)
        tensions = np.array(efforts, dtype=np.float64).reshape(len(efforts), n)
        tensions = (tensions if order is None else tensions[:, order]) if np.isfinite(tensions).all() else None
    if tensions is None:  # point by point, so that the error names the first bad point
        tensions = np.stack([_named_field(e, n, order, f"command plan point {h} effort", required=True)
                             for h, e in enumerate(efforts)])
    times = np.array([stamp_to_seconds(p.time_from_start) for p in msg.points])
    _check_increasing(times, "command plan time_from_start")
    return CommandPlan(stamp_to_seconds(msg.header.stamp), times, tensions)


def _check_increasing(values: np.ndarray, what: str) -> None:
    if values.size > 1:
        bad = np.flatnonzero(np.diff(values) <= 0)
        if bad.size:
            i = int(bad[0])
            raise CodecError(f"{what} must increase strictly: [{i}] = {values[i]}, [{i + 1}] = {values[i + 1]}")
    if values.size and values[0] < 0:
        raise CodecError(f"{what} must be >= 0, got {values[0]}")


# --------------------------------------------------------------------------- PointCloud2
def _cloud_dtype(layout: Sequence[tuple[str, int]], itemsize: int) -> np.dtype:
    offsets, names, formats, offset = [], [], [], 0
    for name, datatype in layout:
        names.append(name)
        formats.append("<" + _POINTFIELD_TYPES[datatype])
        offsets.append(offset)
        offset += np.dtype(_POINTFIELD_TYPES[datatype]).itemsize
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": itemsize})


MARKER_LAYOUT = (("x", _FLOAT32), ("y", _FLOAT32), ("z", _FLOAT32), ("id", _UINT32), ("valid", _UINT8))
MARKER_DTYPE = _cloud_dtype(MARKER_LAYOUT, 20)  # 17 bytes of fields, padded to 4-byte alignment
ENSEMBLE_LAYOUT = (("x", _FLOAT32), ("y", _FLOAT32), ("z", _FLOAT32), ("q", _FLOAT32), ("t", _FLOAT32),
                   ("sample", _UINT32), ("step", _UINT32), ("link", _UINT32))
ENSEMBLE_DTYPE = _cloud_dtype(ENSEMBLE_LAYOUT, 32)


def _encode_cloud(stamp_s: float, frame_id: str, layout: Sequence[tuple[str, int]], points: np.ndarray,
                  is_dense: bool, factory: MessageFactory) -> Any:
    """An unorganized PointCloud2 (height 1) holding the structured array `points`."""
    dtype, n_points = points.dtype, points.size
    fields = [factory.new("sensor_msgs/msg/PointField", name=name, offset=dtype.fields[name][1],
                          datatype=datatype, count=1) for name, datatype in layout]
    msg = factory.new(POINT_CLOUD2_TYPE, header=_header(stamp_s, frame_id, factory), height=1,
                      width=n_points, fields=fields, is_bigendian=False, point_step=dtype.itemsize,
                      row_step=dtype.itemsize * n_points,
                      data=factory.uint8s(np.ascontiguousarray(points).reshape(-1).view(np.uint8)),
                      is_dense=is_dense)
    return msg


def _decode_cloud(msg: Any, layout: Sequence[tuple[str, int]], what: str) -> np.ndarray:
    """PointCloud2 -> structured array with the `layout` fields, whatever the producer's offsets."""
    by_name = {f.name: f for f in msg.fields}
    names, formats, offsets = [], [], []
    order = ">" if msg.is_bigendian else "<"
    for name, datatype in layout:
        f = by_name.get(name)
        if f is None:
            raise CodecError(f"{what}: field {name!r} missing; fields are {sorted(by_name)}")
        if int(f.datatype) != datatype or int(f.count) != 1:
            raise CodecError(f"{what}: field {name!r} has datatype {f.datatype} count {f.count}, "
                             f"expected datatype {datatype} count 1")
        size = np.dtype(_POINTFIELD_TYPES[datatype]).itemsize
        if int(f.offset) + size > int(msg.point_step):
            raise CodecError(f"{what}: field {name!r} at offset {f.offset} overruns point_step {msg.point_step}")
        names.append(name)
        formats.append(order + _POINTFIELD_TYPES[datatype])
        offsets.append(int(f.offset))
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(msg.point_step)})
    n_points = int(msg.width) * int(msg.height)
    data = _as_bytes(msg.data)
    n_bytes = memoryview(data).nbytes
    if int(msg.row_step) != int(msg.point_step) * int(msg.width) or n_bytes != n_points * int(msg.point_step):
        raise CodecError(f"{what}: {n_bytes} data bytes do not match width {msg.width} x height {msg.height} "
                         f"x point_step {msg.point_step} (row_step {msg.row_step})")
    return np.frombuffer(data, dtype=dtype, count=n_points)


@dataclass(frozen=True)
class Markers:
    """Marker positions in the base frame; invalid markers (not seen) have valid False."""

    stamp_s: float
    xy: np.ndarray  # [M, 2] m
    ids: np.ndarray  # [M] int64
    valid: np.ndarray  # [M] bool
    frame_id: str = BASE_FRAME


def encode_markers(stamp_s: float, xy: Any, ids: Any, valid: Any, frame_id: str = BASE_FRAME,
                   factory: MessageFactory = RCLPY) -> Any:
    """PointCloud2 with x, y, z (float32 m), id (uint32), valid (uint8); invalid points may be NaN."""
    xy = np.asarray(xy, dtype=np.float64)
    ids = np.asarray(ids)
    valid = np.asarray(valid, dtype=bool)
    m = xy.shape[0] if xy.ndim == 2 else -1
    if xy.shape != (m, 2) or ids.shape != (m,) or valid.shape != (m,):
        raise CodecError(f"markers need xy [M, 2], ids [M], valid [M], got {xy.shape}, {ids.shape}, {valid.shape}")
    if m and (ids.min() < 0 or ids.max() >= 2**32 or not np.array_equal(ids, np.round(ids))):
        raise CodecError(f"marker ids must be integers in [0, 2^32), got {ids.tolist()}")
    _check_finite(xy[valid], "valid marker xy")
    points = np.zeros(m, dtype=MARKER_DTYPE)
    points["x"], points["y"], points["z"] = xy[:, 0], xy[:, 1], 0.0
    points["id"], points["valid"] = ids, valid
    return _encode_cloud(stamp_s, frame_id, MARKER_LAYOUT, points, bool(valid.all()), factory)


def decode_markers(msg: Any) -> Markers:
    """PointCloud2 markers -> Markers; CodecError on a bad layout or non-finite valid points."""
    points = _decode_cloud(msg, MARKER_LAYOUT, "markers")
    xy = np.stack([points["x"], points["y"]], axis=-1).astype(np.float64)
    valid = points["valid"] != 0
    _check_finite(xy[valid], "valid marker xy")
    return Markers(stamp_to_seconds(msg.header.stamp), xy, points["id"].astype(np.int64), valid,
                   msg.header.frame_id)


@dataclass(frozen=True)
class Ensemble:
    """K sampled trajectories over H steps of the n link centres and joint angles."""

    positions: np.ndarray  # [K, H, n, 2] m, base frame (forward kinematics of the angles)
    angles: np.ndarray  # [K, H, n] rad
    times: np.ndarray  # [H] s after stamp
    stamp_s: float  # time of the newest observation the ensemble is conditioned on
    frame_id: str = field(default=BASE_FRAME)


#: Labels of the ensemble's Float32MultiArray dimensions, outermost first (C order).
ENSEMBLE_DIMS = ("sample", "step", "joint")


def _check_ensemble_arrays(angles: np.ndarray, times: np.ndarray, positions: np.ndarray | None = None) -> None:
    if angles.ndim != 3 or times.shape != angles.shape[1:2] or 0 in angles.shape \
            or (positions is not None and positions.shape != angles.shape + (2,)):
        shapes = f"{angles.shape}, {times.shape}" + ("" if positions is None else f", {positions.shape}")
        raise CodecError(f"ensemble needs angles [K, H, n], times [H]"
                         f"{'' if positions is None else ', positions [K, H, n, 2]'} (all non-empty), got {shapes}")
    for arr, what in ((angles, "ensemble angles"), (times, "ensemble times"), (positions, "ensemble positions")):
        if arr is not None:
            _check_finite(arr, what)


def _grid_interval(times: np.ndarray) -> float:
    """dt of the grid times = dt, 2 dt, ..., H dt (the only grid the ensemble message carries)."""
    dt = float(times[0])
    if not dt > 0 or not np.allclose(times, dt * np.arange(1, times.size + 1), rtol=1e-9, atol=1e-12):
        raise CodecError(f"ensemble times must be dt, 2 dt, ..., H dt after the stamp, got {times[:3].tolist()}...")
    return dt


def _step_label(stamp_s: float, dt: float) -> str:
    sec, nanosec = divmod(seconds_to_nanoseconds(stamp_s), NS_PER_S)
    return f"step; stamp={sec}.{nanosec:09d}; dt={dt!r}"


def _parse_step_label(label: str) -> tuple[float, float]:
    """'step; stamp=<sec>.<9-digit nanosec>; dt=<s>' -> (stamp_s, dt)."""
    parts = [part.strip() for part in str(label).split(";")]
    if parts[0] != "step":
        raise CodecError(f"ensemble dimension 1 must be labelled 'step; stamp=...; dt=...', got {label!r}")
    try:
        values = dict(part.split("=", 1) for part in parts[1:])
        sec, nanosec = values["stamp"].split(".")
        stamp_s, dt = int(sec) + int(nanosec) * 1e-9, float(values["dt"])
    except (KeyError, ValueError) as err:
        raise CodecError(f"ensemble step label {label!r} lacks a stamp=<sec>.<nanosec> or dt=<s>: {err}") from None
    if not (math.isfinite(dt) and dt > 0) or len(nanosec) != 9:
        raise CodecError(f"ensemble step label {label!r}: need dt > 0 and 9 nanosecond digits")
    return stamp_s, dt


def encode_ensemble(stamp_s: float, angles: Any, times: Any, factory: MessageFactory = RCLPY) -> Any:
    """std_msgs/Float32MultiArray of the joint angles [K, H, n] (rad, C order).

    Layout: dim[0] 'sample' (size K, stride K H n), dim[1] 'step; stamp=<sec>.<nanosec>; dt=<s>'
    (size H, stride H n), dim[2] 'joint' (size n, stride n), data_offset 0. The array has no
    header, so the stamp (the newest joint state it was conditioned on, exact to the ns) and the
    time grid travel in the step label: step h is at stamp + (h + 1) dt. 4 bytes a value:
    K 64 x H 300 x n 23 = 1.77 MB. float32 keeps |angle| < 8 rad to 4.8e-7 rad (joint limits are
    +/- 0.52 rad: 3e-8 rad); the model samples in float32, so nothing is lost."""
    angles = np.asarray(angles)
    times = np.asarray(times, dtype=np.float64)
    _check_ensemble_arrays(angles, times)
    dt = _grid_interval(times)
    k, h, n = angles.shape
    dims = [factory.new("std_msgs/msg/MultiArrayDimension", label=label, size=size, stride=stride)
            for label, size, stride in (("sample", k, k * h * n), (_step_label(stamp_s, dt), h, h * n),
                                        ("joint", n, n))]
    layout = factory.new("std_msgs/msg/MultiArrayLayout", dim=dims, data_offset=0)
    return factory.new(FLOAT32_MULTI_ARRAY_TYPE, layout=layout, data=factory.float32s(angles))


def encode_ensemble_cloud(stamp_s: float, positions: Any, angles: Any, times: Any, frame_id: str = BASE_FRAME,
                          factory: MessageFactory = RCLPY) -> Any:
    """The optional RViz view: PointCloud2 with one point per (sample, step, link) in C order
    (x, y, z, q, t float32; sample, step, link uint32: 32 bytes a point, 14.1 MB for 64 x 300 x 23)."""
    positions = np.asarray(positions)
    angles = np.asarray(angles)
    times = np.asarray(times, dtype=np.float64)
    _check_ensemble_arrays(angles, times, positions)
    k, h, n = angles.shape
    points = np.empty((k, h, n), dtype=ENSEMBLE_DTYPE)
    points["x"] = positions[..., 0]
    points["y"] = positions[..., 1]
    points["z"] = 0.0
    points["q"] = angles
    points["t"] = times[None, :, None]
    points["sample"] = np.arange(k, dtype=np.uint32)[:, None, None]
    points["step"] = np.arange(h, dtype=np.uint32)[None, :, None]
    points["link"] = np.arange(n, dtype=np.uint32)[None, None, :]
    return _encode_cloud(stamp_s, frame_id, ENSEMBLE_LAYOUT, points, True, factory)


def ensemble_stamp_s(msg: Any) -> float:
    """The stamp of an ensemble message (either format) without decoding its data: what a
    monitor needs to measure latency (receipt minus the newest joint state it is conditioned on)."""
    if hasattr(msg, "fields"):
        return stamp_to_seconds(msg.header.stamp)
    if len(msg.layout.dim) != 3:
        raise CodecError(f"ensemble layout must have dims (sample, step, joint), got {len(msg.layout.dim)} dims")
    return _parse_step_label(msg.layout.dim[1].label)[0]


def decode_ensemble(msg: Any, robot: Any = None) -> Ensemble:
    """prediction/ensemble -> Ensemble: a Float32MultiArray of angles (positions by forward
    kinematics of `robot`, default the shipped description) or the PointCloud2 view."""
    if hasattr(msg, "fields"):
        return decode_ensemble_cloud(msg)
    from spirob_description import default_robot, forward_kinematics

    dims = list(msg.layout.dim)
    if len(dims) != 3 or dims[0].label != "sample" or dims[2].label != "joint":
        raise CodecError(f"ensemble layout must have dims (sample, step, joint), got {[d.label for d in dims]}")
    stamp_s, dt = _parse_step_label(dims[1].label)
    k, h, n = (int(d.size) for d in dims)
    if [int(d.stride) for d in dims] != [k * h * n, h * n, n] or 0 in (k, h, n):
        raise CodecError(f"ensemble dims sizes {[k, h, n]} need strides {[k * h * n, h * n, n]}, got "
                         f"{[int(d.stride) for d in dims]}")
    data = msg.data
    values = np.frombuffer(data, np.float32) if isinstance(data, array.array) else np.asarray(data, np.float32)
    offset = int(msg.layout.data_offset)
    if values.size != offset + k * h * n:
        raise CodecError(f"ensemble has {values.size} values, its layout needs {offset} + {k} x {h} x {n}")
    angles = values[offset:].reshape(k, h, n)
    _check_finite(angles, "ensemble angles")
    robot = robot or default_robot()
    if n != robot.n_joints:
        raise CodecError(f"ensemble has {n} joints, the robot has {robot.n_joints}")
    positions = forward_kinematics(angles.astype(np.float64), robot)
    return Ensemble(positions, angles.astype(np.float64), dt * np.arange(1, h + 1), stamp_s)


def decode_ensemble_cloud(msg: Any) -> Ensemble:
    """PointCloud2 ensemble -> Ensemble; points may come in any order but each (k, h, i) once."""
    points = _decode_cloud(msg, ENSEMBLE_LAYOUT, "ensemble")
    total = points.shape[0]
    if total == 0:
        raise CodecError("ensemble has no points")
    sample, step, link = (points[name].astype(np.int64) for name in ("sample", "step", "link"))
    k, h, n = int(sample.max()) + 1, int(step.max()) + 1, int(link.max()) + 1
    if k * h * n != total:
        raise CodecError(f"ensemble has {total} points but its indices span {k} samples x {h} steps x {n} links")
    flat = (sample * h + step) * n + link
    if not np.array_equal(flat, np.arange(total)):  # not in canonical order: scatter by index
        counts = np.bincount(flat, minlength=total)
        if (counts != 1).any():
            raise CodecError(f"ensemble repeats {int((counts > 1).sum())} (sample, step, link) index triple(s)")
        points = points[np.argsort(flat)]
    values = {name: points[name].astype(np.float64) for name in ("x", "y", "q", "t")}
    for name, arr in values.items():
        _check_finite(arr, f"ensemble field {name}")
    times = values["t"].reshape(k, h, n)[0, :, 0].copy()
    if not np.array_equal(np.broadcast_to(times[None, :, None], (k, h, n)), values["t"].reshape(k, h, n)):
        raise CodecError("ensemble points of one step disagree on t")
    positions = np.stack([values["x"], values["y"]], axis=-1).reshape(k, h, n, 2)
    return Ensemble(positions, values["q"].reshape(k, h, n), times, stamp_to_seconds(msg.header.stamp),
                    msg.header.frame_id)
