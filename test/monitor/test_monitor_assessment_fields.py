"""Every assessment the monitor builds holds every field of :class:`Assessment`, in the order of
the dataclass, with and without the in-flight identification (the tick writes its ``__dict__``
in one literal, monitor._assessment), and reads back as the dataclass's own construction does."""

from __future__ import annotations

import dataclasses

from test_monitor_tick_fast import FLIGHTS

from pitchstab_ros.monitor import Assessment, Level, Monitor, config_from_parameters

FIELDS = [f.name for f in dataclasses.fields(Assessment)]


def _assessments(values: dict[str, object], ss) -> list[Assessment]:
    mon = Monitor(config_from_parameters(values))
    return [a for s in ss for a in mon.push(s)]


def test_every_field_in_the_dataclass_order():
    seen = set()
    for name, cfg, ss in FLIGHTS:
        for over in ({}, {"inputs.alpha.enabled": True, "identification.enabled": True}):
            if over and not any(s.signal.value == "alpha" for s in ss):
                continue
            out = _assessments({**cfg.values, **over}, ss)
            assessed = [a for a in out if a.level is not Level.STALE]
            assert assessed, name
            for a in out:
                assert list(a.__dict__) == FIELDS, (name, a.t, a.reason)
                seen.add((a.level, bool(over)))
            # the same values through the dataclass's own constructor
            a = assessed[-1]
            b = Assessment(**{k: getattr(a, k) for k in FIELDS})
            assert list(b.__dict__) == FIELDS and b.reason == a.reason and b.t == a.t
    assert (Level.STALE, False) in seen and any(lv is not Level.STALE for lv, _i in seen)
    assert any(ident for _lv, ident in seen)
