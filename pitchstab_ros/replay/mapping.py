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
    topics = {t.name: t for t in source.topics}
    usable = {n: t for n, t in topics.items() if n not in source.undecodable_topics}
    bindings: dict[str, InputBinding] = {}
    why_not: dict[str, str] = {}
    taken: set[str] = set()

    def accepts(name: str, t: TopicInfo) -> bool:
        if name in fixed_types:
            return t.msgtype == fixed_types[name]
        return t.msgtype in INPUT_TYPES[name]

    for name, topic in remaps.items():
        if name not in wanted:
            continue
        t = (
            topics.get(topic)
            or topics.get(topic.lstrip("/"))
            or topics.get("/" + topic.lstrip("/"))
        )
        if t is None:
            msg = (
                f"{source.path}: --remap {name}:={topic}: no such topic; the bag has "
                f"{source.describe_topics()}"
            )
            raise ReplayError(msg)
        if t.name in source.undecodable_topics:
            msg = (
                f"{source.path}: --remap {name}:={topic}: the topic cannot be decoded "
                f"({source.undecodable_topics[t.name]})"
            )
            raise ReplayError(msg)
        if not accepts(name, t):
            allowed = [fixed_types[name]] if name in fixed_types else list(INPUT_TYPES[name])
            msg = (
                f"{source.path}: --remap {name}:={topic}: type {t.msgtype} is not accepted for "
                f"input {name} (accepted: {', '.join(allowed)})"
            )
            raise ReplayError(msg)
        bindings[name] = InputBinding(name, t.name, t.msgtype, "remap", t.message_count)
        taken.add(t.name)

    # default names
    for name in wanted:
        if name in bindings:
            continue
        same = [t for n, t in usable.items() if _last_segment(n) == name and n not in taken]
        ok = [t for t in same if accepts(name, t)]
        if ok:
            ok.sort(key=lambda t: (_depth(t.name), t.name))
            if len(ok) > 1 and _depth(ok[0].name) == _depth(ok[1].name):
                names = ", ".join(t.name for t in ok)
                why_not[name] = f"several topics named {name!r} ({names}); use --remap"
                continue
            t = ok[0]
            bindings[name] = InputBinding(name, t.name, t.msgtype, "name", t.message_count)
            taken.add(t.name)
        elif same:
            t = same[0]
            why_not[name] = f"topic {t.name} has type {t.msgtype}, not accepted for {name}"

    # unambiguous types (never Float64; a topic may feed several inputs, e.g. Odometry)
    for name in wanted:
        if name in bindings or name in why_not:
            continue
        cands = [
            t
            for t in usable.values()
            if t.msgtype != _FLOAT64 and accepts(name, t) and t.message_count != 0
        ]
        if len(cands) == 1:
            t = cands[0]
            bindings[name] = InputBinding(name, t.name, t.msgtype, "type", t.message_count)
        elif len(cands) > 1:
            names = ", ".join(t.name for t in cands)
            why_not[name] = f"several topics could be {name} ({names}); use --remap"
        else:
            types = [fixed_types[name]] if name in fixed_types else list(INPUT_TYPES[name])
            why_not[name] = f"no topic named {name!r} of type {' or '.join(types)}"
    return bindings, why_not
