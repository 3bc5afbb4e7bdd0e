"""The integration layer: compiled solvers for any ODE, knowing nothing of pendulums.

A :class:`System` holds a numba-compiled right-hand side ``f(t, y, p, out)`` for a
state of any size, an optional Jacobian, a parameter vector and an optional slot for
inputs (generalised forces evaluated inside the kernel at every stage). Solvers are
frozen objects that check their options: :class:`RK4`, :class:`DOP853`,
:class:`ImplicitMidpoint`, :class:`Vern9`, the Gauss-Legendre methods :class:`Gauss4`,
:class:`Gauss6`, :class:`Gauss8`, and the Taylor method :class:`Taylor` (on a
system's generated coefficient function), registered by name in :data:`SOLVERS`. :func:`solve` runs
one to the end with output times and :class:`Event` objects located on the dense
output; :class:`Integrator` is the chunked interface (advance to a time, read or
replace the state between steps) under it.

Imports numpy, numba and itself only (``docs/architecture.md``: the kernel contract).
"""

from spatial_pendulum.integrate.errors import SolverError
from spatial_pendulum.integrate.events import Event, EventRecord
from spatial_pendulum.integrate.integrator import Integrator
from spatial_pendulum.integrate.signatures import (
    EVENT_SIGNATURE,
    JAC_SIGNATURE,
    MESSAGES,
    RHS_SIGNATURE,
    SCALAR_SIGNATURE,
)
from spatial_pendulum.integrate.solution import Solution
from spatial_pendulum.integrate.solve import solve
from spatial_pendulum.integrate.solvers import (
    DOP853,
    RK4,
    SOLVERS,
    Gauss4,
    Gauss6,
    Gauss8,
    GaussLegendre,
    ImplicitMidpoint,
    Solver,
    Taylor,
    Vern9,
    make_solver,
    register,
)
from spatial_pendulum.integrate.system import System

__all__ = [
    "DOP853",
    "EVENT_SIGNATURE",
    "JAC_SIGNATURE",
    "MESSAGES",
    "RHS_SIGNATURE",
    "RK4",
    "SCALAR_SIGNATURE",
    "SOLVERS",
    "Event",
    "EventRecord",
    "Gauss4",
    "Gauss6",
    "Gauss8",
    "GaussLegendre",
    "ImplicitMidpoint",
    "Integrator",
    "Solution",
    "Solver",
    "SolverError",
    "System",
    "Taylor",
    "Vern9",
    "make_solver",
    "register",
    "solve",
]
