"""Running the package's commands in a child process, as a user's shell would (real exit codes).

Imported as a module (``from commands import run_module``): pytest puts ``test/`` on sys.path.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_module(module: str, *args: str, timeout: float = 240.0) -> subprocess.CompletedProcess[str]:
    """``python -m MODULE ARGS`` in the repo root, output captured as text; ``timeout`` (s) is a
    hang guard only."""
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
        env=os.environ,
        check=False,
    )
