"""RK4 and DOP853 compiled per generated right-hand side, with it inlined.

The general kernels call a system's field through its address. For the package's
own equations (``_equations.rhs`` and the specialised ``rhs_<geometry>``) this
module compiles the kernels' ``inline="always"`` bodies
(:data:`~spatial_pendulum.integrate.rk4.rk4_chunk_inline`,
:data:`~spatial_pendulum.integrate.dop853.dop853_chunk_inline`) with the equations as
numba dispatchers, so that numba inlines them: no call through an address, and LLVM
optimises the stages and the equations together. The operations are the same, in
the same order: the bits are those of the address path (tests/test_inlined.py).

Each entry point is a ``njit(cache=True)`` function, compiled on its first call (only
the equations a run uses) and cached on disk; those of one kernel are made together
on the first use of that kernel (:class:`~spatial_pendulum.integrate.inlined.Inlined`),
which imports its module then: a run loads the cached kernels of its own solver only,
not every solver's (the start-up of a command). numba checks only the source file of
a cached function, not the modules it calls: an entry point stays cached when
``_equations.py`` is regenerated or a kernel changes. Each therefore closes over
:data:`STAMP`, the SHA-256 of those sources, which numba hashes into the key of its
cache index (the contents of a closure's cells): a change in any of them compiles
the entry points afresh, and the stale entries are never loaded. :func:`register`
hands them to ``integrate.inlined`` for the compiled ``rhs`` that ``Model.system()``
carries.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
from pathlib import Path
from typing import Any

import numba as nb

from spatial_pendulum.integrate.inlined import Inlined
from spatial_pendulum.integrate.inlined import register as _register
from spatial_pendulum.model import _equations as _eq


def _source(module: str) -> Path:
    spec = importlib.util.find_spec(f"spatial_pendulum.{module}")  # found, not imported
    assert spec is not None and spec.origin is not None
    return Path(spec.origin).resolve()


#: The sources that the entry points compile in, besides this file.
SOURCES = (Path(_eq.__file__).resolve(),
           *(_source(f"integrate.{m}") for m in ("rk4", "dop853", "verner", "_common",
                                                  "signatures")))


def _stamp() -> str:
    h = hashlib.sha256()
    for path in SOURCES:
        h.update(path.read_bytes())
    return h.hexdigest()


#: SHA-256 of :data:`SOURCES`, in the cache key of every entry point.
STAMP = _stamp()

# The equations as dispatchers to inline; error_model="numpy" is the entry points'
# (inlined code takes its caller's), as the compiled rhs of model.compiled has it.
_rhs_general = nb.njit(inline="always")(_eq.rhs)
_rhs_vertical = nb.njit(inline="always")(_eq.rhs_vertical)
_rhs_planar = nb.njit(inline="always")(_eq.rhs_planar)
_OPTIONS: dict[str, Any] = {"cache": True, "error_model": "numpy"}

# Each factory below makes the entry points of one kernel, closing over ``stamp``
# (numba's cache key; unused otherwise). Each names its rhs and its kernel's module
# as globals: a dispatcher or a module in a closure cell would put numba's
# per-process id of it into the key. The module is imported by its factory (the
# ``global`` binds it here, as an import at the top would).


def _rk4_entry_points(stamp: str) -> dict[str, Any]:
    """The rk4 entry points of each equations, closing over ``stamp``."""
    global rk4
    from spatial_pendulum.integrate import rk4

    @nb.njit(**_OPTIONS)
    def rk4_general(evfn, y, f, p, t0, h, i_start, i_stop, t_out, y_out, k, info, g_prev,
                    flags, ev_t, ev_y, ev_i, tstate, dense, dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return rk4.rk4_chunk_inline(_rhs_general, evfn, y, f, p, t0, h, i_start, i_stop,
                                    t_out, y_out, k, info, g_prev, flags, ev_t, ev_y, ev_i,
                                    tstate, dense, dstate)

    @nb.njit(**_OPTIONS)
    def rk4_vertical(evfn, y, f, p, t0, h, i_start, i_stop, t_out, y_out, k, info, g_prev,
                     flags, ev_t, ev_y, ev_i, tstate, dense, dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return rk4.rk4_chunk_inline(_rhs_vertical, evfn, y, f, p, t0, h, i_start, i_stop,
                                    t_out, y_out, k, info, g_prev, flags, ev_t, ev_y, ev_i,
                                    tstate, dense, dstate)

    @nb.njit(**_OPTIONS)
    def rk4_planar(evfn, y, f, p, t0, h, i_start, i_stop, t_out, y_out, k, info, g_prev,
                   flags, ev_t, ev_y, ev_i, tstate, dense, dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return rk4.rk4_chunk_inline(_rhs_planar, evfn, y, f, p, t0, h, i_start, i_stop,
                                    t_out, y_out, k, info, g_prev, flags, ev_t, ev_y, ev_i,
                                    tstate, dense, dstate)

    return {"general": rk4_general, "vertical": rk4_vertical, "planar": rk4_planar}


def _dop853_entry_points(stamp: str) -> dict[str, Any]:
    """The dop853 entry points of each equations, closing over ``stamp``."""
    global dop853
    from spatial_pendulum.integrate import dop853

    @nb.njit(**_OPTIONS)
    def dop853_general(evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k,
                       info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense,
                       dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return dop853.dop853_chunk_inline(_rhs_general, evfn, y, f, p, t, h, t_end, rtol,
                                          atol, max_steps, t_out, y_out, k, info, tstate,
                                          g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)

    @nb.njit(**_OPTIONS)
    def dop853_vertical(evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k,
                        info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense,
                        dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return dop853.dop853_chunk_inline(_rhs_vertical, evfn, y, f, p, t, h, t_end, rtol,
                                          atol, max_steps, t_out, y_out, k, info, tstate,
                                          g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)

    @nb.njit(**_OPTIONS)
    def dop853_planar(evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k,
                      info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense,
                      dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return dop853.dop853_chunk_inline(_rhs_planar, evfn, y, f, p, t, h, t_end, rtol,
                                          atol, max_steps, t_out, y_out, k, info, tstate,
                                          g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)

    return {"general": dop853_general, "vertical": dop853_vertical, "planar": dop853_planar}


def _vern9_entry_points(stamp: str) -> dict[str, Any]:
    """The vern9 entry points of each equations, closing over ``stamp``."""
    global verner
    from spatial_pendulum.integrate import verner

    @nb.njit(**_OPTIONS)
    def vern9_general(evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k,
                      info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense,
                      dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return verner.vern9_chunk_inline(_rhs_general, evfn, y, f, p, t, h, t_end, rtol,
                                         atol, max_steps, t_out, y_out, k, info, tstate,
                                         g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)

    @nb.njit(**_OPTIONS)
    def vern9_vertical(evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k,
                       info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense,
                       dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return verner.vern9_chunk_inline(_rhs_vertical, evfn, y, f, p, t, h, t_end, rtol,
                                         atol, max_steps, t_out, y_out, k, info, tstate,
                                         g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)

    @nb.njit(**_OPTIONS)
    def vern9_planar(evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k,
                     info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense,
                     dstate):  # pragma: no cover
        stamp  # noqa: B018 - in the cache key
        return verner.vern9_chunk_inline(_rhs_planar, evfn, y, f, p, t, h, t_end, rtol,
                                         atol, max_steps, t_out, y_out, k, info, tstate,
                                         g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)

    return {"general": vern9_general, "vertical": vern9_vertical, "planar": vern9_planar}


_energy = nb.njit(inline="always")(_eq.energy)
_p_theta = nb.njit(inline="always")(_eq.p_theta)


def _invariants_entry_point(stamp: str) -> Any:
    """The energy and p_theta of rows of states with both inlined, closing over ``stamp``.

    The error model of ``model.compiled.energy`` and ``p_theta`` (numba's default):
    the bits of ``integrate.evaluate.evaluate_pair`` on them, without its two
    function arguments to type on every call (tests/test_invariants_kernel.py).
    """

    @nb.njit(cache=True)
    def invariants(Y, p, E, P):  # pragma: no cover - compiled
        stamp  # noqa: B018 - in the cache key
        for i in range(Y.shape[0]):
            E[i] = _energy(Y[i], p)
            P[i] = _p_theta(Y[i], p)

    return invariants


_FACTORIES = {"rk4": _rk4_entry_points, "dop853": _dop853_entry_points,
              "vern9": _vern9_entry_points}


@functools.cache
def _entry_points(kind: str) -> dict[str, Any]:
    """The entry points of the kernel ``kind``, made once (immutable: a cache only)."""
    return _FACTORIES[kind](STAMP)


def _entry_point(name: str, kind: str) -> Any:
    return _entry_points(kind)[name]


#: The entry points of each equations (keys of compiled.GENERAL and SPECIALISED),
#: each kernel's made on its first use.
KERNELS = {name: Inlined(functools.partial(_entry_point, name), name)
           for name in ("general", "vertical", "planar")}


@functools.cache
def invariants_kernel() -> Any:
    """``invariants(Y, p, E, P)``: ``E[i]``, ``P[i]`` = energy, p_theta of ``Y[i]``.

    ``Y`` C-contiguous (n, 4), ``p`` the model's parameter vector; made on first use.
    """
    return _invariants_entry_point(STAMP)


def register(rhs_by_name: dict[str, Any]) -> None:
    """Register the entry points of each name for the compiled rhs of that name."""
    if set(rhs_by_name) != set(KERNELS):
        raise AssertionError(f"inlined kernels for {sorted(KERNELS)}, "
                             f"got rhs for {sorted(rhs_by_name)}")
    for name, fn in rhs_by_name.items():
        _register(fn, KERNELS[name])
