"""The specialised equations (geometry substituted exactly) against the general family.

Each specialised rhs and jac must equal the general one to rounding. The bound is
derived, not guessed: both forms are run in plain Python on :class:`Err`, a number
that carries, beside its value, a first-order bound ``e`` on its rounding error in
units of the unit roundoff u = 2^-53 (Higham, *Accuracy and Stability of Numerical
Algorithms*, ch. 3: each operation adds |result| u to the errors it propagates). The
two double results then differ by at most (e_general + e_specialised) u to first
order, component by component, whatever the cancellation in the expression: the
bound is the condition of the expression times the rounding of its operations. The
general form reads the cosine 6.1e-17 of the double nearest pi/2 where the
specialised one has 0: that input is given an error of 1 u (1.1e-16 > 6.1e-17), so
the bound covers the term it drops. A factor 2 covers the second-order terms.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
from numpy.testing import assert_allclose

from spatial_pendulum.io.cases import PRESETS
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model import compiled as C
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import Body1, Body2, PendulumParams

U = 2.0**-53
#: (tilt, axis_angle) of each specialised geometry.
GEOMETRY = {"vertical": (0.0, math.pi / 2), "planar": (math.pi / 2, 0.0)}


class Err:
    """A value and a first-order bound ``e`` on its absolute rounding error, in u."""

    __slots__ = ("e", "v")

    def __init__(self, v: float, e: float = 0.0) -> None:
        self.v = float(v)
        self.e = float(e)

    @staticmethod
    def of(x: object) -> Err:
        return x if isinstance(x, Err) else Err(float(x))  # type: ignore[arg-type]

    def __add__(self, o: object) -> Err:
        o = Err.of(o)
        v = self.v + o.v
        return Err(v, self.e + o.e + abs(v))

    __radd__ = __add__

    def __neg__(self) -> Err:
        return Err(-self.v, self.e)

    def __sub__(self, o: object) -> Err:
        return self + (-Err.of(o))

    def __rsub__(self, o: object) -> Err:
        return Err.of(o) + (-self)

    def __mul__(self, o: object) -> Err:
        o = Err.of(o)
        v = self.v * o.v
        return Err(v, abs(self.v) * o.e + abs(o.v) * self.e + abs(v))

    __rmul__ = __mul__

    def __truediv__(self, o: object) -> Err:
        o = Err.of(o)
        v = self.v / o.v
        return Err(v, (self.e + abs(v) * o.e) / abs(o.v) + abs(v))

    def __rtruediv__(self, o: object) -> Err:
        return Err.of(o) / self

    def __pow__(self, k: int) -> Err:
        assert isinstance(k, int) and k >= 1
        out = self
        for _ in range(k - 1):
            out = out * self
        return out

    def __ne__(self, o: object) -> bool:
        return self.v != Err.of(o).v

    def __eq__(self, o: object) -> bool:
        return self.v == Err.of(o).v

    __hash__ = None  # type: ignore[assignment]


def _trig(fn: object) -> object:
    def f(x: Err) -> Err:  # |d cos/dx|, |d sin/dx| <= 1; libm rounds within 1 ulp
        v = fn(x.v)  # type: ignore[operator]
        return Err(v, x.e + 2 * abs(v) + 1e-300)
    return f


_MATH = types.SimpleNamespace(cos=_trig(math.cos), sin=_trig(math.sin))


def _on_err(fn: object) -> object:
    """The generated plain-Python function ``fn`` with ``math`` on :class:`Err`."""
    glb = dict(fn.__globals__)  # type: ignore[attr-defined]
    glb["math"] = _MATH
    return types.FunctionType(fn.__code__, glb)  # type: ignore[attr-defined]


def _err_inputs(p: np.ndarray, y: np.ndarray) -> tuple[list[Err], list[Err]]:
    """p and y as Err: exact inputs, but a cosine of 6.1e-17 (a rounded 0) is 1 u off."""
    pe = [Err(v, 1.0 if 0.0 < abs(v) < 1e-16 else 0.0) for v in p]
    return pe, [Err(v) for v in y]


def _bound(general: object, special: object, p: np.ndarray, y: np.ndarray,
           shape: tuple[int, ...]) -> np.ndarray:
    """2 (e_general + e_specialised) u per component (see the module docstring)."""
    total = np.zeros(shape)
    for fn in (general, special):
        out = np.empty(shape, dtype=object)
        pe, ye = _err_inputs(p, y)
        _on_err(fn)(Err(0.0), ye, pe, out)  # type: ignore[operator]
        total += np.vectorize(lambda x: Err.of(x).e)(out)
    return 2.0 * total * U


def _assert_within(actual: np.ndarray, desired: np.ndarray, bound: np.ndarray) -> None:
    """assert_allclose component by component, with the derived absolute bound."""
    for i in np.ndindex(desired.shape):
        assert_allclose(actual[i], desired[i], rtol=0, atol=bound[i], err_msg=f"entry {i}")


def _random_params(rng: np.random.Generator, geometry: str, model: str) -> PendulumParams:
    tilt, axis = GEOMETRY[geometry]
    m1, l1, m2, l2 = rng.uniform(0.2, 2.0, 4)
    jz = rng.uniform(0.0, 0.2)
    jx = rng.uniform(0.0, jz)
    jy = rng.uniform(jz - jx, jz + jx)  # the triangle inequality of principal moments
    return PendulumParams(
        Body1(m1, l1, rng.uniform(0.0, l1), rng.uniform(0.0, 0.1)),
        Body2(m2, l2, rng.uniform(0.05, l2), (jx, jy, jz)),
        g=9.81, tilt=tilt, axis_angle=axis, inertia_model=model)  # type: ignore[arg-type]


@pytest.mark.parametrize("model", ["full", "paper"])
@pytest.mark.parametrize("geometry", list(GEOMETRY))
def test_specialised_equal_general_to_rounding(geometry: str, model: str) -> None:
    rng = np.random.default_rng(20261216)
    rhs_s, jac_s = C.SPECIALISED[geometry]
    py_rhs, py_jac = getattr(_eq, f"rhs_{geometry}"), getattr(_eq, f"jac_{geometry}")
    for _ in range(8):
        params = _random_params(rng, geometry, model)
        p = np.array(params.vector)
        assert C.equations_for(p) == geometry
        for _ in range(8):
            y = np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.uniform(-5, 5, 2)])
            a, b = np.empty(4), np.empty(4)
            C.rhs(0.0, y, p, a)
            rhs_s(0.0, y, p, b)
            _assert_within(b, a, _bound(_eq.rhs, py_rhs, p, y, (4,)))
            A, B = np.empty((4, 4)), np.empty((4, 4))
            C.jac(0.0, y, p, A)
            jac_s(0.0, y, p, B)
            _assert_within(B, A, _bound(_eq.jac, py_jac, p, y, (4, 4)))
            assert np.all(np.isfinite(b)) and np.all(np.isfinite(B))


def test_the_bound_is_tight_enough_to_fail() -> None:
    """The bound is a few ulp of the scale: an error of 1e-12 relative would fail it."""
    rng = np.random.default_rng(7)
    params = _random_params(rng, "vertical", "full")
    p = np.array(params.vector)
    y = np.array([0.3, 1.1, 0.7, -1.9])
    a = np.empty(4)
    C.rhs(0.0, y, p, a)
    bound = _bound(_eq.rhs, _eq.rhs_vertical, p, y, (4,))
    assert np.all(bound[2:] < 1e-12 * np.abs(a[2:]))


@pytest.mark.parametrize("preset, expected", [
    ("seed", "vertical"), ("double-mathematical", "planar"),
    ("double-physical", "planar"), ("tilted", "general")])
def test_model_selects_the_specialised_equations(preset: str, expected: str) -> None:
    params = PRESETS[preset].config().params
    for model in ("full", "paper"):
        m = Model(params.with_inertia_model(model))  # type: ignore[arg-type]
        assert m.equations == expected
        system = m.system()
        f, J = (C.rhs, C.jac) if expected == "general" else C.SPECIALISED[expected]
        assert system.rhs is f and system.jac is J
        assert m.forced_system(balance=False).rhs is f


def _one_ulp(geometry: str) -> list[tuple[float, float]]:
    tilt, axis = GEOMETRY[geometry]
    out = [(math.nextafter(tilt, 4.0), axis), (tilt, math.nextafter(axis, 4.0))]
    if tilt > 0:
        out.append((math.nextafter(tilt, 0.0), axis))
    if axis > 0:
        out.append((tilt, math.nextafter(axis, 0.0)))
    return out


@pytest.mark.parametrize("geometry", list(GEOMETRY))
def test_one_ulp_off_the_geometry_is_general(geometry: str) -> None:
    base = PRESETS["seed"].config().params
    tilt, axis = GEOMETRY[geometry]
    assert Model(PendulumParams(base.body1, base.body2, tilt=tilt,
                                axis_angle=axis)).equations == geometry
    for t, a in _one_ulp(geometry):
        m = Model(PendulumParams(base.body1, base.body2, tilt=t, axis_angle=a))
        assert m.equations == "general", (t, a)
        assert m.system().rhs is C.rhs


def test_specialised_forms_are_straight_line_code() -> None:
    """No branch in a specialised rhs or jac (vectorisable in batch kernels), and no
    transcendental call of theta in the vertical form (theta is cyclic)."""
    import inspect

    for name in _eq.SPECIALISED:
        for kind in ("rhs", "jac"):
            src = inspect.getsource(getattr(_eq, f"{kind}_{name}"))
            assert " if " not in src and "\n    if" not in src
            assert "sin_tau" not in src and "cos_alpha" not in src
    assert "theta)" not in inspect.getsource(_eq.rhs_vertical)
    assert "math.sin(theta)" in inspect.getsource(_eq.rhs_planar)
