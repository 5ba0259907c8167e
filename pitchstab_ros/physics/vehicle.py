"""The rigid vehicle of the paper: mass, inertia, reference geometry, constant derivatives."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from numpy.typing import ArrayLike

from . import _checks, kernels

RATE_REFERENCES = ("L/V", "c/2V")


def rate_derivative_to_L_over_V(value: float, convention: str) -> float:
    """Convert a rate derivative (C_mq or C_mα̇) to the rate group qL/V used here.

    Parameters
    ----------
    value : float
        The derivative, per radian of the rate group named by ``convention``.
    convention : {"L/V", "c/2V"}
        ``"L/V"``: already per qL/V (returned unchanged). ``"c/2V"``: per q·c̄/(2V)
        (JSBSim, DATCOM), with L = c̄; then C(L/V) = ½·C(c̄/2V) (docs/equations.md §12).

    Returns
    -------
    float
        The derivative per qL/V, 1/rad.
    """
    v = _checks.scalar("rate derivative", value, "1/rad")
    if convention == "L/V":
        return v
    if convention == "c/2V":
        return 0.5 * v  # docs/equations.md §12
    raise ValueError(
        f"rate convention must be one of {RATE_REFERENCES}, got {convention!r}; "
        "say per which rate group (qL/V or q c/2V) C_mq and C_malphadot are given"
    )


@dataclass(frozen=True)
class Vehicle:
    """A rigid vehicle with constant aerodynamic derivatives (all per radian).

    Parameters
    ----------
    mass : float
        m, kg (> 0).
    pitch_inertia : float
        I, pitch moment of inertia about the c.g., kg m^2 (> 0).
    reference_area : float
        S, m^2 (> 0).
    reference_length : float
        L, m (> 0); the length of the rate groups qL/V and α̇L/V.
    CL_alpha : float
        Lift-curve slope C_Lα, 1/rad.
    CD : float
        Drag coefficient C_D (>= 0).
    Cm_alpha : float
        Static pitch-moment derivative C_mα, 1/rad (< 0 is statically stable).
    Cm_alphadot : float
        C_mα̇ per α̇L/V.
    Cm_q : float
        C_mq per qL/V.
    """

    mass: float
    pitch_inertia: float
    reference_area: float
    reference_length: float
    CL_alpha: float
    CD: float
    Cm_alpha: float
    Cm_alphadot: float
    Cm_q: float

    def __post_init__(self) -> None:
        fix = "check the vehicle parameters"
        for name in VEHICLE_FIELDS:
            unit = POSITIVE_FIELDS.get(name, "")
            object.__setattr__(self, name, _checks.scalar(name, getattr(self, name), unit, fix))
            if name in POSITIVE_FIELDS:
                _checks.positive(name, getattr(self, name), unit, fix)
        _checks.nonnegative("CD", self.CD, "", fix)

    @property
    def sigma(self) -> float:
        """σ = m L² / I (Eq 14), dimensionless."""
        return self.mass * self.reference_length**2 / self.pitch_inertia  # Eq 14

    @functools.cached_property
    def constants(self) -> kernels.VehicleConstants:
        """The vehicle's constants regrouped for :mod:`.kernels` (Eqs 5-7), computed once."""
        return _derive_constants(self)

    def mu(self, rho: ArrayLike) -> float | _checks.FloatArray:
        """μ = ρ S L / (2 m) (Eq 7), dimensionless, for density ``rho`` in kg/m^3 (> 0)."""
        r = _checks.density("rho", rho)
        return _checks.out(kernels.mu(self.constants, r))

    @classmethod
    def from_mapping(cls, params: Mapping[str, Any]) -> Vehicle:
        """Build from the ``vehicle.*`` parameters of a vehicle file (config/vehicles/*.yaml).

        ``rate_reference`` (default ``"L/V"``) says per which rate group Cm_q and Cm_alphadot are
        given; ``"c/2V"`` values are halved (docs/equations.md §12). ``name`` and unknown keys are
        ignored.
        """
        missing = [f for f in VEHICLE_FIELDS if f not in params]
        if missing:
            raise ValueError(
                f"vehicle parameters missing {missing}; give all of {list(VEHICLE_FIELDS)}"
            )
        conv = str(params.get("rate_reference", "L/V"))
        values = {f: float(params[f]) for f in VEHICLE_FIELDS}
        values["Cm_q"] = rate_derivative_to_L_over_V(values["Cm_q"], conv)
        values["Cm_alphadot"] = rate_derivative_to_L_over_V(values["Cm_alphadot"], conv)
        return cls(**values)


@functools.lru_cache(maxsize=64)
def _derive_constants(v: Vehicle) -> kernels.VehicleConstants:
    """:meth:`kernels.VehicleConstants.derive` of a (frozen, hashable) vehicle, shared by equal
    vehicles."""
    return kernels.VehicleConstants.derive(
        m=v.mass,
        L=v.reference_length,
        S=v.reference_area,
        sigma=v.sigma,
        CL_alpha=v.CL_alpha,
        CD=v.CD,
        Cm_alpha=v.Cm_alpha,
        Cm_alphadot=v.Cm_alphadot,
        Cm_q=v.Cm_q,
    )


def constants_of(vehicle: Any) -> kernels.VehicleConstants:
    """The kernel constants of ``vehicle``; ValueError unless it is a :class:`Vehicle`."""
    if not isinstance(vehicle, Vehicle):
        raise ValueError(f"vehicle must be a Vehicle, got {type(vehicle).__name__}")
    return vehicle.constants


# The physical keys of a vehicle file (config/vehicles/*.yaml, under ``vehicle.``): one home.
VEHICLE_FIELDS: tuple[str, ...] = (
    "mass",
    "pitch_inertia",
    "reference_area",
    "reference_length",
    "CL_alpha",
    "CD",
    "Cm_alpha",
    "Cm_alphadot",
    "Cm_q",
)
# The vehicle keys that must be > 0 (inertia and geometry), with their SI units.
POSITIVE_FIELDS: dict[str, str] = {
    "mass": "kg",
    "pitch_inertia": "kg m^2",
    "reference_area": "m^2",
    "reference_length": "m",
}
