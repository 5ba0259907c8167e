"""The Foxglove layout (config/foxglove/pitchstab.json) shows what a replay output bag holds.

A real ``pitchstab_replay`` run writes an output bag; its messages are decoded with rosbags from
the bag's own schemas (``AnyReader`` without a default typestore). Every message path of the
layout is resolved against them by a small resolver of the Foxglove message-path subset the
layout uses: ``/topic.field``, ``[N]``, ``[:]`` and ``{field=="value"}`` filters.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field, fields, is_dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat

from pitchstab_ros.monitor.outputs import OUTPUT_TOPICS
from pitchstab_ros.monitor.types import COEFFICIENT_LABELS, FORECAST_LABELS, Level

ROOT = Path(__file__).resolve().parent.parent
LAYOUT = ROOT / "config" / "foxglove" / "pitchstab.json"
BAG = ROOT / "bags" / "reentry_probe"


# -- message paths -----------------------------------------------------------------------------
class PathError(ValueError):
    """A message path that does not resolve; the message says where and why."""


TOKEN = re.compile(
    r"""\.(?P<field>[A-Za-z_][A-Za-z0-9_]*)
      | \[(?P<index>-?\d+)\]
      | \[(?P<slice>:)\]
      | \{(?P<key>[A-Za-z_][A-Za-z0-9_]*)==(?:"(?P<sval>[^"]*)"|(?P<nval>-?[0-9.]+))\}""",
    re.VERBOSE,
)


def parse_path(path: str) -> tuple[str, list[tuple[str, Any]]]:
    """Split a message path into its topic and its steps (field, index, slice, filter)."""
    m = re.match(r"/[A-Za-z0-9_/]*[A-Za-z0-9_]", path)
    if m is None:
        raise PathError(f"{path!r}: does not start with a topic name")
    topic, rest, steps = m.group(0), path[m.end() :], []
    while rest:
        t = TOKEN.match(rest)
        if t is None:
            raise PathError(f"{path!r}: cannot parse {rest!r}")
        if t["field"]:
            steps.append(("field", t["field"]))
        elif t["index"]:
            steps.append(("index", int(t["index"])))
        elif t["slice"]:
            steps.append(("slice", None))
        else:
            value = t["sval"] if t["sval"] is not None else float(t["nval"])
            steps.append(("filter", (t["key"], value)))
        rest = rest[t.end() :]
    return topic, steps


def _type(v: Any) -> str:
    return getattr(v, "__msgtype__", type(v).__name__)


@cache
def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls)) if is_dataclass(cls) else ()


def _field(v: Any, name: str, path: str) -> Any:
    have = _field_names(type(v))
    if name not in have:
        raise PathError(f"{path!r}: {_type(v)} has no field {name!r} (fields: {list(have)})")
    return getattr(v, name)


def _items(v: Any, path: str) -> list[Any]:
    if isinstance(v, list | tuple | np.ndarray):
        return list(v)
    raise PathError(f"{path!r}: {_type(v)} is not an array")


def resolve(path: str, message: Any) -> list[Any]:
    """The values ``path`` (its topic already matched) picks from one decoded ``message``:
    none where an index is out of range or a filter matches nothing; :class:`PathError` where
    a field does not exist or an index or slice is applied to a non-array."""
    _, steps = parse_path(path)
    values = [message]
    for kind, arg in steps:
        if kind == "field":
            values = [_field(v, arg, path) for v in values]
        elif kind == "index":
            values = [x[arg] for v in values if -len(x := _items(v, path)) <= arg < len(x)]
        elif kind == "slice":
            values = [x for v in values for x in _items(v, path)]
        else:
            key, want = arg
            values = [v for v in values if _field(v, key, path) == want]
    return [_scalar(v) for v in values]


def _scalar(v: Any) -> Any:
    """Numpy scalars as Python numbers; everything else unchanged."""
    if isinstance(v, np.generic):
        return v.item()
    return v


@dataclass
class Bag:
    """The decoded messages of a bag, per topic, and the message type of each topic."""

    messages: dict[str, list[Any]] = field(repr=False)
    types: dict[str, str]

    def values(self, path: str) -> list[Any]:
        """Every value ``path`` picks over all the messages of its topic; :class:`PathError` if
        its topic is not in the bag or it picks nothing at all."""
        topic, _ = parse_path(path)
        if topic not in self.types:
            raise PathError(f"{path!r}: no topic {topic} in the bag (topics: {sorted(self.types)})")
        if topic not in self.messages:
            raise PathError(f"{path!r}: {topic} was not decoded")
        out = [v for m in self.messages[topic] for v in resolve(path, m)]
        if not out:
            n = len(self.messages[topic])
            raise PathError(f"{path!r}: picks nothing in the {n} messages on {topic}")
        return out


def read_bag(path: Path, topics: set[str]) -> Bag:
    """Decode the messages on ``topics`` of a rosbag2 bag with the schemas the bag carries (the
    other topics are listed in ``types`` but not decoded)."""
    messages: dict[str, list[Any]] = {}
    with AnyReader([path]) as reader:
        for c in reader.connections:
            assert c.msgdef.format != MessageDefinitionFormat.NONE, f"{c.topic}: no schema"
        wanted = [c for c in reader.connections if c.topic in topics]
        for c, _t, raw in reader.messages(connections=wanted):
            messages.setdefault(c.topic, []).append(reader.deserialize(raw, c.msgtype))
        types = {c.topic: c.msgtype for c in reader.connections}
    return Bag(messages, types)


# -- the layout --------------------------------------------------------------------------------
def is_reference_line(value: str) -> bool:
    """A Plot series whose value is a number is a horizontal line (Foxglove's rule)."""
    try:
        float(value)
    except ValueError:
        return False
    return True


def panel_paths(panel_id: str, config: dict) -> list[tuple[str, str]]:
    """(kind, message path) of a panel: ``plot`` (numbers), ``state`` (scalars), ``message``."""
    kind = panel_id.split("!", maxsplit=1)[0]
    if kind == "Plot":
        out = [("plot", p["value"]) for p in config["paths"] if not is_reference_line(p["value"])]
        if config.get("xAxisPath"):
            out.append(("plot", config["xAxisPath"]["value"]))
        return out
    if kind == "StateTransitions":
        return [("state", p["value"]) for p in config["paths"]]
    if kind == "Indicator":
        return [("state", config["path"])]
    if kind in ("RawMessages", "Table"):
        return [("message", config["topicPath"])]
    if kind in ("DiagnosticSummary", "DiagnosticStatusPanel"):
        return [("message", config["topicToRender"])]
    raise AssertionError(f"panel {panel_id}: a panel type this test does not know")


def layout_leaves(node: Any) -> Iterable[str]:
    """Panel ids in a Foxglove mosaic layout tree."""
    if isinstance(node, str):
        yield node
        return
    assert set(node) >= {"first", "second", "direction"}, node
    assert node["direction"] in ("row", "column")
    yield from layout_leaves(node["first"])
    yield from layout_leaves(node["second"])


def strings_in(obj: Any) -> Iterable[str]:
    if isinstance(obj, str):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from strings_in(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from strings_in(v)


def _number(v: Any) -> bool:
    if isinstance(v, bool | int | float):
        return True
    if isinstance(v, str):  # Foxglove plots a numeric string (key-values) as its number
        try:
            float(v)
        except ValueError:
            return False
        return True
    return False


def default_params() -> dict:
    """The node defaults of config/pitchstab.yaml (``ros__parameters``)."""
    return yaml.safe_load((ROOT / "config" / "pitchstab.yaml").read_text())["/**"][
        "ros__parameters"
    ]


@pytest.fixture(scope="module")
def layout() -> dict:
    return json.loads(LAYOUT.read_text())


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory, layout: dict) -> Bag:
    """The output bag of a real ``pitchstab_replay`` run on a shipped flight bag."""
    out = tmp_path_factory.mktemp("replay") / "out"
    exe = Path(sys.executable).with_name("pitchstab_replay")
    r = subprocess.run(
        [str(exe), str(BAG), "-o", str(out), "-q", "--no-progress"],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    topics = {parse_path(s)[0] for s in strings_in(layout["configById"]) if s.startswith("/")}
    return read_bag(out, topics | {t.resolved for t in OUTPUT_TOPICS.values()})


# -- tests of the resolver ---------------------------------------------------------------------
def test_resolver_picks_what_direct_access_gives(bag: Bag):
    forecasts = bag.messages["/pitchstab_monitor/forecast"]
    np.testing.assert_array_equal(
        bag.values("/pitchstab_monitor/forecast.data[0]"), [m.data[0] for m in forecasts]
    )
    diag = bag.messages["/diagnostics"]
    want = [
        kv.value
        for m in diag
        for s in m.status
        if s.name == "pitchstab_monitor: velocity input"
        for kv in s.values
        if kv.key == "rate_hz"
    ]
    path = (
        '/diagnostics.status[:]{name=="pitchstab_monitor: velocity input"}'
        '.values[:]{key=="rate_hz"}.value'
    )
    assert want and bag.values(path) == want
    env = [m for m in bag.messages["/pitchstab_monitor/envelope"] if m.points][-1]
    alpha = resolve("/pitchstab_monitor/envelope.points[:].positions[0]", env)
    assert alpha == [float(p.positions[0]) for p in env.points]
    assert resolve("/pitchstab_monitor/envelope.points[-1].positions[0]", env) == [
        float(env.points[-1].positions[0])
    ]


@pytest.mark.parametrize(
    ("path", "why"),
    [
        ("/pitchstab_monitor/forecast.datum[0]", "has no field 'datum'"),
        ("/pitchstab_monitor/warning.values[:].val", "has no field 'val'"),
        ("/pitchstab_monitor/warning.level[0]", "is not an array"),
        ("/pitchstab_monitor/forecast.data[99]", "picks nothing"),
        ('/pitchstab_monitor/warning.values[:]{key=="no_such_key"}.value', "picks nothing"),
        ('/pitchstab_monitor/warning.values[:]{kee=="reason"}.value', "has no field 'kee'"),
        ("/pitchstab_monitor/warnings.level", "no topic /pitchstab_monitor/warnings"),
        ("/pitchstab_monitor/warning.level.@abs", "cannot parse"),
        ("pitchstab_monitor/warning.level", "does not start with a topic"),
    ],
)
def test_resolver_fails_on_a_wrong_path(bag: Bag, path: str, why: str):
    with pytest.raises(PathError, match=re.escape(why)):
        bag.values(path)


# -- tests of the layout -----------------------------------------------------------------------
def test_layout_is_a_foxglove_layout(layout: dict):
    assert set(layout) >= {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"}
    leaves = list(layout_leaves(layout["layout"]))
    assert sorted(leaves) == sorted(layout["configById"]), "layout tree and configById differ"
    for panel_id, config in layout["configById"].items():
        assert re.fullmatch(r"[A-Za-z]+![a-z0-9-]+", panel_id), panel_id
        assert panel_paths(panel_id, config), f"{panel_id} shows nothing"


def test_every_message_path_resolves_in_a_replay_output_bag(layout: dict, bag: Bag):
    checked = set()
    for panel_id, config in layout["configById"].items():
        for kind, path in panel_paths(panel_id, config):
            values = bag.values(path)
            checked.add(path)
            if kind == "plot":
                bad = [v for v in values if not _number(v)]
                assert not bad, f"{panel_id}: {path} gives non-numbers, e.g. {bad[:3]}"
            elif kind == "state":
                assert all(isinstance(v, int | float | str) for v in values), f"{panel_id}: {path}"
    # No path slips through unchecked: every topic-like string of the panels was resolved.
    paths = {s for s in strings_in(layout["configById"]) if s.startswith("/")}
    assert paths == checked


def test_array_indices_match_the_published_labels(layout: dict, bag: Bag):
    """A Plot series on data[N] of forecast or coefficients is labelled with the N-th label of
    the message's layout.dim[0].label (the contract: FORECAST_LABELS, COEFFICIENT_LABELS)."""
    contract = {"forecast": FORECAST_LABELS, "coefficients": COEFFICIENT_LABELS}
    seen = 0
    for panel_id, config in layout["configById"].items():
        for p in config.get("paths", []):
            m = re.fullmatch(
                r"/pitchstab_monitor/(forecast|coefficients)\.data\[(\d+)\]", p["value"]
            )
            if m is None:
                continue
            topic = f"/pitchstab_monitor/{m[1]}"
            (labels,) = set(bag.values(f"{topic}.layout.dim[0].label"))
            assert labels.split(",") == list(contract[m[1]])
            label = p["label"].split()[0]
            assert label == contract[m[1]][int(m[2])], f"{panel_id}: {p['value']} is {label!r}"
            seen += 1
    assert seen >= 7


def test_reference_lines_are_the_parameter_defaults(layout: dict):
    params = default_params()
    seen = 0
    for config in layout["configById"].values():
        for p in config.get("paths", []):
            if is_reference_line(p["value"]):
                section, name = p["label"].split()[0].split(".")
                assert float(p["value"]) == params[section][name], p
                seen += 1
    assert seen >= 5


def test_layout_shows_what_a_ground_engineer_follows(layout: dict, bag: Bag):
    cfg = layout["configById"]
    topics = {parse_path(s)[0] for s in strings_in(cfg) if s.startswith("/")}
    assert {t.resolved for t in OUTPUT_TOPICS.values()} <= topics, "an output topic not shown"
    # The warning state: one Indicator rule per level, with its name.
    rules = cfg["Indicator!warning-level"]["rules"]
    assert [(r["rawValue"], r["label"]) for r in rules] == [(str(int(lv)), lv.name) for lv in Level]
    assert {int(v) for v in bag.values(cfg["Indicator!warning-level"]["path"])} <= {
        int(lv) for lv in Level
    }
    # The message with its key-values.
    assert cfg["RawMessages!warning-message"]["topicPath"] == "/pitchstab_monitor/warning"
    # Critical altitude (and its band of three forms) against the altitude.
    crit = [p["value"] for p in cfg["Plot!critical-altitude"]["paths"]]
    assert "/altitude.data" in crit
    assert {f"/pitchstab_monitor/forecast.data[{i}]" for i in range(3)} <= set(crit)
    finite = [v for v in bag.values("/pitchstab_monitor/forecast.data[0]") if math.isfinite(v)]
    assert finite, "the replayed flight has a critical altitude to show"
    # The envelope of the latest message over its points: x is the point index, as the points
    # are time_from_start = i * horizon_s / (points - 1) (Foxglove's ROS 2 decoding gives a
    # Duration as {sec, nanosec}, which its Plot does not take as an x value).
    env = cfg["Plot!envelope"]
    assert env["xAxisVal"] == "index"
    assert [p["value"] for p in env["paths"]] == [
        "/pitchstab_monitor/envelope.points[:].positions[0]"
    ]
    forecast = default_params()["forecast"]
    dt = forecast["horizon_s"] / (forecast["points"] - 1)
    for m in bag.messages["/pitchstab_monitor/envelope"]:
        t = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in m.points]
        np.testing.assert_allclose(t, dt * np.arange(len(t)), rtol=0, atol=1e-9)
    # An input rate for every input status the node writes to /diagnostics.
    inputs = {
        s.name for m in bag.messages["/diagnostics"] for s in m.status if s.name.endswith(" input")
    }
    shown = {re.search(r'name=="([^"]+)"', p["value"])[1] for p in cfg["Plot!input-rates"]["paths"]}
    assert inputs and shown == inputs
