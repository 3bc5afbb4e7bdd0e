"""``exact`` next to the separatrix, against a 40-digit quadrature computed here.

The reference is independent of the package's quadrature: the reduced system of
docs/exact.md (A, B, C, V written out by hand, as checked against the generated
code in test_exact.py) evaluated in mpmath at 40 digits on the exact binary values
of the parameter vector, with E and p_theta from the initial state, E - U(phi)
formed as a plain difference (40 digits leave >= 15 after the cancellation at any
node used), turning points by bisection, and Gauss-Legendre rules (32 points) on
pieces that shrink geometrically (ratio 2) towards the inverted position, where
the integrands vary on the scale sqrt(distance from the separatrix).

Conditioning. The exact period is a function of the initial state; changing one
component of y0 by one ulp changes it by cond (relative), computed by the same
reference for each nonzero component (theta is cyclic and does not count; an ulp
of a zero component, 5e-324, changes nothing). Near the separatrix cond is set by
the gap E - U(pi) ~ delta * range(U): an ulp of phi0 moves it by U'(phi0) ulp(phi0).
The result is a double and a sum: cond is taken no smaller than its own rounding,
one ulp of T for the period and one ulp of each of the two integrals whose sum the
theta advance is (int p_theta / A dt and -int B / A dphi, |.| each). The issue's
bound: error <= 10 cond.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from spatial_pendulum.analysis import exact
from spatial_pendulum.model.params import PendulumParams

mp = pytest.importorskip("mpmath")

DPS = 40
#: Gauss-Legendre points per piece. A piece [x, 2x] has the nearest singularity of
#: its integrand ~x away (the complex zeros of E - U next to the inverted
#: position), so the error falls geometrically with n: measured against n = 48 at
#: delta = 1e-12, 1e-19 relative at n = 24 and 1e-25 at n = 32 (the slowest piece
#: is the last one of a libration, next to the real zero of E - U at -b);
#: test_reference_quadrature_is_converged checks n = 24 against 32.
GL_POINTS = 32
EPS = 2.0**-52
#: The issue's bound: error within 10x the conditioning.
FACTOR = 10.0

SEED = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
#: Unequal rods, the paper's inertia model, joint axes at 1.2 rad (A has a term
#: in cos(phi), B a constant part): every coefficient of U(cos phi) is active.
SKEW = PendulumParams.uniform_rods(mass1=0.7, length1=0.45, mass2=0.3, length2=0.6,
                                   axis_angle=1.2, inertia_model="paper")
#: The seed with the fixed axis upside down (tilt = 180 degrees): gravity reversed
#: along the axis, the inverted position at phi = 0, the hanging one at pi.
UPSIDE_DOWN = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                          tilt=math.pi)


def _gl(n: int):
    with mp.workdps(DPS + 10):
        x, w = [], []
        for i in range(1, n + 1):
            r = mp.cos(mp.pi * (i - mp.mpf(1) / 4) / (n + mp.mpf(1) / 2))
            for _ in range(60):
                p0, p1 = mp.mpf(1), r
                for k in range(2, n + 1):
                    p0, p1 = p1, ((2 * k - 1) * r * p1 - (k - 1) * p0) / k
                dp = n * (r * p1 - p0) / (r * r - 1)
                step = p1 / dp
                r -= step
                if abs(step) < mp.mpf(10) ** (-DPS - 8):
                    break
            x.append(r)
            w.append(2 / ((1 - r * r) * dp * dp))
    return x, w


class _Reference:
    """The reduced system in mpmath (docs/exact.md, 1.1), vertical axis: U depends
    on cos(phi) only, with its maximum at ``top`` (pi, or 0 upside down) and its
    minimum half a turn away (for the small p_theta used here)."""

    def __init__(self, params: PendulumParams, n: int = GL_POINTS):
        mp.mp.dps = DPS
        (self.M1, self.L1, self.xi1, self.J1, self.M2, self.xi2, self.Jx, self.Jy, self.Jz,
         self.g, self.ct, _, self.ca, self.sa) = (mp.mpf(float(v)) for v in params.vector)
        # the generated code writes sin^2(alpha) as 1 - cos^2(alpha); so does this
        self.sa2 = 1 - self.ca**2
        self.top = mp.pi if self.ct > 0 else mp.mpf(0)
        self.nodes = _gl(n)

    def A(self, phi):
        c = mp.cos(phi)
        return (self.J1 + self.M1 * self.xi1**2 + self.M2 * self.L1**2 + self.Jz * self.ca**2
                + self.sa2 * (self.Jx * c * c + self.Jy * (1 - c * c))
                + self.M2 * self.xi2**2 * (1 - self.sa2 * c * c)
                + 2 * self.M2 * self.L1 * self.xi2 * self.ca * c)

    def B(self, phi):
        return ((self.Jz + self.M2 * self.xi2**2) * self.ca
                + self.M2 * self.L1 * self.xi2 * mp.cos(phi))

    def C(self):
        return self.Jz + self.M2 * self.xi2**2

    def V(self, phi):
        return -self.g * self.M2 * self.xi2 * self.sa * self.ct * mp.cos(phi)

    def invariants(self, y):
        _, ph, thd, phd = (mp.mpf(float(v)) for v in y)
        A, B = self.A(ph), self.B(ph)
        E = (A * thd**2 + 2 * B * thd * phd + self.C() * phd**2) / 2 + self.V(ph)
        return E, A * thd + B * phd

    def U(self, phi, P):
        return self.V(phi) + P * P / (2 * self.A(phi))

    def _integrate(self, f, pts):
        x, w = self.nodes
        tot = None
        for lo, hi in itertools.pairwise(pts):
            h, m = (hi - lo) / 2, (hi + lo) / 2
            for xi, wi in zip(x, w, strict=True):
                v = [h * wi * fi for fi in f(m + h * xi)]
                tot = v if tot is None else [a + b for a, b in zip(tot, v, strict=True)]
        return tot

    def period(self, y):
        """(motion, T, theta advance, its rounding scale, delta): delta = (E - U(top))
        / (U(top) - U(bottom))."""
        E, P = self.invariants(y)
        C, top = self.C(), self.top
        bottom = top + mp.pi if top == 0 else mp.mpf(0)

        def G(ph):
            return E - self.U(ph, P)

        delta = G(top) / (self.U(top, P) - self.U(bottom, P))

        def rates(ph, jac):  # dt, p_theta/A dt, |B/A| dphi per unit of the variable
            A, B = self.A(ph), self.B(ph)
            dt = jac / mp.sqrt(2 * G(ph) / (C - B * B / A))
            return dt, P / A * dt, abs(B / A) * jac

        if delta < 0:  # libration about bottom between b and its mirror image
            lo, hi = (bottom, top) if top > bottom else (top, bottom)  # b in (lo, hi)
            for _ in range(4 * DPS):
                mid = (lo + hi) / 2
                if (G(mid) > 0) == (G(lo) > 0):
                    lo = mid
                else:
                    hi = mid
            b = (lo + hi) / 2
            sgn = 1 if bottom > b else -1  # phi = b + sgn s^2 runs from b to bottom
            s_end = mp.sqrt(abs(bottom - b))
            s1 = mp.sqrt(2 * abs(top - b))  # the mirror zero of G, i s1 away in s
            pts = [mp.mpf(0)] + [s1 * mp.mpf(2) ** j for j in range(-4, 200)
                                 if s1 * mp.mpf(2) ** j < s_end] + [s_end]
            T, th, S = self._integrate(lambda s: rates(b + sgn * s * s, 2 * s), pts)
            return "libration", 4 * T, 4 * th, 4 * (abs(th) + S), delta
        # rotation: the integrands peak at top, width w0
        w0 = mp.sqrt(2 * G(top) / -mp.diff(lambda x: self.U(x, P), top, 2))
        pts = [mp.mpf(0)] + [w0 * mp.mpf(2) ** j for j in range(-2, 200)
                             if w0 * mp.mpf(2) ** j < mp.pi] + [mp.pi]
        T, th, S = self._integrate(lambda x: rates(top + x, 1), pts)
        ba = self._integrate(lambda x: [self.B(top + x) / self.A(top + x)], pts)[0]
        sgn = 1 if float(y[3]) > 0 else -1
        return "rotation", 2 * T, 2 * th - sgn * 2 * ba, 2 * (abs(th) + S), delta

    def conditioning(self, y, ref):
        """(cond of T, cond of the theta advance): the largest relative change one ulp
        of a nonzero component of y0 (phi, theta_dot, phi_dot) makes, no smaller than
        the rounding of the result."""
        _, T, th, scale, _ = ref
        cT, cth = EPS, EPS * float(scale / max(abs(th), mp.mpf(10) ** -300))
        for i in (1, 2, 3):
            if y[i] == 0.0:
                continue
            yp = list(y)
            yp[i] = float(np.nextafter(y[i], math.inf))
            _, Tp, thp, _, _ = self.period(yp)
            cT = max(cT, float(abs(Tp - T) / T))
            if th != 0:
                cth = max(cth, float(abs(thp - th) / abs(th)))
        return cT, cth


def _state(ref: _Reference, kind: str, delta: float, theta_dot: float, sign: int = 1):
    """An initial state at relative distance delta from the separatrix of ``top``:
    a libration released at rest in phi (phi0 found here), or a rotation through
    phi0 = top - 1e-6 (phi_dot0 found here); theta_dot0 given."""
    top = ref.top
    bottom = top + mp.pi if top == 0 else mp.mpf(0)

    def excess(y):  # (E - U(top)) / range(U) + delta for a libration, - delta for rotation
        E, P = ref.invariants(y)
        d = (E - ref.U(top, P)) / (ref.U(top, P) - ref.U(bottom, P))
        return d + delta if kind == "libration" else d - delta

    if kind == "libration":
        lo, hi = (float(bottom + (top - bottom) / 2), float(top))

        def y_of(x):
            return (0.0, x, theta_dot, 0.0)
    else:
        phi0 = float(top) - 1e-6 if top > 0 else 1e-6
        lo, hi = 0.0, 20.0 * sign

        def y_of(x):
            return (0.0, phi0, theta_dot, x)
    f_lo = excess(y_of(lo))
    for _ in range(80):  # bisection in floats, to the last bit
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if (excess(y_of(mid)) > 0) == (f_lo > 0):
            lo = mid
        else:
            hi = mid
    return y_of(lo)


def _check(params, y, kind):
    ref = _Reference(params)
    r = ref.period(y)
    motion, T, th, _, delta = r
    cT, cth = ref.conditioning(y, r)
    o = exact.orbit(params, y)
    assert (o.motion, motion) == (kind, kind)
    errT = float(abs(o.period - T) / T)
    errth = float(abs(o.theta_advance - th) / abs(th))
    assert errT <= FACTOR * cT, (errT, cT)
    assert errth <= FACTOR * cth, (errth, cth)
    return {"delta": float(delta), "errT": errT, "condT": cT, "errth": errth, "condth": cth,
            "modes": o.modes}


def test_issue_case_released_near_the_top():
    """The issue's case: the seed released from rest at phi0 = pi - 1e-5. The
    40-digit period is 9.911462822985602 s (the issue's value); the package gave
    9.91146337884646 s (5.6e-8 off) when E - U was accumulated along the swing."""
    y = (0.0, math.pi - 1e-5, 0.0, 0.0)
    ref = _Reference(SEED)
    r = ref.period(y)
    T = r[1]
    assert float(T) == 9.911462822985602
    cT, _ = ref.conditioning(y, r)
    # the issue's "3e-12 relative"; measured 3.09e-12. abs=0: the default abs 1e-12 would
    # have widened the window from +/-3e-13 to +/-1e-12
    assert cT == pytest.approx(3e-12, rel=0.1, abs=0)
    o = exact.orbit(SEED, y)
    assert abs(o.period - float(T)) / float(T) <= FACTOR * cT
    # both turning points: b = phi0 and, U being even in phi, a = -phi0 exactly;
    # they were 1.6e-11 rad off
    assert o.phi_turning_points == (-y[1], y[1])
    assert o.theta_advance == 0.0  # p_theta = 0: B/A dphi cancels between half-swings


def test_reference_quadrature_is_converged():
    """The reference with 24 instead of 32 points per piece, at delta = 1e-12 (both
    kinds): they agree to 1e-18 (measured 1e-19), and the error falls by ~1e6 per 8
    more points, so at 32 the reference is good to ~1e-25, nine orders below the
    smallest bound tested (10 ulps)."""
    for kind in ("libration", "rotation"):
        y = _state(_Reference(SEED), kind, 1e-12, 0.3)
        a, b = _Reference(SEED, 24).period(y), _Reference(SEED, GL_POINTS).period(y)
        assert a[0] == b[0] == kind
        assert abs(a[1] / b[1] - 1) <= 1e-18 and abs(a[2] / b[2] - 1) <= 1e-18


def test_mass_matrix_entries_keep_their_relative_accuracy_where_A_is_small():
    """A short arm with the joint axes past 90 degrees makes A(phi = 0) small
    (here 0.067 kg m^2 from terms up to 1): the generated polynomial loses 3e-15
    of it there, which p_theta^2 / (2 A) turns into errors of 5e-14 in E - U. The
    regrouped A of Reduction.entries is a sum of non-negative terms: within 4 ulps
    of the 40-digit value at every angle (and B, C within 4 ulps or 4e-16 of the
    largest term where B changes sign)."""
    params = PendulumParams.uniform_rods(mass1=0.2546, length1=0.2933, mass2=1.0253,
                                         length2=1.8873, axis_angle=1.6927,
                                         inertia_model="paper")
    ref = _Reference(params)
    red = exact.Reduction(params, 0.0)
    for phi in [*np.linspace(-0.3, 0.3, 7).tolist(), 1.0, 2.0, math.pi]:
        A, B, C = red.entries(math.cos(phi), math.sin(phi))
        assert abs(A / ref.A(mp.mpf(phi)) - 1) <= 4 * EPS
        assert abs(B - ref.B(mp.mpf(phi))) <= 4 * EPS * max(abs(B), 0.1)
        assert abs(C / ref.C() - 1) <= 4 * EPS
    assert float(ref.A(mp.mpf(0))) < 0.07


CASES = [(name, kind, delta)
         for name in ("seed", "skew", "upside_down")
         for kind in ("libration", "rotation")
         for delta in (1e-4, 1e-8, 1e-12, 2e-14)]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "kind", "delta"), CASES)
def test_period_and_theta_advance_near_the_separatrix(name, kind, delta):
    """Librations released at rest in phi and rotations through the top, at
    relative distance delta = 1e-4, 1e-8, 1e-12 from the separatrix (and 2e-14,
    just outside exact.SEPARATRIX_RTOL = 1e-14), with p_theta != 0
    (theta_dot0 = 0.3 or 0.5): period and theta advance within 10x of the
    conditioning (measured: at most 1.7e-16 relative for the period, 5.2e-16 for
    the advance, against conditioning from 2.2e-16 (the floor: upside down the
    top is phi = 0, where floats are dense) to 3e-10; docs/exact.md, 2)."""
    params = {"seed": SEED, "skew": SKEW, "upside_down": UPSIDE_DOWN}[name]
    sign = -1 if name == "skew" else 1  # one geometry rotates the other way
    y = _state(_Reference(params), kind, delta, 0.5 if name == "skew" else 0.3, sign)
    res = _check(params, y, kind)
    # the state is where it was meant to be (delta of the rounded state; bisection
    # to the last bit leaves a relative change of ~cond_ulp / delta)
    # to rounding. Measured: at most 4.4e-10 relative over the 24 cases (skew libration,
    # 2e-14). abs=0: the default abs 1e-12 made the 1e-12 and 2e-14 cases vacuous
    assert res["delta"] == pytest.approx(-delta if kind == "libration" else delta, rel=1e-3,
                                         abs=0)
