"""The faster tick against the whole monitor as it was before (pitchstab_ros at git revision
56941ec, extracted with git archive and run in a child process on the same samples): every field
of every assessment of the flights of test_monitor_tick_fast.py is the same, bit for bit (the
speed-ups change no arithmetic). Skipped only where the repository's history is not there."""

from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from revisions import have_revision, package_at
from test_monitor_tick_fast import FLIGHTS

from pitchstab_ros.monitor import Monitor

REV = "56941ec"
REPO = Path(__file__).resolve().parents[2]

CHILD = """
import pickle, sys
from pitchstab_ros.monitor import Monitor, Sample, Signal, config_from_parameters
flights = pickle.load(open(sys.argv[1], "rb"))
out = []
for values, raw in flights:
    mon = Monitor(config_from_parameters(values))
    res = []
    for t, name, x in raw:
        for a in mon.push(Sample(t, Signal(name), x)):
            res.append({k: getattr(v, "value", v) for k, v in a.__dict__.items()})
    out.append(res)
pickle.dump(out, open(sys.argv[2], "wb"))
"""


def _same(x: object, y: object) -> bool:
    if isinstance(y, np.ndarray):
        return isinstance(x, np.ndarray) and np.array_equal(x, y, equal_nan=True)
    if isinstance(y, float) and math.isnan(y):
        return isinstance(x, float) and math.isnan(x)
    return x == y


@pytest.mark.skipif(not have_revision(REV), reason=f"git history with {REV} not available")
def test_every_assessment_is_the_one_before_bit_for_bit(tmp_path: Path) -> None:
    old = package_at(REV, tmp_path / "old")
    flights = [
        (cfg.values, [(s.t, s.signal.value, s.value) for s in ss]) for _n, cfg, ss in FLIGHTS
    ]
    (tmp_path / "in.pickle").write_bytes(pickle.dumps(flights))
    env = dict(os.environ, PYTHONPATH=str(old))
    subprocess.run(
        [sys.executable, "-c", CHILD, str(tmp_path / "in.pickle"), str(tmp_path / "out.pickle")],
        env=env,
        check=True,
        timeout=600,
    )
    before = pickle.loads((tmp_path / "out.pickle").read_bytes())
    for (name, cfg, ss), want in zip(FLIGHTS, before, strict=True):
        mon = Monitor(cfg)
        got = [a for s in ss for a in mon.push(s)]
        assert len(got) == len(want) > 50, name
        for a, b in zip(got, want, strict=True):
            d = {k: getattr(v, "value", v) for k, v in a.__dict__.items()}
            assert d.keys() == b.keys(), name
            bad = [k for k, v in b.items() if not _same(d[k], v)]
            assert not bad, (name, a.t, {k: (d[k], b[k]) for k in bad})
