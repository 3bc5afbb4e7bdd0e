"""Generate ``spatial_pendulum/_equations.py`` from the symbolic derivation.

The generated module is plain Python on ``math`` (no numpy, no sympy), so that it
can be compiled by numba with an on-disk cache and imported on the simulation path
without sympy. It is committed, and ``tests/test_codegen.py`` checks that it equals
what this generator writes now: the derivation stays the single source of truth.

Run ``python -m spatial_pendulum.symbolic.codegen`` to rewrite it, ``--check`` to
only compare.
"""

from __future__ import annotations

import sys
from pathlib import Path

import sympy as sp

from spatial_pendulum._generated_files import generator_main
from spatial_pendulum.symbolic import derive as d

TARGET = Path(__file__).resolve().parent.parent / "model" / "_equations.py"

_STATE = (d.theta, d.phi, d.theta_d, d.phi_d)

#: The numeric parameter vector carries the cosines and sines of the geometry
#: angles, so that the right-hand side evaluates no trigonometric function of a
#: constant.
cos_tau, sin_tau, cos_alpha, sin_alpha = sp.symbols("cos_tau sin_tau cos_alpha sin_alpha")
NUMERIC_PARAMETERS = (*(s for s in d.PARAMETERS if s not in (d.tau, d.alpha)),
                      cos_tau, sin_tau, cos_alpha, sin_alpha)
_ANGLES = {
    sp.cos(d.tau): cos_tau,
    sp.sin(d.tau): sin_tau,
    sp.cos(d.alpha): cos_alpha,
    sp.sin(d.alpha): sin_alpha,
}


#: SI unit of every entry of the numeric parameter vector and of the state ("1":
#: dimensionless). The generated module carries them as PARAMETER_UNITS and
#: STATE_UNITS; :func:`generate` refuses a symbol without one.
UNITS: dict[sp.Symbol, str] = {
    d.M1: "kg", d.L1: "m", d.xi1: "m", d.J1: "kg m^2",
    d.M2: "kg", d.xi2: "m", d.Jx2: "kg m^2", d.Jy2: "kg m^2", d.Jz2: "kg m^2",
    d.g: "m/s^2",
    cos_tau: "1", sin_tau: "1", cos_alpha: "1", sin_alpha: "1",
    d.theta: "rad", d.phi: "rad", d.theta_d: "rad/s", d.phi_d: "rad/s",
    d.b1: "N m s/rad", d.b2: "N m s/rad", d.Fc1: "N m", d.Fc2: "N m",
    d.vs1: "rad/s", d.vs2: "rad/s",
}
#: Names of the state components and of the parameters, in the order of y and p.
STATE_NAMES = tuple(str(s) for s in _STATE)
PARAMETER_NAMES = tuple(str(s) for s in NUMERIC_PARAMETERS)
#: The forces block: its parameters follow the model's in p, from this index on. The
#: free pendulum's functions read none of them (its p ends before the block).
FORCE_PARAMETER_NAMES = d.FORCE_PARAMETER_NAMES
FORCES_OFFSET = len(PARAMETER_NAMES)


def index_name(parameter: str) -> str:
    """The name of the generated constant that holds the index of ``parameter`` in
    the parameter vector: ``IDX_`` and the name as it is (``IDX_J_G1``, ``IDX_xi1``)."""
    return f"IDX_{parameter}"


def force_index_name(parameter: str) -> str:
    """The generated constant of the index of a forces parameter in the extended
    parameter vector: ``FIDX_`` and the name (``FIDX_b1``)."""
    return f"FIDX_{parameter}"


def _tables() -> list[str]:
    """STATE, PARAMETERS, their units and one index constant per parameter."""
    missing = [str(s) for s in (*_STATE, *NUMERIC_PARAMETERS, *d.FORCE_PARAMETERS)
               if s not in UNITS]
    if missing:
        raise AssertionError(f"no unit given for {', '.join(missing)}")
    if len(set(PARAMETER_NAMES)) != len(PARAMETER_NAMES):
        raise AssertionError("parameter names must be distinct")

    def mapping(symbols: tuple[sp.Symbol, ...]) -> list[str]:
        return ["MappingProxyType({",
                *[f"    {str(s)!r}: {UNITS[s]!r}," for s in symbols],
                "})"]

    state_units = mapping(_STATE)
    parameter_units = mapping(NUMERIC_PARAMETERS)
    force_units = mapping(d.FORCE_PARAMETERS)
    return [
        "#: Names of the state components, in the order of y.",
        f"STATE = {STATE_NAMES!r}",
        "#: SI unit of every state component.",
        f"STATE_UNITS = {state_units[0]}",
        *state_units[1:],
        "#: Names of the parameters, in the order of the parameter vector p.",
        f"PARAMETERS = {PARAMETER_NAMES!r}",
        '#: SI unit of every parameter ("1": dimensionless).',
        f"PARAMETER_UNITS = {parameter_units[0]}",
        *parameter_units[1:],
        "",
        "# Index of every parameter in p: PARAMETERS[IDX_name] == name.",
        *[f"{index_name(n)} = {i}" for i, n in enumerate(PARAMETER_NAMES)],
        "",
        "#: Names of the parameters of the forces on the joints (friction), the block of",
        "#: p that follows PARAMETERS where forces act (model.forces); the free",
        "#: pendulum's p ends before it.",
        f"FORCE_PARAMETERS = {FORCE_PARAMETER_NAMES!r}",
        "#: SI unit of every forces parameter.",
        f"FORCE_PARAMETER_UNITS = {force_units[0]}",
        *force_units[1:],
        "#: Index in p of the first forces parameter (the length of PARAMETERS).",
        f"FORCES_OFFSET = {FORCES_OFFSET}",
        "# Index of every forces parameter in the extended p:",
        "# FORCE_PARAMETERS[FIDX_name - FORCES_OFFSET] == name.",
        *[f"{force_index_name(n)} = {FORCES_OFFSET + i}"
          for i, n in enumerate(FORCE_PARAMETER_NAMES)],
    ]


def numeric(e: sp.Expr | sp.Matrix) -> sp.Expr | sp.Matrix:
    """An expression in the symbols of the numeric parameter vector."""
    return e.subs(_ANGLES)


#: theta enters the dynamics only through gravity on a tilted axis, always with the
#: factor sin(tilt). Where that holds for every output of a function, the generated
#: code takes sin(theta), cos(theta) from these symbols, evaluated only when
#: sin_tau != 0: with a vertical axis (the paper's, theta cyclic) the two
#: transcendental calls of every right-hand-side evaluation are skipped.
sin_theta, cos_theta = sp.symbols("sin_theta cos_theta")
_THETA = {sp.sin(d.theta): sin_theta, sp.cos(d.theta): cos_theta}
THETA_PROLOGUE = (
    "if sin_tau != 0.0:",
    "    sin_theta = math.sin(theta)",
    "    cos_theta = math.cos(theta)",
    "else:  # vertical axis: every term in theta carries the factor sin_tau = 0",
    "    sin_theta = 0.0",
    "    cos_theta = 1.0",
)


def theta_through_tilt(exprs: list[sp.Expr]) -> list[sp.Expr] | None:
    """``exprs`` with sin/cos(theta) as :data:`sin_theta`/:data:`cos_theta`, if
    theta enters only in terms with the factor sin_tau (checked); else None."""
    out = [sp.expand(e).subs(_THETA) for e in exprs]
    if any(e.has(d.theta) for e in out):
        return None
    if not any(e.has(sin_theta) or e.has(cos_theta) for e in out):
        return None
    if any(e.subs(sin_tau, 0).has(sin_theta, cos_theta) for e in out):
        return None
    return out


def _unpack(names: list[str], source: str, indent: str = "    ") -> list[str]:
    return [f"{indent}{n} = {source}[{i}]" for i, n in enumerate(names)]


#: The specialised equations: the geometry substituted exactly into the family. Each
#: holds for every inertia model (the paper's eq. 7 is the parameter substitution
#: J_x2 = J_y2 = 0 in p, which a specialised form keeps as parameters).
#: "vertical": the paper's pendulum, fixed axis vertical (tilt 0: cos_tau = 1,
#: sin_tau = 0) and joint axes perpendicular (axis_angle 90 degrees: cos_alpha = 0,
#: sin_alpha = 1). "planar": the plane double pendulum, fixed axis horizontal (tilt
#: 90 degrees: cos_tau = 0, sin_tau = 1) and joint axes parallel (axis_angle 0:
#: cos_alpha = 1, sin_alpha = 0).
GEOMETRIES: dict[str, dict[sp.Symbol, int]] = {
    "vertical": {cos_tau: 1, sin_tau: 0, cos_alpha: 0, sin_alpha: 1},
    "planar": {cos_tau: 0, sin_tau: 1, cos_alpha: 1, sin_alpha: 0},
}


def accepted_values(symbol: sp.Symbol, exact: int) -> tuple[float, ...]:
    """The entries of p for which the cosine or sine ``symbol`` of a specialised
    geometry is ``exact``.

    1 and 0 exactly, and for a cosine 0 also ``math.cos(math.pi / 2)`` = 6.1e-17, the
    cosine of the double nearest pi/2 that PendulumParams computes from 90 degrees
    (the rounding of the angle, not another geometry; sin(pi/2) rounds to 1, and the
    angles 0 give sines of 0 exactly).
    """
    import math

    if exact or symbol not in (cos_tau, cos_alpha):
        return (float(exact),)
    return (0.0, math.cos(math.pi / 2))


#: Generators of the state dependence: a specialised expression is regrouped as a
#: polynomial in these, with coefficients in the parameters only (factored).
_STATE_ATOMS = (sp.sin(d.phi), sp.cos(d.phi), sp.sin(d.theta), sp.cos(d.theta),
                d.theta_d, d.phi_d)


def _by_state_monomials(e: sp.Expr) -> sp.Expr:
    poly = sp.Poly(sp.expand(e), *_STATE_ATOMS)
    return sp.Add(*[sp.factor(coef) * sp.Mul(*[g**k for g, k in zip(_STATE_ATOMS, mon,
                                                                   strict=True)])
                    for mon, coef in poly.terms()])


def _collected(e: sp.Expr) -> sp.Expr:
    return sp.collect(sp.expand(e), [*_STATE_ATOMS[:2], *_STATE_ATOMS[4:], *_STATE_ATOMS[2:4]])


def _cse(exprs: list[sp.Expr]) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
    return temps, list(reduced)


def _operations(temps: list[tuple[sp.Symbol, sp.Expr]], reduced: list[sp.Expr]) -> int:
    return sum(sp.count_ops(e) for _, e in temps) + sum(sp.count_ops(e) for e in reduced)


def _specialised_cse(exprs: list[sp.Expr]) -> tuple[list[tuple[sp.Symbol, sp.Expr]],
                                                      list[sp.Expr]]:
    """The fewest operations of three groupings (as derived, collected in the state,
    by state monomials with factored coefficients), each then CSE'd. Deterministic."""
    forms = [_cse([sp.expand(e) for e in exprs]),
             _cse([_collected(e) for e in exprs]),
             _cse([_by_state_monomials(e) for e in exprs])]
    return min(forms, key=lambda f: _operations(*f))


def _body(outputs: list[tuple[str, sp.Expr]], indent: str = "    ",
          geometry: str | None = None) -> list[str]:
    """Common-subexpression-eliminated assignments of ``outputs``.

    With ``geometry`` (a key of :data:`GEOMETRIES`), its cosines and sines are
    substituted exactly: straight-line code, no branch."""
    names = [n for n, _ in outputs]
    exprs = [numeric(e) for _, e in outputs]
    lines = []
    if geometry is not None:
        exprs = [e.subs(GEOMETRIES[geometry]) for e in exprs]
        if any(e.has(cos_tau, sin_tau, cos_alpha, sin_alpha) for e in exprs):
            raise AssertionError(f"geometry {geometry!r} left an angle in the equations")
        temps, reduced = _specialised_cse(exprs)
    else:
        substituted = theta_through_tilt(exprs)
        if substituted is not None:
            exprs = substituted
            lines += [f"{indent}{line}" for line in THETA_PROLOGUE]
        temps, reduced = _cse(exprs)
    lines += [f"{indent}{sym} = {sp.pycode(e, fully_qualified_modules=True)}" for sym, e in temps]
    lines += [
        f"{indent}{n} = {sp.pycode(e, fully_qualified_modules=True)}"
        for n, e in zip(names, reduced, strict=True)
    ]
    return lines


def _params(geometry: str | None = None) -> list[str]:
    """Unpack p; a specialised form reads no cosine or sine of the geometry."""
    if geometry is None:
        return _unpack(list(PARAMETER_NAMES), "p")
    angles = {str(s) for s in GEOMETRIES[geometry]}
    return [f"    {n} = p[{i}]" for i, n in enumerate(PARAMETER_NAMES) if n not in angles]


def _state(names: tuple[sp.Symbol, ...] = _STATE) -> list[str]:
    return _unpack([str(s) for s in names], "y")


def _force_params() -> list[str]:
    return [f"    {n} = p[{force_index_name(n)}]" for n in FORCE_PARAMETER_NAMES]


def _forces(eq: d.Equations) -> list[str]:
    """The generalised forces of the joints, the power their friction dissipates and
    the derivative of each with respect to its rate (for linearisations)."""
    Q = eq.Q_joints
    rates = (d.theta_d, d.phi_d)
    dQ = [sp.diff(Q[k], rates[k]) for k in range(2)]
    if any(sp.diff(Q[k], rates[1 - k]) != 0 or Q[k].has(d.theta, d.phi) for k in range(2)):
        raise AssertionError("each joint's force is expected to depend on its own rate only")
    return [
        "",
        "",
        "def joint_forces(y, p, u1, u2):",
        '    """Generalised forces (Q_theta, Q_phi) of the joints [N m]: the applied',
        "    torques u1, u2 less viscous and smoothed Coulomb friction, M q'' = f + Q.",
        '    Reads the forces block of p (FIDX_*)."""',
        *_force_params(),
        *_state(),
        *_body([("Q0", Q[0]), ("Q1", Q[1])]),
        "    return Q0, Q1",
        "",
        "",
        "def dissipation(y, p):",
        '    """Power dissipated by the friction of the joints [W] (>= 0):',
        '    dE/dt = u1 theta_dot + u2 phi_dot - dissipation."""',
        *_force_params(),
        *_state(),
        *_body([("D", eq.dissipation)]),
        "    return D",
        "",
        "",
        "def joint_forces_rates(y, p):",
        '    """(dQ_theta/dtheta_dot, dQ_phi/dphi_dot) [N m s/rad]: the friction\'s',
        '    damping about the state (each joint\'s force depends on its own rate only)."""',
        *_force_params(),
        *_state(),
        *_body([("d0", dQ[0]), ("d1", dQ[1])]),
        "    return d0, d1",
    ]


def _rhs_lines(M: sp.Matrix, f: sp.Matrix, geometry: str | None = None) -> list[str]:
    suffix = f"_{geometry}" if geometry else ""
    doc = ('    """dy/dt into ``out``: (theta_dot, phi_dot, theta_ddot, phi_ddot)."""'
           if geometry is None else
           f'    """:func:`rhs` with the geometry {geometry!r} substituted exactly '
           '(SPECIALISED)."""')
    return [
        f"def rhs{suffix}(t, y, p, out):",
        doc,
        *_params(geometry),
        *_state(),
        *_body([("a", M[0, 0]), ("b", M[0, 1]), ("c", M[1, 1]), ("f0", f[0]), ("f1", f[1])],
               geometry=geometry),
        "    det = a * c - b * b",
        "    out[0] = theta_dot",
        "    out[1] = phi_dot",
        "    out[2] = (c * f0 - b * f1) / det",
        "    out[3] = (a * f1 - b * f0) / det",
    ]


def _jac_lines(M: sp.Matrix, f: sp.Matrix, dM: sp.Matrix, df: sp.Matrix,
               geometry: str | None = None) -> list[str]:
    suffix = f"_{geometry}" if geometry else ""
    doc = (['    """d(rhs)/dy into the 4x4 array ``out``:',
            "    d qdd / dy = M^-1 (df/dy - dM/dy qdd).\"\"\""]
           if geometry is None else
           [f'    """:func:`jac` with the geometry {geometry!r} substituted exactly '
            '(SPECIALISED)."""'])
    return [
        f"def jac{suffix}(t, y, p, out):",
        *doc,
        *_params(geometry),
        *_state(),
        *_body(
            [("a", M[0, 0]), ("b", M[0, 1]), ("c", M[1, 1]), ("f0", f[0]), ("f1", f[1]),
             ("da", dM[0, 0]), ("db", dM[0, 1]), ("dc", dM[1, 1])]
            + [(f"df{i}{k}", df[i, k]) for i in range(2) for k in range(4)],
            geometry=geometry,
        ),
        "    det = a * c - b * b",
        "    u0 = (c * f0 - b * f1) / det",
        "    u1 = (a * f1 - b * f0) / det",
        "    for k in range(4):",
        "        for j in range(4):",
        "            out[k, j] = 0.0",
        "    out[0, 2] = 1.0",
        "    out[1, 3] = 1.0",
        "    g01 = df01 - (da * u0 + db * u1)",
        "    g11 = df11 - (db * u0 + dc * u1)",
        *[
            line
            for j, (g0, g1) in enumerate(
                [("df00", "df10"), ("g01", "g11"), ("df02", "df12"), ("df03", "df13")]
            )
            for line in (
                f"    out[2, {j}] = (c * {g0} - b * {g1}) / det",
                f"    out[3, {j}] = (a * {g1} - b * {g0}) / det",
            )
        ],
    ]


def _specialised_table() -> list[str]:
    """SPECIALISED: for each geometry, the entries of p (index, accepted values)."""
    lines = [
        "",
        "",
        "#: The specialised equations rhs_<name>, jac_<name>: for each name, the entries",
        "#: of p as (index, accepted values) for which they equal rhs, jac to rounding",
        "#: (model.compiled chooses them when every entry is one of its values exactly).",
        "SPECIALISED = MappingProxyType({",
    ]
    for geometry, subs in GEOMETRIES.items():
        entries = ", ".join(f"({index_name(str(sym))}, {accepted_values(sym, v)!r})"
                            for sym, v in subs.items())
        lines.append(f"    {geometry!r}: ({entries}),")
    return [*lines, "})"]


def generate() -> str:
    eq = d.derive()
    M, f = eq.M, eq.f
    if M.has(d.theta) or M.has(d.theta_d) or M.has(d.phi_d):
        raise AssertionError("the mass matrix is expected to depend on phi only")
    a, b, c = sp.symbols("a b c")
    f0, f1 = sp.symbols("f0 f1")
    dM = M.diff(d.phi)
    df = f.jacobian(sp.Matrix(_STATE))
    E = eq.T + eq.V
    out: list[str] = [
        '"""Equations of motion of the two-joint pendulum family.',
        "",
        "GENERATED by ``python -m spatial_pendulum.symbolic.codegen`` from",
        "``spatial_pendulum.symbolic.derive``; do not edit. Plain Python on ``math`` so",
        "that numba compiles it (``spatial_pendulum.model.compiled``) and sympy stays off the",
        "simulation path.",
        "",
        f"State y = ({', '.join(STATE_NAMES)}); parameter vector p in the order of",
        "PARAMETERS; M(phi) q'' = f(q, q').",
        '"""',
        "",
        "import math",
        "from types import MappingProxyType",
        "",
        *_tables(),
        "",
        "",
        "def mass_matrix(phi, p):",
        '    """Entries (M00, M01, M11) of the symmetric mass matrix M(phi)."""',
        *_params(),
        *_body([("a", M[0, 0]), ("b", M[0, 1]), ("c", M[1, 1])]),
        "    return a, b, c",
        "",
        "",
        *_rhs_lines(M, f),
        "",
        "",
        *_jac_lines(M, f, dM, df),
        *[line for geometry in GEOMETRIES
          for line in ("", "", *_rhs_lines(M, f, geometry), "", "",
                       *_jac_lines(M, f, dM, df, geometry))],
        *_specialised_table(),
        "",
        "",
        "def energy(y, p):",
        '    """Total energy T + V [J]; V = 0 with both centres of mass at the height of O1."""',
        *_params(),
        *_state(),
        *_body([("E", E)]),
        "    return E",
        "",
        "",
        "def potential(y, p):",
        '    """Potential energy V [J]."""',
        *_params(),
        *_state(),
        *_body([("V", eq.V)]),
        "    return V",
        "",
        "",
        "def p_theta(y, p):",
        '    """Generalised momentum dT/d(theta_dot) [kg m^2/s]."""',
        *_params(),
        *_state(),
        *_body([("P", eq.p[0])]),
        "    return P",
        "",
        "",
        "def kinematics(y, p, out):",
        '    """Rows of the 4x3 ``out``: O2, G1, G2 and the unit vector x2 along rod 2,',
        '    in the fixed frame [m]."""',
        *_params(),
        *_state(),
        *_body(
            [(f"o{i}", eq.r_O2[i]) for i in range(3)]
            + [(f"g1{i}", eq.r_G1[i]) for i in range(3)]
            + [(f"g2{i}", eq.r_G2[i]) for i in range(3)]
            + [(f"e{i}", ((eq.r_G2 - eq.r_O2) / d.xi2)[i].simplify()) for i in range(3)]
        ),
        *[f"    out[0, {i}] = o{i}" for i in range(3)],
        *[f"    out[1, {i}] = g1{i}" for i in range(3)],
        *[f"    out[2, {i}] = g2{i}" for i in range(3)],
        *[f"    out[3, {i}] = e{i}" for i in range(3)],
        *_forces(eq),
        "",
    ]
    del a, b, c, f0, f1
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    return generator_main(TARGET, lambda _current: generate(),
                          "python -m spatial_pendulum.symbolic.codegen",
                          __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    sys.exit(main())
