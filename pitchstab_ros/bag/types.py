"""Message types without rclpy: the rosbags Jazzy typestore, message construction, type names.

Messages are rosbags dataclass instances (attribute access like rclpy messages). Primitive arrays
are numpy arrays, ``byte``/``char`` fields are ints (rclpy's ``bytes`` constants such as
``DiagnosticStatus.WARN`` are accepted by :func:`make_message` and converted).
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from .errors import BagError

_OLD_NAME = re.compile(r"^([A-Za-z0-9_]+)/([A-Za-z0-9_]+)$")

_NP_DTYPES = {
    "bool": np.bool_,
    "byte": np.int8,
    "char": np.uint8,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}
_INT_RANGES = {
    "byte": (-(2**7), 2**7 - 1),  # rosbags maps ROS 2 byte to a signed octet
    "char": (0, 255),
    "uint8": (0, 255),
    "int8": (-(2**7), 2**7 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
}


def normalize_msgtype(name: str) -> str:
    """``pkg/Type`` (old rosbag2 bags) -> ``pkg/msg/Type``; ``pkg/msg/Type`` unchanged."""
    name = name.strip()
    m = _OLD_NAME.match(name)
    if m:
        return f"{m.group(1)}/msg/{m.group(2)}"
    return name


@functools.cache
def jazzy_typestore() -> Typestore:
    """The process-wide rosbags typestore of ROS 2 Jazzy's standard messages."""
    return get_typestore(Stores.ROS2_JAZZY)


def msgdef_and_hash(msgtype: str, typestore: Typestore | None = None) -> tuple[str, str]:
    """The ``ros2msg`` schema text (dependencies concatenated as rosbag2 does) and RIHS01 hash.

    Raises
    ------
    BagError
        If the type is not in the typestore.
    """
    ts = typestore or jazzy_typestore()
    if msgtype not in ts.fielddefs:
        msg = f"message type {msgtype!r} is not known; use a ROS 2 Jazzy standard type"
        raise BagError(msg)
    text, _ = ts.generate_msgdef(msgtype, ros_version=2)
    return text, ts.hash_rihs01(msgtype)


def make_message(msgtype: str, **fields: Any) -> object:
    """Build a message of a ROS 2 Jazzy type: ``make_message("std_msgs/msg/Float64", data=1.0)``.

    Nested messages may be given as dicts or as instances; fields not given get their ROS
    default (0, ``""``, empty sequence, zero-filled fixed array, default nested message such as
    ``header.stamp`` = 0). Primitive arrays accept lists; ``bytes`` of length 1 are accepted for
    ``byte``/``char``/``uint8`` fields (rclpy's constants).

    Raises
    ------
    BagError
        For an unknown type, an unknown field, or a value of the wrong kind.
    """
    ts = jazzy_typestore()
    msgtype = normalize_msgtype(msgtype)
    return _build(ts, msgtype, fields, msgtype)


def _build(ts: Typestore, msgtype: str, fields: Mapping[str, Any], where: str) -> object:
    if msgtype not in ts.fielddefs:
        msg = f"message type {msgtype!r} is not known; use a ROS 2 Jazzy standard type"
        raise BagError(msg)
    _, fdefs = ts.fielddefs[msgtype]
    names = [n for n, _ in fdefs]
    unknown = set(fields) - set(names)
    if unknown:
        msg = f"{where}: unknown field(s) {sorted(unknown)} for {msgtype}; its fields are {names}"
        raise BagError(msg)
    kwargs = {}
    for name, desc in fdefs:
        path = f"{where}.{name}"
        if name in fields:
            kwargs[name] = _convert(ts, desc, fields[name], path)
        else:
            kwargs[name] = _default(ts, desc, path)
    return ts.types[msgtype](**kwargs)


def _default(ts: Typestore, desc: Any, path: str) -> Any:
    kind, arg = desc
    if kind == Nodetype.BASE:
        return _default_base(arg[0])
    if kind == Nodetype.NAME:
        return _build(ts, arg, {}, path)
    sub, length = arg
    if kind == Nodetype.ARRAY:
        if sub[0] == Nodetype.BASE and sub[1][0] != "string":
            return np.zeros(length, dtype=_NP_DTYPES[sub[1][0]])
        return [_default(ts, sub, path) for _ in range(length)]
    # SEQUENCE
    if sub[0] == Nodetype.BASE and sub[1][0] != "string":
        return np.zeros(0, dtype=_NP_DTYPES[sub[1][0]])
    return []


def _default_base(typ: str) -> Any:
    if typ == "string":
        return ""
    if typ == "bool":
        return False
    if typ in ("float32", "float64"):
        return 0.0
    return 0


def _convert(ts: Typestore, desc: Any, value: Any, path: str) -> Any:
    kind, arg = desc
    if kind == Nodetype.BASE:
        return _convert_base(arg[0], value, path)
    if kind == Nodetype.NAME:
        if isinstance(value, Mapping):
            return _build(ts, arg, value, path)
        if getattr(value, "__msgtype__", None) != arg:
            got = getattr(value, "__msgtype__", type(value).__name__)
            msg = f"{path} must be a {arg} (a dict or make_message instance), got {got}"
            raise BagError(msg)
        return value
    sub, length = arg
    if sub[0] == Nodetype.BASE and sub[1][0] != "string":
        try:
            arr = np.asarray(
                [_convert_base(sub[1][0], v, path) for v in value]
                if not isinstance(value, np.ndarray)
                else value,
                dtype=_NP_DTYPES[sub[1][0]],
            )
        except (TypeError, ValueError) as exc:
            msg = f"{path} must be a sequence of {sub[1][0]}, got {value!r} ({exc})"
            raise BagError(msg) from None
        arr = np.ascontiguousarray(arr.reshape(-1))
    else:
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
            msg = f"{path} must be a sequence, got {type(value).__name__}"
            raise BagError(msg)
        arr = [_convert(ts, sub, v, f"{path}[{i}]") for i, v in enumerate(value)]
    if kind == Nodetype.ARRAY and len(arr) != length:
        msg = f"{path} must have exactly {length} elements, got {len(arr)}"
        raise BagError(msg)
    if kind == Nodetype.SEQUENCE and length and len(arr) > length:
        msg = f"{path} may have at most {length} elements, got {len(arr)}"
        raise BagError(msg)
    return arr


def _convert_base(typ: str, value: Any, path: str) -> Any:
    try:
        if typ == "string":
            if not isinstance(value, str):
                raise TypeError("not a str")
            return value
        if typ == "bool":
            return bool(value)
        if typ in ("float32", "float64"):
            if isinstance(value, (str, bytes)):
                raise TypeError("not a number")
            return float(value)
        if typ in _INT_RANGES:
            if isinstance(value, (bytes, bytearray)):
                if len(value) != 1:
                    raise TypeError("bytes must have length 1")
                value = value[0] - 256 if typ == "byte" and value[0] > 127 else value[0]
            if isinstance(value, str):
                raise TypeError("not an integer")
            if isinstance(value, float) and not value.is_integer():
                raise TypeError("not an integer")
            ivalue = int(value)
            lo, hi = _INT_RANGES[typ]
            if not lo <= ivalue <= hi:
                raise ValueError(f"out of range [{lo}, {hi}]")
            return ivalue
    except (TypeError, ValueError) as exc:
        msg = f"{path} must be {typ}, got {value!r} ({exc})"
        raise BagError(msg) from None
    msg = f"{path}: field type {typ} is not supported"
    raise BagError(msg)
