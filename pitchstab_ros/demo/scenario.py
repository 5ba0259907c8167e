"""The demo's scenario: name, duration and the vehicle parameters the monitor gets, and the one
check of the whole configuration made before either child starts."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from pitchstab_ros import paths
from pitchstab_ros.text import first_line

DEFAULT_SCENARIO = "reentry_probe"


DEFAULT_OUT = "demo_out"


MONITOR_NODE = "pitchstab_monitor"


# The default run lasts about this much wall time (the rate factor is chosen from the duration).
TARGET_WALL_S = 22.0


START_TIMEOUT_S = 60.0


class DemoError(RuntimeError):
    """The demo cannot go on; the message is the one-line reason, ``detail`` a log tail."""

    def __init__(self, reason: str, detail: str = "", code: int = 1) -> None:
        super().__init__(reason)
        self.detail = detail
        self.code = code


@dataclass(frozen=True)
class DemoScenario:
    """What the demo needs of a scenario file: its name, duration (s) and vehicle params file."""

    name: str
    path: Path
    description: str
    duration: float
    vehicle: str
    vehicle_params: Path
    #: The file that states the vehicle: the vehicle file, or the scenario for an inline one.
    vehicle_source: Path | None = None


def load_demo_scenario(name: str, workdir: Path) -> DemoScenario:
    """Resolve a scenario by name or path; find (or write, if inline) its vehicle params file."""
    try:
        path = paths.scenario_file(name)
    except FileNotFoundError as exc:
        raise DemoError(str(exc), code=2) from None
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise DemoError(f"{path}: cannot read the scenario ({exc})", code=2) from None
    if not isinstance(data, dict):
        raise DemoError(f"{path}: a scenario must be a YAML mapping", code=2)
    duration = data.get("duration")
    if not isinstance(duration, int | float) or not duration > 0:
        raise DemoError(f"{path}: duration must be > 0 s, got {duration!r}", code=2)
    vehicle = data.get("vehicle")
    if isinstance(vehicle, str):
        try:
            vparams = paths.vehicle_file(vehicle)
        except FileNotFoundError as exc:
            raise DemoError(f"{path}: {exc}", code=2) from None
        vname = vehicle
        vsource = vparams
    elif isinstance(vehicle, dict):
        # Inline vehicle: give the monitor the same values as a params file (doubles as 7.0).
        values = {k: (float(v) if isinstance(v, int | float) else v) for k, v in vehicle.items()}
        vname = str(values.get("name", path.stem))
        vparams = workdir / f"{path.stem}_vehicle.yaml"
        vparams.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"vehicle": values}}}))
        vsource = path
    else:
        raise DemoError(f"{path}: vehicle must be a vehicle file name or a mapping", code=2)
    return DemoScenario(
        name=str(data.get("name", path.stem)),
        path=path,
        description=str(data.get("description", "")).strip(),
        duration=float(duration),
        vehicle=vname,
        vehicle_params=vparams,
        vehicle_source=vsource,
    )


def check_configuration(sc: DemoScenario) -> None:
    """Check the whole configuration once, before either child starts: the scenario as the
    simulator reads it, then the monitor's parameters (``config/pitchstab.yaml`` and the
    vehicle) as the node validates them. So a bad value is reported once, naming its file and
    key, whichever child would have refused it first.

    Raises
    ------
    DemoError
        (code 2) naming the file and the key.
    """
    from pitchstab_ros.monitor import ConfigError, config_from_parameters, load_params_files
    from pitchstab_ros.sim.scenario import ScenarioError, load_scenario

    try:
        load_scenario(sc.path)
    except ScenarioError as exc:
        raise DemoError(f"bad scenario: {first_line(exc)}", code=2) from None
    defaults = paths.config_file("pitchstab.yaml")
    try:
        config_from_parameters(load_params_files([defaults, sc.vehicle_params], MONITOR_NODE))
    except ConfigError as exc:
        where = sc.vehicle_source or sc.vehicle_params
        raise DemoError(
            f"bad monitor parameters: {where} (over {defaults}): {first_line(exc)}", code=2
        ) from None


def default_rate_factor(duration: float) -> float:
    """Real-time factor that makes a flight of ``duration`` s last about TARGET_WALL_S of wall time
    (at least 1: never slower than real time), rounded to a readable value."""
    x = max(1.0, duration / TARGET_WALL_S)
    return float(f"{x:.2g}")
