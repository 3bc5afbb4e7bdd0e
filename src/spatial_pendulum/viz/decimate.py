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


def envelope(x: np.ndarray, y: np.ndarray, columns: int = COLUMNS
             ) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` cut to the first, least, greatest and last point of every one of
    ``columns`` equal columns of x, in the order of x; ``x`` must increase.

    Lines of at most ``4 * columns`` points are returned as they are (the same
    arrays), and so are lines with a value that is not finite. Every point kept is a
    point of the line."""
    n = x.size
    if n <= 4 * columns or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return x, y  # short, or not a run's numbers (a failed run's NaN): as it is
    span = float(x[-1] - x[0])
    col = np.minimum(((x - x[0]) * (columns / span)).astype(np.intp), columns - 1)
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    ends = np.r_[starts[1:], n] - 1
    lows = _arg_reduce(y, starts, np.minimum)
    highs = _arg_reduce(y, starts, np.maximum)
    keep = np.unique(np.concatenate((starts, lows, highs, ends)))
    return x[keep], y[keep]


def _arg_reduce(y: np.ndarray, starts: np.ndarray, ufunc: np.ufunc) -> np.ndarray:
    """The index of the first value of each segment ``y[starts[i]:starts[i + 1]]``
    that equals the segment's ``ufunc.reduce`` (its least or greatest)."""
    best = np.repeat(ufunc.reduceat(y, starts), np.diff(np.r_[starts, y.size]))
    at = np.where(y == best, np.arange(y.size), y.size)
    return np.asarray(np.minimum.reduceat(at, starts))


def cell_segments(x: np.ndarray, y: np.ndarray, cells: int = CELLS,
                  limit: int = 4 * COLUMNS) -> tuple[np.ndarray, np.ndarray]:
    """The segments of the curve ``(x, y)`` that join two cells of its box (cut
    into ``cells x cells``) no earlier segment joined, as one line broken by NaN
    (``x0, x1, nan, ...``), in the curve's order.

    Curves of at most ``limit`` points are returned as they are (the same arrays),
    and so are curves with a value that is not finite."""
    n = x.size
    if n <= limit or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return x, y
    cell = _cells(x, cells) * cells + _cells(y, cells)
    pair = cell[:-1] * (cells * cells) + cell[1:]
    moved = np.flatnonzero(cell[:-1] != cell[1:])
    first = moved[np.sort(np.unique(pair[moved], return_index=True)[1])]
    if first.size == 0:  # the whole curve in one cell: its two ends
        first = np.array([0])
        ends = np.array([0, n - 1])
    else:
        ends = np.stack((first, first + 1), axis=1).ravel()
    xs = np.full((ends.size // 2, 3), np.nan)
    ys = np.full((ends.size // 2, 3), np.nan)
    xs[:, :2] = x[ends].reshape(-1, 2)
    ys[:, :2] = y[ends].reshape(-1, 2)
    return xs.ravel(), ys.ravel()


def _cells(v: np.ndarray, cells: int) -> np.ndarray:
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        return np.zeros(v.size, dtype=np.intp)
    return np.minimum(((v - lo) * (cells / (hi - lo))).astype(np.intp), cells - 1)
