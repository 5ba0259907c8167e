"""The one exception of the replay shell."""

from __future__ import annotations


class ReplayError(Exception):
    """A replay cannot run: bad bag, missing inputs, bad parameters, output in the way.

    The message is one line naming the file (and topic, type or key) and what to do; the CLI
    prints it and exits non-zero.
    """
