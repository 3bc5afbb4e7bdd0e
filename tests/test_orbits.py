"""Periodic orbits, their multipliers, families and bifurcations (spatial_pendulum.orbits),
against references that are not the package's output: the linear frequencies of
analysis.linear, the exact reduction's quadrature (analysis/exact.py), scipy's
DOP853 on the model's right-hand side (the return over a period, and the monodromy
by central differences of its flows), and the theory of Hamiltonian multipliers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from spatial_pendulum.analysis import exact
from spatial_pendulum.analysis.linear import linearize
from spatial_pendulum.errors import ParameterError, RunFailed
from spatial_pendulum.io.cases import PRESETS, paper_config
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.orbits import (
    BRANCH_POINT,
    FOLD,
    PERIOD_DOUBLING,
    Energy,
    Family,
    PeriodicOrbit,
    continue_energy,
    continue_parameter,
    normal_mode_families,
    normal_mode_guess,
    orbit_at_energy,
    pendulum_builder,
    periodic_orbit,
    switch_branch,
)
from spatial_pendulum.orbits.shooting import MAX_ITER, MAX_SEGMENTS, STABILITY_TOL


def _model(preset: str) -> Model:
    return PRESETS[preset].config().model()


def _flow(model: Model, y0, t: float) -> np.ndarray:
    """scipy's DOP853 at rtol 1e-13 on the model's right-hand side: an engine
    independent of the package's solvers and of its tangent dynamics."""
    sol = solve_ivp(lambda _t, y: model.acceleration(y), (0.0, t), np.array(y0, float),
                    method="DOP853", rtol=1e-13, atol=1e-13)
    assert sol.success
    return sol.y[:, -1]


def _monodromy_fd(model: Model, orbit: PeriodicOrbit, h: float = 1e-5) -> np.ndarray:
    """The monodromy by central differences of scipy's flows: error O(h^2 abs(phi''')) +
    O(1e-13 / h), about 1e-8 for h = 1e-5."""
    return _jacobian_fd(model, orbit.state, orbit.period, h)


def _jacobian_fd(model: Model, y0, t: float, h: float = 1e-5) -> np.ndarray:
    """D phi_t(y0) by central differences of scipy's flows (as _monodromy_fd)."""
    M = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        M[:, j] = (_flow(model, np.asarray(y0) + e, t)
                   - _flow(model, np.asarray(y0) - e, t)) / (2 * h)
    return M


def _orbit(model: Model, mode: int, dE: float, **kw) -> PeriodicOrbit:
    """The normal mode's orbit dE above the equilibrium: from the linear guess at
    small dE, else continued there from 0.1 J."""
    energy = Energy.of_model(model)
    if dE <= 1.0:
        y0, T = normal_mode_guess(model, mode, dE)
        return periodic_orbit(model.system(), y0, T, energy=energy, **kw)
    ref = linearize(model).equilibrium.potential
    start = _orbit(model, mode, 0.1)
    family = continue_energy(model.system(), start, energy=energy, energy_max=ref + dE,
                             step=0.05, step_max=0.3)
    return orbit_at_energy(model.system(), family, ref + dE, energy=energy, **kw)


# ---------------------------------------------------------------- small amplitudes
@pytest.mark.parametrize("preset", ["double-physical", "tilted"])
@pytest.mark.parametrize("mode", [0, 1])
def test_small_amplitude_periods_are_the_linear_ones(preset, mode):
    """T(E) = T0 (1 + c A^2 + O(A^4)), A the largest joint angle's amplitude (the
    mode's M-orthonormal coordinate sqrt(2 dE) / omega times the mode shape's
    largest entry): the nonlinear terms of the equations are trigonometric in the
    angles (sin A = A (1 - A^2 / 6), cos phi in the mass matrix), of order A^2
    relative with coefficients below 1 (the simple pendulum's is 1/16), so
    abs(T - T0) / T0 <= A^2 at small A. The mechanism: the shift is linear in dE
    (quadrupling dE quadruples it, to O(a^2) relative)."""
    model = _model(preset)
    lin = linearize(model)
    omega = float(lin.frequencies[mode])
    T0 = 2 * math.pi / omega
    shifts = []
    for dE in (1e-6, 4e-6):
        orbit = _orbit(model, mode, dE)
        # the largest joint angle's amplitude [rad]
        A = math.sqrt(2 * dE) / omega * float(np.abs(lin.mode_shapes[:, mode]).max())
        assert abs(orbit.period - T0) / T0 <= A * A
        assert orbit.energy == pytest.approx(lin.equilibrium.potential + dE, abs=1e-12)
        shifts.append(orbit.period - T0)
    # the shifts are ~1e-7 relative, the shooting's errors ~1e-12: a ratio to 1e-3
    assert shifts[1] / shifts[0] == pytest.approx(4.0, rel=1e-3)


# ---------------------------------------------------------------- the vertical axis
@pytest.mark.parametrize("dE", [0.2, 2.0, 8.0])
def test_vertical_axis_periods_are_the_exact_quadrature(dE):
    """The seed (vertical fixed axis): the orbits through a state at rest have
    p_theta = 0, and theta returns with phi (its advance is minus the integral of
    B/A dphi over a closed path in phi: 0), so they are periodic with the period of
    the reduced motion, the exact reduction's quadrature (accurate to rounding).
    Theta's shift is a symmetry the phase condition leaves: the minimum-norm Newton
    steps cope with the extra singular direction."""
    model = paper_config().model()
    lin = linearize(model)
    mode = lin.kinds.index("oscillatory")
    orbit = _orbit(model, mode, dE)
    # the shooting's state lies at a turning point (phi_dot ~ 1e-14): the
    # reduction takes it as that turning point (analysis.exact.TURNING_ATOL)
    reference = exact.orbit(model, orbit.state)
    assert reference.motion == "libration"
    assert model.p_theta(orbit.state) == pytest.approx(0.0, abs=1e-12)
    assert orbit.period == pytest.approx(reference.period, rel=1e-10, abs=0)
    # theta cyclic and p_theta conserved: all four multipliers at 1 (two Jordan
    # blocks: within sqrt of the monodromy's error, about 1e-6)
    assert np.abs(orbit.multipliers - 1.0).max() < 1e-5


# ---------------------------------------------------------------- the return
@pytest.mark.parametrize(("preset", "mode", "dE"),
                         [("double-physical", 0, 3.0), ("double-physical", 1, 12.0),
                          ("tilted", 0, 2.0), ("tilted", 1, 5.0)])
def test_an_orbit_returns_to_itself_over_its_period(preset, mode, dE):
    """scipy's DOP853 at rtol 1e-13 (its own error over a period about 1e-12) brings
    the state back to itself within 1e-10; a period wrong by 1e-6 relative misses
    by more than 1e-7 (the field's speed is of order 1), so the period is pinned."""
    model = _model(preset)
    orbit = _orbit(model, mode, dE)
    assert orbit.residual < 1e-10
    assert np.abs(_flow(model, orbit.state, orbit.period) - orbit.state).max() < 1e-10
    off = np.abs(_flow(model, orbit.state, orbit.period * (1 + 1e-6)) - orbit.state).max()
    assert off > 1e-7


# ---------------------------------------------------------------- multipliers
@pytest.mark.parametrize(("mode", "dE", "stable"), [(0, 3.0, True), (1, 12.0, False)])
def test_multipliers_come_in_reciprocal_pairs_and_two_are_one(mode, dE, stable):
    """The monodromy of a Hamiltonian orbit is symplectic (in canonical coordinates;
    the multipliers do not depend on them): mu and 1/mu pair up, det = 1, and the
    field and the energy's gradient give the pair at 1 (a Jordan block, so computed
    within sqrt(eps_M) ~ 1e-6 of 1, eps_M ~ 1e-12 the monodromy's error). The
    reference: the monodromy by central differences of scipy's flows (error ~1e-8),
    whose trace matches the package's."""
    model = _model("double-physical")
    orbit = _orbit(model, mode, dE)
    mu = orbit.multipliers
    near_one = np.abs(mu - 1.0) < 1e-5
    assert near_one.sum() == 2
    pair = mu[~near_one]
    assert abs(pair[0] * pair[1] - 1.0) < 1e-9 * max(1.0, float(np.abs(pair).max()))
    assert orbit.monodromy is not None
    assert abs(np.linalg.det(orbit.monodromy) - 1.0) < 1e-9 * np.abs(pair).max() ** 2
    assert orbit.stable is stable
    if stable:
        assert np.abs(np.abs(pair) - 1.0).max() < 1e-9
    else:
        assert np.abs(pair).max() > 1 + 100 * STABILITY_TOL
    M_fd = _monodromy_fd(model, orbit)
    assert orbit.trace == pytest.approx(np.trace(M_fd) - 2.0, abs=1e-6 * np.abs(M_fd).max())


# ---------------------------------------------------------------- a period doubling
def test_period_doubling_on_the_plane_double_pendulum_and_its_family():
    """The in-phase family of the plane double pendulum with point masses (tilt 90
    deg, axis angle 0): its nontrivial pair passes through -1 near 6.62 J above the
    hanging state. Located: the trace of scipy's central-difference monodromy there
    is -2 (the pair at -1) to its own error. Switched: the new family has period
    2 T at the bifurcation, and its orbits are not the old ones run twice (half its
    period does not bring them back) while its full period does (scipy, 1e-9)."""
    model = _model("double-mathematical")
    energy = Energy.of_model(model)
    system = model.system()
    ref = linearize(model).equilibrium.potential
    first = _orbit(model, 0, 1.0)
    family = continue_energy(system, first, energy=energy, energy_max=ref + 8.0, step=0.03,
                             step_max=0.1)
    doublings = [b for b in family.bifurcations if b.kind is PERIOD_DOUBLING]
    assert len(doublings) == 1
    pd = doublings[0]
    E_pd = pd.orbit.energy - ref
    assert 6.0 < E_pd < 7.2
    # it lies between the points of its index, where the trace is above -2
    i = pd.index
    assert family.orbits[i].energy <= pd.orbit.energy <= family.orbits[i + 1].energy
    assert family.orbits[i].trace > -2 and family.orbits[i + 1].trace > -2
    s_fd = np.trace(_monodromy_fd(model, pd.orbit)) - 2.0
    assert s_fd == pytest.approx(-2.0, abs=1e-6)
    # the multipliers there: a pair at -1 (a double one: within sqrt of the error)
    assert np.sort(np.abs(pd.orbit.multipliers + 1.0))[:2].max() < 1e-4

    new = switch_branch(system, pd, energy=energy, amplitude=1e-2)
    assert new.period == pytest.approx(2 * pd.orbit.period, rel=1e-5)
    branch = continue_energy(system, new, energy=energy, energy_max=ref + E_pd + 1.0,
                             step=0.03, step_max=0.1, segments=2, max_points=60)
    assert branch.stop == "energy_max"
    last = branch.orbits[-1]
    assert last.energy - ref == pytest.approx(E_pd + 1.0, rel=0, abs=1e-10)
    assert np.abs(_flow(model, last.state, last.period) - last.state).max() < 1e-9
    half = np.abs(_flow(model, last.state, last.period / 2) - last.state).max()
    assert half > 1e-2
    # the periods leave 2 T continuously
    periods = branch.periods
    assert np.abs(np.diff(periods)).max() < 0.01 * periods[0]


def test_a_branch_point_on_the_antiphase_family_is_a_sign_change_of_s_minus_2():
    """The anti-phase family of the plane double pendulum with rods turns unstable
    where its nontrivial pair meets +1 (s crosses 2) near 8 J: located with s = 2
    to the location's tolerance, the energy still increasing there (a branch point,
    not a fold); the points on either side read s < 2 and s > 2."""
    model = _model("double-physical")
    families = normal_mode_families(model, 10.0, step=0.05, step_max=0.3)
    assert [f.name for f in families] == ["mode 0", "mode 1"]
    bps = [b for b in families[1].bifurcations if b.kind is BRANCH_POINT]
    assert len(bps) == 1
    b = bps[0]
    # At a branch point the shooting Jacobian is singular (its null space is two-
    # dimensional), so the corrector fixes the orbit along the second null direction
    # only to about sqrt(tol) = 3e-6 of the state, and s = trace - 2, whose slope
    # there is O(10) per unit of state, to about 1e-5 .. 1e-4 after the secant's
    # stop on the bracket's width: measured 2.1e-5 on the locked versions and 1.8e-4
    # on the oldest (make test-oldest). 1e-3 bounds both; the neighbours read s - 2 =
    # -0.41 and +0.97, so a location that stopped short misses by far more, and the
    # sign change is checked on them below.
    assert b.orbit.trace == pytest.approx(2.0, abs=1e-3)
    assert families[1].orbits[b.index].trace < 2 < families[1].orbits[b.index + 1].trace
    assert not families[1].orbits[-1].stable


def test_the_in_phase_period_doublings_of_the_rods_are_tangencies_of_s_at_minus_2():
    """The rods' in-phase family (examples/double_pendulum_rods.toml, mode 0) meets
    s = -2 at 12.11 and 16.88 J without s changing sign: a passage of its pair
    through -1 along the unit circle, not a narrow unstable window. Why: its orbits
    have the half-period symmetry x(t + T/2) = -x(t) (q -> -q maps the pendulum onto
    itself), so with S = -I (symplectic, commuting with the flow) the monodromy is
    M = Q^2, Q = S D phi_{T/2}. Q's trivial pair is (1, 1) too (Q f = f), so with q =
    trace(Q) - 2 the trace of Q's nontrivial block, trace(M) - 2 = q^2 - 2:
    s + 2 = q^2 >= 0 exactly, and M's pair is at -1 where q crosses 0 (Q's at
    +-i), generically and transversally. Checked with scipy's DOP853 (rtol 1e-13)
    central-difference Jacobians over T and T/2 (error ~1e-8 an entry, so 1e-7 on
    traces) at the located orbits and 0.01 J either side: the symmetry to 1e-10,
    s + 2 = q^2 to 1e-7, s >= -2 - 1e-7, q of opposite signs on the two sides (0.01
    J from the bifurcation abs(q) ~ 1e-3, far above its error) and every orbit
    stable (its pair on the unit circle)."""
    from spatial_pendulum.io.config import load_config

    root = Path(__file__).resolve().parents[1]
    model = load_config(root / "examples" / "double_pendulum_rods.toml").model()
    energy = Energy.of_model(model)
    system = model.system()
    ref = linearize(model).equilibrium.potential
    (mode0, _) = normal_mode_families(model, 17.5)
    pds = [b for b in mode0.bifurcations if b.kind is PERIOD_DOUBLING]
    assert [round(b.orbit.energy - ref, 1) for b in pds] == [12.1, 16.9]
    assert all(o.stable for o in mode0.orbits)
    for pd in pds:
        qs = []
        for dE in (-0.01, 0.0, 0.01):
            o = pd.orbit if dE == 0 else periodic_orbit(
                system, pd.orbit.state, pd.orbit.period, energy=energy,
                energy_level=pd.orbit.energy + dE)
            half = _flow(model, o.state, o.period / 2)
            assert np.abs(half + o.state).max() < 1e-10
            s_fd = np.trace(_monodromy_fd(model, o)) - 2.0
            q = -np.trace(_jacobian_fd(model, o.state, o.period / 2)) - 2.0
            assert s_fd + 2.0 == pytest.approx(q * q, abs=1e-7)
            assert s_fd >= -2.0 - 1e-7
            assert o.stable and np.abs(np.abs(o.multipliers) - 1.0).max() < 1e-6
            qs.append(q)
        assert qs[0] * qs[2] < 0 and min(abs(qs[0]), abs(qs[2])) > 1e-4
        assert abs(qs[1]) < 1e-5  # the located orbit: s + 2 < 1e-10, q ~ 1e-5 or less


# ---------------------------------------------------------------- energy_max
@pytest.mark.parametrize("e_max", [0.5, 1.0])
def test_a_family_ends_at_energy_max_and_not_beyond(e_max):
    """The step that passes energy_max is replaced by the family's member at
    energy_max: the last orbit's energy, by the independent formula of
    tests/helpers.py (T + V from the rotation matrices), is energy_max to the
    corrector's energy residual (10 tol = 1e-10 J) plus the formulas' rounding
    (1e-13 J); every orbit before lies below it (at energy_max and none one
    past); the last orbit is periodic under scipy's flow (1e-10) and is the
    member a shooting at energy_max finds from the family's orbit before it (the
    same period to the shootings' tolerances: dT/dE ~ 0.1 s/J times 1e-10 J)."""
    from helpers import independent_energy_p_theta

    model = _model("double-physical")
    energy = Energy.of_model(model)
    ref = linearize(model).equilibrium.potential
    first = _orbit(model, 0, 0.05)
    fam = continue_energy(model.system(), first, energy=energy, energy_max=ref + e_max,
                          step=0.05, step_max=0.3)
    assert fam.stop == "energy_max"
    states = np.array([o.state for o in fam.orbits])
    E, _ = independent_energy_p_theta(model.params, states)
    assert E[-1] - ref == pytest.approx(e_max, rel=0, abs=1e-10)
    assert np.all(E[:-1] - ref < e_max)
    last = fam.orbits[-1]
    assert np.abs(_flow(model, last.state, last.period) - last.state).max() < 1e-10
    prev = fam.orbits[-2]
    other = periodic_orbit(model.system(), prev.state, prev.period, energy=energy,
                           energy_level=ref + e_max)
    assert other.period == pytest.approx(last.period, rel=1e-9)


# ---------------------------------------------------------------- data
def test_family_to_dict_is_the_issue_json_and_an_orbit_reads_back():
    model = _model("double-physical")
    ref = linearize(model).equilibrium.potential
    families = normal_mode_families(model, 0.5, step=0.05)
    d = families[0].to_dict(ref)
    assert json.loads(json.dumps(d)) == d  # plain JSON data
    assert set(d) == {"name", "points", "bifurcations"}
    p = d["points"][0]
    assert set(p) == {"energy", "period", "state", "multipliers", "stable"}
    assert len(p["state"]) == 4 and len(p["multipliers"]) == 4
    assert all(len(m) == 2 for m in p["multipliers"])
    assert p["energy"] == pytest.approx(1e-3, abs=1e-12)  # the start, J above
    assert d["points"][-1]["energy"] == pytest.approx(0.5, rel=0, abs=1e-10)
    back = PeriodicOrbit.from_dict(families[0].orbits[-1].to_dict())
    assert back.period == families[0].orbits[-1].period
    from spatial_pendulum.simulation.simulate import simulate

    run = simulate(model.params, y0=back.state, t_end=back.period, method="dop853",
                   rtol=1e-12, atol=1e-12)
    assert np.abs(run.y[-1] - back.state).max() < 1e-8


def test_continuation_in_tilt_at_fixed_energy():
    """From the plane double pendulum (tilt 90 deg) towards tilt 80 deg at fixed
    energy: every orbit keeps the energy and returns over its period (scipy)."""
    model = _model("double-physical")
    orbit = _orbit(model, 0, 1.0)
    build = pendulum_builder(model, "tilt")
    fam = continue_parameter(build, orbit, start=math.pi / 2, end=math.radians(80.0),
                             step=0.05)
    assert isinstance(fam, Family) and fam.stop == "end"
    assert fam.parameter[-1] == pytest.approx(math.radians(80.0), abs=1e-15)
    last = fam.orbits[-1]
    assert last.energy == pytest.approx(orbit.energy, abs=1e-10)
    tilted = Model(pendulum_builder_params(model, math.radians(80.0)))
    assert np.abs(_flow(tilted, last.state, last.period) - last.state).max() < 1e-9


def test_a_branch_point_met_in_g_at_fixed_energy_is_the_one_met_in_energy():
    """Gravity scales out: with t' = t sqrt(g / g0) the motion at g is that at g0
    with every energy times g0 / g, so at the fixed absolute energy E = V0 + 7.5 J
    (V0 = -19.62 J the hanging state's at g0 = 9.81) the anti-phase family meets
    its branch point (E_bp above the hanging state at g0, from the continuation in
    energy) where (E - V0 g / g0) g0 / g = E_bp: g* = E g0 / (E_bp + V0), with the
    period T_bp sqrt(g0 / g*). Two different continuations, one law."""
    model = _model("double-physical")
    energy = Energy.of_model(model)
    V0 = linearize(model).equilibrium.potential
    assert V0 == pytest.approx(-2.0 * 9.81, rel=1e-14)
    families = normal_mode_families(model, 8.5)
    (bp,) = [b for b in families[1].bifurcations if b.kind is BRANCH_POINT]
    E_bp = bp.orbit.energy - V0
    start = orbit_at_energy(model.system(), families[1], V0 + 7.5, energy=energy)
    fam = continue_parameter(pendulum_builder(model, "g"), start, start=9.81, end=10.5,
                             step=0.05)
    assert fam.stop == "end"
    (b,) = fam.bifurcations
    g_star = start.energy * 9.81 / (E_bp + V0)
    # both locations hold s = 2 to LOCATE_TOL-ish (1e-5 next to a branch point):
    # E_bp to about 1e-5 J, so g* to about 1e-5 relative
    assert b.kind is BRANCH_POINT
    assert b.parameter == pytest.approx(g_star, rel=1e-4)
    assert fam.parameter[b.index] < b.parameter < fam.parameter[b.index + 1]
    assert b.orbit.period == pytest.approx(bp.orbit.period * math.sqrt(9.81 / g_star),
                                           rel=1e-4)


def test_continuation_in_tilt_passes_the_fold_where_the_family_meets_the_equilibrium():
    """At the fixed energy E = V0(90 deg) + 1 J the in-phase family of the rods
    exists only where the hanging state lies below E: lowering the tilt raises its
    potential V0(tilt) (the axis leans, gravity's share in the swing plane drops),
    the orbits shrink, and at V0(tilt*) = E the family meets the equilibrium and
    comes back out of it on the other side (amplitude a -> -a: the tilt has a
    minimum there, tilt = tilt* + c a^2). The pseudo-arclength continuation passes
    it: the tilt falls, turns at a reported fold and rises again. References from
    analysis.linear, not from the orbits: tilt* solves V0(tilt*) = E (brentq to
    1e-14), and the orbit there has the linear period 2 pi / omega_0(tilt*). The
    fold is located where d tilt / ds = 0 by linear interpolation between two
    points 0.05 apart (an O(ds^2) error in s, so a few 1e-7 rad in the tilt
    through the curvature; 5e-9 measured) and its orbit, a 1e-4 rad amplitude,
    has the linear period to O(a^2) (4e-8 measured)."""
    import dataclasses

    from scipy.optimize import brentq

    model = _model("double-physical")
    orbit = _orbit(model, 0, 1.0)
    fam = continue_parameter(pendulum_builder(model, "tilt"), orbit, start=math.pi / 2,
                             end=math.radians(60.0), step=0.05, max_points=14)

    def lin(tilt):
        return linearize(Model(dataclasses.replace(model.params, tilt=tilt)))

    tilt_star = brentq(lambda t: lin(t).equilibrium.potential - orbit.energy,
                       math.radians(60.0), math.radians(89.0), xtol=1e-14)
    (fold,) = fam.bifurcations
    assert fold.kind is FOLD
    assert fold.parameter == pytest.approx(tilt_star, abs=1e-6)
    assert fold.orbit.period == pytest.approx(2 * math.pi / lin(tilt_star).frequencies[0],
                                              rel=1e-6)
    mu = np.array(fam.parameter)
    i = fold.index
    assert np.all(np.diff(mu[:i + 1]) < 0) and np.all(np.diff(mu[i + 1:]) > 0)
    assert min(mu) > tilt_star and fam.stop == "max_points"  # never reaches 60 deg
    assert len(mu) - i > 3  # passed: the family goes on past the fold
    for o, t in zip(fam.orbits, mu, strict=True):
        assert o.parameter == t
        assert o.energy == pytest.approx(orbit.energy, abs=1e-9)
    last = fam.orbits[-1]
    tilted = Model(dataclasses.replace(model.params, tilt=float(mu[-1])))
    assert np.abs(_flow(tilted, last.state, last.period) - last.state).max() < 1e-9


def test_switching_branch_at_a_branch_point_met_in_g():
    """The anti-phase family's branch point met in g at a fixed energy (the test
    above): past it the old family is unstable (s > 2). switch_branch returns an
    orbit of the other family through it, at the same energy, on the stable side:
    the new family is born at the branch point as a pitchfork in g (g - g* of the
    order of the amplitude squared). Checked with scipy: the new orbit returns over
    its period under the flow of the model at its g (1e-9), its energy by the
    formula of tests/helpers.py is the fixed one (1e-9 J), and by the
    central-difference monodromies (error 1e-7 on s) it has s < 2 while the old
    family's member at the same g and energy (a shooting from the bifurcation's
    orbit) has s > 2: two different orbits. The new family continues in g at that
    energy."""
    import dataclasses

    from helpers import independent_energy_p_theta

    model = _model("double-physical")
    energy = Energy.of_model(model)
    V0 = linearize(model).equilibrium.potential
    families = normal_mode_families(model, 8.5)
    start = orbit_at_energy(model.system(), families[1], V0 + 7.5, energy=energy)
    build = pendulum_builder(model, "g")
    fam = continue_parameter(build, start, start=9.81, end=10.5, step=0.05)
    (b,) = fam.bifurcations
    assert b.kind is BRANCH_POINT
    system, en = build(b.parameter)
    new = switch_branch(system, b, energy=en, amplitude=1e-2)
    g_new = new.parameter
    assert g_new is not None and 0 < abs(g_new - b.parameter) < 1e-3
    at = Model(dataclasses.replace(model.params, g=g_new))
    assert np.abs(_flow(at, new.state, new.period) - new.state).max() < 1e-9
    E_new, _ = independent_energy_p_theta(at.params, new.state)
    assert E_new[0] == pytest.approx(start.energy, abs=1e-9)
    old = periodic_orbit(at.system(), b.orbit.state, b.orbit.period,
                         energy=Energy.of_model(at), energy_level=start.energy)
    s_new = np.trace(_monodromy_fd(at, new)) - 2.0
    s_old = np.trace(_monodromy_fd(at, old)) - 2.0
    assert s_new < 2.0 - 1e-5 and s_old > 2.0 + 1e-5
    branch = continue_parameter(build, new, start=g_new, end=g_new + 0.1, step=0.02,
                                max_points=6)
    assert len(branch.orbits) == 6
    assert all(o.energy == pytest.approx(start.energy, abs=1e-9) for o in branch.orbits)
    assert all(o.trace < 2.0 for o in branch.orbits)


@pytest.mark.slow
def test_switching_branch_at_the_branch_point_met_in_energy():
    """The anti-phase family (mode 1) of the plane double pendulum with rods meets a
    branch point near 8.02 J above the hanging state (s crosses 2 there). The orbit
    switch_branch returns must lie on the other family, not the old one: an orbit
    of the old family's tangent (an arbitrary vector of the two-dimensional null
    space) would be the old family's member again. Checked with scipy's DOP853 at
    rtol 1e-13: the new orbit returns over its period (1e-9) at the bifurcation's
    energy (1e-9 J, the formula of tests/helpers.py); the old family's member at
    that energy (orbit_at_energy, a shooting on the old family) lies far from it in
    the state (well above the shooting's 1e-11: the predictor's amplitude 1e-2 in
    z moves it by that order off the old family's states) and, by the
    central-difference monodromies (error about 1e-7 on s, _monodromy_fd), the two
    lie on either side of s = 2 (the old family is unstable past the branch point,
    the new one is born stable). The new family continues in energy, its orbits
    on the stable side, each far from the old family's member at its energy."""
    from helpers import independent_energy_p_theta

    model = _model("double-physical")
    system, energy = model.system(), Energy.of_model(model)
    V0 = linearize(model).equilibrium.potential
    families = normal_mode_families(model, 8.5)
    (b,) = [b for b in families[1].bifurcations if b.kind is BRANCH_POINT]
    assert 7.9 < b.orbit.energy - V0 < 8.1
    new = switch_branch(system, b, energy=energy, amplitude=1e-2)
    assert np.abs(_flow(model, new.state, new.period) - new.state).max() < 1e-9
    E_new, _ = independent_energy_p_theta(model.params, new.state)
    assert E_new[0] == pytest.approx(new.energy, abs=1e-9)
    # the predictor's 1e-2 along the new tangent moves the energy by O(1e-2 ^ 2) J
    assert abs(new.energy - b.orbit.energy) < 1e-3
    old = orbit_at_energy(system, families[1], new.energy, energy=energy)
    assert np.abs(np.array(new.state) - np.array(old.state)).max() > 1e-4
    s_new = np.trace(_monodromy_fd(model, new)) - 2.0
    s_old = np.trace(_monodromy_fd(model, old)) - 2.0
    assert s_new < 2.0 - 1e-5 and s_old > 2.0 + 1e-5
    branch = continue_energy(system, new, energy=energy, energy_max=new.energy + 0.3,
                             step=0.02, max_points=5)
    assert len(branch.orbits) == 5
    assert np.all(np.diff(branch.energies) > 0)
    for o in branch.orbits[1:]:
        assert o.trace < 2.0
        twin = orbit_at_energy(system, families[1], o.energy, energy=energy)
        assert np.abs(np.array(o.state) - np.array(twin.state)).max() > 1e-4


def pendulum_builder_params(model: Model, tilt: float) -> PendulumParams:
    import dataclasses

    return dataclasses.replace(model.params, tilt=tilt)


# ---------------------------------------------------------------- bad input
def test_bad_input_is_one_line():
    model = _model("double-physical")
    y0, T = normal_mode_guess(model, 0, 0.1)
    system, energy = model.system(), Energy.of_model(model)
    periodic_orbit(system, y0, T, energy=energy, segments=MAX_SEGMENTS, max_iter=MAX_ITER)
    for kw in ({"segments": 0}, {"segments": MAX_SEGMENTS + 1}, {"max_iter": 0},
               {"max_iter": MAX_ITER + 1}, {"tol": -1.0}, {"fix": "phase"}):
        with pytest.raises(ParameterError) as err:
            periodic_orbit(system, y0, T, energy=energy, **kw)
        assert "\n" not in str(err.value) and next(iter(kw)) in str(err.value)
    with pytest.raises(ParameterError, match="period_guess"):
        periodic_orbit(system, y0, 0.0, energy=energy)
    with pytest.raises(ParameterError, match="state_guess"):
        periodic_orbit(system, y0[:3], T, energy=energy)
    with pytest.raises(ParameterError, match="equilibrium"):
        periodic_orbit(system, linearize(model).equilibrium.y, T, energy=energy)
    with pytest.raises(RunFailed, match="did not converge in 1 Newton"):
        periodic_orbit(system, y0 * 3, T, energy=energy, max_iter=1)


def test_a_start_from_a_poincare_section_fixed_point():
    """An orbit started 1e-3 off the in-phase orbit at 1 J crosses phi = 0 close to
    the section's fixed point each period: the guess of section_guess converges
    to the orbit through that crossing, with the in-phase orbit's period (at the
    guess's energy, which differs from 1 J by the offset's O(1e-3))."""
    from spatial_pendulum.chaos import poincare_section
    from spatial_pendulum.orbits import section_guess

    model = _model("double-physical")
    energy = Energy.of_model(model)
    orbit = _orbit(model, 0, 1.0)
    start = np.array(orbit.state) + np.array([1e-3, 0.0, 0.0, 0.0])
    section = poincare_section(model.system(), start, t_total=12 * orbit.period)
    y0, T = section_guess(section)
    assert T == pytest.approx(orbit.period, rel=1e-2)
    found = periodic_orbit(model.system(), y0, T, energy=energy)
    same = periodic_orbit(model.system(), orbit.state, orbit.period, energy=energy,
                          energy_level=found.energy)
    assert found.period == pytest.approx(same.period, rel=1e-10)
    # the phase condition keeps it on the plane through the guess normal to the flow
    f = model.acceleration(y0)
    assert abs(f @ (found.state - y0)) < 1e-9 * np.linalg.norm(f)


def test_continuation_limits_at_and_one_past():
    from spatial_pendulum.orbits.continuation import MAX_POINTS

    model = _model("double-physical")
    orbit = _orbit(model, 0, 0.1)
    system, energy = model.system(), Energy.of_model(model)
    fam = continue_energy(system, orbit, energy=energy, energy_max=orbit.energy + 10.0,
                          max_points=3)
    assert len(fam.orbits) == 3 and fam.stop == "max_points"
    for bad in (0, MAX_POINTS + 1):
        with pytest.raises(ParameterError, match="max_points"):
            continue_energy(system, orbit, energy=energy, energy_max=orbit.energy + 1.0,
                            max_points=bad)
    with pytest.raises(ParameterError, match="period doubling or a branch point"):
        from spatial_pendulum.orbits import Bifurcation

        switch_branch(system, Bifurcation(FOLD, orbit, 0), energy=energy)


def test_the_continuations_check_tol_and_max_iter_before_any_work():
    """tol > 0 and max_iter in [1, MAX_ITER], as periodic_orbit checks them: at each
    limit accepted (max_points=1: the first orbit only), one past it refused with one
    line naming the parameter; the bad calls fail before any shooting (a build that
    counts its calls is never called)."""
    from spatial_pendulum.orbits import Bifurcation

    model = _model("double-physical")
    orbit = _orbit(model, 0, 0.1)
    system, energy = model.system(), Energy.of_model(model)
    up = orbit.energy + 1.0
    for ok in ({"max_iter": 1}, {"max_iter": MAX_ITER}, {"tol": 1e-11}):
        fam = continue_energy(system, orbit, energy=energy, energy_max=up, max_points=1,
                              **ok)
        assert len(fam.orbits) == 1
    calls = []

    def build(mu):
        calls.append(mu)
        return pendulum_builder(model, "g")(mu)

    bifurcation = Bifurcation(BRANCH_POINT, orbit, 0)
    for bad in ({"max_iter": 0}, {"max_iter": MAX_ITER + 1}, {"tol": 0.0},
                {"tol": -1e-11}, {"tol": math.nan}, {"max_iter": 2.0}):
        name = next(iter(bad))
        for call in (
                lambda b=bad: continue_energy(system, orbit, energy=energy, energy_max=up,
                                              **b),
                lambda b=bad: continue_parameter(build, orbit, start=9.81, end=10.0, **b),
                lambda b=bad: switch_branch(system, bifurcation, energy=energy, **b)):
            with pytest.raises(ParameterError) as err:
                call()
            assert "\n" not in str(err.value) and name in str(err.value)
    assert calls == []


def test_direction_minus_one_is_bounded_below():
    """With direction=-1 energy_max is the family's lower end: it must lie below the
    orbit's energy (and above it for direction=1), and not below energy_min, the
    reference equilibrium's energy (the family shrinks onto the equilibrium there).
    At energy_min it is accepted, one step below refused; the family going down
    ends at energy_max."""
    model = _model("double-physical")
    orbit = _orbit(model, 0, 0.5)
    system, energy = model.system(), Energy.of_model(model)
    V0 = linearize(model).equilibrium.potential
    for direction, e_max, what in ((1, orbit.energy - 0.1, "above"),
                                   (-1, orbit.energy + 0.1, "below"),
                                   (1, orbit.energy, "above")):
        with pytest.raises(ParameterError, match=f"energy_max .* must lie {what}"):
            continue_energy(system, orbit, energy=energy, energy_max=e_max,
                            direction=direction)
    with pytest.raises(ParameterError, match="energy_min"):
        continue_energy(system, orbit, energy=energy, energy_max=V0 - 1e-9, direction=-1,
                        energy_min=V0)
    fam = continue_energy(system, orbit, energy=energy, energy_max=V0, direction=-1,
                          energy_min=V0, max_points=1)
    assert len(fam.orbits) == 1
    fam = continue_energy(system, orbit, energy=energy, energy_max=V0 + 0.3, direction=-1,
                          energy_min=V0, step=0.05)
    assert fam.stop == "energy_max"
    assert fam.orbits[-1].energy == pytest.approx(V0 + 0.3, abs=1e-9)
    assert np.all(np.diff(fam.energies) < 0)


def test_the_continuations_refuse_a_system_that_is_not_of_dimension_4():
    """The bifurcation tests read s = mu + 1/mu of the one nontrivial pair (n = 4):
    a harmonic oscillator (n = 2, H = (x^2 + v^2) / 2) is refused by each, one line
    naming n."""
    import numba

    from spatial_pendulum import integrate
    from spatial_pendulum.orbits import Bifurcation

    @numba.njit(integrate.RHS_SIGNATURE)
    def sho(t, y, p, out):
        out[0] = y[1]
        out[1] = -y[0]

    system = integrate.System(sho, 2, [0.0])
    energy = Energy(lambda y: 0.5 * float(y @ y), lambda y: np.array(y, dtype=float))
    orbit = periodic_orbit(system, [1.0, 0.0], 2 * math.pi, energy=energy)
    assert orbit.period == pytest.approx(2 * math.pi, rel=1e-10)
    for call in (
            lambda: continue_energy(system, orbit, energy=energy, energy_max=1.0),
            lambda: continue_parameter(lambda mu: (system, energy), orbit, start=0.0,
                                       end=1.0),
            lambda: switch_branch(system, Bifurcation(BRANCH_POINT, orbit, 0),
                                  energy=energy)):
        with pytest.raises(ParameterError, match=r"dimension 4.*got n = 2") as err:
            call()
        assert "\n" not in str(err.value)


def test_non_numbers_are_one_line_parameter_errors():
    model = _model("double-physical")
    orbit = _orbit(model, 0, 0.1)
    system, energy = model.system(), Energy.of_model(model)
    fam = continue_energy(system, orbit, energy=energy, energy_max=orbit.energy + 0.05,
                          max_points=3)
    build = pendulum_builder(model, "g")
    for call, name in (
            (lambda: orbit_at_energy(system, fam, "x", energy=energy), "energy_level"),
            (lambda: orbit_at_energy(system, fam, None, energy=energy), "energy_level"),
            (lambda: continue_parameter(build, orbit, start="a", end=10.0), "start"),
            (lambda: continue_parameter(build, orbit, start=9.81, end=[1]), "end"),
            (lambda: continue_energy(system, orbit, energy=energy, energy_max="1"),
             "energy_max")):
        with pytest.raises(ParameterError, match=name) as err:
            call()
        assert "\n" not in str(err.value)


def test_the_reason_a_family_stopped_says_its_energy_is_absolute(monkeypatch):
    """Family.stop names the energy where the step fell below step 2**-10 as
    absolute (J): every correction past the first made to fail, the step halves
    ten times at the first orbit, whose absolute energy the message holds."""
    from spatial_pendulum.orbits import curves

    model = _model("double-physical")
    orbit = _orbit(model, 0, 0.1)
    system, energy = model.system(), Energy.of_model(model)

    def fail(self, *a, **k):
        raise RunFailed("made to fail")

    monkeypatch.setattr(curves.EnergyCurve, "correct", fail)
    fam = continue_energy(system, orbit, energy=energy, energy_max=orbit.energy + 1.0)
    assert len(fam.orbits) == 1
    assert fam.stop == (f"the step fell below {0.02 * 2.0**-10:.3g} at energy "
                        f"{fam.orbits[0].energy:.6g} J (absolute)")


def test_from_dict_checks_the_shape_against_n():
    orbit = PeriodicOrbit(np.array([0.1, 0.0, 0.0, 0.2]), 2.0, np.ones(4, complex), -1.0)
    data = orbit.to_dict()
    back = PeriodicOrbit.from_dict(data, n=4)
    assert np.array_equal(back.state, orbit.state) and back.period == 2.0
    for n, what in ((3, "state must have shape \\(3,\\)"), (5, "shape \\(5,\\)")):
        with pytest.raises(ParameterError, match=what):
            PeriodicOrbit.from_dict(data, n=n)
    short = dict(data, multipliers=data["multipliers"][:3])
    with pytest.raises(ParameterError, match="multipliers must hold 4"):
        PeriodicOrbit.from_dict(short, n=4)
    assert PeriodicOrbit.from_dict(short).multipliers.size == 3  # no n: no check
    with pytest.raises(ParameterError, match="n must be an integer"):
        PeriodicOrbit.from_dict(data, n=0)


def test_stability_of_a_hamiltonian_orbit_is_judged_on_its_nontrivial_pair():
    """With an energy and n = 4, stable means abs(s) <= 2 + TRACE_TOL on the
    nontrivial pair; the trivial pair's split (a Jordan block at 1, split by
    sqrt of the flow's error, more near a separatrix) is not judged. Constructed
    multipliers: a trivial pair split by 1e-3 (abs(mu) - 1 = 100 STABILITY_TOL)
    with an elliptic nontrivial pair (angle 0.1) is stable with an energy and
    unstable without one (the all-multipliers rule); a real nontrivial pair at
    1.01 (s - 2 = 1e-4) is unstable either way; at s - 2 = TRACE_TOL / 2 (mu =
    1 + 2.2e-3) stable, at 2 TRACE_TOL unstable."""
    from spatial_pendulum.orbits.shooting import TRACE_TOL

    def orbit(mults, energy):
        return PeriodicOrbit(np.array([0.1, 0.0, 0.0, 0.0]), 2.0,
                             np.array(mults, complex), energy)

    d = 1e-3
    trivial = [1 + d, 1 / (1 + d)]
    elliptic = [np.exp(0.1j), np.exp(-0.1j)]
    assert orbit(trivial + elliptic, -1.0).stable
    assert not orbit(trivial + elliptic, None).stable
    assert not orbit([1, 1, 1.01, 1 / 1.01], -1.0).stable
    for excess, stable in ((TRACE_TOL / 2, True), (2 * TRACE_TOL, False)):
        # mu + 1/mu = 2 + excess
        mu = 1 + excess / 2 + math.sqrt(excess + excess**2 / 4)
        assert orbit([1, 1, mu, 1 / mu], -1.0).stable is stable
    # the elliptic pair's mirror at -1: s = -2 - 1e-4 (a real pair near -1) unstable
    assert not orbit([1, 1, -1.01, -1 / 1.01], -1.0).stable


def test_the_seeds_orbits_next_to_the_separatrix_are_stable():
    """The seed (vertical axis) is integrable (E and p_theta): the p_theta = 0
    family's four multipliers are exactly 1 (parabolic, not hyperbolic: the orbits
    nearby stay near it up to a drift linear in time), so every orbit of it is
    linearly stable, up to the separatrix at 9.81 J above the hanging state where
    the monodromy's error grows. Its orbits within 0.01 J of the separatrix are
    reported stable, and their s stays within TRACE_TOL of 2 (the error it is
    derived from)."""
    from spatial_pendulum.orbits.shooting import TRACE_TOL

    model = paper_config().model()
    (family,) = normal_mode_families(model, 20.0)
    ref = linearize(model).equilibrium.potential
    near = [o for o in family.orbits if o.energy - ref > 9.80]
    assert len(near) >= 5 and max(o.energy - ref for o in near) > 9.8099
    for o in near:
        assert abs(o.trace - 2.0) < TRACE_TOL
        assert o.stable


@pytest.mark.parametrize(("body", "kw"), [("body1", "mass1"), ("body2", "mass2")])
def test_a_mass_change_scales_the_bodys_inertia(body, kw):
    """pendulum_builder(model, "body1.mass")(m) is the same uniform rod of mass m:
    its energy equals that of PendulumParams.uniform_rods built with that mass
    (J = m L^2 / 12 recomputed there, an independent construction), at random
    states to rounding; a builder that kept J would differ (by the rotational
    energy of the moments' change)."""
    import dataclasses

    model = _model("double-physical")
    masses = dict(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)
    built = pendulum_builder(model, f"{body}.mass")
    _, energy = built(2.5)
    params = model.params
    reference = Model(PendulumParams.uniform_rods(**{**masses, kw: 2.5}, g=params.g,
                                                  tilt=params.tilt,
                                                  axis_angle=params.axis_angle))
    kept = Model(dataclasses.replace(params, **{body: dataclasses.replace(
        getattr(params, body), mass=2.5)}))
    rng = np.random.default_rng(3)
    for y in rng.uniform(-2, 2, (5, 4)):
        assert energy.value(y) == pytest.approx(reference.energy(y), rel=1e-13, abs=1e-13)
        # the kept moments miss (dJ) omega^2 / 2 of rotational energy: far above
        # the rounding of the comparison above
        assert abs(kept.energy(y) - reference.energy(y)) > 1e-9
    assert built(1.0)[1].value(np.ones(4)) == pytest.approx(model.energy(np.ones(4)),
                                                            rel=1e-14)


def test_a_stall_of_the_matching_alone_is_not_accepted():
    """A constructed stall: the harmonic oscillator's orbit through (1, 0) is exact
    (period 2 pi, periodicity residual at rounding from the first iterate), but an
    energy whose gradient is given as zero leaves Newton blind to the energy
    condition H = 2 (the guess has H = 1/2): the matching residual stalls at its
    floor while the energy's residual stays 1.5. That is not convergence: RunFailed
    after max_iter. With the true gradient the same call converges on H = 2
    (amplitude 2, the same period)."""
    import numba

    from spatial_pendulum import integrate

    @numba.njit(integrate.RHS_SIGNATURE)
    def sho(t, y, p, out):
        out[0] = y[1]
        out[1] = -y[0]

    system = integrate.System(sho, 2, [0.0])
    blind = Energy(lambda y: 0.5 * float(y @ y), lambda y: np.zeros(2))
    with pytest.raises(RunFailed, match="did not converge in 6 Newton"):
        periodic_orbit(system, [1.0, 0.0], 2 * math.pi, energy=blind, energy_level=2.0,
                       max_iter=6)
    true = Energy(lambda y: 0.5 * float(y @ y), lambda y: np.array(y, dtype=float))
    orbit = periodic_orbit(system, [1.0, 0.0], 2 * math.pi, energy=true, energy_level=2.0)
    assert orbit.energy == pytest.approx(2.0, abs=1e-10)
    assert orbit.period == pytest.approx(2 * math.pi, rel=1e-10)


def test_no_bifurcation_on_the_integrable_vertical_axis():
    """The seed conserves E and p_theta: all four multipliers stay at 1 along its
    family, so s - 2 is rounding noise (about 1e-11) that changes sign at random:
    none of it is reported (it lies within the monodromy's own error, read from
    M f = f, which must hold exactly and grows near the separatrix), and the
    family runs up to the separatrix at m2 g l2 = 9.81 J (rod 2 upright), where its
    period grows without bound."""
    model = paper_config().model()
    (family,) = normal_mode_families(model, 20.0)
    ref = linearize(model).equilibrium.potential
    assert family.bifurcations == ()
    s2 = np.array([o.trace for o in family.orbits]) - 2.0
    assert np.any(s2[1:] * s2[:-1] < 0)  # the noise changes sign: the filter acts
    energy = Energy.of_model(model)
    for o in family.orbits:  # within the monodromy's own error: M f = f exactly
        f = model.acceleration(o.state)
        error = np.abs(o.monodromy @ f - f).max() / np.abs(f).max()
        assert abs(o.trace - 2.0) <= max(1e-8 * np.abs(o.monodromy).max(), 10 * error)
        assert o.energy == pytest.approx(energy.value(o.state), abs=0)
    top = family.orbits[-1].energy - ref
    assert 9.0 < top < 9.81
    assert family.periods[-1] > 2 * family.periods[0]


def test_normal_mode_families_refuse_a_forced_model():
    cfg = PRESETS["seed"].config()
    from spatial_pendulum.model.forces import Forces, Friction

    forced = Model(cfg.model().params, Forces(friction=Friction(b1=0.1)))
    with pytest.raises(ParameterError, match=r"free pendulum, Model\(model.params\)"):
        normal_mode_families(forced, 1.0)


@pytest.mark.slow
def test_the_orbits_benchmark_runs_and_compares_the_same_orbits(tmp_path):
    """benchmarks/orbits.py --quick end to end: no timing asserted; the premise of
    its ratio is that the package and the scipy baseline reach the same orbit."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "orbits.json"
    proc = subprocess.run([sys.executable, str(root / "benchmarks" / "orbits.py"), "--quick",
                           "--json", str(out)], cwd=root, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    res = json.loads(out.read_text())
    assert set(res) == {"rounds", "shooting", "families"}
    for case in res["shooting"].values():
        assert case["period_difference"] < 1e-10
        assert case["package_s"] > 0 and case["baseline_s"] > 0
    assert res["families"]["orbits"] >= 2


def test_a_member_picked_by_its_period():
    """fix="period": the orbit of the family with the given period has the energy
    of the orbit that has it (the family's period grows with energy, so one)."""
    model = _model("double-physical")
    energy = Energy.of_model(model)
    known = _orbit(model, 0, 0.5)
    y0, _ = normal_mode_guess(model, 0, 0.4)
    found = periodic_orbit(model.system(), y0, known.period, energy=energy, fix="period")
    assert found.period == pytest.approx(known.period, abs=1e-13)
    assert found.energy == pytest.approx(known.energy, abs=1e-9)


def test_a_limit_cycle_without_an_energy():
    """Any System: Van der Pol's oscillator (mu = 1) has an isolated limit cycle of
    period 6.663286859323130 s (the literature's value to 16 digits); without an
    energy there is no unfolding, and the cycle's nontrivial multiplier is
    exp(int_0^T div f dt) < 1 (div f = mu (1 - x^2)), checked against scipy."""
    import numba

    from spatial_pendulum import integrate

    @numba.njit(integrate.RHS_SIGNATURE)
    def vdp(t, y, p, out):
        out[0] = y[1]
        out[1] = p[0] * (1.0 - y[0] ** 2) * y[1] - y[0]

    system = integrate.System(vdp, 2, [1.0])
    orbit = periodic_orbit(system, [2.0, 0.0], 6.6, segments=2)
    assert orbit.energy is None and orbit.unfolding == 0.0
    assert orbit.period == pytest.approx(6.663286859323130, rel=1e-11)
    sol = solve_ivp(lambda t, y: [y[1], (1 - y[0] ** 2) * y[1] - y[0], 1 - y[0] ** 2],
                    (0, orbit.period), [*orbit.state, 0.0], method="DOP853", rtol=1e-13,
                    atol=1e-13)
    mu = np.sort(np.abs(orbit.multipliers))
    assert mu[1] == pytest.approx(1.0, abs=1e-9)  # the flow's direction
    assert mu[0] == pytest.approx(math.exp(sol.y[2, -1]), rel=1e-7)
    assert orbit.stable
