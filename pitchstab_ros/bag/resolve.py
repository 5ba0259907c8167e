"""File resolution: which MCAP files a bag path stands for, and its metadata.yaml.

A path is a bare ``.mcap`` file, a rosbag2 directory (metadata.yaml + one or several .mcap,
split bags), or the directory's metadata.yaml. Unsupported storage, rosbag2 file/message
compression and serialization formats raise :class:`BagError` with a one-line reason; files
listed but missing, or present but not listed, are damage reports and the rest is read.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import BagError
from .metadata import BagInfo, load_metadata

SUPPORTED_SERIALIZATION = "cdr"


@dataclass
class Resolved:
    """The bag directory (or bare file), its MCAP files in order, its metadata.yaml if read."""

    path: Path
    files: list[Path]
    metadata: BagInfo | None


def resolve_files(path: Path, report: Callable[[str], None], notes: list[str]) -> Resolved:
    """The MCAP files of the bag at ``path``; damage goes to ``report``, observations to
    ``notes``.

    Raises
    ------
    BagError
        No such path, not a bag, storage, compression or serialization not supported, none of
        the listed files exist.
    """
    p = path
    if not p.exists():
        msg = f"{p}: no such bag (neither a rosbag2 directory nor an .mcap file)"
        raise BagError(msg)
    if p.is_file():
        if p.name != "metadata.yaml":
            return Resolved(p, [p], None)
        p = p.parent
    meta_path = p / "metadata.yaml"
    present = sorted(p.glob("*.mcap"), key=_natural_key)
    if not meta_path.exists():
        if not present:
            others = sorted(x.name for x in p.iterdir())[:8]
            msg = (
                f"{p}: not a rosbag2 bag (no metadata.yaml and no .mcap file; "
                f"found {others or 'nothing'})"
            )
            raise BagError(msg)
        notes.append(f"{p}: no metadata.yaml; reading {len(present)} .mcap file(s)")
        return Resolved(p, present, None)
    try:
        info = load_metadata(meta_path)
    except BagError as exc:
        if not present:
            raise
        report(f"{exc}; reading the .mcap files of the directory instead")
        return Resolved(p, present, None)
    _check_supported(p, info)
    listed: list[Path] = []
    for rel in info.relative_file_paths:
        cand = p / rel
        if not cand.exists() and (p / Path(rel).name).exists():
            cand = p / Path(rel).name  # old bags list "<bag>/<bag>_0.db3"
        if cand.exists():
            listed.append(cand)
        else:
            n = next(
                (f.message_count for f in info.files if Path(f.path).name == Path(rel).name),
                None,
            )
            lost = f" ({n} messages per metadata.yaml)" if n is not None else ""
            report(f"{p / rel}: listed in metadata.yaml but missing; its messages are lost{lost}")
    unlisted = [x for x in present if x.resolve() not in {y.resolve() for y in listed}]
    for x in unlisted:
        report(f"{x}: not listed in metadata.yaml relative_file_paths; read anyway")
    files = sorted(listed + unlisted, key=_natural_key)
    if not files:
        msg = f"{p}: none of the files listed in metadata.yaml exist ({info.relative_file_paths})"
        raise BagError(msg)
    return Resolved(p, files, info)


def _check_supported(p: Path, info: BagInfo) -> None:
    if info.storage_identifier and info.storage_identifier != "mcap":
        msg = (
            f"{p}: storage '{info.storage_identifier}' is not supported; only 'mcap' is "
            f"(convert with `ros2 bag convert` first)"
        )
        raise BagError(msg)
    if info.compression_mode.lower() in ("file", "message"):
        msg = (
            f"{p}: rosbag2 {info.compression_mode} compression "
            f"({info.compression_format or '?'}) is not supported; only MCAP chunk "
            f"compression is (decompress with `ros2 bag decompress` first)"
        )
        raise BagError(msg)
    formats = {t.serialization_format for t in info.topics}
    if info.topics and SUPPORTED_SERIALIZATION not in formats:
        msg = (
            f"{p}: serialization format {fmt_set(formats)} of every topic is not "
            f"supported; only '{SUPPORTED_SERIALIZATION}' is"
        )
        raise BagError(msg)


def fmt_set(values: set[str]) -> str:
    """``"'a', 'b'"``: a set of names for a message, sorted."""
    return ", ".join(repr(v) for v in sorted(values))


def _natural_key(p: Path) -> list[Any]:
    return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", p.name)]
