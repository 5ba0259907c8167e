"""Input checks shared by the physics functions (one bad-input policy for the whole layer).

Every public function validates its arguments here: a non-finite or out-of-range input raises
``ValueError`` saying what, the value, and what to do. Nothing returns a silent NaN.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def as_array(name: str, value: ArrayLike, unit: str = "", hint: str = "") -> FloatArray:
    """``value`` as a float64 array; raises ValueError unless every element is finite."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number or array, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].reshape(-1)[0]
        raise ValueError(f"{name} must be finite, got {bad!r}{_hint(hint)}")
    return arr


def finite(name: str, value: ArrayLike, unit: str = "", hint: str = "") -> FloatArray:
    """Alias of :func:`as_array` (finite, any sign)."""
    return as_array(name, value, unit, hint)


def positive(name: str, value: ArrayLike, unit: str = "", hint: str = "") -> FloatArray:
    """Finite and > 0 everywhere."""
    arr = as_array(name, value, unit, hint)
    if not np.all(arr > 0.0):
        bad = arr[~(arr > 0.0)].reshape(-1)[0]
        raise ValueError(f"{name} must be > 0{_unit(unit)}, got {bad!r}{_hint(hint)}")
    return arr


def nonnegative(name: str, value: ArrayLike, unit: str = "", hint: str = "") -> FloatArray:
    """Finite and >= 0 everywhere."""
    arr = as_array(name, value, unit, hint)
    if not np.all(arr >= 0.0):
        bad = arr[~(arr >= 0.0)].reshape(-1)[0]
        raise ValueError(f"{name} must be >= 0{_unit(unit)}, got {bad!r}{_hint(hint)}")
    return arr


def nonzero(name: str, value: ArrayLike, unit: str = "", hint: str = "") -> FloatArray:
    """Finite and != 0 everywhere."""
    arr = as_array(name, value, unit, hint)
    if np.any(arr == 0.0):
        raise ValueError(f"{name} must be nonzero{_unit(unit)}, got 0.0{_hint(hint)}")
    return arr


def density(name: str, value: ArrayLike) -> FloatArray:
    """A density, kg/m^3: finite and > 0 everywhere."""
    return positive(name, value, "kg/m^3", "check the density source")


def speed(name: str, value: ArrayLike) -> FloatArray:
    """A flight speed, m/s: finite and > 0 everywhere."""
    return positive(name, value, "m/s", "the linear theory needs a moving vehicle")


def scalar(name: str, value: ArrayLike, unit: str = "", hint: str = "") -> float:
    """A finite Python float (rejects arrays with more than one element)."""
    arr = as_array(name, value, unit, hint)
    if arr.size != 1:
        raise ValueError(f"{name} must be a single number, got shape {arr.shape}")
    return float(arr.reshape(-1)[0])


def positive_along(
    name: str, values: FloatArray, at_name: str, at: FloatArray, purpose: str, advice: str
) -> None:
    """Raise ValueError at the first sample where ``values`` (of ``at``) is not > 0, saying for
    what it must be (``purpose``) and what to do instead (``advice``)."""
    ok = values > 0.0
    if not np.all(ok):
        i = int(np.argmax(~ok))
        raise ValueError(
            f"{name} must be > 0 for {purpose}, got {float(values[i])!r} "
            f"at {at_name}={float(at[i])!r}; {advice}"
        )


def out(value: FloatArray | float) -> float | FloatArray:
    """Return a Python float for 0-d results, else the array."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return float(arr)
    return arr


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def _hint(hint: str) -> str:
    return f"; {hint}" if hint else ""
