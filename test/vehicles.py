"""The tests' vehicles: the shipped vehicle files read one way, and the literal test vehicles.

Imported as a module (``from vehicles import ...``): pytest puts ``test/`` on sys.path (the
rootdir conftest); a script outside pytest inserts ``test/`` itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pitchstab_ros import physics
from pitchstab_ros.yamlfile import read_yaml

REPO = Path(__file__).resolve().parents[1]
VEHICLES_DIR = REPO / "config" / "vehicles"
_BLOCK = ("/**", "ros__parameters", "vehicle")


def vehicle_file(name: str) -> Path:
    """``config/vehicles/<name>.yaml``."""
    return VEHICLES_DIR / f"{name}.yaml"


def vehicle_document(name: str) -> Any:
    """The parsed YAML of a shipped vehicle file (``/**: ros__parameters: vehicle: {...}``)."""
    return read_yaml(vehicle_file(name), "vehicle file")


def vehicle_block(name: str) -> dict[str, Any]:
    """The ``vehicle:`` mapping of a shipped vehicle file (keys without the ``vehicle.``)."""
    block = vehicle_document(name)
    for key in _BLOCK:
        block = block[key]
    return dict(block)


def vehicle_params(name: str) -> dict[str, Any]:
    """The flat ROS parameters of a shipped vehicle file (``vehicle.mass``, ...)."""
    return {f"vehicle.{k}": v for k, v in vehicle_block(name).items()}


def load_vehicle(name: str) -> physics.Vehicle:
    """physics.Vehicle of a shipped vehicle file (rate derivatives per its rate_reference)."""
    return physics.Vehicle.from_mapping(vehicle_block(name))


def vehicle_of_params(values: dict[str, Any]) -> physics.Vehicle:
    """physics.Vehicle of flat ``vehicle.*`` parameters (as :func:`vehicle_params` gives)."""
    prefix = "vehicle."
    return physics.Vehicle.from_mapping(
        {k[len(prefix) :]: v for k, v in values.items() if k.startswith(prefix)}
    )


# Literal test vehicles (m, I, S, L, C_Lα, C_D, C_mα, C_mα̇, C_mq; SI, rate derivatives per qL/V).
# A blunt probe, k1 > 0 in descent (reentry_probe with a damping C_mq).
PROBE = physics.Vehicle(300.0, 36.0, 0.785, 1.0, 0.4, 1.6, -0.1, 0.0, -0.05)
# A small finned missile.
MISSILE = physics.Vehicle(100.0, 7.5, 0.0314, 0.2, 12.0, 0.3, -6.0, -4.0, -40.0)
# A lightly damped finned rocket (damping ratio ~0.06 at sea level, 600 m/s): many cycles.
ROCKET = physics.Vehicle(100.0, 75.0, 0.03, 3.0, 3.0, 0.3, -1.0, -0.3, -1.0)
# The shipped slender_reentry and unstable_body, as literals (independent of config/).
SLENDER = physics.Vehicle(1000.0, 356.0, 0.385, 0.7, 2.0, 0.1, -0.6, -2.0, -8.0)
UNSTABLE = physics.Vehicle(50.0, 4.0, 0.0177, 0.15, 2.5, 0.4, 0.5, 0.0, -20.0)
