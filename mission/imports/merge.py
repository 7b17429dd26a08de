"""Occupancy bitmaps -> few axis-aligned rectangles that cover exactly the occupied cells (pure).

The merge is greedy: the first remaining cell in row-major order starts a rectangle, grown row-first
(along the row as far as it is occupied, then down while the whole span is) and column-first (the other
way round); the larger of the two is taken and its cells removed. Every occupied cell is covered once,
no free cell is covered, so a wall one cell thick stays one cell thick. Each growth step is a numpy
reduction over a slice, so the cost is about (rectangles x their extent), not (cells x rectangles).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class CellRect:
    """Cells ``[row, row + rows) x [col, col + cols)`` of a bitmap (row 0 is the grid's lowest row, y = 0)."""

    row: int
    col: int
    rows: int
    cols: int

    @property
    def cells(self) -> int:
        return self.rows * self.cols


def _run(line: Any) -> int:
    """Length of the leading run of True in ``line``."""
    if line.all():
        return int(line.size)
    return int(np.argmin(line))


def merge_cells(mask: BoolArray) -> list[CellRect]:
    """Rectangles covering exactly the True cells of a 2-D ``mask`` (disjoint, in row-major start order)."""
    remaining = np.array(mask, dtype=bool, copy=True)
    if remaining.ndim != 2:
        raise ValueError(f"merge_cells needs a 2-D bitmap, not shape {remaining.shape}")
    n_rows, n_cols = remaining.shape
    flat = remaining.reshape(-1)
    rects: list[CellRect] = []
    pointer = 0
    while True:
        offset = int(np.argmax(flat[pointer:])) if pointer < flat.size else 0
        start = pointer + offset
        if pointer >= flat.size or not flat[start]:
            return rects
        r, c = divmod(start, n_cols)
        # row-first: the run along row r, then every following row whose span is fully occupied
        w = _run(remaining[r, c:])
        h_row = _run(remaining[r:, c:c + w].all(axis=1))
        # column-first: the run down column c, then every following column fully occupied over it
        h = _run(remaining[r:, c])
        w_col = _run(remaining[r:r + h, c:].all(axis=0))
        rect = CellRect(r, c, h_row, w) if w * h_row >= h * w_col else CellRect(r, c, h, w_col)
        remaining[rect.row:rect.row + rect.rows, rect.col:rect.col + rect.cols] = False
        rects.append(rect)
        pointer = start + 1


def cover_mask(shape: tuple[int, int], rects: list[CellRect]) -> BoolArray:
    """The bitmap a list of rectangles covers (for checks and tests)."""
    out = np.zeros(shape, dtype=bool)
    for rect in rects:
        out[rect.row:rect.row + rect.rows, rect.col:rect.col + rect.cols] = True
    return out
