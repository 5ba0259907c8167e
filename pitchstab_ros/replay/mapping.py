"""Which bag topic feeds which monitor input.

In order: ``--remap input:=/bag/topic``; then the default names (a topic whose last name segment
is the input's name, ``/velocity`` or ``/ns/velocity``; the root-namespace one preferred); then
the message type where it is unambiguous (exactly one topic of a type that only that input
accepts, e.g. sensor_msgs/msg/NavSatFix -> altitude; std_msgs/msg/Float64 never maps by type).
A ``--params`` file that sets ``inputs.<name>.type`` restricts that input to that type.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from pitchstab_ros.bag import BagSource, TopicInfo
from pitchstab_ros.monitor import INPUT_NAMES, INPUT_TYPES

from .errors import ReplayError

_FLOAT64 = "std_msgs/msg/Float64"


@dataclass(frozen=True)
class InputBinding:
    """Input ``name`` is read from bag ``topic`` of type ``msgtype``; ``how`` it was chosen."""

    name: str
    topic: str
    msgtype: str
    how: str  # "remap", "name", "type"
    message_count: int


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    """``["velocity:=/ap/airspeed", ...]`` -> ``{"velocity": "/ap/airspeed"}``.

    Raises
    ------
    ReplayError
        Malformed item, unknown input name, or an input remapped twice.
    """
    out: dict[str, str] = {}
    for item in items:
        if ":=" not in item:
            msg = f"--remap {item!r} must be INPUT:=TOPIC, e.g. velocity:=/ap/airspeed"
            raise ReplayError(msg)
        name, topic = (s.strip() for s in item.split(":=", 1))
        if name not in INPUT_NAMES:
            msg = (
                f"--remap {item!r}: unknown input {name!r}; the inputs are {', '.join(INPUT_NAMES)}"
            )
            raise ReplayError(msg)
        if not topic:
            msg = f"--remap {item!r}: empty topic name"
            raise ReplayError(msg)
        if name in out and out[name] != topic:
            msg = f"--remap: input {name!r} remapped twice ({out[name]!r}, {topic!r})"
            raise ReplayError(msg)
        out[name] = topic
    return out


def _last_segment(topic: str) -> str:
    return topic.rstrip("/").rsplit("/", 1)[-1]


def _depth(topic: str) -> int:
    return topic.strip("/").count("/")


def bind_inputs(
    source: BagSource,
    wanted: Sequence[str],
    remaps: Mapping[str, str],
    fixed_types: Mapping[str, str],
) -> tuple[dict[str, InputBinding], dict[str, str]]:
    """Bind each input of ``wanted`` to a bag topic.

    Parameters
    ----------
    source
        The open bag.
    wanted
        Input names to look for (required and optional ones).
    remaps
        Explicit ``input -> topic`` (from ``--remap``).
    fixed_types
        ``input -> type`` the parameters insist on (``inputs.<name>.type`` set in ``--params``).

    Returns
    -------
    (bindings, why_not)
        ``bindings``: input -> :class:`InputBinding` for the inputs found; ``why_not``: input ->
        a short reason for the others (for the error message).

    Raises
    ------
    ReplayError
        A remap naming a topic the bag does not have, or of a type the input does not accept.
    """
    b = _Binder(source, wanted, fixed_types)
    for name, topic in remaps.items():
        if name in wanted:
            b.by_remap(name, topic)
    for name in wanted:
        if name not in b.bindings:
            b.by_name(name)
    for name in wanted:
        if name not in b.bindings and name not in b.why_not:
            b.by_type(name)
    return b.bindings, b.why_not


class _Binder:
    """The three passes of :func:`bind_inputs`: explicit remaps, default names, unambiguous
    types (never Float64; a topic may feed several inputs, e.g. Odometry)."""

    def __init__(
        self, source: BagSource, wanted: Sequence[str], fixed_types: Mapping[str, str]
    ) -> None:
        self.source = source
        self.wanted = wanted
        self.fixed_types = fixed_types
        self.topics = {t.name: t for t in source.topics}
        self.usable = {n: t for n, t in self.topics.items() if n not in source.undecodable_topics}
        self.bindings: dict[str, InputBinding] = {}
        self.why_not: dict[str, str] = {}
        self.taken: set[str] = set()

    def accepts(self, name: str, t: TopicInfo) -> bool:
        if name in self.fixed_types:
            return t.msgtype == self.fixed_types[name]
        return t.msgtype in INPUT_TYPES[name]

    def allowed(self, name: str) -> list[str]:
        return [self.fixed_types[name]] if name in self.fixed_types else list(INPUT_TYPES[name])

    def bind(self, name: str, t: TopicInfo, how: str) -> None:
        self.bindings[name] = InputBinding(name, t.name, t.msgtype, how, t.message_count)
        self.taken.add(t.name)

    def by_remap(self, name: str, topic: str) -> None:
        source, topics = self.source, self.topics
        t = (
            topics.get(topic)
            or topics.get(topic.lstrip("/"))
            or topics.get("/" + topic.lstrip("/"))
        )
        where = f"{source.path}: --remap {name}:={topic}"
        if t is None:
            raise ReplayError(f"{where}: no such topic; the bag has {source.describe_topics()}")
        if t.name in source.undecodable_topics:
            raise ReplayError(
                f"{where}: the topic cannot be decoded ({source.undecodable_topics[t.name]})"
            )
        if not self.accepts(name, t):
            raise ReplayError(
                f"{where}: type {t.msgtype} is not accepted for input {name} "
                f"(accepted: {', '.join(self.allowed(name))})"
            )
        self.bind(name, t, "remap")

    def by_name(self, name: str) -> None:
        same = [
            t for n, t in self.usable.items() if _last_segment(n) == name and n not in self.taken
        ]
        ok = sorted(
            (t for t in same if self.accepts(name, t)), key=lambda t: (_depth(t.name), t.name)
        )
        if ok:
            if len(ok) > 1 and _depth(ok[0].name) == _depth(ok[1].name):
                names = ", ".join(t.name for t in ok)
                self.why_not[name] = f"several topics named {name!r} ({names}); use --remap"
                return
            self.bind(name, ok[0], "name")
        elif same:
            t = same[0]
            self.why_not[name] = f"topic {t.name} has type {t.msgtype}, not accepted for {name}"

    def by_type(self, name: str) -> None:
        cands = [
            t
            for t in self.usable.values()
            if t.msgtype != _FLOAT64 and self.accepts(name, t) and t.message_count != 0
        ]
        if len(cands) == 1:
            t = cands[0]
            self.bindings[name] = InputBinding(name, t.name, t.msgtype, "type", t.message_count)
        elif len(cands) > 1:
            names = ", ".join(t.name for t in cands)
            self.why_not[name] = f"several topics could be {name} ({names}); use --remap"
        else:
            types = " or ".join(self.allowed(name))
            self.why_not[name] = f"no topic named {name!r} of type {types}"
