"""Where the package's shared files (config/, bags/) are, however it was installed.

- colcon / ament: ``<prefix>/share/pitchstab_ros`` found through the ament index;
- pip (wheel): ``<sys.prefix>/share/pitchstab_ros`` (setup.py ``data_files``);
- source tree or editable install: the repository root beside the package.
"""

from __future__ import annotations

import os
import sys
from functools import cache
from pathlib import Path

PACKAGE = "pitchstab_ros"


def _candidates() -> list[Path]:
    out: list[Path] = []
    repo = Path(__file__).resolve().parent.parent
    if (repo / "package.xml").is_file():
        out.append(repo)
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            out.append(Path(prefix) / "share" / PACKAGE)
    out.append(Path(sys.prefix) / "share" / PACKAGE)
    return out


@cache
def share_dir() -> Path:
    """The directory holding ``config/`` (and ``bags/`` in a source tree)."""
    for c in _candidates():
        if (c / "config").is_dir():
            return c
    tried = ", ".join(str(c) for c in _candidates())
    raise FileNotFoundError(f"pitchstab_ros config directory not found; looked in: {tried}")


def config_file(*parts: str) -> Path:
    """Path of a shipped config file, e.g. ``config_file("vehicles", "reentry_probe.yaml")``."""
    return share_dir().joinpath("config", *parts)


def vehicle_file(name: str) -> Path:
    """A shipped vehicle file by name (``reentry_probe``) or a path to one."""
    return _named(name, "vehicles")


def scenario_file(name: str) -> Path:
    """A shipped scenario file by name (``reentry_probe``) or a path to one."""
    return _named(name, "scenarios")


def _named(name: str, kind: str) -> Path:
    p = Path(name)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    f = config_file(kind, f"{name}.yaml")
    if not f.is_file():
        known = sorted(x.stem for x in config_file(kind).glob("*.yaml"))
        raise FileNotFoundError(f"no {kind[:-1]} named {name!r}; shipped: {', '.join(known)}")
    return f
