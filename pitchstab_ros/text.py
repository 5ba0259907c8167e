"""Short texts for users: the one home of how an exception becomes a one-line reason.

Pure Python; every layer (physics excepted, which raises and never reports) may import it.
"""

from __future__ import annotations

__all__ = ["first_line"]


def first_line(exc: BaseException) -> str:
    """The first non-empty line of ``str(exc)``, or the exception's type name when it has no
    message (never raises, whatever ``exc`` holds)."""
    try:
        text = str(exc)
    except Exception:  # a broken __str__ must not hide the original fault
        text = ""
    for line in text.splitlines():
        if line.strip():
            return line.strip()
    return type(exc).__name__
