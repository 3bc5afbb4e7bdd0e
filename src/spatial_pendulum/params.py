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
from collections.abc import Iterable
from dataclasses import dataclass, field, fields, replace
from typing import Literal

from spatial_pendulum.errors import ParameterError

InertiaModel = Literal["full", "paper"]
INERTIA_MODELS = ("full", "paper")

#: Relative tolerance for the triangle inequality of principal moments:
#: J_x + J_y >= J_z (1 - TRIANGLE_RTOL). A thin uniform rod has J_x = 0 and
#: J_y = J_z exactly, so its rounding must pass.
TRIANGLE_RTOL = 1e-9
#: Smallest admissible det M(phi) relative to the product of its diagonal.
SINGULAR_RTOL = 1e-9


def _check_real(errors: list[str], name: str, value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        errors.append(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
        return None
    v = float(value)
    if not math.isfinite(v):
        errors.append(f"{name} must be finite, got {v!r}")
        return None
    return v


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
        errors: list[str] = []
        m = _check_real(errors, f"{prefix}.mass", self.mass)
        L = _check_real(errors, f"{prefix}.length", self.length)
        c = _check_real(errors, f"{prefix}.com", self.com)
        j = _check_real(errors, f"{prefix}.inertia_z", self.inertia_z)
        if m is not None and m <= 0:
            errors.append(f"{prefix}.mass must be > 0 kg, got {m!r}")
        if L is not None and L <= 0:
            errors.append(f"{prefix}.length must be > 0 m, got {L!r}")
        if c is not None and L is not None and L > 0 and not 0 <= c <= L:
            errors.append(f"{prefix}.com must lie in [0, length] = [0, {L!r}] m, got {c!r}")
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

    def _errors(self, prefix: str = "body2", *, rigid: bool = True) -> list[str]:
        errors: list[str] = []
        m = _check_real(errors, f"{prefix}.mass", self.mass)
        L = _check_real(errors, f"{prefix}.length", self.length)
        c = _check_real(errors, f"{prefix}.com", self.com)
        if m is not None and m <= 0:
            errors.append(f"{prefix}.mass must be > 0 kg, got {m!r}")
        if L is not None and L <= 0:
            errors.append(f"{prefix}.length must be > 0 m, got {L!r}")
        if c is not None and L is not None and L > 0 and not 0 <= c <= L:
            errors.append(f"{prefix}.com must lie in [0, length] = [0, {L!r}] m, got {c!r}")
        inertia = self.inertia
        if isinstance(inertia, str | bytes) or not isinstance(inertia, Iterable):
            errors.append(
                f"{prefix}.inertia must be a list of 3 numbers [Jx, Jy, Jz], got {inertia!r}"
            )
            return errors
        inertia = tuple(inertia)
        if len(inertia) != 3:
            errors.append(
                f"{prefix}.inertia must have 3 entries [Jx, Jy, Jz], got {len(inertia)}: "
                f"{list(inertia)!r}"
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
                        f"inequality {names} that every rigid body satisfies; use "
                        f'inertia_model "paper" for the paper\'s eq. 7 moments'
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
        errors += self.body1._errors()
        errors += self.body2._errors(rigid=self.inertia_model == "full")
        g = _check_real(errors, "model.g", self.g)
        if g is not None and g < 0:
            errors.append(f"model.g must be >= 0 m/s^2, got {g!r}")
        for name in ("tilt", "axis_angle"):
            v = _check_real(errors, f"model.{name}", getattr(self, name))
            if v is not None and not 0 <= v <= math.pi:
                errors.append(
                    f"model.{name} must lie in [0, 180] degrees, got {math.degrees(v)!r} degrees"
                )
        if errors:
            raise ParameterError(errors)
        # normalise numbers to float (ints are accepted on input)
        b1 = Body1(*(float(getattr(self.body1, f.name)) for f in fields(Body1)))
        b2 = Body2(
            float(self.body2.mass),
            float(self.body2.length),
            float(self.body2.com),
            tuple(float(v) for v in self.body2.inertia),  # type: ignore[arg-type]
        )
        object.__setattr__(self, "body1", b1)
        object.__setattr__(self, "body2", b2)
        for name in ("g", "tilt", "axis_angle"):
            object.__setattr__(self, name, float(getattr(self, name)))
        jx, jy, jz = self.effective_inertia2
        vector = (b1.mass, b1.length, b1.com, b1.inertia_z, b2.mass, b2.com, jx, jy, jz,
                  self.g, math.cos(self.tilt), math.sin(self.tilt),
                  math.cos(self.axis_angle), math.sin(self.axis_angle))
        object.__setattr__(self, "_vector", vector)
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
        """Parameters in the order of :data:`spatial_pendulum._equations.PARAMETERS`."""
        return self._vector

    def _check_mass_matrix(self) -> None:
        """Refuse parameters whose mass matrix M(phi) becomes singular.

        M depends on phi only; its entries are trigonometric polynomials of degree
        2, so det M is one of degree 4 and a grid of 720 points resolves it.
        """
        from spatial_pendulum._equations import mass_matrix

        p = self._vector
        worst = (math.inf, 0.0, 0.0)
        for k in range(720):
            phi = 2 * math.pi * k / 720
            a, b, c = mass_matrix(phi, p)
            det = a * c - b * b
            rel = det / (a * c) if a > 0 and c > 0 else -math.inf
            if rel < worst[0]:
                worst = (rel, phi, det)
        if worst[0] <= SINGULAR_RTOL:
            raise ParameterError(
                [
                    "the mass matrix M(phi) is singular (det M = "
                    f"{worst[2]:.3g} at phi = {math.degrees(worst[1]):.1f} degrees): "
                    "the accelerations are undefined there. Give body 1 a moment about "
                    "its axis (body1.mass with com > 0, or body1.inertia_z > 0) and "
                    "body 2 a moment about its joint (body2.com > 0 or inertia[2] > 0)"
                ]
            )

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
        (J_x2, J_y2, J_z2) = (0, M2 L2^2/12, M2 L2^2/12) (``"paper"``: (0, 0, M2 L2^2/12)).
        """
        j2 = _rod_moment(mass2, length2)
        inertia = (0.0, 0.0, j2) if inertia_model == "paper" else (0.0, j2, j2)
        return cls(
            Body1(mass1, length1, _half(length1), _rod_moment(mass1, length1)),
            Body2(mass2, length2, _half(length2), inertia),  # type: ignore[arg-type]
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

    def with_inertia_model(self, inertia_model: InertiaModel) -> PendulumParams:
        """The same bodies under another inertia model."""
        return replace(self, inertia_model=inertia_model)


def _rod_moment(mass: float, length: float) -> float:
    try:
        return float(mass) * float(length) ** 2 / 12.0
    except (TypeError, ValueError):
        return math.nan  # reported by validation with the parameter's name


def _half(length: float) -> float:
    try:
        return float(length) / 2.0
    except (TypeError, ValueError):
        return math.nan
