"""Typed look-ups of a scenario's keys: each raises :class:`ScenarioError` naming the file and
the dotted key (``initial.V0``), the value and what it should be."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any


class ScenarioError(ValueError):
    """A scenario file is missing, unreadable or has a bad key (the message names file and key)."""


def is_number(x: Any) -> bool:
    """A YAML int or float (not a bool)."""
    return isinstance(x, int | float) and not isinstance(x, bool)


class KeyReader:
    """Typed look-ups in the mappings of one scenario file (``where`` names it in messages)."""

    _MISSING = object()

    def __init__(self, where: str) -> None:
        self.where = where

    def error(self, text: str) -> ScenarioError:
        """A ScenarioError whose message starts with the file name."""
        return ScenarioError(f"{self.where}: {text}")

    def _key(self, ctx: str, key: str) -> str:
        return f"{ctx}.{key}" if ctx else key

    def known(self, m: Mapping[str, Any], ctx: str, allowed: tuple[str, ...]) -> None:
        for k in m:
            if k not in allowed:
                raise self.error(
                    f"unknown key {self._key(ctx, str(k))!r}; allowed here: {', '.join(allowed)}"
                )

    def entry(self, v: Any, ctx: str, allowed: tuple[str, ...]) -> Mapping[str, Any]:
        """``v`` (the entry ``ctx`` of a list or mapping), a mapping of ``allowed`` keys only."""
        if not isinstance(v, Mapping):
            raise self.error(f"{ctx} must be a mapping {{{', '.join(allowed)}}}, got {v!r}")
        self.known(v, ctx, allowed)
        return v

    def get(self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING) -> Any:
        if key in m:
            return m[key]
        if default is KeyReader._MISSING:
            raise self.error(f"missing key {self._key(ctx, key)!r}")
        return default

    def mapping(
        self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING
    ) -> Any:
        v = self.get(m, key, ctx, default)
        if v is None and default is None:
            return None
        if not isinstance(v, Mapping):
            raise self.error(f"{self._key(ctx, key)} must be a mapping, got {v!r}")
        return v

    def items(
        self, m: Mapping[str, Any], key: str, ctx: str, what: str, default: Any = _MISSING
    ) -> list[Any]:
        """The list at ``key`` (``what`` says what its entries are); None or a non-list is an
        error, and so is an empty list unless the default is one."""
        v = self.get(m, key, ctx, default)
        if not isinstance(v, list) or (not v and default is KeyReader._MISSING):
            raise self.error(f"{self._key(ctx, key)} must be a list of {what}, got {v!r}")
        return v

    def number(
        self,
        m: Mapping[str, Any],
        key: str,
        ctx: str = "",
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
        unit: str = "",
        default: Any = _MISSING,
    ) -> Any:
        v = self.get(m, key, ctx, default)
        if v is None and key not in m:
            return None
        name = self._key(ctx, key)
        u = f" {unit}" if unit else ""
        if not is_number(v) or not math.isfinite(float(v)):
            raise self.error(f"{name} must be a finite number{u}, got {v!r}")
        x = float(v)
        if lo is not None and (x < lo or (lo_open and x == lo)):
            raise self.error(f"{name} must be {'>' if lo_open else '>='} {lo:g}{u}, got {v!r}")
        if hi is not None and (x > hi or (hi_open and x == hi)):
            raise self.error(f"{name} must be {'<' if hi_open else '<='} {hi:g}{u}, got {v!r}")
        return x

    def positive(
        self, m: Mapping[str, Any], key: str, ctx: str, unit: str = "", default: Any = _MISSING
    ) -> Any:
        """A finite number > 0 (None when the default None is taken)."""
        return self.number(m, key, ctx, lo=0.0, lo_open=True, unit=unit, default=default)

    def integer(
        self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING
    ) -> int:
        v = self.get(m, key, ctx, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < 0:
            raise self.error(f"{self._key(ctx, key)} must be an integer >= 0, got {v!r}")
        return int(v)

    def boolean(
        self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING
    ) -> bool:
        v = self.get(m, key, ctx, default)
        if not isinstance(v, bool):
            raise self.error(f"{self._key(ctx, key)} must be true or false, got {v!r}")
        return v

    def text(self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING) -> str:
        v = self.get(m, key, ctx, default)
        if not isinstance(v, str):
            raise self.error(f"{self._key(ctx, key)} must be a string, got {v!r}")
        return v

    def choice(
        self, m: Mapping[str, Any], key: str, ctx: str, options: tuple[str, ...], default: str
    ) -> str:
        v = self.get(m, key, ctx, default)
        if v not in options:
            raise self.error(
                f"{self._key(ctx, key)} must be one of {', '.join(options)}, got {v!r}"
            )
        return str(v)
