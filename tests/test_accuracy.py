"""A tiny work-precision study: errors measured against the exact reference, and
falling with the step or tolerance at each method's order."""

import json
import subprocess
import sys

import numpy as np
import pytest

from helpers import optional_import
from spatial_pendulum.analysis import accuracy, exact
from spatial_pendulum.cli.main import main
from spatial_pendulum.errors import ConfigError
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.reports.accuracy import OUTPUT_FILES, write_study
from spatial_pendulum.simulation.simulate import simulate
from spatial_pendulum.viz.accuracy import plot_energy, plot_work_precision

TINY = accuracy.StudySettings(
    rk4_dts=(2e-2, 1e-2), midpoint_dts=(2e-2, 1e-2), dop853_tols=(1e-6, 1e-10),
    gauss4_dts=(5e-2,), gauss6_dts=(1e-1,), gauss8_dts=(1e-1,),
    scipy_tols=(1e-6, 1e-10), radau_tols=(1e-5,), heyoka_tols=(1e-6, 1e-12), repeats=1,
    long_periods=100, long_steps_per_period=25, long_samples_per_period=64)
Y0 = (0.2, 0.5, 2.0, 0.3)  # a libration with p_theta != 0
T_END = 3.0


@pytest.fixture(scope="module")
def study():
    params = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)
    return accuracy.work_precision(params, Y0, T_END, settings=TINY)


def _errors(study, name):
    return {p.value: p.error for p in study.points if p.integrator == name}


def test_errors_are_measured_against_the_exact_reference(study):
    o = exact.orbit(study.params, Y0)
    assert np.array_equal(study.reference, o.state(T_END)[0])
    # recompute one point independently
    run = simulate(Model(study.params), Y0, T_END, rtol=1e-10, atol=1e-10, t_eval=[T_END])
    omega = 2 * np.pi / o.period
    d = np.abs(run.y[-1] - o.state(T_END)[0])
    expect = max(d[0], d[1], d[2] / omega, d[3] / omega)
    assert _errors(study, "dop853")[1e-10] == expect


def test_errors_fall_with_step_and_tolerance(study):
    rk4 = _errors(study, "rk4")
    # order 4: 16 per halving; at dt omega ~ 0.1 the next term still shows (10..25)
    assert 1 / 25 <= rk4[1e-2] / rk4[2e-2] <= 1 / 10
    mid = _errors(study, "midpoint")
    assert mid[1e-2] / mid[2e-2] == pytest.approx(0.25, rel=0.05, abs=0)  # order 2
    # error-controlled methods: 1e4 tighter tolerance, at least 1e2 smaller error
    for name in ("dop853", "scipy-DOP853", "scipy-LSODA"):
        e = _errors(study, name)
        assert e[1e-10] <= 1e-2 * e[1e-6], name
    assert set(_errors(study, "scipy-Radau")) == {1e-5}


def test_heyoka_errors_fall_with_tolerance(study):
    """heyoka is in the extra `all`, which CI installs: absent, this is a counted skip
    that CI refuses (tests/conftest.py), never assertions silently dropped."""
    optional_import("heyoka", "heyoka")
    hy = _errors(study, "heyoka")
    assert set(hy) == set(TINY.heyoka_tols)
    assert hy[1e-12] <= 1e-4 * hy[1e-6]
    assert hy[1e-12] <= 1e-11  # Taylor at 1e-12 against the exact reference


def test_costs_are_recorded(study):
    for p in study.points:
        assert p.wall_time > 0
        assert (p.nfev is None) == (p.integrator == "heyoka")
    mid = [p for p in study.points if p.integrator == "midpoint"]
    assert all(p.extra["newton_iterations"] >= p.nsteps for p in mid)


def test_every_registered_solver_is_in_the_study(study):
    """The study runs every solver of SOLVERS (no list of its own), on its own grid
    (StudySettings.grid) or, for one the settings do not name, the generic one."""
    from spatial_pendulum.integrate import SOLVERS

    ours = [p.integrator for p in study.points if p.integrator in SOLVERS]
    assert list(dict.fromkeys(ours)) == list(SOLVERS)
    for name in SOLVERS:
        assert {p.value for p in study.points if p.integrator == name} <= set(TINY.grid(name))
    assert {p.value for p in study.points if p.integrator == "gauss4"} == {5e-2}


def test_the_grid_of_a_method_without_settings_of_its_own(monkeypatch):
    from dataclasses import dataclass
    from typing import ClassVar

    from spatial_pendulum.integrate import SOLVERS, solvers

    @dataclass(frozen=True)
    class Heun(solvers.RK4):
        name: ClassVar[str] = "heun"

    @dataclass(frozen=True)
    class Adaptive(solvers.DOP853):
        name: ClassVar[str] = "adaptive"

    monkeypatch.setitem(SOLVERS, "heun", Heun)
    monkeypatch.setitem(SOLVERS, "adaptive", Adaptive)
    settings = accuracy.StudySettings(fixed_step_dts=(0.5,), adaptive_tols=(1e-3,))
    assert settings.grid("heun") == (0.5,) and settings.grid("adaptive") == (1e-3,)
    assert settings.grid("rk4") == settings.rk4_dts and settings.grid("taylor") == \
        settings.taylor_tols


def test_figures_take_each_solvers_declared_style(monkeypatch):
    from spatial_pendulum.integrate import SOLVERS
    from spatial_pendulum.viz.accuracy import OTHER_STYLE, REFERENCE_STYLE, style

    for name, cls in SOLVERS.items():
        assert style(name) == cls.style
    assert len({cls.style for cls in SOLVERS.values()} | set(REFERENCE_STYLE.values())) == \
        len(SOLVERS) + len(REFERENCE_STYLE)  # every integrator its own colour and marker
    monkeypatch.setattr(SOLVERS["vern9"], "style", ("C5", "x"))
    assert style("vern9") == ("C5", "x")
    assert style("scipy-Radau") == REFERENCE_STYLE["scipy-Radau"]
    assert style("unknown") == OTHER_STYLE


def test_long_run_energy_midpoint_bounded_rk4_drifts(study):
    runs = {r.integrator: r for r in study.energy_runs}
    assert set(runs) == {"rk4", "dop853", "midpoint", "gauss6"}
    # bounded: the sampled maxima (64 samples a period) of an oscillating error
    # agree to a few per cent between the first and the last tenth
    first, last = runs["midpoint"].growth()
    assert last <= 1.1 * first
    # a linear drift makes the last tenth's maximum ~10 times the first's (plus
    # the oscillating part: 8.3 measured)
    first, last = runs["rk4"].growth()
    assert last >= 5 * first
    k, env = accuracy.energy_envelope(runs["midpoint"])
    assert k[0] == 1 and k[-1] == TINY.long_periods and env.size == TINY.long_periods
    # gauss6 (order 6, 64.5 steps a period, samples on step ends) stays far below the
    # midpoint rule at 25 steps a period (measured 2.7e-10 J against 3.6e-3 J; bound
    # 1e-2 of it) and bounded too (first and last tenth 2.6608e-10 and 2.6628e-10 J)
    g_first, g_last = runs["gauss6"].growth()
    assert g_last <= 1e-2 * runs["midpoint"].growth()[1]
    assert g_last <= 1.1 * g_first


def test_heyoka_system_is_the_generated_rhs():
    hy = optional_import("heyoka", "heyoka")
    params = PendulumParams.uniform_rods(mass1=0.7, length1=0.5, mass2=1.2, length2=0.8,
                                         tilt=0.3, axis_angle=1.1)
    state, rhs = accuracy.heyoka_system(params)
    cf = hy.cfunc(rhs, state)
    y = np.array([0.3, 1.1, 0.7, -0.4])
    assert np.allclose(cf(y), Model(params).acceleration(y), rtol=1e-14, atol=1e-14)


def test_write_study_and_refuse_to_overwrite(study, tmp_path):
    out = tmp_path / "acc"
    paths = write_study(study, out, {"case": "tiny"})
    assert sorted(p.name for p in paths) == sorted(OUTPUT_FILES)
    meta = json.loads((out / "accuracy.json").read_text())
    assert meta["inputs"] == {"case": "tiny"}
    assert meta["study"]["exact"]["motion"] == "libration"
    assert len(meta["study"]["points"]) == len(study.points)
    lines = (out / "work_precision.csv").read_text().splitlines()
    assert lines[0] == "integrator,setting,error,wall_time,nfev,value"
    assert len(lines) == len(study.points) + 1
    assert (out / "work_precision.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ConfigError, match="exists; pass --force"):
        write_study(study, out, {"case": "tiny"})
    write_study(study, out, {"case": "tiny"}, force=True)


def test_work_precision_figure(study):
    from matplotlib.figure import Figure

    fig = plot_work_precision(study)
    ax_t, ax_n = fig.axes
    assert ax_t.get_xlabel() == "wall time [s]"
    assert ax_t.get_ylabel() == "error at t_end vs exact [rad]"
    assert ax_t.get_xscale() == ax_t.get_yscale() == "log"
    # one line per integrator in the wall-time panel; heyoka has no rhs count
    names = {line.get_label() for line in ax_t.get_lines()}
    assert names == {p.integrator for p in study.points}
    assert "heyoka" not in {line.get_label() for line in ax_n.get_lines()}
    rk4 = next(line for line in ax_t.get_lines() if line.get_label() == "rk4")
    assert sorted(rk4.get_ydata()) == sorted(_errors(study, "rk4").values())
    given = Figure()
    assert plot_work_precision(study, fig=given) is given and len(given.axes) == 2


def test_energy_figure_shows_the_per_period_maxima(study):
    fig = plot_energy(study.energy_runs)
    (ax,) = fig.axes
    assert ax.get_ylabel().endswith("[J]") and ax.get_yscale() == "log"
    lines = {line.get_label().split()[0]: line for line in ax.get_lines()}
    run = next(r for r in study.energy_runs if r.integrator == "rk4")
    x, y = lines["rk4"].get_data()
    # the maximum of |E - E(0)| over the samples of each period, recomputed here
    first = run.energy_error[(run.t > 0) & (run.t <= 1 + 1e-9)].max()
    assert x[0] == 1 and x[-1] == TINY.long_periods
    assert y[0] == first


def test_equilibrium_has_nothing_to_measure(seed_params):
    with pytest.raises(accuracy.SolverError, match="equilibrium"):
        accuracy.work_precision(seed_params, (0.0, 0.0, 0.0, 0.0), 1.0, settings=TINY)


CONFIG = """
[body1]
mass = 1.0
length = 1.0
[body2]
mass = 1.0
length = 1.0
[initial]
theta = 0.2
phi = 0.5
theta_dot = 2.0
phi_dot = 0.3
[solver]
t_end = 3.0
"""


def test_accuracy_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(accuracy, "DEFAULT_SETTINGS", TINY)
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "out"
    assert main(["accuracy", str(cfg), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "scipy-LSODA" in text and "long run midpoint" in text
    assert all((out / n).exists() for n in OUTPUT_FILES)
    # refused before any work without --force
    assert main(["accuracy", str(cfg), "--out", str(out), "--quiet"]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert main(["accuracy", str(cfg), "--out", str(out), "--quiet", "--force"]) == 0
    assert capsys.readouterr().out == ""


def test_accuracy_imports_no_plotting_or_heyoka_until_used():
    code = ("import sys, spatial_pendulum.analysis.accuracy, spatial_pendulum.cli.accuracy, "
            "spatial_pendulum.reports.accuracy, spatial_pendulum.viz.accuracy; "
            "print('matplotlib' in sys.modules, 'heyoka' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert res.stdout.split() == ["False", "False"]
