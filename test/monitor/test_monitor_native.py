"""The compiled kernel (pitchstab_ros.physics._native) against its specification, the numpy
path: the window fits' moment sums (np.add.reduceat's pairwise summation) and whole fits on
randomized segments (lengths 0..600, NaN and inf, irregular stamps), the coasting envelope on
randomized states of the shipped vehicles (every branch), bit for bit; and the whole monitor on
the flights of test_monitor_tick_fast.py with the kernel and without it (switched in-process:
filter._kernel and forecast._kernel set to None, the numpy path). Skipped where the kernel is
not built (the numpy path is then all there is)."""

from __future__ import annotations

import ctypes
import ctypes.util
import math
from types import SimpleNamespace

import numpy as np
import pytest
from monitor_flights import config_for
from test_monitor_tick_fast import FLIGHTS

from pitchstab_ros.monitor import Monitor, forecast
from pitchstab_ros.monitor import filter as fit_module
from pitchstab_ros.monitor.channel import Channel
from pitchstab_ros.monitor.estimate import State
from pitchstab_ros.physics import kernels as K  # noqa: N812
from pitchstab_ros.physics import native

pytestmark = pytest.mark.skipif(not native.ACTIVE, reason=f"no compiled kernel: {native.REASON}")
kernel = native.KERNEL
VEHICLES = ("finned_missile", "reentry_probe", "slender_reentry", "unstable_body")
VKS = [K.VehicleConstants.of(config_for(v).vehicle) for v in VEHICLES]  # the shipped vehicles


def bits_equal(a: object, b: object) -> bool:
    """The same float64 values bit for bit (the sign of zero included), NaN where NaN: the sign
    and payload of a NaN made from several NaN operands are not IEEE 754's to say (x86 keeps
    the first operand's, and a compiler may swap the operands of a commutative +)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return False
    same = a.view(np.int64) == b.view(np.int64)
    return bool(np.all(same | (np.isnan(a) & np.isnan(b))))


@pytest.fixture
def numpy_path(monkeypatch):
    """Run the numpy path in this process (the selector's choice, switched)."""
    monkeypatch.setattr(fit_module, "_kernel", None)
    monkeypatch.setattr(forecast, "_kernel", None)


# ---------------------------------------------------------------- the window fits

LENGTHS = [1, 2, 3, 7, 8, 9, 15, 16, 17, 127, 128, 129, 130, 255, 256, 257, 258, 511, 513, 600]


def _xt(rng: np.random.Generator, n: int, bad: bool) -> np.ndarray:
    """A 2 x n buffer: values and irregular increasing stamps (s); NaN/inf values when bad."""
    t = np.cumsum(rng.exponential(0.01, n)) + rng.uniform(0.0, 1e3)
    x = rng.normal(0.0, 10.0 ** rng.uniform(-3, 5), n)
    if bad:
        k = rng.integers(0, n, size=max(1, n // 50))
        x[k] = rng.choice([np.nan, np.inf, -np.inf, -0.0], size=k.size)
    return np.ascontiguousarray(np.vstack((x, t)))


def test_moment_sums_are_reduceat_bit_for_bit():
    rng = np.random.default_rng(10)
    cases = 0
    for trial in range(400):
        lens = [int(rng.choice(LENGTHS)) if rng.random() < 0.6 else int(rng.integers(1, 601))]
        lens += [int(rng.integers(1, 601)) for _ in range(int(rng.integers(0, 4)))]
        segs, got = [], []
        for n in lens:
            extra = int(rng.integers(0, 50))
            xt = _xt(rng, n + extra, bad=trial % 3 == 0)
            lo = int(rng.integers(0, extra + 1))
            segs.append((SimpleNamespace(xtb=xt), lo, lo + n))
        tk = float(segs[-1][0].xtb[1, segs[-1][2] - 1]) + float(rng.choice([0.0, 1e-3]))
        invW = 1.0 / float(rng.uniform(0.05, 2.0))
        want = fit_module.moment_sums_numpy(segs, tk, invW)
        for ch, lo, hi in segs:
            got.append(kernel.moment_sums(ch.xtb, lo, hi, tk, invW))
        assert bits_equal(got, want), (trial, lens)
        cases += len(segs)
    assert cases > 800


def test_moment_sums_of_signed_zeros_and_nan():
    # -0 + -0 = -0 (numpy starts its pairwise sums at -0): the sign of zero is kept, as numpy
    for n in (1, 2, 5, 8, 9, 200):
        xt = np.vstack((np.full(n, -0.0), np.zeros(n)))
        seg = [(SimpleNamespace(xtb=xt), 0, n)]
        want = fit_module.moment_sums_numpy(seg, 0.0, 1.0)
        assert bits_equal(kernel.moment_sums(xt, 0, n, 0.0, 1.0), want[0]), n
        xt = np.vstack((np.full(n, np.nan), np.full(n, np.inf)))
        want = fit_module.moment_sums_numpy([(SimpleNamespace(xtb=xt), 0, n)], 1.0, 1.0)
        assert bits_equal(kernel.moment_sums(xt, 0, n, 1.0, 1.0), want[0]), n


def _channel(rng: np.random.Generator, n: int, bad: bool) -> Channel:
    ch = Channel("thrust")
    xt = _xt(rng, n, bad)
    r = rng.random()
    if r < 0.1:  # sparse: a gap longer than 5 windows before the tick
        xt[1, -1] += 100.0
    elif r < 0.3:  # repeated stamps (two or three distinct ones): a singular normal matrix
        xt[1] = np.sort(rng.choice(xt[1, :3], n))
    for x, t in zip(xt[0].tolist(), xt[1].tolist(), strict=True):
        ch.append(t, x)
    return ch


def test_window_fit_is_window_fits_bit_for_bit(numpy_path):
    rng = np.random.default_rng(11)
    seen = {"hold": 0, "fit": 0, "lower degree": 0}
    for trial in range(1500):
        n = int(rng.choice(LENGTHS)) if rng.random() < 0.5 else int(rng.integers(1, 601))
        ch = _channel(rng, n, bad=trial % 4 == 0)
        ts = ch.ts
        tk = float(rng.choice([ts[-1], ts[-1] + rng.uniform(0, 0.1), ts[n // 2], ts[0] - 1.0],
                              p=[0.4, 0.3, 0.2, 0.1]))  # fmt: skip
        W = float(rng.choice([rng.uniform(1e-3, 2.0), 1e-9]))  # tiny W: singular normal matrix
        deg = int(rng.integers(0, 3))
        want = fit_module.window_fits([ch], tk, W, deg)["thrust"]  # the numpy path (the fixture)
        got = kernel.window_fit(ch.xtb, len(ts), tk, W, deg)
        both = kernel.window_fits([ch], tk, W, deg)["thrust"]
        assert both[3] == got[3] and bits_equal(both[:3] + both[4:], got[:3] + got[4:])
        assert got[3] == want[3] and type(got[3]) is int, (trial, got, want)
        assert bits_equal(got[:3] + got[4:], want[:3] + want[4:]), (trial, got, want)
        seen["hold" if want[4] == 0.0 and want[3] == 1 else "fit"] += 1
        seen["lower degree"] += deg == 2 and want[3] > 2 and want[2] == 0.0
    assert min(seen.values()) > 10, seen


def test_window_fits_of_several_channels_are_the_numpy_paths(numpy_path):
    rng = np.random.default_rng(15)
    names = ("velocity", "altitude", "density", "thrust")
    for trial in range(300):
        channels = []
        for name in names[: int(rng.integers(1, 5))]:
            ch = _channel(rng, int(rng.integers(1, 300)), bad=trial % 5 == 0)
            ch.name = name
            channels.append(ch)
        tk = max(ch.ts[-1] for ch in channels) + float(rng.choice([0.0, 0.05]))
        W, deg = float(rng.uniform(0.01, 1.0)), int(rng.integers(0, 3))
        want = fit_module.window_fits(channels, tk, W, deg)
        got = kernel.window_fits(channels, tk, W, deg)
        assert list(got) == [ch.name for ch in channels] and got.keys() == want.keys()
        for name, w in want.items():
            assert got[name][3] == w[3] and bits_equal(got[name][:3] + got[name][4:], w[:3] + w[4:])
    with pytest.raises(AttributeError):
        kernel.window_fits([object()], 1.0, 1.0, 2)  # as the numpy path
    with pytest.raises(TypeError):
        kernel.window_fits(None, 1.0, 1.0, 2)


def test_kernels_refuse_what_they_cannot_read():
    xt = np.zeros((2, 10))
    with pytest.raises(ValueError, match="lo < hi"):
        kernel.moment_sums(xt, 3, 3, 0.0, 1.0)  # an empty segment: window_fits holds instead
    with pytest.raises(ValueError):
        kernel.moment_sums(xt, 0, 11, 0.0, 1.0)
    with pytest.raises(TypeError):
        kernel.moment_sums(xt.astype(np.float32), 0, 5, 0.0, 1.0)
    with pytest.raises(TypeError):
        kernel.moment_sums(np.zeros((10, 2)).T, 0, 5, 0.0, 1.0)  # not C-contiguous
    with pytest.raises(TypeError):
        kernel.moment_sums([[0.0] * 10] * 2, 0, 5, 0.0, 1.0)
    with pytest.raises(TypeError):
        kernel.moment_sums(xt, 0, 5, "0", 1.0)
    with pytest.raises(ValueError):
        kernel.window_fit(xt, 11, 0.0, 1.0, 2)
    with pytest.raises(ValueError):
        kernel.window_fit(np.zeros((3, 10)), 5, 0.0, 1.0, 2)
    with pytest.raises(TypeError):
        kernel.window_fit(xt, 5, 0.0, 1.0)
    g = forecast.ForecastGrid(10.0, 20)
    ro = np.zeros(20)
    ro.flags.writeable = False
    args = [g.unit, g.tau, g.b_e, g.b_f, g.b_t, np.empty(20), g.b_q] + [1.0] * 10
    with pytest.raises(TypeError, match="writable"):
        kernel.coasting_path(*args[:5], ro, *args[6:])
    with pytest.raises(ValueError, match="points"):
        kernel.coasting_path(*args[:5], np.empty(19), *args[6:])
    with pytest.raises(TypeError):
        kernel.coasting_path(*args[:-1])


# ---------------------------------------------------------------- the coasting envelope

_LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
_LIBM.exp.restype = _LIBM.log.restype = _LIBM.pow.restype = ctypes.c_double
_LIBM.exp.argtypes = _LIBM.log.argtypes = [ctypes.c_double]
_LIBM.pow.argtypes = [ctypes.c_double, ctypes.c_double]


def numpy_exp_is_libm(args: np.ndarray) -> bool:
    """Whether numpy's float64 exp is libm's on these arguments (so on machines without
    AVX512F; with it numpy has its own SIMD exp, within 4 ulp)."""
    return bits_equal(np.exp(args), [_LIBM.exp(v) for v in args.tolist()])


def numpy_log_is_libm(args: np.ndarray) -> bool:
    """Whether numpy's float64 log is libm's on these arguments (> 0)."""
    args = args[args > 0.0]
    return bits_equal(np.log(args), [_LIBM.log(v) for v in args.tolist()])


def _state(rng: np.random.Generator, rho: float) -> State:
    st = State()
    st.V, st.rho = float(rng.uniform(50.0, 8000.0)), rho
    st.V_d = st.V_dd = st.l1 = st.l2 = st.T = st.T_d = st.T_dd = st.y = st.y_d = 0.0
    return st


def test_coasting_envelope_is_the_numpy_path(numpy_path, monkeypatch):
    rng = np.random.default_rng(12)
    grid = forecast.ForecastGrid(10.0, 200)
    seen = dict.fromkeys(("ascent", "descent", "held", "not monotonic", "dY ~ 0", "cap"), 0)
    pairs, exp_args = [], []
    held = forecast._held_where_invalid

    def counted(*a):
        seen["held"] += 1
        return held(*a)

    monkeypatch.setattr(forecast, "_held_where_invalid", counted)
    for trial in range(3000):
        vk = VKS[trial % len(VKS)]
        rho0 = float(rng.choice([1.225, rng.uniform(0.5, 3.0)]))
        beta = 1.0 / float(rng.uniform(5000.0, 9000.0))
        gamma0 = float(
            rng.choice(
                [rng.uniform(-1.5, 1.5), 0.0, 1e-18, -0.9, 0.9], p=[0.6, 0.05, 0.05, 0.15, 0.15]
            )
        )
        rho = rho0 * math.exp(-float(rng.uniform(-0.1, 12.0)))
        st = _state(rng, rho)
        k = K.coasting_constants(vk, rho0, beta, gamma0 or 0.5)[:3]
        if rng.random() < 0.3:  # arbitrary constants: the WKB form fails somewhere (held)
            k = tuple(float(v) for v in rng.normal(0.0, 10.0 ** rng.uniform(-2, 3), 3))
        if rng.random() < 0.03:  # a non-finite input (never so in the monitor): the same too
            k = (float(rng.choice([np.nan, np.inf, -np.inf])), *k[1:])
        if rng.random() < 0.02:
            st.rho = float(rng.choice([np.nan, np.inf]))
        args = (vk, grid, st, gamma0, beta, rho0, k)
        dY = beta * st.V * math.sin(gamma0) * grid.horizon_s
        want = forecast.envelope_coasting(*args)  # numpy (the fixture)
        if abs(dY) > 1e-12:  # the path was computed: its exp arguments
            exp_args += [grid.unit * -dY]
            kappa = vk.CD * rho * vk.mu_per_rho / (beta * vk.L * math.sin(gamma0))
            exp_args += [grid.b_e * -kappa]
        monkeypatch.setattr(forecast, "_kernel", kernel)
        got = forecast.envelope_coasting(*args)
        monkeypatch.setattr(forecast, "_kernel", None)
        pairs.append((got, want))
        seen["dY ~ 0"] += not abs(dY) > 1e-12
        seen["ascent" if dY > 0 else "descent"] += abs(dY) > 1e-12
        seen["not monotonic"] += abs(dY) > 1e-12 and not math.isfinite(grid.b_t[-1])
        seen["cap"] += dY < -1e-12 and st.rho / rho0 * math.exp(-dY) > 1.0
    assert min(seen.values()) >= 20, seen
    if numpy_exp_is_libm(np.concatenate(exp_args)):  # this machine: bit for bit
        bad = [i for i, (g, w) in enumerate(pairs) if not bits_equal(g, w)]
        assert not bad, (len(bad), bad[:5])
    else:  # numpy's own SIMD exp/log (AVX512F): within a few ulp of the terms
        for g, w in pairs:
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12, equal_nan=True)


# ---------------------------------------------------------------- the whole monitor


def _assessments(cfg, ss) -> list[dict]:
    mon = Monitor(cfg)
    out = [dict(a.__dict__) for s in ss for a in mon.push(s)]
    assert mon.internal_errors == 0
    return out


def _same(x: object, y: object) -> bool:
    if isinstance(y, (np.ndarray, float)):
        return type(x) is type(y) and bits_equal(x, y)
    return x == y


@pytest.mark.parametrize(("name", "cfg", "ss"), FLIGHTS, ids=[f[0] for f in FLIGHTS])
def test_every_assessment_is_the_numpy_paths(name, cfg, ss, monkeypatch):
    got = _assessments(cfg, ss)
    monkeypatch.setattr(fit_module, "_kernel", None)
    monkeypatch.setattr(forecast, "_kernel", None)
    want = _assessments(cfg, ss)
    assert len(got) == len(want) > 50
    for a, b in zip(got, want, strict=True):
        assert a.keys() == b.keys()
        for key, value in b.items():
            assert _same(a[key], value), (name, b["t"], key, a[key], value)


# ---------------------------------------------------------------- the general envelope


def _general_state(rng: np.random.Generator) -> State:
    """A random state of every thrust and clamp case (as test_monitor_forecast_fast.py)."""
    st = State()
    st.V, st.V_d = float(rng.uniform(30.0, 2000.0)), float(rng.uniform(-20.0, 30.0))
    st.rho, st.l1 = math.exp(float(rng.uniform(-9.0, 0.2))), float(rng.uniform(-0.05, 0.02))
    st.T = float(rng.choice([0.0, -50.0, rng.uniform(0.0, 5000.0), rng.uniform(0.0, 1e6)]))
    st.T_d = float(rng.choice([0.0, rng.uniform(-600.0, 100.0), rng.uniform(-1e5, 1e5)]))
    if rng.random() < 0.1:  # decelerating to a stop within the horizon: V clamped
        st.V_d = -st.V / float(rng.uniform(1.0, 9.0))
    st.V_dd = st.l2 = st.T_dd = 0.0
    st.y, st.y_d = 1000.0, 10.0
    return st


def test_general_envelope_is_the_numpy_path(numpy_path, monkeypatch):
    rng = np.random.default_rng(13)
    seen = dict.fromkeys(("clamped", "c <= 0 ahead", "n < 2", "simple form", "stable"), 0)
    simple = []
    liouville = K.liouville_omega2

    def noted(b, c, b_dot):
        om2 = liouville(b, c, b_dot)
        simple.append(not float(om2.min()) > 0.0)
        return om2

    monkeypatch.setattr(K, "liouville_omega2", noted)
    exp_args, pairs = [], []
    for trial in range(3000):
        vk = VKS[trial % len(VKS)]
        grid = forecast.ForecastGrid(float(rng.choice([10.0, 3.0])), int(rng.choice([200, 50, 2])))
        st = _general_state(rng)
        rho0 = float(rng.choice([1.5, st.rho * 1.05, math.inf]))
        if rng.random() < 0.03:  # a non-finite state (never so in the monitor): the same too
            setattr(st, str(rng.choice(["V_d", "l1", "T_d"])), float(rng.choice([np.nan, np.inf])))
        n_simple = len(simple)
        want = forecast.envelope_general(vk, grid, st, rho0)  # numpy (the fixture)
        seen["clamped"] += forecast._bc_unclamped(vk, grid, st, rho0) is None
        monkeypatch.setattr(forecast, "_kernel", kernel)
        got = forecast.envelope_general(vk, grid, st, rho0)
        monkeypatch.setattr(forecast, "_kernel", None)
        pairs.append((got, want))
        exp_args.append(grid.tau * st.l1)
        finite = int(np.isfinite(want[0]).sum())
        seen["c <= 0 ahead"] += not math.isnan(want[1])
        seen["n < 2"] += finite < 2
        seen["simple form"] += len(simple) > n_simple and simple[-1]
        seen["stable"] += math.isnan(want[1])
    assert min(seen.values()) >= 20, seen
    exact = numpy_exp_is_libm(np.concatenate(exp_args))
    for g, w in pairs:
        assert isinstance(g[1], float) and bits_equal(g[1], w[1])
        if exact:  # this machine (numpy's exp is libm's): bit for bit
            assert bits_equal(g[0], w[0]), (g, w)
        else:  # numpy's own SIMD exp (AVX512F)
            np.testing.assert_allclose(g[0], w[0], rtol=1e-12, atol=1e-12, equal_nan=True)


def test_general_kernels_refuse_what_they_cannot_read():
    b = np.ones(10)
    with pytest.raises(ValueError, match="2 points"):
        kernel.wkb_general(b[:1], b[:1], np.empty(1), np.empty(1), np.empty(1), 1.0, 0.5, -0.25)
    with pytest.raises(ValueError):
        kernel.wkb_general(b, b[:9], np.empty(10), np.empty(10), np.empty(10), 1.0, 0.5, -0.25)
    with pytest.raises(TypeError):
        kernel.wkb_general(b, b, b.astype(np.float32), np.empty(10), np.empty(10), 1.0, 0.5, 0.0)
    with pytest.raises(ValueError):
        kernel.bc_rows(b, np.zeros((4, 10)), 0.0, 0.0)
    with pytest.raises(TypeError):
        kernel.bc_rows(b, np.zeros((5, 10), order="F"), 0.0, 0.0)


def test_constant_acceleration_envelope_is_the_numpy_path(numpy_path, monkeypatch):
    rng = np.random.default_rng(14)
    seen = dict.fromkeys(("Eq 29", "None", "u clamped", "constant speed"), 0)
    pow_args, pairs = [], []
    grid = forecast.ForecastGrid(10.0, 200)
    for trial in range(3000):
        vk = VKS[trial % len(VKS)]
        st = _general_state(rng)
        st.V_d = float(rng.choice([rng.uniform(-150.0, 150.0), rng.uniform(-1e-3, 1e-3)]))
        want = forecast.envelope_constant_acceleration(vk, grid, st)  # numpy (the fixture)
        monkeypatch.setattr(forecast, "_kernel", kernel)
        got = forecast.envelope_constant_acceleration(vk, grid, st)
        monkeypatch.setattr(forecast, "_kernel", None)
        pairs.append((got, want))
        const_speed = abs(st.V_d) * grid.horizon_s < 1e-3 * st.V
        seen["constant speed"] += const_speed
        seen["None"] += want is None
        if want is not None and not const_speed:
            seen["Eq 29"] += 1
            seen["u clamped"] += 1.0 + st.V_d / st.V * grid.horizon_s < 0.05
            _b0, _c0, _e0, lam, eta = K.constant_acceleration_parameters(vk, st.V, st.rho, st.V_d)
            u = np.maximum(1.0 + (st.V_d / st.V) * grid.tau, 0.05)
            pow_args.append(1.0 - 2.0 * eta / (lam * u * u))
    assert min(seen.values()) >= 20, seen
    args = np.concatenate(pow_args)
    exact = bits_equal(args**-0.25, [_LIBM.pow(v, -0.25) for v in args.tolist()])
    exact = exact and numpy_log_is_libm(args)
    for g, w in pairs:
        assert (g is None) == (w is None)
        if w is None:
            continue
        if exact:  # this machine (numpy's pow and log are libm's): bit for bit
            assert bits_equal(g, w), (g, w)
        else:  # numpy's own SIMD pow/log (AVX512F)
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12, equal_nan=True)
