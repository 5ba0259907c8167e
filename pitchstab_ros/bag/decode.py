"""Schema -> decoder: the CDR decoder of each channel, built from the bag's own schema text.

The types of a bag's schemas (ros2msg, or ros2idl as rosbag2 writes it) are registered in one
rosbags typestore per bag; a schema that disagrees with an earlier one on a shared type gets a
store of its own. A schema that cannot serve gives a :class:`Decoder` without a store and with
the reason in ``error``; its topic is then undecodable and the others are still read.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from rosbags.typesys import Stores, TypesysError, get_types_from_idl, get_types_from_msg
from rosbags.typesys import get_typestore as _get_typestore
from rosbags.typesys.store import Typestore

from ..text import first_line
from .types import jazzy_typestore

_SEPARATOR = "=" * 80 + "\n"  # between the definitions of a ros2idl schema rosbag2 writes


@dataclass
class Decoder:
    """CDR bytes -> message of ``msgtype`` (``typestore`` None: cannot decode, see ``error``)."""

    msgtype: str
    typestore: Typestore | None
    error: str = ""
    _le: Any = None  # rosbags' generated little-endian deserializer, set on first use
    _cls: Any = None

    def decode(self, data: bytes | memoryview) -> object:
        """CDR -> message. Little-endian CDR (all of ROS 2 on x86/ARM) takes rosbags' generated
        deserializer directly; anything else goes through ``Typestore.deserialize_cdr``."""
        store = self.typestore
        assert store is not None
        if self._le is None:
            md = store.get_msgdef(self.msgtype)
            self._le, self._cls = md.deserialize_cdr_le, md.cls
        if len(data) >= 4 and data[0] == 0 and data[1] == 1:
            msg, pos = self._le(data[4:], 0, self._cls, store)
            if pos + 4 + 3 < len(data):
                raise ValueError(f"CDR message size mismatch for {self.msgtype!r}")
            return msg
        return store.deserialize_cdr(data, self.msgtype)


class Decoders:
    """The decoders of one bag: one per distinct (type, schema encoding, schema text)."""

    def __init__(self) -> None:
        self._cache: dict[tuple[str, str, bytes], Decoder] = {}
        self._typestore = _get_typestore(Stores.EMPTY)

    def for_schema(self, msgtype: str, encoding: str, data: bytes) -> Decoder:
        """The decoder of a channel whose schema says ``encoding`` and ``data``."""
        key = (msgtype, encoding, bytes(data))
        if key not in self._cache:
            self._cache[key] = self._make(msgtype, encoding, bytes(data))
        return self._cache[key]

    @staticmethod
    def without_schema(msgtype: str) -> Decoder:
        """The decoder of a channel without a schema: a Jazzy standard type, or none."""
        if msgtype and msgtype in jazzy_typestore().fielddefs:
            return Decoder(msgtype, jazzy_typestore())
        what = msgtype or "unknown type"
        return Decoder(
            msgtype, None, f"no schema for {what} in the bag and not a Jazzy standard type"
        )

    def _make(self, msgtype: str, encoding: str, data: bytes) -> Decoder:
        text = data.decode("utf-8", errors="replace")
        if encoding not in ("ros2msg", "ros2idl"):
            return Decoder(
                msgtype, None, f"schema encoding {encoding!r} is not supported (ros2msg, ros2idl)"
            )
        if not text.strip():
            if msgtype in jazzy_typestore().fielddefs:
                return Decoder(msgtype, jazzy_typestore())
            if msgtype.endswith("/Empty"):
                text = ""
            else:
                return Decoder(
                    msgtype, None, f"empty schema for {msgtype} and not a Jazzy standard type"
                )
        if "/srv/" in msgtype and re.search(r"^---\s*$", text, re.MULTILINE):
            return Decoder(
                msgtype,
                None,
                f"schema of {msgtype} is the raw .srv text, not a message definition "
                f"(rosbag2 issue #2365); service-event messages cannot be decoded",
            )
        try:
            if encoding == "ros2msg":
                types = get_types_from_msg(text, msgtype)
            elif text.startswith(_SEPARATOR + "IDL: "):
                types = {}
                for part in text.split(_SEPARATOR)[1:]:
                    _, idl = part.split("\n", 1)
                    types.update(get_types_from_idl(idl))
            else:
                types = get_types_from_idl(text)
        except Exception as exc:
            return Decoder(
                msgtype, None, f"schema of {msgtype} cannot be parsed ({first_line(exc)})"
            )
        if msgtype not in types:
            return Decoder(msgtype, None, f"schema of {msgtype} does not define {msgtype}")
        store = self._typestore
        try:
            store.register(types)
        except TypesysError:
            # Two schemas of one bag disagree on a shared type: give this one its own store.
            store = _get_typestore(Stores.EMPTY)
            store.register(types)
        try:
            store.get_msgdef(msgtype)
        except Exception as exc:
            return Decoder(msgtype, None, f"schema of {msgtype} is incomplete ({first_line(exc)})")
        return Decoder(msgtype, store)
