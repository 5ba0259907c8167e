"""The one exception of the bag package."""

from __future__ import annotations


class BagError(Exception):
    """A bag cannot be read or written.

    The message is one line and names the file (and topic and type where it applies), what is
    wrong and what is supported, e.g. ``"/data/run1: topic /array_topic has serialization
    format 'wrong_format'; only 'cdr' is supported"``.
    """
