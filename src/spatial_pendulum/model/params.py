"""Physical parameters of the two-joint pendulum: immutable and validated.

Conventions (see ``docs/theory.md``):

* Body 1 (the arm) turns about the fixed axis ``z1`` through ``O1``; its centre of
  mass ``G1`` lies on ``x1`` at distance ``com`` (xi1) from ``O1``; ``inertia_z`` is
  its central moment about the axis through ``G1`` parallel to ``z1`` (J_G1).
* Body 2 (the pendulum) turns about ``z2`` through ``O2``, at distance ``length`` (L1)
  from ``O1`` along ``x1``. ``G2`` lies on ``x2`` at distance ``com`` (xi2) from ``O2``;
  ``inertia = (J_x2, J_y2, J_z2)`` are its principal central moments, ``x2`` along the
  rod and ``z2`` parallel to the joint axis.
* ``tilt`` is the angle of the fixed axis from the vertical (radians), ``axis_angle``
  the angle between the second and the first joint axes (radians, pi/2 for the
  paper's pendulum, 0 for parallel axes).
* ``inertia_model="paper"`` uses eq. 7 of the paper (J_x2 = J_y2 = 0, J_z2 kept),
  ``"full"`` the moments as given, which must be those of a rigid body.
"""

from __future__ import annotations

import math
import numbers
import reprlib
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any, Literal, NoReturn

import numpy as np

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.model._equations import PARAMETERS, mass_matrix

InertiaModel = Literal["full", "paper"]
INERTIA_MODELS = ("full", "paper")

#: Relative tolerance for the triangle inequality of principal moments:
#: J_x + J_y >= J_z (1 - TRIANGLE_RTOL). A thin uniform rod has J_x = 0 and
#: J_y = J_z exactly, so its rounding must pass.
TRIANGLE_RTOL = 1e-9
#: Smallest admissible det M(phi) relative to the product of its diagonal.
SINGULAR_RTOL = 1e-9


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlong = 40


def show(value: object) -> str:
    """``repr(value)`` cut to about 60 characters, for one-line error messages.

    Never raises: integers beyond Python's 4300-digit ``str`` limit and objects
    whose ``repr`` fails are described instead of shown.
    """
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            text = repr(value)
        except ValueError:  # more digits than sys.get_int_max_str_digits()
            return f"an integer of about {int(value.bit_length() * 0.30103)} digits"
        return text if len(text) <= 40 else f"{text[:18]}...{text[-18:]} ({len(text)} digits)"
    try:
        return _REPR.repr(value)
    except Exception:  # a foreign object with a broken __repr__
        return f"<{type(value).__name__} object>"


def _check_real(errors: list[str], name: str, value: object) -> float | None:
    # numbers.Real: Python and NumPy ints and floats; bool is refused (True is no mass)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        errors.append(f"{name} must be a real number, got {show(value)} ({type(value).__name__})")
        return None
    try:
        v = float(value)
    except (OverflowError, ValueError, TypeError):  # e.g. an int beyond 1.8e308
        errors.append(f"{name} must be finite, got {show(value)}")
        return None
    if not math.isfinite(v):
        errors.append(f"{name} must be finite, got {v!r}")
        return None
    return v


def _rod_errors(prefix: str, mass: object, length: object, com: object) -> list[str]:
    """Problems of a body's mass, length and centre-of-mass distance."""
    errors: list[str] = []
    m = _check_real(errors, f"{prefix}.mass", mass)
    L = _check_real(errors, f"{prefix}.length", length)
    c = _check_real(errors, f"{prefix}.com", com)
    if m is not None and m <= 0:
        errors.append(f"{prefix}.mass must be > 0 kg, got {m!r}")
    if L is not None and L <= 0:
        errors.append(f"{prefix}.length must be > 0 m, got {L!r}")
    if c is not None and L is not None and L > 0 and not 0 <= c <= L:
        errors.append(f"{prefix}.com must lie in [0, length] = [0, {L!r}] m, got {c!r}")
    return errors


@dataclass(frozen=True, slots=True)
class Body1:
    """The arm turning about the fixed axis.

    Parameters
    ----------
    mass : float
        M1 > 0 [kg].
    length : float
        L1 > 0 [m], distance from O1 to the second joint O2.
    com : float
        xi1 in [0, L1] [m], distance from O1 to the centre of mass G1.
    inertia_z : float
        J_G1 >= 0 [kg m^2], central moment about the axis through G1 parallel to z1.
    """

    mass: float
    length: float
    com: float
    inertia_z: float

    def _errors(self, prefix: str = "body1") -> list[str]:
        errors = _rod_errors(prefix, self.mass, self.length, self.com)
        j = _check_real(errors, f"{prefix}.inertia_z", self.inertia_z)
        if j is not None and j < 0:
            errors.append(f"{prefix}.inertia_z must be >= 0 kg m^2, got {j!r}")
        return errors


@dataclass(frozen=True, slots=True)
class Body2:
    """The pendulum hanging on the second joint.

    Parameters
    ----------
    mass : float
        M2 > 0 [kg].
    length : float
        L2 > 0 [m] (enters only drawings and the multibody model).
    com : float
        xi2 in [0, L2] [m], distance from O2 to the centre of mass G2 along x2.
    inertia : tuple of 3 floats
        (J_x2, J_y2, J_z2) >= 0 [kg m^2], principal central moments; x2 along the
        rod, z2 parallel to the joint axis.
    """

    mass: float
    length: float
    com: float
    inertia: tuple[float, float, float]

    def __post_init__(self) -> None:
        # a list or an iterator becomes a tuple: read once, hashable, immutable
        inertia = self.inertia
        if not isinstance(inertia, tuple | str | bytes) and isinstance(inertia, Iterable):
            object.__setattr__(self, "inertia", tuple(inertia))

    def _errors(self, prefix: str = "body2", *, rigid: bool = True) -> list[str]:
        errors = _rod_errors(prefix, self.mass, self.length, self.com)
        raw: object = self.inertia
        if isinstance(raw, str | bytes) or not isinstance(raw, Iterable):
            errors.append(
                f"{prefix}.inertia must be a list of 3 numbers [Jx, Jy, Jz], got {show(raw)}"
            )
            return errors
        inertia = tuple(raw)
        if len(inertia) != 3:
            errors.append(
                f"{prefix}.inertia must have 3 entries [Jx, Jy, Jz], got {len(inertia)}: "
                f"{show(list(inertia))}"
            )
            return errors
        vals = [_check_real(errors, f"{prefix}.inertia[{i}]", v) for i, v in enumerate(inertia)]
        if any(v is None for v in vals):
            return errors
        jx, jy, jz = (float(v) for v in vals)  # type: ignore[arg-type]
        for i, v in enumerate((jx, jy, jz)):
            if v < 0:
                errors.append(f"{prefix}.inertia[{i}] must be >= 0 kg m^2, got {v!r}")
        if rigid and min(jx, jy, jz) >= 0:
            for a, b, cc, names in (
                (jx, jy, jz, "Jx + Jy >= Jz"),
                (jy, jz, jx, "Jy + Jz >= Jx"),
                (jz, jx, jy, "Jz + Jx >= Jy"),
            ):
                if a + b < cc * (1 - TRIANGLE_RTOL):
                    errors.append(
                        f"{prefix}.inertia = [{jx!r}, {jy!r}, {jz!r}] breaks the triangle "
                        f"inequality {names} that every rigid body satisfies; use the "
                        'inertia model "paper" ([model] inertia = "paper") for the paper\'s '
                        "eq. 7 moments"
                    )
        return errors


@dataclass(frozen=True, slots=True)
class PendulumParams:
    """All parameters of a two-joint pendulum.

    Parameters
    ----------
    body1, body2 : Body1, Body2
    g : float
        Gravitational acceleration >= 0 [m/s^2] along -z0.
    tilt : float
        Angle of the fixed axis from the vertical [rad], in [0, pi]. The axis is
        turned about y0, so that at tilt = pi/2 the arm at theta = 0 hangs down.
    axis_angle : float
        Angle between the second and the first joint axes [rad], in [0, pi],
        turning within the plane of z1 and rod 1. pi/2: the paper's pendulum.
    inertia_model : {"full", "paper"}
        ``"paper"``: J_x2 = J_y2 = 0 as in eq. 7 of the paper; ``"full"``: the given
        principal moments, which must satisfy the triangle inequality.

    Examples
    --------
    >>> p = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)
    >>> p.body2.inertia
    (0.0, 0.08333333333333333, 0.08333333333333333)
    """

    body1: Body1
    body2: Body2
    g: float = 9.81
    tilt: float = 0.0
    axis_angle: float = math.pi / 2
    inertia_model: InertiaModel = "full"
    _vector: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        errors: list[str] = []
        if not isinstance(self.body1, Body1):
            errors.append(f"body1 must be a Body1, got {type(self.body1).__name__}")
        if not isinstance(self.body2, Body2):
            errors.append(f"body2 must be a Body2, got {type(self.body2).__name__}")
        if self.inertia_model not in INERTIA_MODELS:
            errors.append(
                f'model.inertia must be "full" or "paper", got {self.inertia_model!r}'
            )
        if errors:
            raise ParameterError(errors)
        errors = _value_errors(self.body1, self.body2, self.g, self.tilt, self.axis_angle,
                               self.inertia_model)
        if errors:
            raise ParameterError(errors)
        # normalise numbers to float (ints are accepted on input)
        b1 = Body1(*(float(getattr(self.body1, f.name)) for f in fields(Body1)))
        jx2, jy2, jz2 = (float(v) for v in self.body2.inertia)
        b2 = Body2(float(self.body2.mass), float(self.body2.length), float(self.body2.com),
                   (jx2, jy2, jz2))
        object.__setattr__(self, "body1", b1)
        object.__setattr__(self, "body2", b2)
        for name in ("g", "tilt", "axis_angle"):
            object.__setattr__(self, name, float(getattr(self, name)))
        jx, jy, jz = self.effective_inertia2
        by_name = {
            "M1": b1.mass, "L1": b1.length, "xi1": b1.com, "J_G1": b1.inertia_z,
            "M2": b2.mass, "xi2": b2.com, "J_x2": jx, "J_y2": jy, "J_z2": jz,
            "g": self.g,
            "cos_tau": math.cos(self.tilt), "sin_tau": math.sin(self.tilt),
            "cos_alpha": math.cos(self.axis_angle), "sin_alpha": math.sin(self.axis_angle),
        }
        object.__setattr__(self, "_vector", parameter_vector(by_name))
        self._check_mass_matrix()

    # ------------------------------------------------------------------ derived
    @property
    def effective_inertia2(self) -> tuple[float, float, float]:
        """Principal moments of body 2 that enter the dynamics (eq. 7 under "paper")."""
        jx, jy, jz = self.body2.inertia
        if self.inertia_model == "paper":
            return (0.0, 0.0, jz)
        return (jx, jy, jz)

    @property
    def vector(self) -> tuple[float, ...]:
        """Parameters in the order of :data:`spatial_pendulum.model._equations.PARAMETERS`."""
        return self._vector

    def _check_mass_matrix(self) -> None:
        """Refuse parameters whose mass matrix M(phi) is singular somewhere.

        Or whose entries leave the floating-point range.

        M depends on phi only; its entries are trigonometric polynomials of degree
        2, so det M is one of degree 4 and a grid of 720 points resolves it. The
        relative determinant det M / (M00 M11) = 1 - (M01/M00)(M01/M11) is formed
        without products that could overflow. det M itself divides the
        accelerations, so it must be a finite, normal float (between 2.2e-308 and
        1.8e308): masses of 1e-300 kg or lengths of 1e200 m are refused here,
        with a hint to change units, instead of failing inside the integrator.
        """
        p = self._vector
        worst = (math.inf, 0.0, 0.0)  # smallest relative determinant: (rel, phi, det)
        smallest = (math.inf, 0.0)  # smallest determinant: (det, phi)
        for k in range(720):
            phi = 2 * math.pi * k / 720
            try:
                a, b, c = mass_matrix(phi, p)
            except OverflowError:  # float ** in the generated code
                a = b = c = math.inf
            det = a * c - b * b
            if not (math.isfinite(a) and math.isfinite(c) and math.isfinite(det)):
                self._out_of_range(math.inf, phi)
            rel = 1.0 - (b / a) * (b / c) if a > 0 and c > 0 else -math.inf
            if rel < worst[0]:
                worst = (rel, phi, det)
            if det < smallest[0]:
                smallest = (det, phi)
        rel, phi, det = worst
        if not rel > SINGULAR_RTOL:
            raise ParameterError([singular_message(det, phi)])
        if smallest[0] < sys.float_info.min:  # underflow: tiny masses or lengths
            self._out_of_range(*smallest)

    @staticmethod
    def _out_of_range(det: float, phi: float) -> NoReturn:
        raise ParameterError([out_of_range_message(det, phi)])

    # ------------------------------------------------------------- constructors
    @classmethod
    def uniform_rods(
        cls,
        *,
        mass1: float,
        length1: float,
        mass2: float,
        length2: float,
        g: float = 9.81,
        tilt: float = 0.0,
        axis_angle: float = math.pi / 2,
        inertia_model: InertiaModel = "full",
    ) -> PendulumParams:
        """Two uniform thin rods, each pivoted at one end.

        Body 1: xi1 = L1/2, J_G1 = M1 L1^2/12. Body 2: xi2 = L2/2,
        (J_x2, J_y2, J_z2) = (0, M2 L2^2/12, M2 L2^2/12), under either inertia model
        (``"paper"`` applies eq. 7 through :attr:`effective_inertia2`).
        """
        j1, j2 = _rod_moment(mass1, length1), _rod_moment(mass2, length2)
        for i, (m, L, j) in enumerate(((mass1, length1, j1), (mass2, length2, j2)), 1):
            if math.isinf(j):
                raise ParameterError(
                    f"body{i}: the uniform-rod moment mass * length^2 / 12 must be finite, "
                    f"got overflow from mass = {m!r} kg, length = {L!r} m: choose other units"
                )
        inertia = (0.0, j2, j2)  # the rod's moments; "paper" zeroes Jx, Jy in the dynamics
        return cls(
            Body1(mass1, length1, half_length(length1), j1),
            Body2(mass2, length2, half_length(length2), inertia),  # type: ignore[arg-type]
            g=g,
            tilt=tilt,
            axis_angle=axis_angle,
            inertia_model=inertia_model,
        )

    @classmethod
    def point_masses(
        cls,
        *,
        mass1: float,
        length1: float,
        mass2: float,
        length2: float,
        g: float = 9.81,
        tilt: float = 0.0,
        axis_angle: float = math.pi / 2,
        inertia_model: InertiaModel = "full",
    ) -> PendulumParams:
        """Point masses at the ends of massless rods (the "mathematical" pendulum)."""
        return cls(
            Body1(mass1, length1, length1, 0.0),
            Body2(mass2, length2, length2, (0.0, 0.0, 0.0)),
            g=g,
            tilt=tilt,
            axis_angle=axis_angle,
            inertia_model=inertia_model,
        )

    @staticmethod
    def batch(**fields: Any) -> ParamsBatch:
        """Return many parameter sets checked together: :class:`ParamsBatch` (``fields``)."""
        return ParamsBatch(**fields)

    def with_inertia_model(self, inertia_model: InertiaModel) -> PendulumParams:
        """Return the same bodies under another inertia model."""
        return replace(self, inertia_model=inertia_model)


def _value_errors(body1: Body1, body2: Body2, g: object, tilt: object, axis_angle: object,
                  inertia_model: str) -> list[str]:
    """Problems of the values of one parameter set (all but det M), in the order found.

    The one source of these checks and their messages, for :class:`PendulumParams`
    and :class:`ParamsBatch` (which reports those of its first bad entry).
    """
    errors = body1._errors()
    errors += body2._errors(rigid=inertia_model == "full")
    gv = _check_real(errors, "model.g", g)
    if gv is not None and gv < 0:
        errors.append(f"model.g must be >= 0 m/s^2, got {gv!r}")
    for name, value in (("tilt", tilt), ("axis_angle", axis_angle)):
        v = _check_real(errors, f"model.{name}", value)
        if v is not None and not 0 <= v <= math.pi:
            errors.append(
                f"model.{name} must lie in [0, 180] degrees, got {math.degrees(v):.10g} "
                f"degrees ({v:.10g} rad)"
            )
    return errors


def singular_message(det: float, phi: float) -> str:
    """Return the refusal of a mass matrix singular at ``phi`` (det M = ``det`` there)."""
    return ("det M(phi) of the mass matrix must be > 0 at every phi, got det M = "
            f"{det:.3g} at phi = {math.degrees(phi):.1f} degrees: the accelerations "
            "are undefined there. Give body 1 a moment about its axis (body1.mass "
            "with com > 0, or body1.inertia_z > 0) and body 2 a moment about its "
            "joint (body2.com > 0 or inertia[2] > 0)")


def out_of_range_message(det: float, phi: float) -> str:
    """Return the refusal of a det M outside the floating-point range at ``phi``."""
    return (f"det M(phi) of the mass matrix must lie between {sys.float_info.min:.3g} "
            f"and {sys.float_info.max:.3g} (floating-point range), got "
            f"{'overflow' if not math.isfinite(det) else format(det, '.3g')} at "
            f"phi = {math.degrees(phi):.1f} degrees: choose units that keep masses "
            "and lengths nearer 1 (det M scales as mass^2 length^4)")


def parameter_vector(by_name: Mapping[str, float]) -> tuple[float, ...]:
    """Return the parameter vector from its entries by name.

    In the order of :data:`spatial_pendulum.model._equations.PARAMETERS`; every name
    must be given, and no other.
    """
    if by_name.keys() != set(PARAMETERS):
        missing = [n for n in PARAMETERS if n not in by_name]
        extra = [n for n in by_name if n not in PARAMETERS]
        raise ValueError(f"parameter vector: missing {missing}, unknown {extra}")
    return tuple(by_name[n] for n in PARAMETERS)


def _rod_moment(mass: float, length: float) -> float:
    """Return M L^2 / 12, the central moment of a uniform rod.

    0 where mass or length is itself invalid (reported by name), inf on overflow
    (reported as an infinite moment).
    """
    try:
        m, L = float(mass), float(length)
    except (TypeError, ValueError, OverflowError):
        return 0.0
    if not (m > 0 and L > 0 and math.isfinite(m) and math.isfinite(L)):
        return 0.0
    return m * L * L / 12.0  # L * L: inf on overflow, where L ** 2 would raise


def half_length(length: float) -> float:
    """Return half of ``length``, the centre of mass of a uniform rod (0 if invalid)."""
    try:
        L = float(length)
    except (TypeError, ValueError, OverflowError):
        return 0.0
    return L / 2.0 if L > 0 and math.isfinite(L) else 0.0


# ---------------------------------------------------------------- parameter sets
#: The columns of a :class:`ParamsBatch`, one number per parameter set each, with the
#: name of the scalar parameter that its messages use (``PendulumParams``'s).
BATCH_FIELDS: Mapping[str, str] = MappingProxyType({
    "body1_mass": "body1.mass",
    "body1_length": "body1.length",
    "body1_com": "body1.com",
    "body1_inertia_z": "body1.inertia_z",
    "body2_mass": "body2.mass",
    "body2_length": "body2.length",
    "body2_com": "body2.com",
    "body2_inertia_x": "body2.inertia[0]",
    "body2_inertia_y": "body2.inertia[1]",
    "body2_inertia_z": "body2.inertia[2]",
    "g": "model.g",
    "tilt": "model.tilt",
    "axis_angle": "model.axis_angle",
})
_INERTIA = ("body2_inertia_x", "body2_inertia_y", "body2_inertia_z")


class _Column:
    """One field of a batch as given: its float64 values and its raw entries."""

    def __init__(self, label: str, value: object):
        self.label = label
        self.raw = value
        self.bad = -1  # the first entry that is no real number, or whose float overflows
        self.scalar = False
        if isinstance(value, np.ndarray):
            arr = value.reshape(-1) if value.ndim == 0 else value
            if arr.ndim != 1:
                raise ParameterError(f"{label} must be a number or a 1-D array of numbers, "
                                     f"got an array of shape {value.shape}")
            self.scalar = value.ndim == 0
            if arr.dtype.kind in "fiu":
                self.values = arr.astype(np.float64)
                self.items: Any = arr
                return
            self.items = list(arr.tolist()) if arr.dtype.kind != "O" else list(arr)
            if arr.dtype.kind in "bUSV":  # bool, strings: the first entry is refused
                self.bad = 0 if arr.size else -1
                self.values = np.zeros(arr.size)
                return
        elif isinstance(value, str | bytes) or not isinstance(value, Iterable):
            self.scalar = True
            self.items = [value]
        else:
            self.items = list(value)
        vals = np.empty(len(self.items))
        for i, v in enumerate(self.items):
            ok = not isinstance(v, bool | np.bool_) and isinstance(v, numbers.Real)
            if ok:
                try:
                    vals[i] = float(v)
                except (OverflowError, ValueError, TypeError):
                    ok = False
            if not ok:
                if self.bad < 0:
                    self.bad = i
                vals[i] = 0.0
        self.values = vals

    def __len__(self) -> int:
        return int(self.values.size)

    def item(self, i: int) -> object:
        """Return the entry of parameter set i as given (a broadcast scalar for every i)."""
        j = 0 if len(self) == 1 else i
        v = self.items[j]
        return v.item() if isinstance(v, np.generic) else v


def _inertia_columns(value: object) -> list[_Column]:
    """Return the three moment columns of ``body2_inertia``: shape (3,) or (n, 3)."""
    labels = [BATCH_FIELDS[n] for n in _INERTIA]
    if isinstance(value, str | bytes) or not isinstance(value, Iterable):
        raise ParameterError(f"body2.inertia must be a list of 3 numbers [Jx, Jy, Jz] or an "
                             f"(n, 3) array, got {show(value)}")
    arr = value if isinstance(value, np.ndarray) else None
    if arr is None:
        rows = list(value)
        if rows and all(isinstance(r, Iterable) and not isinstance(r, str | bytes)
                        for r in rows):
            rows = [list(r) for r in rows]
            if any(len(r) != 3 for r in rows):
                k = next(i for i, r in enumerate(rows) if len(r) != 3)
                raise ParameterError(f"body2.inertia must have 3 entries [Jx, Jy, Jz] in "
                                     f"every row, got {len(rows[k])} in row {k}: "
                                     f"{show(rows[k])}")
            return [_Column(labels[j], [r[j] for r in rows]) for j in range(3)]
        if len(rows) != 3:
            raise ParameterError(f"body2.inertia must have 3 entries [Jx, Jy, Jz], got "
                                 f"{len(rows)}: {show(rows)}")
        return [_Column(labels[j], rows[j]) for j in range(3)]
    if arr.shape == (3,):
        return [_Column(labels[j], arr[j]) for j in range(3)]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ParameterError(f"body2.inertia must have shape (3,) or (n, 3), got an array of "
                             f"shape {arr.shape}")
    return [_Column(labels[j], np.ascontiguousarray(arr[:, j])) for j in range(3)]


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class ParamsBatch:
    """Many parameter sets of the pendulum, validated together: arrays, immutable.

    The vectorised form of :class:`PendulumParams`: every field is a number (the
    same for every set) or an array with one entry per set; ``body2_inertia`` is
    three moments [Jx, Jy, Jz] or an (n, 3) array. The checks are those of
    :class:`PendulumParams` (det M(phi) > 0 on the same 720 points, in compiled
    code), done on the arrays; the first parameter set that fails is refused with
    its index and the messages :class:`PendulumParams` gives for it. Building one
    costs a few microseconds per set instead of about a millisecond.

    Parameters
    ----------
    body1_mass, body1_length, body1_com, body1_inertia_z : float or array_like
        The fields of :class:`Body1` [kg, m, m, kg m^2].
    body2_mass, body2_length, body2_com : float or array_like
        The fields of :class:`Body2` [kg, m, m].
    body2_inertia : array_like, shape (3,) or (n, 3)
        (J_x2, J_y2, J_z2) [kg m^2].
    g, tilt, axis_angle : float or array_like
        As in :class:`PendulumParams` [m/s^2, rad, rad].
    inertia_model : {"full", "paper"} or array_like of them

    Attributes
    ----------
    matrix : ndarray, shape (n, 14)
        The parameter vectors (:attr:`PendulumParams.vector`), one row per set,
        read-only.
    columns : Mapping[str, ndarray]
        The fields by their :data:`BATCH_FIELDS` names (the moments of body 2 as
        ``body2_inertia_x``, ``_y``, ``_z``), read-only float arrays, and
        ``inertia_model`` (strings).

    Examples
    --------
    >>> b = ParamsBatch(body1_mass=1.0, body1_length=1.0, body1_com=0.5,
    ...                 body1_inertia_z=0.1, body2_mass=[1.0, 2.0], body2_length=1.0,
    ...                 body2_com=0.5, body2_inertia=[0.0, 0.1, 0.1])
    >>> len(b), b.matrix.shape, b[1].body2.mass
    (2, (2, 14), 2.0)
    """

    __slots__ = ("_columns", "_matrix", "_n")
    _columns: Mapping[str, np.ndarray]
    _matrix: np.ndarray
    _n: int

    def __init__(self, *, body1_mass: Any, body1_length: Any, body1_com: Any,
                 body1_inertia_z: Any, body2_mass: Any, body2_length: Any, body2_com: Any,
                 body2_inertia: Any, g: Any = 9.81, tilt: Any = 0.0,
                 axis_angle: Any = math.pi / 2, inertia_model: Any = "full"):
        given = {"body1_mass": body1_mass, "body1_length": body1_length,
                 "body1_com": body1_com, "body1_inertia_z": body1_inertia_z,
                 "body2_mass": body2_mass, "body2_length": body2_length,
                 "body2_com": body2_com, "g": g, "tilt": tilt, "axis_angle": axis_angle}
        cols = {name: _Column(BATCH_FIELDS[name], v) for name, v in given.items()}
        for name, col in zip(_INERTIA, _inertia_columns(body2_inertia), strict=True):
            cols[name] = col
        models = self._models(inertia_model)
        n = self._length(cols, models)
        object.__setattr__(self, "_n", n)
        full = {name: (np.broadcast_to(c.values, (n,)) if len(c) == 1 else c.values)
                for name, c in cols.items()}
        bad_model = np.flatnonzero((models != "full") & (models != "paper"))
        first_model = int(bad_model[0]) if bad_model.size else n
        first = min([first_model] + [c.bad if len(c) > 1 or c.bad < 0 else 0
                                     for c in cols.values() if c.bad >= 0])
        rigid = models == "full"
        bad = self._value_mask(full, rigid)
        first_value = int(np.argmax(bad)) if bad.any() else n
        first = min(first, first_value)
        # det M on the sets before the first with a bad value (the first bad set is
        # the first that PendulumParams, set by set, would refuse)
        head = {name: a[:first] for name, a in full.items()}
        matrix = self._vector_matrix(head, models if models.size == 1 else models[:first])
        from spatial_pendulum.model import _params_check

        i, code, det, phi = _params_check.first_bad(matrix, np.arange(first), SINGULAR_RTOL)
        if i >= 0:
            message = (singular_message(det, phi) if code == _params_check.SINGULAR
                       else out_of_range_message(det, phi))
            raise ParameterError(self._where(i, n) + message)
        if first < n:
            self._refuse(first, cols, models)
        object.__setattr__(self, "_matrix", _read_only(matrix))
        columns: dict[str, np.ndarray] = {
            name: _read_only(np.array(full[name], dtype=np.float64)) for name in BATCH_FIELDS}
        columns["inertia_model"] = _read_only(np.array(np.broadcast_to(models, (n,)),
                                                        dtype=object))
        object.__setattr__(self, "_columns", MappingProxyType(columns))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"a ParamsBatch is immutable: cannot set {name!r}")

    # ----------------------------------------------------------------- checks
    @staticmethod
    def _models(inertia_model: Any) -> np.ndarray:
        if isinstance(inertia_model, str) or not isinstance(inertia_model, Iterable):
            return np.array([inertia_model], dtype=object)
        return np.array(list(inertia_model), dtype=object)

    @staticmethod
    def _length(cols: Mapping[str, _Column], models: np.ndarray) -> int:
        n = 1
        first = ""
        sizes = [(c.label, len(c)) for c in cols.values()] + [("model.inertia", models.size)]
        for label, size in sizes:
            if size == 0:
                raise ParameterError(f"{label} must have at least one entry, got none")
            if size != 1:
                if n == 1:
                    n, first = size, label
                elif size != n:
                    raise ParameterError(
                        f"{label} must have one entry per parameter set ({n}, as {first}) "
                        f"or one, got {size}")
        return n

    @staticmethod
    def _value_mask(v: Mapping[str, np.ndarray], rigid: np.ndarray) -> np.ndarray:
        """Return True for every parameter set with a problem of :func:`_value_errors`."""
        fin = {name: np.isfinite(a) for name, a in v.items()}
        bad = ~np.logical_and.reduce(list(fin.values()))
        with np.errstate(invalid="ignore"):
            for body in ("body1", "body2"):
                m, L, c = v[f"{body}_mass"], v[f"{body}_length"], v[f"{body}_com"]
                bad |= (m <= 0) | (L <= 0) | ((L > 0) & ~((0 <= c) & (c <= L)))
            bad |= v["body1_inertia_z"] < 0
            jx, jy, jz = (v[n] for n in _INERTIA)
            bad |= (jx < 0) | (jy < 0) | (jz < 0)
            scale = 1 - TRIANGLE_RTOL
            broken = ((jx + jy < jz * scale) | (jy + jz < jx * scale)
                      | (jz + jx < jy * scale))
            bad |= rigid & broken
            bad |= v["g"] < 0
            for name in ("tilt", "axis_angle"):
                bad |= ~((0 <= v[name]) & (v[name] <= math.pi))
        return np.asarray(bad)

    @staticmethod
    def _where(i: int, n: int) -> str:
        return f"parameter set {i} (of {n}): "

    def _refuse(self, i: int, cols: Mapping[str, _Column], models: np.ndarray) -> NoReturn:
        """Raise the messages of :class:`PendulumParams` for parameter set ``i``."""
        model = models[0 if models.size == 1 else i]
        model = model.item() if isinstance(model, np.generic) else model
        where = self._where(i, self._n)
        if model not in INERTIA_MODELS:
            raise ParameterError(where + f'model.inertia must be "full" or "paper", got '
                                 f"{model!r}")
        item = {name: c.item(i) for name, c in cols.items()}
        errors = _value_errors(
            Body1(item["body1_mass"], item["body1_length"], item["body1_com"],  # type: ignore[arg-type]
                  item["body1_inertia_z"]),  # type: ignore[arg-type]
            Body2(item["body2_mass"], item["body2_length"], item["body2_com"],  # type: ignore[arg-type]
                  tuple(item[n] for n in _INERTIA)),  # type: ignore[arg-type]
            item["g"], item["tilt"], item["axis_angle"], model)
        raise ParameterError(where + "; ".join(errors or ["refused"]))

    @staticmethod
    def _vector_matrix(v: Mapping[str, np.ndarray], models: np.ndarray) -> np.ndarray:
        n = v["g"].shape[0]
        paper = np.broadcast_to(models == "paper", (n,))
        trig = {}
        for name, (cos_name, sin_name) in (("tilt", ("cos_tau", "sin_tau")),
                                          ("axis_angle", ("cos_alpha", "sin_alpha"))):
            values = v[name].tolist()  # math.cos/sin of each, as PendulumParams does
            trig[cos_name] = np.array([math.cos(x) for x in values])
            trig[sin_name] = np.array([math.sin(x) for x in values])
        by_name = {
            "M1": v["body1_mass"], "L1": v["body1_length"], "xi1": v["body1_com"],
            "J_G1": v["body1_inertia_z"], "M2": v["body2_mass"], "xi2": v["body2_com"],
            "J_x2": np.where(paper, 0.0, v["body2_inertia_x"]),
            "J_y2": np.where(paper, 0.0, v["body2_inertia_y"]),
            "J_z2": v["body2_inertia_z"], "g": v["g"], **trig,
        }
        columns = parameter_vector(by_name)  # type: ignore[arg-type]
        out = np.empty((n, len(columns)))
        for j, col in enumerate(columns):
            out[:, j] = col
        return out

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_params(cls, params: Iterable[PendulumParams]) -> ParamsBatch:
        """Return the batch of the given parameter sets (already checked: not again)."""
        items = list(params)
        if not items:
            raise ParameterError("params must hold at least one PendulumParams, got none")
        for i, p in enumerate(items):
            if not isinstance(p, PendulumParams):
                raise ParameterError(f"params[{i}] must be a PendulumParams, got "
                                     f"{type(p).__name__}")
        columns = {
            "body1_mass": [p.body1.mass for p in items],
            "body1_length": [p.body1.length for p in items],
            "body1_com": [p.body1.com for p in items],
            "body1_inertia_z": [p.body1.inertia_z for p in items],
            "body2_mass": [p.body2.mass for p in items],
            "body2_length": [p.body2.length for p in items],
            "body2_com": [p.body2.com for p in items],
            "body2_inertia_x": [p.body2.inertia[0] for p in items],
            "body2_inertia_y": [p.body2.inertia[1] for p in items],
            "body2_inertia_z": [p.body2.inertia[2] for p in items],
            "g": [p.g for p in items],
            "tilt": [p.tilt for p in items],
            "axis_angle": [p.axis_angle for p in items],
        }
        cols: dict[str, np.ndarray] = {k: _read_only(np.array(v, dtype=np.float64))
                                       for k, v in columns.items()}
        cols["inertia_model"] = _read_only(np.array([p.inertia_model for p in items],
                                                    dtype=object))
        return cls._trusted(cols, np.array([p.vector for p in items], dtype=np.float64))

    @classmethod
    def _trusted(cls, columns: Mapping[str, np.ndarray], matrix: np.ndarray) -> ParamsBatch:
        self = object.__new__(cls)
        object.__setattr__(self, "_n", int(matrix.shape[0]))
        object.__setattr__(self, "_matrix", _read_only(np.ascontiguousarray(matrix)))
        object.__setattr__(self, "_columns", MappingProxyType(dict(columns)))
        return self

    @classmethod
    def uniform_rods(cls, *, mass1: Any, length1: Any, mass2: Any, length2: Any,
                     g: Any = 9.81, tilt: Any = 0.0, axis_angle: Any = math.pi / 2,
                     inertia_model: Any = "full") -> ParamsBatch:
        """Two uniform thin rods, as :meth:`PendulumParams.uniform_rods`, on arrays."""
        m1, L1, m2, L2 = (np.asarray(x, dtype=np.float64) for x in (mass1, length1, mass2,
                                                                     length2))
        for name, a in (("mass1", m1), ("length1", L1), ("mass2", m2), ("length2", L2)):
            if a.ndim > 1:
                raise ParameterError(f"{name} must be a number or a 1-D array, got shape "
                                     f"{a.shape}")
        with np.errstate(all="ignore"):
            j1 = np.where((m1 > 0) & (L1 > 0) & np.isfinite(m1) & np.isfinite(L1),
                          m1 * L1 * L1 / 12.0, 0.0)
            j2 = np.where((m2 > 0) & (L2 > 0) & np.isfinite(m2) & np.isfinite(L2),
                          m2 * L2 * L2 / 12.0, 0.0)
            c1 = np.where((L1 > 0) & np.isfinite(L1), L1 / 2.0, 0.0)
            c2 = np.where((L2 > 0) & np.isfinite(L2), L2 / 2.0, 0.0)
        for i, j in ((1, j1), (2, j2)):
            if np.isinf(j).any():
                k = int(np.flatnonzero(np.isinf(np.atleast_1d(j)))[0])
                raise ParameterError(f"parameter set {k}: body{i}: the uniform-rod moment "
                                     "mass * length^2 / 12 must be finite, got overflow: "
                                     "choose other units")
        j2b = np.atleast_1d(j2)
        inertia = np.column_stack([np.zeros_like(j2b), j2b, j2b])
        return cls(body1_mass=m1, body1_length=L1, body1_com=c1, body1_inertia_z=j1,
                   body2_mass=m2, body2_length=L2, body2_com=c2,
                   body2_inertia=inertia if inertia.shape[0] > 1 else inertia[0], g=g,
                   tilt=tilt, axis_angle=axis_angle, inertia_model=inertia_model)

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return self._n

    @property
    def matrix(self) -> np.ndarray:
        """The (n, 14) parameter vectors, read-only."""
        return self._matrix

    @property
    def columns(self) -> Mapping[str, np.ndarray]:
        """The fields by name (:data:`BATCH_FIELDS` and ``inertia_model``), read-only."""
        return self._columns

    def __getitem__(self, index: Any) -> Any:
        """Return set ``index`` as a :class:`PendulumParams`; a slice or indices: a batch."""
        if isinstance(index, numbers.Integral) and not isinstance(index, bool):
            i = int(index)
            if not -self._n <= i < self._n:
                raise IndexError(f"parameter set {index} out of range for {self._n}")
            return self._params(i % self._n)
        rows = np.arange(self._n)[index]
        cols = {k: _read_only(np.array(v[rows])) for k, v in self._columns.items()}
        return ParamsBatch._trusted(cols, np.array(self._matrix[rows]))

    def __iter__(self) -> Iterator[PendulumParams]:
        for i in range(self._n):
            yield self._params(i)

    def _params(self, i: int) -> PendulumParams:
        """Set i as a PendulumParams, built from checked values without checking again."""
        c = self._columns
        f = {k: float(c[k][i]) for k in BATCH_FIELDS}
        p = object.__new__(PendulumParams)
        for name, value in (
            ("body1", Body1(f["body1_mass"], f["body1_length"], f["body1_com"],
                            f["body1_inertia_z"])),
            ("body2", Body2(f["body2_mass"], f["body2_length"], f["body2_com"],
                            (f["body2_inertia_x"], f["body2_inertia_y"], f["body2_inertia_z"]))),
            ("g", f["g"]), ("tilt", f["tilt"]), ("axis_angle", f["axis_angle"]),
            ("inertia_model", str(c["inertia_model"][i])),
            ("_vector", tuple(self._matrix[i].tolist())),
        ):
            object.__setattr__(p, name, value)
        return p

    def __repr__(self) -> str:
        return f"ParamsBatch(<{self._n} parameter sets>)"
