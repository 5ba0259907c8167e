"""Sensors on a simulated trajectory: a sample rate and Gaussian noise per signal, seeded.

Each signal samples the dense trajectory on its own grid ``t_k = k / rate_hz`` (k = 0, 1, ...,
up to the end of the flight) and adds white Gaussian noise of standard deviation
``noise_std + noise_relative·|value|``. Every signal draws from its own random stream, derived
from the seed and the signal's name, so a signal's noise does not change when another signal is
added, removed or resampled. Same seed, same samples, bit for bit.

Times are also kept as integer nanoseconds (the ROS stamp / bag log time), computed exactly from
``k`` and the rate so that grids of commensurate rates coincide.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pitchstab_ros.monitor.types import Sample, Signal

from .state import SimulationError, require_positive
from .trajectory import Trajectory

FloatArray = NDArray[np.float64]

# What each sensor reads from the trajectory (attribute of TrajectorySamples) and its unit.
SIGNALS: dict[str, tuple[str, str]] = {
    "velocity": ("V", "m/s"),
    "altitude": ("altitude", "m"),
    "density": ("rho", "kg/m^3"),
    "thrust": ("T", "N"),
    "truth_alpha": ("alpha", "rad"),  # the true angle of attack (published on truth/alpha)
    "alpha": ("alpha", "rad"),  # a measured angle of attack (optional monitor input)
    "pitch_rate": ("q", "rad/s"),  # a measured pitch rate, a gyro (optional monitor input)
}

_MONITOR_SIGNAL = {
    "velocity": Signal.VELOCITY,
    "altitude": Signal.ALTITUDE,
    "density": Signal.DENSITY,
    "thrust": Signal.THRUST,
    "alpha": Signal.ALPHA,
    "pitch_rate": Signal.PITCH_RATE,
}


@dataclass(frozen=True)
class SensorSpec:
    """Sample rate ``rate_hz`` (Hz, > 0) and noise: ``noise_std`` (absolute, in the signal's
    unit) plus ``noise_relative`` (a fraction of |value|), both >= 0.
    """

    rate_hz: float
    noise_std: float = 0.0
    noise_relative: float = 0.0

    def __post_init__(self) -> None:
        require_positive("rate_hz", self.rate_hz, "Hz")
        for name in ("noise_std", "noise_relative"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise SimulationError(f"{name} must be >= 0, got {v!r}")


@dataclass(frozen=True)
class SampleStream:
    """One signal's samples: times ``t`` (s), ``t_ns`` (int ns), noisy ``value`` and ``truth``."""

    name: str
    unit: str
    t: FloatArray
    t_ns: NDArray[np.int64]
    value: FloatArray
    truth: FloatArray

    def __len__(self) -> int:
        return int(self.t.size)


def sample_times_ns(rate_hz: float, t_end: float) -> NDArray[np.int64]:
    """Integer-nanosecond grid ``round(k·1e9/rate_hz)`` for k = 0 .. floor(t_end·rate_hz)."""
    n = math.floor(t_end * rate_hz * (1.0 + 1e-12)) + 1
    k = np.arange(n, dtype=np.int64)
    period_ns = 1e9 / rate_hz
    if float(period_ns).is_integer():
        return k * np.int64(int(period_ns))
    return np.rint(k * period_ns).astype(np.int64)


def _stream_seed(seed: int, name: str) -> list[int]:
    return [int(seed) & 0xFFFFFFFF, zlib.crc32(name.encode())]


def sample_signal(traj: Trajectory, name: str, spec: SensorSpec, seed: int = 0) -> SampleStream:
    """Sample signal ``name`` (a key of :data:`SIGNALS`) of ``traj`` per ``spec``, noise seeded."""
    if name not in SIGNALS:
        raise SimulationError(f"unknown signal {name!r}; known: {', '.join(SIGNALS)}")
    attr, unit = SIGNALS[name]
    t_ns = sample_times_ns(spec.rate_hz, traj.t_end)
    t = t_ns.astype(float) * 1e-9
    t = np.minimum(t, traj.t_end)
    truth = np.asarray(getattr(traj.sample(t), attr), dtype=float)
    value = truth
    if spec.noise_std > 0.0 or spec.noise_relative > 0.0:
        rng = np.random.default_rng(_stream_seed(seed, name))
        std = spec.noise_std + spec.noise_relative * np.abs(truth)
        value = truth + std * rng.standard_normal(truth.size)
    return SampleStream(name=name, unit=unit, t=t, t_ns=t_ns, value=value, truth=truth)


def sample_sensors(
    traj: Trajectory, specs: Mapping[str, SensorSpec], seed: int = 0
) -> dict[str, SampleStream]:
    """Sample every signal of ``specs`` (name -> SensorSpec); see :func:`sample_signal`."""
    return {name: sample_signal(traj, name, spec, seed) for name, spec in specs.items()}


def monitor_samples(streams: Mapping[str, SampleStream]) -> Iterator[Sample]:
    """The monitor's input samples (velocity, altitude, density, thrust, alpha, pitch_rate) in
    time order.

    Truth streams are left out. Ties keep the order velocity, altitude, density, thrust, alpha,
    pitch_rate.
    """
    names = [n for n in _MONITOR_SIGNAL if n in streams]
    if not names:
        return
    t_all = np.concatenate([streams[n].t_ns for n in names])
    which = np.concatenate([np.full(len(streams[n]), i) for i, n in enumerate(names)])
    pos = np.concatenate([np.arange(len(streams[n])) for n in names])
    order = np.lexsort((which, t_all))
    for j in order:
        st = streams[names[which[j]]]
        k = pos[j]
        yield Sample(t=float(st.t[k]), signal=_MONITOR_SIGNAL[st.name], value=float(st.value[k]))
