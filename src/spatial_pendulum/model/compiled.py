"""The pendulum as a compiled dynamical system: parameters plus compiled functions.

:class:`Model` holds no state of a run; integrators receive its ``rhs`` (and ``jac``)
as first-class compiled functions and its parameter vector. The functions are the
generated :mod:`spatial_pendulum.model._equations`, compiled by numba once and cached on
disk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.integrate import System
from spatial_pendulum.integrate.signatures import (
    JAC_SIGNATURE,
    RHS_SIGNATURE,
    SCALAR_SIGNATURE,
)
from spatial_pendulum.integrate.taylor import FASTMATH, TaylorCoefficients
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model import kernels as _kernels
from spatial_pendulum.model.forces import Forces
from spatial_pendulum.model.params import PendulumParams

# error_model="numpy": a division by zero gives inf/nan (caught by the kernels'
# finite checks) instead of a Python exception, which spares a branch per division
# (det M > 0 is guaranteed by the parameter validation).
rhs = nb.njit(RHS_SIGNATURE, cache=True, error_model="numpy")(_eq.rhs)
jac = nb.njit(JAC_SIGNATURE, cache=True, error_model="numpy")(_eq.jac)
mass_matrix = nb.njit(cache=True, error_model="numpy")(_eq.mass_matrix)
energy = nb.njit(SCALAR_SIGNATURE, cache=True)(_eq.energy)
potential = nb.njit(SCALAR_SIGNATURE, cache=True)(_eq.potential)
p_theta = nb.njit(SCALAR_SIGNATURE, cache=True)(_eq.p_theta)

#: The specialised equations of ``_equations.SPECIALISED`` (the geometry substituted
#: exactly: straight-line code with fewer operations), compiled like ``rhs`` and
#: ``jac``. numba compiles a function on its first call only (explicit
#: signatures compile on import: these stay lazy), so a run loads only its own.
SPECIALISED: dict[str, tuple[Any, Any]] = {
    name: (nb.njit(RHS_SIGNATURE, cache=True, error_model="numpy")(getattr(_eq, f"rhs_{name}")),
           nb.njit(JAC_SIGNATURE, cache=True, error_model="numpy")(getattr(_eq, f"jac_{name}")))
    for name in _eq.SPECIALISED
}
#: The name of the general equations (every geometry) in :func:`equations_for`.
GENERAL = "general"


# The RK4 and DOP853 kernels with each of these rhs inlined (the drivers use them for
# a system whose field is one of them); the address path serves every other system.
_kernels.register({GENERAL: rhs, **{name: f for name, (f, _) in SPECIALISED.items()}})


def equations_for(p: Any) -> str:
    """Name the equations that serve the parameter vector ``p``.

    A key of ``_equations.SPECIALISED`` when every entry it names holds one of its
    accepted values exactly (the cosines and sines of the geometry: an angle one ulp
    away is another geometry), else :data:`GENERAL`.
    """
    for name, entries in _eq.SPECIALISED.items():
        if all(float(p[i]) in values for i, values in entries):
            return name
    return GENERAL


def _taylor_loader(name: str) -> Any:
    def load() -> tuple[Any, int]:
        from spatial_pendulum.model import _taylor as _tay

        fn = nb.njit(cache=True, error_model="numpy", fastmath=set(FASTMATH))(
            getattr(_tay, f"taylor_{name}"))
        return fn, _tay.ROWS[name]
    return load


#: The Taylor coefficient functions of the generated ``model/_taylor.py`` (method
#: ``taylor``), one per name of :func:`equations_for`. Imported and compiled on first
#: use (a run of method taylor), cached on disk like the right-hand sides.
TAYLOR: dict[str, TaylorCoefficients] = {
    name: TaylorCoefficients.lazy(_taylor_loader(name)) for name in (GENERAL, *_eq.SPECIALISED)
}


def taylor_for(p: Any) -> TaylorCoefficients:
    """Return the Taylor coefficient function of :func:`equations_for` ``(p)``."""
    return TAYLOR[equations_for(p)]


def _taylor_jac_loader(name: str) -> Any:
    def load() -> tuple[Any, int]:
        from spatial_pendulum.model import _taylor as _tay

        fn = nb.njit(cache=True, error_model="numpy", fastmath=set(FASTMATH))(
            getattr(_tay, f"taylor_jac_{name}"))
        return fn, _tay.JAC_ROWS[name]
    return load


#: The generated ``taylor_jac_*`` of ``model/_taylor.py``: the Taylor coefficients and
#: the series of the Jacobian along the solution (``System.taylor_jac``: the tangent
#: dynamics' Taylor method), one per name of :func:`equations_for`; loaded on first use.
TAYLOR_JAC: dict[str, TaylorCoefficients] = {
    name: TaylorCoefficients.lazy(_taylor_jac_loader(name))
    for name in (GENERAL, *_eq.SPECIALISED)
}


def taylor_jac_for(p: Any) -> TaylorCoefficients:
    """Return the ``taylor_jac`` function of :func:`equations_for` ``(p)``."""
    return TAYLOR_JAC[equations_for(p)]


def functions_for(p: Any) -> tuple[Any, Any]:
    """Return the compiled (rhs, jac) of :func:`equations_for` ``(p)``."""
    name = equations_for(p)
    return (rhs, jac) if name == GENERAL else SPECIALISED[name]



def evaluate_invariants(Y: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the energy and p_theta of every row of the C-contiguous states ``Y``.

    ``Y`` has shape (n, 4); one kernel call, both functions inlined in it
    (``kernels.invariants_kernel``: the bits of ``integrate.evaluate.evaluate_pair`` on
    them, without two function arguments to type on every call).
    """
    if not (isinstance(Y, np.ndarray) and Y.dtype == np.float64 and Y.ndim == 2
            and Y.shape[1] == len(STATE_NAMES) and Y.flags.c_contiguous):
        raise TypeError("Y must be a C-contiguous float64 array of shape (n, 4), got "
                        + (f"shape {Y.shape}, dtype {Y.dtype}" if isinstance(Y, np.ndarray)
                           else type(Y).__name__))
    if np.shape(p) != (len(_eq.PARAMETERS),):
        raise TypeError(f"p must be the model's parameter vector ({len(_eq.PARAMETERS)} "
                        f"numbers), got shape {np.shape(p)}")
    E = np.empty(Y.shape[0])
    P = np.empty(Y.shape[0])
    _kernels.invariants_kernel()(Y, p, E, P)
    return E, P


STATE_NAMES = _eq.STATE


@dataclass(frozen=True)
class Model:
    """A compiled two-joint pendulum.

    Parameters
    ----------
    params : PendulumParams
    forces : Forces, optional
        Friction and applied torques on the joints
        (:class:`~spatial_pendulum.model.forces.Forces`). Where none acts (None, or
        every force zero) the model is the free pendulum, bit for bit: its
        :meth:`system` has no inputs function.

    Attributes
    ----------
    p : ndarray, shape (14,)
        Parameter vector in the order of ``_equations.PARAMETERS`` (a fresh copy on
        every access: the model cannot be changed through it); the forced system's
        vector extends it (:meth:`forced_system`).
    rhs, jac : compiled functions
        ``rhs(t, y, p, out)``: dy/dt of y = (theta, phi, theta_dot, phi_dot);
        ``jac(t, y, p, out)``: its 4x4 Jacobian. The general family; :meth:`system`
        takes the specialised form of the geometry where there is one
        (:attr:`equations`, :attr:`functions`).

    The invariants, energy (always conserved) and p_theta (conserved when the
    fixed axis is vertical), are :func:`evaluate_invariants` of a state array.
    """

    params: PendulumParams
    forces: Forces | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.params, PendulumParams):
            raise TypeError(f"params must be a PendulumParams, got {type(self.params).__name__}")
        if self.forces is not None and not isinstance(self.forces, Forces):
            raise TypeError(f"forces must be a Forces, got {type(self.forces).__name__}")

    @property
    def forced(self) -> bool:
        """Whether a force acts on a joint (then :meth:`system` has inputs)."""
        return self.forces is not None and self.forces.acts

    @property
    def p(self) -> np.ndarray:
        """The parameter vector of the compiled functions (a fresh float64 array)."""
        return np.array(self.params.vector, dtype=np.float64)

    rhs = staticmethod(rhs)
    jac = staticmethod(jac)

    @property
    def equations(self) -> str:
        """The equations that :meth:`system` integrates.

        ``"general"`` (the two-axis family), or the specialised form of its geometry
        (``"vertical"``: the paper's pendulum; ``"planar"``: the plane double
        pendulum), equal to the general one to rounding (:func:`equations_for`).
        """
        return equations_for(self.params.vector)

    @property
    def functions(self) -> tuple[Any, Any]:
        """The compiled (rhs, jac) of :attr:`equations`."""
        return functions_for(self.params.vector)

    def system(self) -> System:
        """Return the pendulum as an :class:`~spatial_pendulum.integrate.System`.

        In the Lagrangian state (theta, phi, theta_dot, phi_dot), with its Jacobian
        (built once per model: both are immutable). Where forces act, the forced
        system of :meth:`forced_system` (state extended by the work and the
        dissipation).
        """
        if self.forced:
            return self.forced_system()
        cached = self.__dict__.get("_system")
        if cached is None:
            f, J = self.functions
            cached = System(f, len(STATE_NAMES), self.p, jac=J, name="pendulum",
                            taylor=taylor_for(self.params.vector),
                            taylor_jac=taylor_jac_for(self.params.vector))
            self.__dict__["_system"] = cached  # frozen: no __setattr__, a cache only
        return cached

    def forced_system(self, *, balance: bool = True) -> System:
        """Return the pendulum with its forces as inputs, even where they are all zero.

        The free ``rhs`` followed by :func:`~spatial_pendulum.model.forces.inputs`,
        parameter vector ``p`` then the forces block. With ``balance`` the state has
        two more components, the work of the torques and the energy dissipated
        (:data:`~spatial_pendulum.model.forces.BALANCE`, 0 at the start); without,
        it is the 4-component state and ``jac`` the free Jacobian.
        """
        key = f"_forced_{balance}"
        cached = self.__dict__.get(key)
        if cached is None:
            from spatial_pendulum.model import forces as _forces

            forces = self.forces if self.forces is not None else Forces()
            inputs, _ = _forces.compiled_inputs(forces)
            n = len(STATE_NAMES) + (len(_forces.BALANCE) if balance else 0)
            f, J = self.functions
            cached = System(f, n, forces.vector(self.params), jac=None if balance else J,
                            inputs=inputs, name="pendulum with forces on its joints")
            self.__dict__[key] = cached
        return cached

    @property
    def p_theta_conserved(self) -> bool:
        """Whether theta is cyclic (p_theta conserved).

        It is when the fixed axis is vertical (tilt 0 or 180 degrees: sin(tilt) is
        then 0, or one rounding error, 1.2e-16, that no run can tell from 0) or g = 0,
        and no force acts on joint 1 (a torque or friction there changes p_theta; on
        joint 2 they are internal).
        """
        free = self.params.tilt in (0.0, math.pi) or self.params.g == 0.0
        return free and not (self.forced and self.forces is not None
                             and self.forces.acts_on(0))

    def acceleration(self, y: np.ndarray, t: float = 0.0) -> np.ndarray:
        """dy/dt at one state (convenience; the integrators call ``rhs`` directly)."""
        y = np.array(y, dtype=np.float64)  # a writable copy: numba refuses read-only arrays
        out = np.empty(4)
        rhs(float(t), y, self.p, out)
        return out

    def jacobian(self, y: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Return the (4, 4) Jacobian of the right-hand side at the state ``y``."""
        y = np.array(y, dtype=np.float64)  # a writable copy: numba refuses read-only arrays
        out = np.empty((4, 4))
        jac(float(t), y, self.p, out)
        return out

    def energy(self, y: np.ndarray) -> float:
        """Return the total energy [J] of the state ``y``."""
        return float(energy(np.array(y, dtype=np.float64), self.p))  # a writable copy

    def p_theta(self, y: np.ndarray) -> float:
        """Return p_theta = dT/d(theta_dot) [kg m^2/s] of the state ``y``."""
        return float(p_theta(np.array(y, dtype=np.float64), self.p))  # a writable copy

    def mass_matrix(self, phi: float) -> np.ndarray:
        """Return the (2, 2) mass matrix M(phi) [kg m^2]."""
        a, b, c = _eq.mass_matrix(float(phi), self.params.vector)
        return np.array([[a, b], [b, c]])

    def kinematics(self, y: np.ndarray) -> np.ndarray:
        """Rows O2, G1, G2 and the unit vector along rod 2 in the fixed frame [m]."""
        out = np.empty((4, 3))
        _eq.kinematics(np.asarray(y, dtype=float), self.params.vector, out)
        return out
