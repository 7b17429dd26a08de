"""Typed fields of a YAML document, each failure one :class:`MapError` naming the file, key and value.

:class:`FieldParser` raises at the first bad field (the SITL's world files extend it); :class:`Problems`
collects every failure of a whole document, so that a map with five mistakes gets five lines.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

from ..errors import MapError

T = TypeVar("T")


class FieldParser:
    """Typed fields of a YAML document (maps here; the SITL's world files reuse it)."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, message: str, value: object = None, *, has_value: bool = True) -> MapError:
        return MapError(self.source, key, message, value, has_value=has_value)

    def mapping(self, key: str, value: Any, allowed: set[str], required: set[str]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key or "<top>", f"must be a mapping, not {type(value).__name__}", value)
        for k in value:
            if not isinstance(k, str):
                raise self.fail(key or "<top>", "keys must be strings", k)
            if k not in allowed:
                where = f"{key}.{k}" if key else k
                raise self.fail(where, f"unknown key; expected one of {', '.join(sorted(allowed))}",
                                has_value=False)
        for k in sorted(required):
            if k not in value:
                raise self.fail(f"{key}.{k}" if key else k, "is required", has_value=False)
        return value

    def number(self, key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"must be a number, not {type(value).__name__}", value)
        number = float(value)
        if not math.isfinite(number):
            raise self.fail(key, "must be finite", value)
        return number

    def positive(self, key: str, value: Any) -> float:
        number = self.number(key, value)
        if number <= 0.0:
            raise self.fail(key, "must be > 0", value)
        return number

    def vector(self, key: str, value: Any, n: int) -> tuple[float, ...]:
        if not isinstance(value, list | tuple) or len(value) != n:
            raise self.fail(key, f"must be a list of {n} numbers", value)
        return tuple(self.number(f"{key}[{i}]", v) for i, v in enumerate(value))

    def text(self, key: str, value: Any) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, not {type(value).__name__}", value)
        return value

    def flag(self, key: str, value: Any) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, "must be true or false", value)
        return value

    def points(self, key: str, value: Any, minimum: int) -> tuple[tuple[float, float], ...]:
        """A list of at least ``minimum`` [x, y] points."""
        if not isinstance(value, list | tuple) or len(value) < minimum:
            raise self.fail(key, f"must be a list of at least {minimum} [x, y] points", value)
        return tuple(self.vector(f"{key}[{i}]", p, 2) for i, p in enumerate(value))  # type: ignore[misc]

    def obstacle(self, key: str, raw: Any) -> Any:
        """One obstacle entry (kept for callers of the single-error API; raises at the first problem)."""
        from .obstacles import parse_obstacle

        problems = Problems(self.source)
        parsed = parse_obstacle(problems, key, raw)
        if problems.errors:
            raise problems.errors[0]
        assert parsed is not None
        return parsed.obstacle


class Problems(FieldParser):
    """A :class:`FieldParser` that also collects problems: ``attempt`` runs one field's check and records
    its :class:`MapError` instead of letting it stop the whole document."""

    def __init__(self, source: str):
        super().__init__(source)
        self.errors: list[MapError] = []

    def add(self, key: str, message: str, value: object = None, *, has_value: bool = True) -> None:
        self.errors.append(self.fail(key, message, value, has_value=has_value))

    def attempt(self, check: Callable[..., T], *args: Any) -> T | None:
        try:
            return check(*args)
        except MapError as err:
            self.errors.extend(err.problems)
            return None

    def keys(self, key: str, value: Any, allowed: set[str], required: set[str]) -> dict[str, Any] | None:
        """Like :meth:`mapping`, but every unknown and every missing key is its own problem; None only
        when ``value`` is not a mapping at all."""
        if not isinstance(value, dict):
            self.add(key or "<top>", f"must be a mapping, not {type(value).__name__}", value)
            return None
        ok = True
        for k in value:
            if not isinstance(k, str):
                self.add(key or "<top>", "keys must be strings", k)
                ok = False
            elif k not in allowed:
                where = f"{key}.{k}" if key else k
                self.add(where, f"unknown key; expected one of {', '.join(sorted(allowed))}", has_value=False)
        for k in sorted(required):
            if k not in value:
                self.add(f"{key}.{k}" if key else k, "is required", has_value=False)
                ok = False
        return value if ok else {k: v for k, v in value.items() if isinstance(k, str)}
