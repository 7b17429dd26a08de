"""argparse value types for ``sitl-sim`` and its option groups: one error line each ("must be ...")."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def int_in(low: int, high: int) -> Callable[[str], int]:
    """An integer in ``low..high``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be {low}..{high}: {text!r}")
        return value

    return parse


def number(ok: Callable[[float], bool], expected: str) -> Callable[[str], float]:
    """A number for which ``ok`` holds (NaN never does); ``expected`` completes "must be ..."."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"must be {expected}: {text!r}")
        return value

    return parse


def number_in(low: float, high: float) -> Callable[[str], float]:
    """A number in the closed interval [low, high]."""
    return number(lambda v: low <= v <= high, f"in [{low:g}, {high:g}]")
