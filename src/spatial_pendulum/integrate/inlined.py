"""Kernels compiled for one right-hand side, with it inlined: a registry.

The kernels of :mod:`~spatial_pendulum.integrate.rk4` and
:mod:`~spatial_pendulum.integrate.dop853` serve every system: they call the field
through its address (``numba.types.FunctionType``), which costs a call and keeps
LLVM from optimising across it. A library that owns a right-hand side can also
compile the kernels' ``inline="always"`` bodies (``rk4_chunk_inline``,
``dop853_chunk_inline``) with that function as a numba dispatcher, in module-level
``njit(cache=True)`` entry points, and register them here for the compiled ``rhs``
that its :class:`~spatial_pendulum.integrate.System` carries. :class:`Integrator
<spatial_pendulum.integrate.Integrator>` then calls them (the same arguments less
the field, the same bits) for a system whose field is that ``rhs`` (no inputs);
every other system keeps the address path. The pendulum's equations are registered
by ``spatial_pendulum.model.kernels``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any


@dataclass(frozen=True)
class Inlined:
    """The entry points compiled for one right-hand side, each made on first use.

    ``make(kind)`` returns the entry point of ``kind`` ("rk4", "dop853" or "vern9";
    None for one it does not provide), called at most once per kind: making one
    imports the kernel it inlines, and a run needs only its own solver's. Each entry
    point takes the arguments of the general kernel without its first
    (``rhs``): ``rk4(evfn, y, f, p, t0, h, ...)`` as ``rk4_chunk(rhs, evfn, y, f, p,
    t0, h, ...)``, ``dop853`` as ``dop853_chunk``, ``vern9`` (optional) as
    ``verner.vern9_chunk``.
    """

    make: Callable[[str], Any]
    name: str = ""

    @cached_property
    def rk4(self) -> Any:
        """The RK4 entry point."""
        return self.make("rk4")

    @cached_property
    def dop853(self) -> Any:
        """The DOP853 entry point."""
        return self.make("dop853")

    @cached_property
    def vern9(self) -> Any:
        """The Vern9 entry point, or None."""
        return self.make("vern9")


_REGISTRY: dict[int, tuple[Any, Inlined]] = {}


def register(rhs: Any, kernels: Inlined) -> None:
    """Make ``kernels`` the ones that drivers use for a field that is ``rhs``."""
    if not isinstance(kernels, Inlined):
        raise TypeError(f"kernels must be an Inlined, got {type(kernels).__name__}")
    _REGISTRY[id(rhs)] = (rhs, kernels)  # holds rhs: its id stays its own


def inlined_for(field: Any) -> Inlined | None:
    """The kernels registered for the compiled function ``field``, or None."""
    entry = _REGISTRY.get(id(field))
    if entry is None or entry[0] is not field:
        return None
    return entry[1]
