"""Poincaré sections (spatial_pendulum.chaos.poincare) by measurable criteria, not
against the package's own output:

* every crossing satisfies the surface equation (phi = 0 mod 2 pi, to 1e-10 rad), in
  the asked direction, and lies on the energy surface to the integrator's accuracy;
* the crossing times agree with SciPy's solve_ivp events on the same equations;
* the seed's pendulum (integrable) puts one orbit's crossings on a smooth closed
  curve: a Fourier fit of the curve in angle order converges (residual < 1e-4), and
  on phi = 0 its points fill a circle (box-counting dimension 1 by the count here);
* the double pendulum at high energy fills an area: box-counting dimension clearly
  above 1, and the occupied boxes keep growing with the number of crossings where
  a curve's saturate.

The box counting and the Fourier fit are written here, independently of the
package's ``box_counting_dimension``, which is then checked against them.
"""

import math

import numba
import numpy as np
import pytest

from spatial_pendulum import integrate as I
from spatial_pendulum.chaos import poincare as P
from spatial_pendulum.errors import RunFailed, SolverError
from spatial_pendulum.io.cases import preset
from spatial_pendulum.model.compiled import Model

SEED = preset("seed")
DOUBLE = preset("double-physical")
TOL = 1e-12  # the default solver's rtol = atol


def seed_model():
    return Model(SEED.params)


def double_model():
    return Model(DOUBLE.params)


def boxes(points, extent, s):
    """The number of the s x s boxes of ``extent`` that hold a point."""
    (x0, x1), (y0, y1) = extent
    ix = np.minimum(((points[:, 0] - x0) / (x1 - x0) * s).astype(int), s - 1)
    iy = np.minimum(((points[:, 1] - y0) / (y1 - y0) * s).astype(int), s - 1)
    return len(set(zip(ix.tolist(), iy.tolist(), strict=True)))


def slope(points, extent, sizes):
    counts = [boxes(points, extent, s) for s in sizes]
    return np.polyfit(np.log(sizes), np.log(counts), 1)[0], counts


def fourier_residual(x, y, order):
    """The largest residual of a Fourier series of the given order fitted to the
    curve's radius against its polar angle about the centre of its bounding box
    (axes scaled to the box): small only for a smooth closed curve."""
    cx, cy = (x.max() + x.min()) / 2, (y.max() + y.min()) / 2
    sx, sy = (x.max() - x.min()) / 2, (y.max() - y.min()) / 2
    u, v = (x - cx) / sx, (y - cy) / sy
    ang, r = np.arctan2(v, u), np.hypot(u, v)
    cols = [np.ones_like(ang)] + [f(k * ang) for k in range(1, order + 1)
                                  for f in (np.cos, np.sin)]
    A = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(A, r, rcond=None)
    return float(np.max(np.abs(A @ coef - r)))


def plane(model, section):
    """(theta wrapped, p_theta) of the crossings, p = M q_dot computed here."""
    out = []
    for y in section.y:
        M = model.mass_matrix(y[1])
        out.append((math.remainder(y[0], 2 * math.pi), (M @ y[2:])[0]))
    return np.array(out)


# ------------------------------------------------------------ every crossing
@pytest.mark.parametrize("name", ["seed", "tilted", "double-physical", "double-mathematical"])
def test_every_crossing_is_on_the_surface_and_the_energy_surface(name):
    cfg = preset(name)
    model = Model(cfg.params)
    energy = model.energy(cfg.y0)
    states = P.section_states(model, energy, 3, seed=4)
    sec = P.poincare_section(model.system(), np.vstack([cfg.y0, states]), t_total=200.0)
    assert len(sec) > 4 * 50 and np.all(sec.counts() > 20)
    phi = sec.y[:, 1]
    wrapped = phi - 2 * math.pi * np.round(phi / (2 * math.pi))
    assert np.max(np.abs(wrapped)) <= 1e-10
    assert np.max(np.abs(np.sin(phi))) <= 1e-10
    assert np.all(np.cos(phi) > 0.99)  # phi = 0, not pi
    assert np.all(sec.y[:, 3] > 0)  # phi_dot > 0
    np.testing.assert_array_equal(sec.residual(), wrapped)
    # the energy surface, to the integrator's accuracy: the tolerance times the
    # energy's scale (the potential's range, m g l) and the number of steps
    scale = max(abs(energy), cfg.params.g * (cfg.params.body1.mass + cfg.params.body2.mass))
    errors = [abs(model.energy(y) - energy) for y in sec.y]
    assert max(errors) <= 1e3 * TOL * scale, max(errors)
    # each orbit's crossings in time order, after t = 0
    for i in range(sec.n_orbits):
        t = sec.t[sec.orbit == i]
        assert np.all(np.diff(t) > 0) and t[0] > 0 and t[-1] <= 200.0


def test_the_crossing_times_agree_with_scipy():
    """solve_ivp (its own DOP853 and event location) on the package's accelerations:
    the crossings of sin(phi) = 0 upwards with cos(phi) > 0 over 11 s of the
    double pendulum (chaotic: short enough that the two stay within 1e-8 s; by
    12.5 s their 1e-13 differences have grown to 1e-7)."""
    from scipy.integrate import solve_ivp

    model = double_model()

    def f(t, y):
        return model.acceleration(y)

    def g(t, y):
        return math.sin(y[1])

    g.direction = 1
    ref = solve_ivp(f, (0.0, 11.0), DOUBLE.y0, method="DOP853", rtol=1e-13, atol=1e-13,
                    events=g)
    keep = (np.cos(ref.y_events[0][:, 1]) > 0) & (ref.t_events[0] > 0)  # t = 0 is no event
    t_ref = ref.t_events[0][keep]
    sec = P.poincare_section(model.system(), DOUBLE.y0, t_total=11.0)
    assert len(sec) == t_ref.size >= 5
    np.testing.assert_allclose(sec.t, t_ref, rtol=0, atol=1e-8)


def test_directions():
    model = double_model()
    up = P.poincare_section(model.system(), DOUBLE.y0, t_total=100.0, direction=1)
    down = P.poincare_section(model.system(), DOUBLE.y0, t_total=100.0, direction=-1)
    both = P.poincare_section(model.system(), DOUBLE.y0, t_total=100.0, direction=0)
    assert np.all(up.y[:, 3] > 0) and np.all(down.y[:, 3] < 0)
    assert len(both) == len(up) + len(down)
    np.testing.assert_allclose(np.sort(both.t), np.sort(np.concatenate([up.t, down.t])),
                               rtol=0, atol=1e-9)  # the same crossings: 0 measured
    for sec in (up, down, both):
        assert np.all(np.cos(sec.y[:, 1]) > 0)


def test_another_angle_and_value():
    """theta = 0.5 (mod 2 pi) on the tilted pendulum: the surface equation there."""
    cfg = preset("tilted")
    model = Model(cfg.params)
    states = P.section_states(model, model.energy(cfg.y0) + 5.0, 2, seed=1)
    surf = P.AngleSurface(0, 0.5 + 4 * math.pi, "theta")
    assert surf.value == pytest.approx(0.5, rel=0, abs=1e-15)  # wrapped to [-pi, pi]
    sec = P.poincare_section(model.system(), states, t_total=100.0, surface=surf, direction=0)
    assert len(sec) > 10
    d = sec.y[:, 0] - 0.5
    assert np.max(np.abs(d - 2 * math.pi * np.round(d / (2 * math.pi)))) <= 1e-10


def test_a_users_own_surface_on_lorenz():
    """Any compiled g(t, y, p): the Lorenz system's plane z = 27, upwards."""
    @numba.njit(I.RHS_SIGNATURE)
    def lorenz(t, y, p, out):
        out[0] = p[0] * (y[1] - y[0])
        out[1] = y[0] * (p[1] - y[2]) - y[1]
        out[2] = y[0] * y[1] - p[2] * y[2]

    @numba.njit(I.EVENT_SIGNATURE)
    def plane_z(t, y, p):
        return y[2] - 27.0

    system = I.System(lorenz, 3, [10.0, 28.0, 8 / 3])
    sec = P.poincare_section(system, [[1.0, 1.0, 1.0], [-1.0, 2.0, 20.0]], t_total=30.0,
                             surface=plane_z, solver=I.DOP853(rtol=1e-12, atol=1e-12))
    assert len(sec) > 20 and sec.n_orbits == 2
    assert np.max(np.abs(sec.y[:, 2] - 27.0)) < 1e-10
    assert np.max(np.abs(sec.residual())) < 1e-10
    dz = sec.y[:, 0] * sec.y[:, 1] - 8 / 3 * sec.y[:, 2]  # z_dot at the crossing
    assert np.all(dz > 0)
    assert "surface" in sec.settings()


# --------------------------------------------------- integrable against chaotic
def test_the_seed_orbit_crosses_theta_on_a_smooth_closed_curve():
    """On theta = 0 the seed's orbit (E and p_theta fixed) crosses on the level curve
    of the reduced motion in (phi, p_phi): a Fourier fit of it converges like that of
    a smooth curve, while the double pendulum's crossings fit no curve at all."""
    model = seed_model()
    y0 = P.section_state(model, model.energy(SEED.y0), 0.0, 0.6)
    sec = P.poincare_section(model.system(), y0, t_total=3000.0,
                             surface=P.AngleSurface(0, 0.0, "theta"), direction=0)
    assert len(sec) > 300
    cc = P.canonical_coordinates(model, sec.y)
    res = [fourier_residual(cc[:, 1], cc[:, 3], k) for k in (8, 16, 24)]
    assert res[0] > res[1] > res[2] and res[2] < 1e-4, res
    # p_theta on the curve is the one given, conserved to the tolerance
    assert np.max(np.abs(cc[:, 2] - 0.6)) < 1e-9
    dbl = double_model()
    sec2 = P.poincare_section(dbl.system(), DOUBLE.y0, t_total=1000.0)
    pts = plane(dbl, sec2)
    assert fourier_residual(pts[:, 0], pts[:, 1], 24) > 0.1


def test_the_seed_section_is_a_circle_the_double_pendulums_an_area():
    """On phi = 0 in (theta, p_theta): the seed's orbit at p_theta = 0.6 fills the
    line p_theta = 0.6 over every theta (a circle of the cylinder; dimension 1 by
    box counting over the accessible rectangle), the double pendulum's orbit at
    E = 0 (both rods released horizontal) an area (dimension > 1.6)."""
    model = seed_model()
    energy = model.energy(SEED.y0)
    bound = P.p_theta_bound(model, energy)
    sec = P.poincare_section(model.system(), P.section_state(model, energy, 0.0, 0.6),
                             t_total=4000.0)
    pts = plane(model, sec)
    assert np.ptp(pts[:, 1]) < 1e-8  # p_theta = 0.6 at every crossing
    gaps = np.diff(np.sort(pts[:, 0]))
    assert len(sec) > 2000 and gaps.max() < 0.05  # theta fills the circle
    extent = ((-math.pi, math.pi), (-bound, bound))
    d_seed, counts = slope(pts, extent, [8, 16, 32, 64])
    # 0 measured
    assert counts == [8, 16, 32, 64] and d_seed == pytest.approx(1.0, rel=0, abs=1e-12)

    dbl = double_model()
    energy2 = dbl.energy(DOUBLE.y0)
    bound2 = P.p_theta_bound(dbl, energy2)
    sec2 = P.poincare_section(dbl.system(), DOUBLE.y0, t_total=8000.0)
    pts2 = plane(dbl, sec2)
    assert len(sec2) > 4000
    extent2 = ((-math.pi, math.pi), (-bound2, bound2))
    d_double, _ = slope(pts2, extent2, [4, 8, 16, 32])
    assert d_double > 1.6, d_double
    # the package's counting agrees with the one here
    assert P.box_counting_dimension(pts2, extent2, sizes=(4, 8, 16, 32))[0] == \
        pytest.approx(d_double, rel=1e-12, abs=0)  # 0 measured
    # boxes of a 48 x 48 grid: the area's keep filling as the crossings grow from
    # 250 to 1000, a curve's do not
    few, more = boxes(pts2[:250], extent2, 48), boxes(pts2[:1000], extent2, 48)
    assert more > 2.0 * few, (few, more)
    assert boxes(pts[:1000], extent, 48) == boxes(pts, extent, 48) == 48 < few


def test_orbit_dimensions_tell_them_apart():
    """Over grids 4 to 32 (and more with more crossings): at least 4096 crossings
    each (9000 s)."""
    seed, dbl = seed_model(), double_model()
    for model, cfg, lo, hi in ((seed, SEED, 0.9, 1.1), (dbl, DOUBLE, 1.6, 2.1)):
        energy = model.energy(cfg.y0)
        y0 = P.section_state(model, energy, 0.0, 0.6) if model is seed else cfg.y0
        sec = P.poincare_section(model.system(), y0, t_total=9000.0)
        assert len(sec) >= 4096
        coords = plane(model, sec)
        bound = P.p_theta_bound(model, energy)
        (d,) = P.orbit_dimensions(coords, sec.orbit, ((-math.pi, math.pi), (-bound, bound)))
        assert lo < d < hi, (cfg.source, d)
    assert np.isnan(P.orbit_dimensions(np.zeros((3, 2)), np.zeros(3, int),
                                       ((0, 1), (0, 1)))[0])


def test_orbit_dimensions_need_four_grid_sizes():
    """Grids s with s^2 <= k / 4 (4 boxes a point): 4096 points give 4, 8, 16, 32, the
    least 4 grid sizes of a fit; 4095 give three, and no dimension (NaN, which the
    command leaves out). Points uniform in the square: the slope is that of the counts
    over exactly those grids (an area: near 2)."""
    pts = np.random.default_rng(1).uniform(0.0, 1.0, (4096, 2))
    orbit = np.zeros(4096, int)
    (d,) = P.orbit_dimensions(pts, orbit, ((0, 1), (0, 1)))
    box = [(float(pts[:, i].min()) - 1e-9 * np.ptp(pts[:, i]),
            float(pts[:, i].max()) + 1e-9 * np.ptp(pts[:, i])) for i in range(2)]
    assert d == P.box_counting_dimension(pts, box, sizes=(4, 8, 16, 32))[0]
    assert 1.9 < d <= 2.0
    assert np.isnan(P.orbit_dimensions(pts[:4095], orbit[:4095], ((0, 1), (0, 1)))[0])
    assert P.MIN_GRID_SIZES == 4


# -------------------------------------------------------- initial conditions
@pytest.mark.parametrize("name", ["seed", "tilted", "double-mathematical"])
def test_section_states_are_on_the_energy_surface_and_the_section(name):
    cfg = preset(name)
    model = Model(cfg.params)
    energy = model.energy(cfg.y0) + 1.0
    states = P.section_states(model, energy, 200, seed=3)
    assert states.shape == (200, 4)
    assert np.all(states[:, 1] == 0.0) and np.all(states[:, 3] > 0)
    e = np.array([model.energy(y) for y in states])
    np.testing.assert_allclose(e, energy, rtol=0, atol=1e-12 * max(1.0, abs(energy)))
    # uniform over the section's accessible area: theta and p_theta spread out
    pt = np.array([model.p_theta(y) for y in states])
    bound = P.p_theta_bound(model, energy)
    assert np.all(np.abs(pt) <= bound * (1 + 1e-12))
    assert abs(np.mean(pt)) < 0.25 * bound and np.std(pt) > 0.2 * bound
    assert np.ptp(states[:, 0]) > 1.0
    np.testing.assert_array_equal(states, P.section_states(model, energy, 200, seed=3))
    down = P.section_states(model, energy, 5, seed=3, direction=-1)
    assert np.all(down[:, 3] < 0)


def test_section_states_at_one_p_theta():
    """On the vertical axis p_theta is conserved: every state at the one given."""
    model = seed_model()
    energy = model.energy(SEED.y0)
    states = P.section_states(model, energy, 50, p_theta=0.4, seed=1)
    # 1.1e-16 measured
    np.testing.assert_allclose([model.p_theta(y) for y in states], 0.4, rtol=0, atol=1e-13)
    # 8.9e-16 measured
    np.testing.assert_allclose([model.energy(y) for y in states], energy, rtol=0, atol=1e-13)
    y = P.section_state(model, energy, 1.0, -0.2, direction=-1)
    assert model.p_theta(y) == pytest.approx(-0.2, rel=0, abs=1e-14) and y[3] < 0
    assert model.energy(y) == pytest.approx(energy, rel=0, abs=1e-13)  # 0 measured


def test_energies_the_section_cannot_have():
    model = seed_model()
    low = -100.0
    with pytest.raises(ValueError, match="no state on the section phi = 0 has the energy"):
        P.section_states(model, low, 3)
    energy = model.energy(SEED.y0)
    bound = P.p_theta_bound(model, energy)
    with pytest.raises(ValueError, match="and p_theta = "):
        P.section_states(model, energy, 3, p_theta=2 * bound)
    with pytest.raises(ValueError, match="is below the least energy"):
        P.section_state(model, energy, 0.0, 2 * bound)
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        P.section_states(model, energy, 0)
    with pytest.raises(ValueError, match="direction must be 1 or -1"):
        P.section_states(model, energy, 2, direction=0)


def test_hanging_kick():
    """The hanging equilibrium plus the given kinetic energy, shared by the joints."""
    from spatial_pendulum.analysis.linear import hanging_equilibrium

    for name in ("seed", "tilted", "double-physical"):
        model = Model(preset(name).params)
        eq = hanging_equilibrium(model)
        y = P.hanging_kick(model, 3.0)
        assert (y[0], y[1]) == (eq.theta, eq.phi)
        # 5.9e-16 measured
        assert model.energy(y) - eq.potential == pytest.approx(3.0, rel=1e-12, abs=0)
        M = model.mass_matrix(y[1])
        # 1.4e-16 measured
        assert M[0, 0] * y[2] ** 2 == pytest.approx(M[1, 1] * y[3] ** 2, rel=1e-12, abs=0)
        assert y[2] > 0 and y[3] > 0
        np.testing.assert_array_equal(P.hanging_kick(model, 0.0)[2:], [0.0, 0.0])
    with pytest.raises(ValueError, match=">= 0 J"):
        P.hanging_kick(seed_model(), -1.0)


# ------------------------------------------------------------------ bad input
def test_bad_arguments():
    system = seed_model().system()
    y0 = SEED.y0
    with pytest.raises(SolverError, match="direction must be -1, 0 or 1"):
        P.poincare_section(system, y0, t_total=1.0, direction=2)
    with pytest.raises(SolverError, match="t_total must be > 0"):
        P.poincare_section(system, y0, t_total=0.0)
    with pytest.raises(SolverError, match=r"initial_states must be an array \(m, 4\)"):
        P.poincare_section(system, [1.0, 2.0], t_total=1.0)
    with pytest.raises(SolverError, match="initial_states must be finite"):
        P.poincare_section(system, [0.0, math.nan, 0.0, 0.0], t_total=1.0)
    with pytest.raises(SolverError, match="outside the state of size 4"):
        P.poincare_section(system, y0, t_total=1.0, surface=P.AngleSurface(7))
    with pytest.raises(SolverError, match="surface value must be a finite angle"):
        P.AngleSurface(1, math.inf)
    with pytest.raises(SolverError, match=r"system must be an integrate\.System"):
        P.poincare_section(object(), y0, t_total=1.0)  # type: ignore[arg-type]


def test_a_failed_orbit_is_a_run_failure():
    with pytest.raises(RunFailed, match="orbit 0 of the Poincare section failed"):
        P.poincare_section(seed_model().system(), SEED.y0, t_total=10.0,
                           solver=I.DOP853(rtol=1e-10, atol=1e-10, max_steps=5))


def test_progress_and_the_result_is_read_only():
    calls = []
    model = seed_model()
    states = P.section_states(model, model.energy(SEED.y0), 3, p_theta=0.2)
    sec = P.poincare_section(model.system(), states, t_total=20.0,
                             progress=lambda d, n: calls.append((d, n)))
    assert calls == [(1, 3), (2, 3), (3, 3)]
    with pytest.raises(ValueError):
        sec.y[0, 0] = 1.0
    assert sec.of_orbit(1).shape == (int(sec.counts()[1]), 4)


# ---------------------------------------------------------------------- figures
def test_the_figures_follow_the_viz_convention():
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from spatial_pendulum.chaos import divergence, lyapunov_spectrum
    from spatial_pendulum.viz import chaos as V
    from spatial_pendulum.viz.common import new_figure

    model = seed_model()
    states = P.section_states(model, model.energy(SEED.y0), 3, seed=0)
    sec = P.poincare_section(model.system(), states, t_total=50.0)
    drawn = V.plot_section(sec)
    assert len(drawn) == 3
    fig = drawn[0].figure
    assert isinstance(fig.canvas, FigureCanvasAgg)
    total = sum(c.get_offsets().shape[0] for c in drawn)
    assert total == len(sec)
    ax = new_figure((4, 3)).subplots()
    assert V.plot_section(sec, coords=plane(model, sec), ax=ax)[0].axes is ax
    with pytest.raises(ValueError, match="one row per crossing"):
        V.plot_section(sec, coords=np.zeros((2, 2)))
    div = divergence(double_model().system(), DOUBLE.y0, t_total=20.0)
    artists = V.plot_divergence(div)
    assert len(artists) == 3  # reached the threshold: curve, threshold, time
    spec = lyapunov_spectrum(model.system(), SEED.y0, t_total=20.0)
    lines = V.plot_convergence(spec)
    assert len(lines) == 5  # four exponents and ln(t)/t
    import xarray as xr

    ds = xr.Dataset({"lambda_max": (("energy", "tilt"), np.array([[0.0, 0.5], [0.2, 0.9]]),
                                    {"units": "1/s"})},
                    coords={"energy": [1.0, 2.0], "tilt": [0.0, 30.0]})
    drawn = V.plot_chaos_map(ds, level=0.3)
    assert len(drawn) == 3 and drawn[0].axes.get_xlabel().startswith("tilt")
