"""Lines of more points than a figure can show, cut to what it can.

:func:`envelope` is the min/max-per-pixel-column decimation of a line y(x) whose x
increases (a column of a run against t): the x range is cut into ``columns``
equal columns and each column keeps, in the order of x, its first point, the
points of its least and greatest y, and its last point. What a column of pixels
shows of a line is the segment from its least to its greatest y, joined to the
neighbouring columns at its first and last point; those are kept, so the line
drawn is the full line's at that resolution, from at most ``4 * columns`` points.

:func:`cell_segments` is the same idea for a curve (x(s), y(s)) whose x does
not increase (a phase portrait, which may pass the same places again and again):
its box is cut into ``cells x cells`` cells, and of the segments between
consecutive points that join two different cells, the first that joins each pair
of cells is drawn. Every segment left out lies within one cell, or joins the same
two cells as one drawn, so the picture is the full curve's to within a cell; the
points drawn are the curve's own, and their number follows the cells the curve
passes through, not its length.

Lines of ``4 * COLUMNS`` points or fewer are returned as they are (the same
arrays), so a figure of a short run is what it was, bit for bit.
"""

from __future__ import annotations

import numpy as np

#: Pixel columns a line is decimated to: more than any axes of the package's
#: figures has (the widest, 12.5 in at 120 dpi, is 1500 pixels in all), twice
#: over, so a figure shown or saved at twice its dpi is still exact.
COLUMNS = 4096
#: Cells a side of a phase portrait's box: two a pixel of its axes (under 500 pixels
#: a side in the figure of a run at 120 dpi).
CELLS = 1024
#: Points of a phase portrait gone through at a time.
BLOCK = 1 << 20


def envelope(x: np.ndarray, y: np.ndarray, columns: int = COLUMNS
             ) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` cut to the first, least, greatest and last point of every one of
    ``columns`` equal columns of x, in the order of x; ``x`` must increase.

    Lines of at most ``4 * columns`` points are returned as they are (the same
    arrays), and so are lines with a value that is not finite. Every point kept is a
    point of the line. Nothing of the line's length is allocated but the result."""
    n = x.size
    if n <= 4 * columns or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return x, y  # short, or not a run's numbers (a failed run's NaN): as it is
    edges = x[0] + (x[-1] - x[0]) * np.arange(1, columns) / columns
    bounds = np.unique(np.r_[0, np.searchsorted(x, edges), n])  # x[a:b]: one column
    keep: list[int] = []
    for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist(), strict=True):
        column = y[a:b]
        keep += [a, a + int(column.argmin()), a + int(column.argmax()), b - 1]
    at = np.unique(keep)
    return x[at], y[at]


def cell_segments(x: np.ndarray, y: np.ndarray, cells: int = CELLS,
                  limit: int = 4 * COLUMNS) -> tuple[np.ndarray, np.ndarray]:
    """The segments of the curve ``(x, y)`` that join two cells of its box (cut
    into ``cells x cells``) no earlier segment joined, as one line broken by NaN
    (``x0, x1, nan, ...``), in the curve's order.

    Curves of at most ``limit`` points are returned as they are (the same arrays),
    and so are curves with a value that is not finite. The curve is gone through a
    block of :data:`BLOCK` points at a time: memory follows the block and the
    segments kept."""
    n = x.size
    if n <= limit or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return x, y
    box = (float(x.min()), float(x.max()), float(y.min()), float(y.max()))
    seen = np.empty(0, dtype=np.int64)  # the pairs of cells joined so far, sorted
    first: list[np.ndarray] = []
    for a in range(0, n - 1, BLOCK):
        b = min(a + BLOCK + 1, n)  # one point more: the segment to the next block
        cell = _cells(x[a:b], box[0], box[1], cells) * cells + _cells(y[a:b], box[2],
                                                                      box[3], cells)
        moved = np.flatnonzero(cell[:-1] != cell[1:])
        pair = cell[moved] * (cells * cells) + cell[moved + 1]
        pair, at = np.unique(pair, return_index=True)
        new = ~np.isin(pair, seen, assume_unique=True)
        first.append(a + moved[at[new]])
        seen = np.union1d(seen, pair[new])
    starts = np.sort(np.concatenate(first))
    if starts.size == 0:  # the whole curve in one cell: its two ends
        return np.array([x[0], x[-1], np.nan]), np.array([y[0], y[-1], np.nan])
    xs = np.full((starts.size, 3), np.nan)
    ys = np.full((starts.size, 3), np.nan)
    xs[:, 0], xs[:, 1] = x[starts], x[starts + 1]
    ys[:, 0], ys[:, 1] = y[starts], y[starts + 1]
    return xs.ravel(), ys.ravel()


def _cells(v: np.ndarray, lo: float, hi: float, cells: int) -> np.ndarray:
    """The cell (0 to ``cells - 1``) of each value of ``v`` in ``[lo, hi]``."""
    if hi <= lo:
        return np.zeros(v.size, dtype=np.int64)
    return np.minimum(((v - lo) * (cells / (hi - lo))).astype(np.int64), cells - 1)
