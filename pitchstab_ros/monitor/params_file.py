"""ROS 2 params YAML files -> flat dotted parameter names (read with pitchstab_ros.yamlfile).

A file that describes a vehicle describes all of it (:func:`check_vehicle_complete`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pitchstab_ros.physics import VEHICLE_FIELDS
from pitchstab_ros.yamlfile import YamlFileError, read_yaml

from .parameters import ConfigError

__all__ = ["VEHICLE_KEYS", "check_vehicle_complete", "load_params_files"]

_NODE_KEYS = ("/**",)

VEHICLE_KEYS: tuple[str, ...] = tuple(f"vehicle.{k}" for k in VEHICLE_FIELDS)


def check_vehicle_complete(values: Mapping[str, Any], where: str = "the parameters") -> None:
    """Raise ConfigError naming the first missing key when ``values`` gives a vehicle in part.

    A params file that sets any physical ``vehicle.*`` key must set all of :data:`VEHICLE_KEYS`:
    a vehicle half from a file and half from the defaults would be a vehicle nobody described.
    Single-parameter updates (the node's set-parameters callback) are not checked.
    """
    given = [k for k in VEHICLE_KEYS if k in values]
    if given and len(given) < len(VEHICLE_KEYS):
        missing = [k for k in VEHICLE_KEYS if k not in values]
        raise ConfigError(
            missing[0],
            f"is missing in {where}, which describes a vehicle in part (has {given[0]!r}); "
            f"a vehicle needs all of {list(VEHICLE_KEYS)} (missing {missing})",
        )


def _flatten(prefix: str, d: Mapping[str, Any], out: dict[str, Any], where: str) -> None:
    for k, val in d.items():
        if not isinstance(k, str):
            raise ConfigError(f"{prefix}{k}", f"in {where}: parameter names must be strings")
        name = f"{prefix}{k}"
        if isinstance(val, Mapping):
            _flatten(name + ".", val, out, where)
        else:
            out[name] = val


def load_params_files(
    paths: Sequence[str | Path], node_name: str = "pitchstab_monitor"
) -> dict[str, Any]:
    """Read ROS 2 params YAML files into flat dotted parameter names (later files win).

    The top-level keys read are ``"/**"``, ``node_name``, ``"/" + node_name`` and any
    ``"/<ns>/" + node_name``, each with a ``ros__parameters`` mapping; nested mappings are
    flattened (``vehicle: {mass: 1.0}`` -> ``"vehicle.mass"``). Other top-level keys (other
    nodes) are ignored. Values are not validated here: pass the result to
    :func:`config_from_parameters`.

    Raises
    ------
    ConfigError
        A missing file, bad YAML, or a node section without ``ros__parameters`` (names the file
        and the key).
    """
    out: dict[str, Any] = {}
    for p in paths:
        path = Path(p)
        try:
            doc = read_yaml(path, "params file")
        except YamlFileError as exc:
            raise ConfigError("", str(exc)) from None
        if doc is None:
            continue
        if not isinstance(doc, Mapping):
            raise ConfigError(
                "",
                f"params file {str(path)!r} must map node names to ros__parameters, "
                f"got {type(doc).__name__}",
            )
        matched = False
        file_values: dict[str, Any] = {}
        for top, section in doc.items():
            top_s = str(top)
            if not (
                top_s in _NODE_KEYS
                or top_s == node_name
                or top_s.lstrip("/") == node_name
                or (top_s.startswith("/") and top_s.rsplit("/", 1)[-1] == node_name)
            ):
                continue
            matched = True
            if not isinstance(section, Mapping) or "ros__parameters" not in section:
                raise ConfigError(
                    f"{top_s}.ros__parameters",
                    f"is missing in params file {str(path)!r}; "
                    f"write '{top_s}: {{ros__parameters: ...}}'",
                )
            params = section["ros__parameters"]
            if params is None:
                continue
            if not isinstance(params, Mapping):
                raise ConfigError(
                    f"{top_s}.ros__parameters",
                    f"in params file {str(path)!r} must be a mapping, got {type(params).__name__}",
                )
            flat: dict[str, Any] = {}
            _flatten("", params, flat, repr(str(path)))
            file_values.update(flat)
        # The first file that describes a vehicle must describe all of it; later files may
        # change single keys (a tuned coefficient).
        if not any(k in out for k in VEHICLE_KEYS):
            check_vehicle_complete(file_values, f"params file {str(path)!r}")
        out.update(file_values)
        if not matched:
            raise ConfigError(
                "ros__parameters",
                f"params file {str(path)!r} has no section for node {node_name!r} "
                f"(top-level keys: {[str(k) for k in doc]}); use '/**' or '{node_name}'",
            )
    check_vehicle_complete(out, "params files " + ", ".join(repr(str(p)) for p in paths))
    return out
