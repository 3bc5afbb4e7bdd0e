"""Printable equations of motion for one member of the family."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import sympy as sp

from spatial_pendulum.symbolic import derive as d


def _exact_angle(degrees: float) -> sp.Expr:
    return sp.pi * sp.Rational(Fraction(degrees).limit_denominator(10**6)) / 180


def substitutions(*, tilt_deg: float = 0.0, axis_angle_deg: float = 90.0,
                  inertia_model: str = "full",
                  values: dict[str, float] | None = None) -> dict[sp.Symbol, Any]:
    """Geometry (exact multiples of pi), eq. 7 under ``"paper"``, and optionally the
    numeric parameters (keys as in ``derive.PARAMETER_NAMES``)."""
    subs: dict[sp.Symbol, Any] = {d.tau: _exact_angle(tilt_deg),
                                  d.alpha: _exact_angle(axis_angle_deg)}
    if inertia_model == "paper":
        subs.update(d.paper_inertia_substitution())
    if values:
        by_name = {str(s): s for s in d.PARAMETERS}
        for name, v in values.items():
            if by_name[name] not in subs:
                subs[by_name[name]] = sp.Float(v)
    return subs


def equations_text(subs: dict[sp.Symbol, Any], *, latex: bool = False) -> str:
    """T, V, M(q), f(q, q') and the accelerations, after ``subs``."""
    eq = d.derive()
    T = d.pretty(eq.T.subs(subs))
    V = d.pretty(eq.V.subs(subs))
    M = eq.M.subs(subs).applyfunc(d.pretty)
    f = eq.f.subs(subs).applyfunc(d.pretty)
    det = d.pretty(M.det())
    qdd = [
        d.pretty(M[1, 1] * f[0] - M[0, 1] * f[1]),
        d.pretty(M[0, 0] * f[1] - M[1, 0] * f[0]),
    ]
    if latex:
        out = sp.latex
        items = [
            ("T", out(T)),
            ("V", out(V)),
            ("M(q)", out(M)),
            ("f(q, \\dot q)", out(f)),
            ("\\det M", out(det)),
            ("\\ddot\\theta", f"\\frac{{{out(qdd[0])}}}{{\\det M}}"),
            ("\\ddot\\varphi", f"\\frac{{{out(qdd[1])}}}{{\\det M}}"),
        ]
        return "\n".join(f"{k} = {v}" for k, v in items)
    items = [
        ("Kinetic energy T", sp.sstr(T)),
        ("Potential energy V", sp.sstr(V)),
        ("Mass matrix M(q)  [M q'' = f]", sp.sstr(M)),
        ("Right-hand side f(q, q')", sp.sstr(f)),
        ("det M", sp.sstr(det)),
        ("theta_ddot = (M11 f0 - M01 f1) / det M, numerator", sp.sstr(qdd[0])),
        ("phi_ddot   = (M00 f1 - M01 f0) / det M, numerator", sp.sstr(qdd[1])),
    ]
    return "\n\n".join(f"{k}:\n  {v}" for k, v in items)
