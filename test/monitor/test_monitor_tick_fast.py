"""The faster forecast tick against the tick as it was (tick_reference.py, pitchstab_ros at
56941ec): on flights of every regime, input source and rate, with noise, irregular stamps and
alpha, every field of every assessment and the envelope are the reference's to 1e-12 relative
(bit for bit where the arithmetic is the same), and the window fits of each tick equal the
reference refit of the window to 1e-12 of the window's value scale."""

from __future__ import annotations

import math

import numpy as np
import pytest
import tick_reference as ref
from monitor_flights import (
    LIGHT_DAMPED,
    RATES,
    Sample,
    Signal,
    config_for,
    constant_acceleration_flight,
    pressure_temperature_samples,
    samples,
    straight_flight,
)

from pitchstab_ros.monitor import Monitor, config_from_parameters, forecast
from pitchstab_ros.monitor import filter as fit_module
from pitchstab_ros.monitor import monitor as monitor_module

RTOL = 1e-12
FAST = {k: 100.0 for k in RATES}


def _jittered(ss: list[Sample], seed: int) -> list[Sample]:
    """The samples with each stamp moved by up to a quarter of a millisecond (irregular)."""
    rng = np.random.default_rng(seed)
    out = [Sample(s.t + float(rng.uniform(0.0, 2.5e-4)), s.signal, s.value) for s in ss]
    out.sort(key=lambda s: s.t)
    return out


def _flights():
    cfg = config_for("finned_missile", **{"inputs.thrust.required": False})
    fl = straight_flight(cfg.vehicle, 1500.0, 10000.0, math.radians(60.0), 40.0)
    yield "ascent", cfg, samples(fl, signals=("velocity", "altitude", "density"))
    cfg = config_for("reentry_probe", **{"inputs.filter_window_s": 0.2})
    fl = straight_flight(cfg.vehicle, 6000.0, 60000.0, math.radians(-45.0), 20.0, dt=0.001)
    yield "descent", cfg, samples(fl, rates=FAST)
    yield (
        "descent noisy jittered",
        cfg,
        _jittered(samples(fl, rates=FAST, rel_noise={"velocity": 1e-4, "density": 1e-3}), 3),
    )
    cfg = config_for("slender_reentry", **{"inputs.filter_window_s": 0.3})
    fl = straight_flight(cfg.vehicle, 5000.0, 50000.0, math.radians(-60.0), 11.0, dt=0.001)
    yield "slender", cfg, samples(fl, rates=FAST)
    cfg = config_from_parameters({**LIGHT_DAMPED, "inputs.filter_degree": 1})
    fl = constant_acceleration_flight(cfg.vehicle, 300.0, 20.0, 3000.0, 30.0)
    yield "constant acceleration, degree 1", cfg, samples(fl, noise={"velocity": 0.05})
    cfg = config_from_parameters(LIGHT_DAMPED)
    fl = straight_flight(cfg.vehicle, 400.0, 2000.0, math.radians(30.0), 30.0, thrust=2500.0)
    yield "general", cfg, samples(fl)
    std = config_from_parameters({**LIGHT_DAMPED, "atmosphere.source": "standard"})
    yield "standard", std, [s for s in samples(fl) if s.signal is not Signal.DENSITY]
    pt = config_from_parameters({**LIGHT_DAMPED, "atmosphere.source": "pressure_temperature"})
    ss = [s for s in samples(fl) if s.signal is not Signal.DENSITY]
    ss += pressure_temperature_samples(fl)
    ss.sort(key=lambda s: s.t)
    yield "pressure temperature", pt, ss
    al = config_from_parameters({**LIGHT_DAMPED, "inputs.alpha.enabled": True})
    ss = samples(fl) + [
        Sample(float(t), Signal.ALPHA, 0.02 * math.sin(9.0 * t)) for t in fl.t[::20].tolist()
    ]
    ss.sort(key=lambda s: s.t)
    yield "alpha", al, ss


FLIGHTS = list(_flights())


def _close(name: str, got: object, want: object) -> None:
    if isinstance(want, np.ndarray):
        assert isinstance(got, np.ndarray) and got.shape == want.shape, name
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=0.0, equal_nan=True, err_msg=name)
    elif isinstance(want, float):
        if math.isnan(want):
            assert isinstance(got, float) and math.isnan(got), (name, got)
        else:
            assert got == pytest.approx(want, rel=RTOL, abs=0.0), name
    else:
        assert got == want, name


def _run(cfg, ss) -> list:
    mon = Monitor(cfg)
    out = [a for s in ss for a in mon.push(s)]
    assert mon.internal_errors == 0
    return out


@pytest.mark.parametrize(("name", "cfg", "ss"), FLIGHTS, ids=[f[0] for f in FLIGHTS])
def test_tick_equals_the_reference_tick(name, cfg, ss, monkeypatch):
    got = _run(cfg, ss)
    monkeypatch.setattr(monitor_module, "window_fits", ref.window_fits)
    monkeypatch.setattr(forecast, "envelope_coasting", ref.envelope_coasting)
    want = _run(cfg, ss)
    assert len(got) == len(want) > 50
    assessed = 0
    for a, b in zip(got, want, strict=True):
        assert a.__dict__.keys() == b.__dict__.keys()
        for key, value in b.__dict__.items():
            _close(f"{name} t={b.t} {key}", a.__dict__[key], value)
        assessed += b.envelope.size > 0
    assert assessed > 50


@pytest.mark.parametrize(("name", "cfg", "ss"), FLIGHTS, ids=[f[0] for f in FLIGHTS])
def test_window_fits_equal_the_reference_refit(name, cfg, ss, monkeypatch):
    seen: list[tuple[dict, dict]] = []
    fast = fit_module.window_fits

    def both(channels, tk, W, deg):
        f = fast(channels, tk, W, deg)
        seen.append((f, ref.window_fits(channels, tk, W, deg)))
        return f

    monkeypatch.setattr(monitor_module, "window_fits", both)
    _run(cfg, ss)
    assert len(seen) > 50
    for got, want in seen:
        assert got.keys() == want.keys()
        for ch, (x, xd, xdd, n, span) in want.items():
            g = got[ch]
            assert g[3:] == (n, span), (name, ch)
            # 1e-12 of the value's scale (x, x' W, x'' W², as the filter's own tests)
            W = cfg.filter_window_s
            scale = max(abs(x), abs(xd) * W, abs(xdd) * W * W, 1e-300)
            for k, (u, v) in enumerate(zip(g[:3], (x, xd, xdd), strict=True)):
                assert abs(u - v) * W**k <= RTOL * scale, (name, ch, k, u, v)
