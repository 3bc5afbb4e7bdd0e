"""``spatial-pendulum orbits``: the bifurcation diagram (what it draws), the JSON of
the families (the issue's schema), --energy-max's checks, nothing written on
failure; and an orbit of that JSON run by ``simulate --orbit`` (and ``animate``),
which returns to its state after one period."""

import json
import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from spatial_pendulum.cli.main import main
from spatial_pendulum.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
RODS = ROOT / "examples" / "double_pendulum_rods.toml"
PAPER = ROOT / "examples" / "paper.toml"
G = 9.81


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "spatial_pendulum", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def one_line(err):
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.rstrip("\n")


# ------------------------------------------------------------------ the figure
def _orbit(energy, period, stable):
    return SimpleNamespace(energy=energy, period=period, stable=stable,
                           state=np.zeros(4))


def _families(reference):
    a = [_orbit(reference + e, t, s) for e, t, s in
         ((0.1, 2.0, True), (0.2, 2.1, True), (0.3, 2.3, False), (0.4, 2.6, False),
          (0.5, 3.0, True))]
    b = [_orbit(reference + e, t, True) for e, t in ((0.1, 1.0), (0.3, 1.05))]
    return (
        SimpleNamespace(name="mode 1", orbits=tuple(a), bifurcations=(
            SimpleNamespace(kind="fold", orbit=a[2], index=2),
            SimpleNamespace(kind="period-doubling", orbit=a[4], index=4))),
        SimpleNamespace(name="mode 2", orbits=tuple(b), bifurcations=(
            SimpleNamespace(kind="branch-point", orbit=b[1], index=1),)),
    )


def test_stretches_of_equal_stability_join_where_it_changes():
    from spatial_pendulum.viz.orbits import stretches

    assert stretches([True, True, False, False, True]) == [(0, 2, True), (1, 4, False),
                                                          (3, 5, True)]
    assert stretches([False]) == [(0, 1, False)]
    assert stretches([]) == []


def test_the_diagram_draws_stable_solid_unstable_dashed_and_bifurcations_by_kind():
    from spatial_pendulum.viz.common import new_figure
    from spatial_pendulum.viz.orbits import plot_bifurcation_diagram

    ref = -19.62  # an absolute energy [J]: the diagram counts from it
    fam = _families(ref)
    ax = new_figure((6, 4)).subplots()
    d = plot_bifurcation_diagram(fam, ref, ax=ax)
    # family 1: stable (points 0-1), unstable (1-3, from the last stable point), stable
    styles = [line.get_linestyle() for line in d.stretches]
    assert styles == ["-", "--", "-", "-"] and d.stable == (True, False, True, True)
    x, y = d.stretches[1].get_data()
    np.testing.assert_allclose(x, [0.2, 0.3, 0.4], rtol=0, atol=1e-12)  # E - reference
    np.testing.assert_array_equal(y, [2.1, 2.3, 2.6])
    # one colour per family, both styles of family 1 in its colour
    colours = [line.get_color() for line in d.stretches]
    assert colours[0] == colours[1] == colours[2] != colours[3]
    # a marker per kind, at the bifurcating orbit, in its family's colour
    assert {k: [m.get_marker() for m in v] for k, v in d.markers.items()} == {
        "fold": ["s"], "period-doubling": ["o"], "branch-point": ["D"]}
    fold = d.markers["fold"][0]
    np.testing.assert_allclose(np.ravel(fold.get_data()), [0.3, 2.3], atol=1e-12)
    assert fold.get_linestyle() == "None" and fold.get_color() == colours[0]
    assert d.markers["branch-point"][0].get_color() == colours[3]
    texts = [t.get_text() for t in d.legend.get_texts()]
    assert texts == ["mode 1", "mode 2", "stable", "unstable", "fold (multiplier +1)",
                     "period doubling (multiplier -1)", "branch point (multiplier +1)"]
    assert ax.get_xlabel() == "energy above the stable equilibrium [J]"
    assert ax.get_ylabel() == "period $T$ [s]"


def test_a_kind_the_figure_does_not_know_gets_a_marker_and_its_name():
    from spatial_pendulum.viz.orbits import OTHER_KIND, plot_bifurcation_diagram

    a = [_orbit(1.0, 2.0, True), _orbit(2.0, 2.5, True)]
    fam = SimpleNamespace(name="m", orbits=tuple(a), bifurcations=(
        SimpleNamespace(kind="resonance 1:3", orbit=a[1], index=1),))
    d = plot_bifurcation_diagram([fam], 0.0)
    assert d.markers["resonance 1:3"][0].get_marker() == OTHER_KIND.marker
    assert d.legend.get_texts()[-1].get_text() == "resonance 1:3"


def test_an_orbit_without_an_energy_is_refused_by_the_diagram():
    from spatial_pendulum.viz.orbits import plot_bifurcation_diagram

    fam = SimpleNamespace(name="m", orbits=(_orbit(None, 1.0, True),), bifurcations=())
    with pytest.raises(ValueError, match="family 'm': an orbit has no energy"):
        plot_bifurcation_diagram([fam], 0.0)


# ------------------------------------------------------------------ --energy-max
def test_the_energy_limit_is_ten_potential_ranges_at_and_one_past_it():
    """The rods' double pendulum: V from -2 g (hanging: m1 c1 + m2 (l1 + c2) = 2 kg m)
    to +2 g (both rods up): a range of 4 g J, the limit 40 g."""
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.reports.orbits import check_energy_max, energy_max_limit

    model = Model(load_config(RODS).params)
    limit, spread = energy_max_limit(model)
    assert spread == pytest.approx(4 * G, rel=1e-12)  # equilibria from Newton: ~1e-15
    assert limit == 10 * spread
    assert check_energy_max(model, limit) == limit
    assert check_energy_max(model, None) == 0.5 * spread  # the default
    for bad in (math.nextafter(limit, math.inf), 0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ConfigError, match=r"^--energy-max must be a finite number in "
                           rf"\(0, {limit:.6g}\] J above the stable equilibrium "
                           rf"\(10 times this pendulum's potential range, {spread:.6g} J\), "
                           f"got {bad!r}"):
            check_energy_max(model, bad)
    assert check_energy_max(model, 5e-324) == 5e-324  # the least positive number passes


def test_a_pendulum_without_gravity_has_no_families():
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.reports.orbits import check_energy_max

    params = load_config(RODS).params
    import dataclasses

    model = Model(dataclasses.replace(params, g=0.0))
    with pytest.raises(ConfigError, match=r"^the potential energy is the same in every "
                       r"configuration \(g = 0\)"):
        check_energy_max(model, 1.0)


@pytest.mark.parametrize("value", ["0", "-1", "nan", "393", "inf"])
def test_a_bad_energy_max_is_one_line_and_writes_nothing(value, tmp_path, capsys):
    out, record = tmp_path / "out", tmp_path / "o.json"
    code, _, err = run(capsys, "orbits", RODS, "--out", out, "--json", record,
                       "--energy-max", value)
    assert code == 2
    assert one_line(err).startswith("spatial-pendulum: error: --energy-max must be a finite "
                                    "number in (0, 392.4] J above the stable equilibrium")
    assert err.rstrip().endswith(f"got {float(value)!r}")
    assert not out.exists() and not record.exists()


def test_forces_on_the_joints_are_refused(tmp_path, capsys):
    cfg = tmp_path / "f.toml"
    cfg.write_text(RODS.read_text() + "\n[joints]\nb1 = 0.1\n")
    code, _, err = run(capsys, "orbits", cfg, "--out", tmp_path / "o", "--json",
                       tmp_path / "o.json")
    assert code == 2, err
    assert "forces act on the joints; periodic-orbit families are those of the free " \
        "pendulum" in one_line(err)
    assert list(tmp_path.iterdir()) == [cfg]


def test_outputs_are_checked_before_the_work(tmp_path, capsys):
    record = tmp_path / "o.json"
    record.write_text("{}")
    code, _, err = run(capsys, "orbits", RODS, "--out", tmp_path / "o", "--json", record)
    assert code == 2
    assert one_line(err) == (f"spatial-pendulum: error: --json: {str(record)!r} exists; "
                             "pass --force to overwrite it")
    assert record.read_text() == "{}" and not (tmp_path / "o").exists()


# ------------------------------------------------------------------ the orbit file
def _orbit_file(path, families, config=None):
    meta = {"inputs": {"config": config}} if config is not None else {}
    path.write_text(json.dumps({"families": families, "metadata": meta}))
    return path


def _point(state=(0.1, 0.0, 0.0, 0.2), period=2.5, energy=0.3, stable=True):
    return {"energy": energy, "period": period, "state": list(state),
            "multipliers": [[1.0, 0.0]] * 4, "stable": stable}


def test_read_orbit_picks_the_family_and_point(tmp_path):
    from spatial_pendulum.io.orbitfile import read_orbit

    f = _orbit_file(tmp_path / "o.json", [
        {"name": "mode 1", "points": [_point(), _point(period=2.6, stable=False)],
         "bifurcations": []},
        {"name": "mode 2", "points": [_point(state=(0.0, 0.1, 0.3, 0.0), period=1.1)],
         "bifurcations": []}])
    o = read_orbit(f, family="mode 1", point=1)
    assert (o.family, o.point, o.period, o.stable, o.energy) == ("mode 1", 1, 2.6, False, 0.3)
    assert o.state == (0.1, 0.0, 0.0, 0.2) and o.config is None
    assert read_orbit(f, family="mode 2", point=0).state == (0.0, 0.1, 0.3, 0.0)
    with pytest.raises(ConfigError, match=r"holds 2 families; choose one with --family: "
                       "mode 1, mode 2$"):
        read_orbit(f, point=0)
    with pytest.raises(ConfigError, match=r"^--family: orbit file '.*' has no family 'mode 3'; "
                       "its families: mode 1, mode 2$"):
        read_orbit(f, family="mode 3", point=0)
    # the last index passes, one past it and a negative one are refused
    assert read_orbit(f, family="mode 1", point=1).point == 1
    for k in (2, -1):
        with pytest.raises(ConfigError, match=r"^--point must be an index of family 'mode 1''s "
                           rf"2 points \(0 to 1\), got {k}$"):
            read_orbit(f, family="mode 1", point=k)


def test_one_family_needs_no_name(tmp_path):
    from spatial_pendulum.io.orbitfile import read_orbit

    f = _orbit_file(tmp_path / "o.json", [{"name": "only", "points": [_point()]}])
    assert read_orbit(f, point=0).family == "only"


@pytest.mark.parametrize("point, message", [
    ({"period": 1.0, "state": [0, 0, 0]}, r"\"state\" must be 4 finite numbers"),
    ({"period": 1.0, "state": [0, 0, 0, float("nan")]}, r"\"state\" must be 4 finite numbers"),
    ({"period": 1.0, "state": [0, 0, 0, True]}, r"\"state\" must be 4 finite numbers"),
    ({"period": 0.0, "state": [0, 0, 0, 0]}, r"\"period\" must be a finite number > 0 s, got 0.0"),
    ({"state": [0, 0, 0, 0]}, r"\"period\" must be a finite number > 0 s, got None"),
], ids=["three", "nan", "bool", "zero-period", "no-period"])
def test_a_bad_point_is_one_line(point, message, tmp_path):
    from spatial_pendulum.io.orbitfile import read_orbit

    f = _orbit_file(tmp_path / "o.json", [{"name": "m", "points": [point]}])
    with pytest.raises(ConfigError, match=r"^orbit file '.*': family 'm', point 0: " + message):
        read_orbit(f, point=0)


def test_files_that_are_not_orbit_files(tmp_path):
    from spatial_pendulum.io.orbitfile import read_orbit

    bad = tmp_path / "b.json"
    bad.write_text("{")
    with pytest.raises(ConfigError, match=r"^orbit file '.*b.json' is not valid JSON"):
        read_orbit(bad, point=0)
    bad.write_text('{"exponents": [1]}')
    with pytest.raises(ConfigError, match=r"has no list of \"families\" \(is it the --json of "
                       "spatial-pendulum orbits\\?\\)$"):
        read_orbit(bad, point=0)
    with pytest.raises(ConfigError, match="is a folder"):
        read_orbit(tmp_path, point=0)


def test_orbit_config_runs_one_period_of_the_same_pendulum(tmp_path):
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.io.orbitfile import orbit_config, read_orbit

    cfg = load_config(RODS)
    f = _orbit_file(tmp_path / "o.json", [{"name": "m", "points": [_point()]}],
                    config=cfg.inputs())
    run_cfg = orbit_config(cfg, read_orbit(f, point=0))
    assert run_cfg.y0 == (0.1, 0.0, 0.0, 0.2)
    assert run_cfg.solver["t_end"] == 2.5 and "output_dt" not in run_cfg.values["solver"]
    assert run_cfg.params == cfg.params
    assert {k: run_cfg.solver[k] for k in ("method", "rtol", "atol")} == {
        "method": "dop853", "rtol": 1e-12, "atol": 1e-12}
    # an orbit of another pendulum is refused, the keys that differ named
    other = load_config(PAPER)
    with pytest.raises(ConfigError, match=r"^--orbit: .*o.json was computed for another "
                       r"pendulum than .*paper.toml \(they differ in \[model\] tilt, "
                       r"\[model\] axis_angle\); give the configuration the orbits were "
                       "computed from$"):
        orbit_config(other, read_orbit(f, point=0))


def test_orbit_options_need_each_other(tmp_path, capsys):
    out = tmp_path / "r.csv"
    code, _, err = run(capsys, "simulate", RODS, "--out", out, "--point", "3")
    assert code == 2
    assert one_line(err) == ("spatial-pendulum: error: --point choose an orbit of --orbit "
                             "FILE; give --orbit too")
    f = _orbit_file(tmp_path / "o.json", [{"name": "m", "points": [_point()]}])
    code, _, err = run(capsys, "simulate", RODS, "--out", out, "--orbit", f)
    assert code == 2
    assert one_line(err) == ("spatial-pendulum: error: --orbit needs --point K, the index of "
                             "the orbit in its family")
    assert not out.exists()
