"""The mass-matrix check of :class:`~spatial_pendulum.model.params.ParamsBatch`, compiled.

The loop of ``PendulumParams._check_mass_matrix`` (det M(phi) on 720 points of phi,
the generated :func:`~spatial_pendulum.model._equations.mass_matrix`) over the rows
of a parameter matrix. Imported only when a batch is built, so that importing
:mod:`spatial_pendulum.model.params` does not import numba.
"""

from __future__ import annotations

import math
import sys

import numba as nb
import numpy as np

from spatial_pendulum.model import _equations as _eq

#: Codes of :func:`check_rows`.
OK, SINGULAR, NONFINITE, UNDERFLOW = 0, 1, 2, 3
_POINTS = 720
_TINY = sys.float_info.min

_mass_matrix = nb.njit(cache=True, error_model="numpy")(_eq.mass_matrix)


_BLOCK = 64


@nb.njit(cache=True, error_model="numpy", parallel=True)
def check_rows(P, rows, rtol, code, det_out, phi_out):
    """For every row i of ``rows``: ``code[i]`` and the det M and phi that it names.

    OK (0), SINGULAR (1: the smallest relative determinant 1 - (b/a)(b/c) is not
    above ``rtol``; ``det_out`` the determinant there), NONFINITE (2: an entry or
    det M is not finite at ``phi_out``, the first such point) or UNDERFLOW (3: the
    smallest det M, at ``phi_out``, is below the smallest normal float). The order of
    the tests is that of ``PendulumParams._check_mass_matrix``. Rows in blocks, the
    points of phi outermost in a block (cos(phi) computed once per block and point).
    """
    n_blocks = (rows.size + _BLOCK - 1) // _BLOCK
    for blk in nb.prange(n_blocks):
        r0 = blk * _BLOCK
        m = min(_BLOCK, rows.size - r0)
        worst_rel = np.full(m, math.inf)
        worst_phi = np.zeros(m)
        worst_det = np.zeros(m)
        small_det = np.full(m, math.inf)
        small_phi = np.zeros(m)
        c_b = np.zeros(m, dtype=np.int64)
        for k in range(_POINTS):
            phi = 2 * math.pi * k / _POINTS
            for b in range(m):
                if c_b[b] != OK:
                    continue
                a, bb, c = _mass_matrix(phi, P[rows[r0 + b]])
                det = a * c - bb * bb
                if not (math.isfinite(a) and math.isfinite(c) and math.isfinite(det)):
                    c_b[b] = NONFINITE
                    worst_det[b] = math.inf
                    worst_phi[b] = phi
                    continue
                rel = 1.0 - (bb / a) * (bb / c) if a > 0 and c > 0 else -math.inf
                if rel < worst_rel[b]:
                    worst_rel[b] = rel
                    worst_phi[b] = phi
                    worst_det[b] = det
                if det < small_det[b]:
                    small_det[b] = det
                    small_phi[b] = phi
        for b in range(m):
            i = rows[r0 + b]
            c_i = c_b[b]
            det_out[i] = worst_det[b]
            phi_out[i] = worst_phi[b]
            if c_i == OK:
                if not worst_rel[b] > rtol:
                    c_i = SINGULAR
                elif small_det[b] < _TINY:
                    c_i = UNDERFLOW
                    det_out[i] = small_det[b]
                    phi_out[i] = small_phi[b]
            code[i] = c_i


def first_bad(P: np.ndarray, rows: np.ndarray,
              singular_rtol: float) -> tuple[int, int, float, float]:
    """Return (index, code, det, phi) of the first refused row of ``rows``, or (-1, 0, ...);
    ``singular_rtol`` is the caller's bound on det M relative to its diagonal."""
    n = P.shape[0]
    code = np.zeros(n, dtype=np.int64)
    det = np.zeros(n)
    phi = np.zeros(n)
    check_rows(np.ascontiguousarray(P), np.ascontiguousarray(rows, dtype=np.int64),
               singular_rtol, code, det, phi)
    bad = np.flatnonzero(code[rows] != OK)
    if not bad.size:
        return -1, OK, 0.0, 0.0
    i = int(rows[bad[0]])
    return i, int(code[i]), float(det[i]), float(phi[i])
