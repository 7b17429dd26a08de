"""argparse value types shared by the ``mission`` commands (one wording for every bad number)."""

from __future__ import annotations

import argparse
import math


def number_type(kind: type, minimum: float, strict: bool):  # type: ignore[no-untyped-def]
    """An argparse type: a finite ``kind`` number above ``minimum`` (strictly, or at least)."""
    word = "an integer" if kind is int else "a number"

    def parse(text: str):  # type: ignore[no-untyped-def]
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {word}: {text!r}") from None
        if not math.isfinite(value) or value < minimum or (strict and value == minimum):
            raise argparse.ArgumentTypeError(f"must be {'>' if strict else '>='} {minimum:g}: {text!r}")
        return value

    return parse
