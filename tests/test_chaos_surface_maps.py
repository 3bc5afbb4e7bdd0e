"""Chaos maps over energy surfaces (chaos_map(..., samples=N), chaos-map's energy axis):
the sampled states lie on the energy surface and on the section, uniformly in the
section's canonical coordinates (theta, p_theta); the seed reproduces the map whatever
the workers; the level's boundary; and the chaotic fraction of the plane double
pendulum's mixed surface against an independent scipy estimate on the same states.

The references are the textbook double pendulum of two uniform rods (1 kg, 1 m) in
absolute angles (theta1 = theta, theta2 = theta + phi), its energy and its equations
written here, integrated with scipy's solve_ivp."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest
from scipy import integrate, stats

from spatial_pendulum.chaos import chaos_map
from spatial_pendulum.chaos.maps import cell_seed, chaotic_fraction, regular_level
from spatial_pendulum.cli.chaos_map import surface_point
from spatial_pendulum.errors import SolverError
from spatial_pendulum.io.cases import preset

G = 9.81
#: The hanging equilibrium's energy of two uniform rods of 1 kg and 1 m: -(3/2 + 1/2) m g l.
HANGING = -2.0 * G


def tables() -> dict:
    cfg = preset("double-physical")
    return {k: v for k, v in cfg.inputs().items() if k != "defaulted"}


def build(samples: int):
    """The command's own cell builder, the grid energy (x) by tilt (y, 90: the double
    pendulum's own axis); picklable (a partial of a module-level function)."""
    return partial(surface_point, tables(), "energy", "tilt", samples)


def absolute(y: np.ndarray) -> np.ndarray:
    """(theta1, theta2, theta1_dot, theta2_dot) of states (k, 4) of the package."""
    y = np.atleast_2d(y)
    return np.column_stack([y[:, 0], y[:, 0] + y[:, 1], y[:, 2], y[:, 2] + y[:, 3]])


def textbook_energy(a: np.ndarray) -> np.ndarray:
    """T + V of the rods in absolute angles: T = (2/3) w1^2 + (1/6) w2^2 + (1/2) w1 w2
    cos(th1 - th2), V = -(3/2) g cos th1 - (1/2) g cos th2 (m = l = 1)."""
    th1, th2, w1, w2 = a.T
    return ((2 / 3) * w1 ** 2 + (1 / 6) * w2 ** 2 + 0.5 * w1 * w2 * np.cos(th1 - th2)
            - 1.5 * G * np.cos(th1) - 0.5 * G * np.cos(th2))


def textbook_rhs(t, Y):
    """Lagrange's equations of the rods, for m pendulums at once (blocks th1, th2, w1,
    w2): (4/3) a1 + (1/2) c a2 = -(1/2) w2^2 s - (3/2) g sin th1 and (1/2) c a1 +
    (1/3) a2 = (1/2) w1^2 s - (1/2) g sin th2, c, s = cos, sin(th1 - th2)."""
    th1, th2, w1, w2 = Y.reshape(4, -1)
    c, s = np.cos(th1 - th2), np.sin(th1 - th2)
    r1 = -0.5 * w2 * w2 * s - 1.5 * G * np.sin(th1)
    r2 = 0.5 * w1 * w1 * s - 0.5 * G * np.sin(th2)
    det = (4 / 3) * (1 / 3) - 0.25 * c * c
    return np.concatenate([w1, w2, ((1 / 3) * r1 - 0.5 * c * r2) / det,
                           ((4 / 3) * r2 - 0.5 * c * r1) / det])


def two_trajectory(states: np.ndarray, t_total: float, d0: float = 1e-8) -> np.ndarray:
    """The two-trajectory exponent of each state (k, 4) (absolute angles): a partner
    d0 away along (1, 1, 1, 1) / 2, both renormalised to d0 every second."""
    m = states.shape[0]
    a = states.T.copy()
    b = a + d0 * 0.5
    total = np.zeros(m)
    for k in range(round(t_total)):
        sol = integrate.solve_ivp(textbook_rhs, (k, k + 1.0),
                                  np.concatenate([a, b], axis=1).reshape(-1),
                                  method="DOP853", rtol=1e-10, atol=1e-10)
        y = sol.y[:, -1].reshape(4, 2 * m)
        a, diff = y[:, :m], y[:, m:] - y[:, :m]
        d = np.linalg.norm(diff, axis=0)
        total += np.log(d / d0)
        b = a + diff * (d0 / d)
    return total / t_total


def small_map(**kw):
    """A cheap map: 2 energies x 1 tilt, 3 states a cell, 4 s each."""
    options = {"t_total": 4.0, "x_name": "energy", "y_name": "tilt", "samples": 3,
               "workers": 1} | kw
    return chaos_map(build(options["samples"]), [8.0, 12.0], [90.0], **options)


# ------------------------------------------------------------------ the states
def test_the_states_lie_on_the_energy_surface_and_the_section():
    ds = small_map()
    states = ds["initial_state"].values  # (tilt, energy, sample, component)
    assert states.shape == (1, 2, 3, 4)
    np.testing.assert_array_equal(ds["component"].values, [0, 1, 2, 3])
    for j, e in enumerate([8.0, 12.0]):
        y = states[0, j]
        # on the section phi = 0 exactly, with phi_dot > 0
        np.testing.assert_array_equal(y[:, 1], 0.0)
        assert np.all(y[:, 3] > 0)
        # the textbook energy: terms up to ~30 J, each rounded to half an ulp (3.6e-15)
        # over ~10 operations and the square root that sets phi_dot: bound 1.2e-13
        # (16 ulp of 32 J); measured 1.2e-14
        np.testing.assert_allclose(textbook_energy(absolute(y)), HANGING + e, rtol=0,
                                   atol=1.2e-13)


def test_the_sampling_is_uniform_in_the_section_coordinates():
    """Uniform on the accessible area A = {p^2 < 2 a (E - V(theta))} of the plane
    (theta, p_theta) means: theta has the density of A's width 2 p_max(theta), and
    u = p / p_max(theta) is uniform on [-1, 1] whatever theta. So (F(theta), (u + 1)
    / 2), with F theta's distribution function, is uniform on the unit square."""
    n, energy = 3600, 9.0
    _, y = build(n)(energy, 90.0, 12345)
    a = absolute(y)
    # on phi = 0 (rods in line): p_theta = p1 + p2 = (11/6) w1 + (5/6) w2, M11 = 8/3,
    # V = -2 g cos(theta); the region's edge p_max = sqrt(2 (8/3) (E - V))
    p = (11 / 6) * a[:, 2] + (5 / 6) * a[:, 3]
    e_abs = HANGING + energy

    def p_max(theta):
        return np.sqrt(np.maximum(2 * (8 / 3) * (e_abs + 2 * G * np.cos(theta)), 0.0))

    u = p / p_max(y[:, 0])
    assert np.all(np.abs(u) <= 1.0)
    edge = math.acos(-e_abs / (2 * G))  # |theta| < edge on the section

    assert np.all(np.abs(y[:, 0]) < edge)
    norm = integrate.quad(p_max, -edge, edge)[0]
    f = np.array([integrate.quad(p_max, -edge, th)[0] / norm for th in y[:, 0]])
    # Kolmogorov-Smirnov: a uniform sample passes at the 0.1 % level (D sqrt(n) <
    # 1.95) with probability 0.999; the seed is fixed, so the test is deterministic
    assert stats.kstest(f, "uniform").pvalue > 1e-3
    assert stats.kstest((u + 1) / 2, "uniform").pvalue > 1e-3
    # and jointly (independence of u and theta): chi-square on a 6 x 6 grid, 100
    # states a cell expected, 35 degrees of freedom, at the 0.1 % level
    counts = np.histogram2d(f, (u + 1) / 2, bins=6, range=[[0, 1], [0, 1]])[0]
    assert stats.chisquare(counts.ravel()).pvalue > 1e-3
    # the test can fail: theta uniform over the same range (the width ignored) is
    # refused by the first check
    wrong = np.random.default_rng(0).uniform(-edge, edge, 400)
    f_wrong = [integrate.quad(p_max, -edge, th)[0] / norm for th in wrong]
    assert stats.kstest(f_wrong, "uniform").pvalue < 1e-3


# ------------------------------------------------------------------ the seed
def test_the_seed_reproduces_the_map_whatever_the_workers():
    serial = small_map(seed=7)
    parallel = small_map(seed=7, workers=2, chunk=2)
    for name in ("lambda_max", "initial_state", "chaotic_fraction"):
        np.testing.assert_array_equal(parallel[name].values, serial[name].values)
    other = small_map(seed=8)
    assert not np.array_equal(other["initial_state"].values, serial["initial_state"].values)
    # every cell its own states: the cell's seed from the map's seed and its place
    _, y = build(3)(12.0, 90.0, cell_seed(7, 0, 1))
    np.testing.assert_array_equal(serial["initial_state"].values[0, 1], y)
    assert cell_seed(7, 0, 1) != cell_seed(7, 1, 0) != cell_seed(8, 0, 1)
    assert serial.attrs["seed"] == 7 and serial.attrs["samples"] == 3


# ------------------------------------------------------------------ the level
def test_the_level_boundary_at_and_one_past():
    ds = small_map()
    lam = ds["lambda_max"].values
    v = float(lam[0, 0, 1])
    at = small_map(level=v)  # an exponent equal to the level is regular
    past = small_map(level=float(np.nextafter(v, -np.inf)))  # one ulp below: chaotic
    np.testing.assert_array_equal(at["lambda_max"].values, lam)
    frac_at, frac_past = at["chaotic_fraction"].values, past["chaotic_fraction"].values
    below = (lam[0, 0] > v).sum()
    assert frac_at[0, 0] == below / 3 and frac_past[0, 0] == (below + 1) / 3
    assert at.attrs["level"] == v
    # the function itself, with a failed (NaN) sample left out
    assert chaotic_fraction([v, v, np.nan], v) == 0.0
    assert chaotic_fraction([v, np.nextafter(v, np.inf), np.nan], v) == 0.5
    assert math.isnan(chaotic_fraction([np.nan, np.nan], v))


def test_the_default_level_is_four_regular_decays():
    # 4 ln(1 + T) / T: 0.1846 at 100 s, 0.1061 at 200 s
    assert regular_level(100.0) == pytest.approx(4 * math.log(101) / 100, rel=1e-15)
    assert small_map().attrs["level"] == regular_level(4.0)


def test_bad_sampling_inputs_are_refused():
    with pytest.raises(SolverError, match="samples must be an integer >= 1"):
        small_map(samples=0)
    with pytest.raises(SolverError, match="seed must be an integer >= 0"):
        small_map(seed=-1)
    with pytest.raises(SolverError, match="level must be a finite number"):
        small_map(level=math.nan)
    with pytest.raises(SolverError, match=r"shape \(samples, n\) = \(3, 4\), got shape \(2, 4\)"):
        chaos_map(build(2), [8.0], [90.0], t_total=1.0, samples=3, workers=1)


def test_a_surface_below_the_section_is_a_failed_cell():
    # 0 J above the hanging state: no state on the section has that energy
    ds = chaos_map(build(2), [0.0, 8.0], [90.0], t_total=2.0, samples=2, workers=1)
    assert np.isnan(ds["lambda_max"].values[0, 0]).all()
    assert "no states at 0 J" in ds["failure"].values[0, 0, 0]
    assert ds["valid"].values.tolist() == [[0, 2]]
    assert np.isnan(ds["chaotic_fraction"].values[0, 0])
    assert np.isfinite(ds["lambda_max"].values[0, 1]).all()


# ------------------------------------------------------------------ the fraction
@pytest.mark.slow
def test_the_chaotic_fraction_of_a_mixed_surface_against_scipy():
    """The double pendulum 9 J above hanging (a mixed surface: regular islands in a
    chaotic sea), 16 states, 200 s. The reference: the textbook equations, scipy's
    DOP853 and two trajectories, on the same states. A regular state's two estimates
    differ by the log of their initial vectors' projections over T (measured at most
    0.007, against a level of 0.106); a chaotic state's by its finite-time
    fluctuations (up to 0.11), but every one lies above the level in both (the least
    0.127): the classes agree state by state."""
    t_total, n = 200.0, 16
    ds = chaos_map(build(n), [9.0], [90.0], t_total=t_total, samples=n, workers=2,
                   x_name="energy", y_name="tilt")
    level = regular_level(t_total)
    lam = ds["lambda_max"].values[0, 0]
    reference = two_trajectory(absolute(ds["initial_state"].values[0, 0]), t_total)
    np.testing.assert_array_equal(lam > level, reference > level)
    fraction = float(ds["chaotic_fraction"].values[0, 0])
    assert fraction == np.mean(reference > level)
    assert 0.25 <= fraction <= 0.75  # a mixed surface: the test can tell
    # the regular states agree closely (both decay like ln(T) / T)
    regular = reference < level
    np.testing.assert_allclose(lam[regular], reference[regular], rtol=0, atol=0.02)
