"""The one home of reading a YAML file (params, vehicle and scenario files) into plain data.

Pure Python (PyYAML); every layer but physics/ may import it. Each caller wraps
:class:`YamlFileError` in its own exception type, keeping the message: it names the file and,
for a syntax error, the line and column.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .text import first_line

__all__ = ["YamlFileError", "read_yaml"]

# libyaml's loader where PyYAML was built with it (the wheels are): the same safe schema, and
# about 60 % of a replay's fixed cost per bag was pure-Python YAML parsing.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class YamlFileError(ValueError):
    """A YAML file that cannot be read or parsed; the message names the file and the place."""


def read_yaml(path: str | Path, what: str = "file") -> Any:
    """Parse ``path`` (safe loader) and return its data (None for an empty file).

    ``what`` names the file's role in the message (``"vehicle file"``, ``"params file"``).
    Raises YamlFileError, never OSError or yaml.YAMLError.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise YamlFileError(f"{p}: cannot read the {what} ({first_line(exc)})") from None
    try:
        return yaml.load(text, Loader=_LOADER)  # a safe loader (no arbitrary objects)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or first_line(exc)
        raise YamlFileError(f"{p}: the {what} is not valid YAML{where} ({problem})") from None
