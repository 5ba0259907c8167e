"""Which kernel the forecast tick runs: the compiled one (``_native.c``) or numpy's.

Chosen once, at import: the compiled module ``pitchstab_ros.physics._native`` when it imports
and its ``ABI`` is this file's :data:`ABI` (a stale build from an older checkout is not used),
else the numpy path; ``PITCHSTAB_NATIVE=0`` in the environment forces numpy. The numpy functions
are the specification (monitor.filter and monitor.forecast); the compiled ones give the same
results bit for bit (tested).

:data:`ACTIVE` says which runs, :data:`REASON` why not ("" when active), :data:`KERNEL` is the
compiled module or None; :func:`status` is the node status' value of ``native_kernel``.
"""

from __future__ import annotations

import os
from types import ModuleType

__all__ = ["ABI", "ACTIVE", "KERNEL", "REASON", "select", "status"]

ABI = 2  # the _native.c interface this Python side expects (its NATIVE_ABI)


def select(env: str | None, abi: int = ABI) -> tuple[ModuleType | None, str]:
    """(the compiled module or None, the reason when None) for ``PITCHSTAB_NATIVE`` = ``env``."""
    if env is not None and env.strip() == "0":
        return None, "PITCHSTAB_NATIVE=0"
    try:
        from . import _native
    except ImportError as exc:
        return None, f"not built ({str(exc).splitlines()[0] if str(exc) else 'ImportError'})"
    found = getattr(_native, "ABI", None)
    if found != abi:
        return None, f"stale build: ABI {found}, expected {abi}"
    return _native, ""


KERNEL, REASON = select(os.environ.get("PITCHSTAB_NATIVE"))
ACTIVE = KERNEL is not None


def status() -> str:
    """``true``, or ``false (reason)``: the node status' ``native_kernel``."""
    return "true" if ACTIVE else f"false ({REASON})"
