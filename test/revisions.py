"""The package as it was at a git revision, for the tests that compare against it.

Imported as a module (``from revisions import have_revision``): pytest puts ``test/`` on
sys.path.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def have_revision(rev: str) -> bool:
    """Whether git and the repository's history with ``rev`` are there."""
    if shutil.which("git") is None:
        return False
    r = subprocess.run(
        ["git", "-C", str(REPO), "cat-file", "-e", f"{rev}^{{commit}}"],
        capture_output=True,
        check=False,
    )
    return r.returncode == 0


def package_at(rev: str, dest: Path) -> Path:
    """``pitchstab_ros`` at ``rev`` extracted (git archive) under ``dest`` (made); ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    tar = subprocess.run(
        ["git", "-C", str(REPO), "archive", rev, "pitchstab_ros"], capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=tar, check=True)
    return dest
