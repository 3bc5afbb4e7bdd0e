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
from spatial_pendulum.errors import ConfigError, ParameterError
from spatial_pendulum.orbits.bifurcations import BRANCH_POINT, FOLD, PERIOD_DOUBLING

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
def _orbit(energy, period, stable, state=None):
    """A stand-in orbit; its state (what orders bifurcations within an interval)
    defaults to (energy, period, 0, 0), so that it lies along its family's chord."""
    if state is None:
        state = [0.0 if energy is None else energy, period, 0.0, 0.0]
    return SimpleNamespace(energy=energy, period=period, stable=stable,
                           state=np.array(state, dtype=float))


def _families(reference):
    a = [_orbit(reference + e, t, s) for e, t, s in
         ((0.1, 2.0, True), (0.2, 2.1, True), (0.3, 2.3, False), (0.4, 2.6, False),
          (0.5, 3.0, True))]
    b = [_orbit(reference + e, t, True) for e, t in ((0.1, 1.0), (0.3, 1.05))]
    return (
        SimpleNamespace(name="mode 1", orbits=tuple(a), bifurcations=(
            SimpleNamespace(kind=FOLD, orbit=_orbit(reference + 0.25, 2.2, False), index=1),
            SimpleNamespace(kind=PERIOD_DOUBLING,
                            orbit=_orbit(reference + 0.45, 2.8, True), index=3))),
        SimpleNamespace(name="mode 2", orbits=tuple(b), bifurcations=(
            SimpleNamespace(kind=BRANCH_POINT, orbit=_orbit(reference + 0.2, 1.02, True),
                            index=0),)),
    )


def test_stretches_of_equal_stability_join_where_it_changes():
    from spatial_pendulum.viz.orbits import stretches

    assert stretches([True, True, False, False, True]) == [(0, 2, True), (1, 4, False),
                                                          (3, 5, True)]
    assert stretches([False]) == [(0, 1, False)]
    assert stretches([]) == []


def test_the_curve_passes_through_each_bifurcation_in_its_place():
    from spatial_pendulum.viz.orbits import curve

    fam = _families(0.0)[0]
    path, flags = curve(fam)
    assert [o.energy for o in path] == [0.1, 0.2, 0.25, 0.3, 0.4, 0.45, 0.5]
    # a located orbit takes the stability of the orbit before it, whatever its own
    assert flags == [True, True, True, False, False, False, True]
    # two in one interval go in the order of their distance from its start
    two = SimpleNamespace(name="m", orbits=fam.orbits[:2], bifurcations=(
        SimpleNamespace(kind=FOLD, orbit=_orbit(0.18, 2.08, True), index=0),
        SimpleNamespace(kind=FOLD, orbit=_orbit(0.12, 2.02, True), index=0)))
    assert [o.energy for o in curve(two)[0]] == [0.1, 0.12, 0.18, 0.2]
    # the order is that of the states' fraction of the chord, not of a distance in
    # (energy, period) that adds joules to seconds: x lies at 0.8 of the chord but
    # nearest the start in (energy, period), y at 0.2 but far in both
    a, b = _orbit(0.0, 1.0, True, [0, 0, 0, 0]), _orbit(1.0, 1.0, True, [1, 0, 0, 0])
    x = _orbit(0.01, 1.0, True, [0.8, 0, 0, 0])
    y = _orbit(0.5, 5.0, True, [0.2, 0, 0, 0])
    mixed = SimpleNamespace(name="m", orbits=(a, b), bifurcations=(
        SimpleNamespace(kind=FOLD, orbit=x, index=0),
        SimpleNamespace(kind=FOLD, orbit=y, index=0)))
    assert curve(mixed)[0] == [a, y, x, b]
    # one past the last orbit has no place on the curve (its marker is still drawn)
    past = SimpleNamespace(name="m", orbits=fam.orbits[:2], bifurcations=(
        SimpleNamespace(kind=FOLD, orbit=_orbit(0.3, 2.2, True), index=1),))
    assert len(curve(past)[0]) == 2


def test_the_diagram_draws_stable_solid_unstable_dashed_and_bifurcations_by_kind():
    from spatial_pendulum.viz.common import new_figure
    from spatial_pendulum.viz.orbits import plot_bifurcation_diagram

    ref = -19.62  # an absolute energy [J]: the diagram counts from it
    fam = _families(ref)
    ax = new_figure((6, 4)).subplots()
    d = plot_bifurcation_diagram(fam, ref, ax=ax)
    # family 1: stable up to the fold, unstable from it to the period doubling, then
    # stable; family 2 stable throughout
    styles = [line.get_linestyle() for line in d.stretches]
    assert styles == ["-", "--", "-", "-"] and d.stable == (True, False, True, True)
    x, y = d.stretches[1].get_data()
    np.testing.assert_allclose(x, [0.25, 0.3, 0.4, 0.45], rtol=0, atol=1e-12)  # E - ref
    np.testing.assert_array_equal(y, [2.2, 2.3, 2.6, 2.8])
    np.testing.assert_allclose(d.stretches[0].get_xdata(), [0.1, 0.2, 0.25], atol=1e-12)
    np.testing.assert_allclose(d.stretches[3].get_xdata(), [0.1, 0.2, 0.3], atol=1e-12)
    # one colour per family, both styles of family 1 in its colour
    colours = [line.get_color() for line in d.stretches]
    assert colours[0] == colours[1] == colours[2] != colours[3]
    # a marker per kind, at the bifurcating orbit, in its family's colour
    assert {k: [m.get_marker() for m in v] for k, v in d.markers.items()} == {
        "fold": ["s"], "period-doubling": ["o"], "branch-point": ["D"]}
    fold = d.markers["fold"][0]
    np.testing.assert_allclose(np.ravel(fold.get_data()), [0.25, 2.2], atol=1e-12)
    assert fold.get_linestyle() == "None" and fold.get_color() == colours[0]
    assert d.markers["branch-point"][0].get_color() == colours[3]
    texts = [t.get_text() for t in d.legend.get_texts()]
    assert texts == ["mode 1", "mode 2", "stable", "unstable", "fold (multiplier +1)",
                     "period doubling (multiplier -1)", "branch point (multiplier +1)"]
    assert ax.get_xlabel() == "energy above the stable equilibrium [J]"
    assert ax.get_ylabel() == "period $T$ [s]"


def test_a_kind_declares_its_own_marker_and_label():
    """The figure reads the marker and the legend's words from the kind object (no
    table of names in viz): a kind the package does not define is drawn as it says."""
    from spatial_pendulum.orbits.bifurcations import BifurcationKind
    from spatial_pendulum.viz.orbits import plot_bifurcation_diagram

    own = BifurcationKind("resonance-2:5", 0.618, "P", "my resonance 2:5")
    a = [_orbit(1.0, 2.0, True), _orbit(2.0, 2.5, True)]
    fam = SimpleNamespace(name="m", orbits=tuple(a), bifurcations=(
        SimpleNamespace(kind=own, orbit=a[1], index=1),))
    d = plot_bifurcation_diagram([fam], 0.0)
    assert d.markers["resonance-2:5"][0].get_marker() == "P"
    assert d.legend.get_texts()[-1].get_text() == "my resonance 2:5"


def test_the_kinds_keep_their_json_names_and_distinct_markers():
    from spatial_pendulum.orbits.bifurcations import KINDS

    assert [k.name for k in KINDS] == ["fold", "branch-point", "period-doubling",
                                       "resonance-1:3", "resonance-1:4"]
    assert len({k.marker for k in KINDS}) == len(KINDS)
    # the trace s = mu + 1/mu of the pair at each kind's multiplier
    roots = {k.name: k.root for k in KINDS}
    for name, mu in (("fold", 1.0), ("period-doubling", -1.0),
                     ("resonance-1:3", np.exp(2j * np.pi / 3)),
                     ("resonance-1:4", 1j)):
        assert roots[name] == pytest.approx((mu + 1 / mu).real, abs=1e-15)
    assert [k.name for k in KINDS if k.switches] == ["branch-point", "period-doubling"]


def test_an_orbit_without_an_energy_is_refused_by_the_diagram():
    from spatial_pendulum.viz.orbits import plot_bifurcation_diagram

    fam = SimpleNamespace(name="m", orbits=(_orbit(1.0, 1.0, True), _orbit(None, 1.0, True)),
                          bifurcations=())
    with pytest.raises(ParameterError, match="family 'm': orbit 1 has no energy") as err:
        plot_bifurcation_diagram([fam], 0.0)
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------ --energy-max
def test_the_energy_range_runs_from_the_first_orbits_to_ten_potential_ranges():
    """The rods' double pendulum: V from -2 g (hanging: m1 c1 + m2 (l1 + c2) = 2 kg m)
    to +2 g (both rods up): a range of 4 g J, the limit 40 g, the first orbits at
    2.5e-5 of the range. At each end and one past it."""
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.reports.orbits import EnergyRange

    r = EnergyRange.of(Model(load_config(RODS).params))
    assert r.spread == pytest.approx(4 * G, rel=1e-12)  # equilibria from Newton: ~1e-15
    assert (r.limit, r.start) == (10 * r.spread, 2.5e-5 * r.spread)
    assert r.check(r.limit) == r.limit
    assert r.check(math.nextafter(r.start, math.inf)) > r.start
    assert r.check(None) == 0.5 * r.spread  # the default
    for bad in (math.nextafter(r.limit, math.inf), r.start, 0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ConfigError, match=r"^--energy-max must be a finite number in "
                           rf"\({r.start:.6g}, {r.limit:.6g}\] J above the stable equilibrium "
                           r"\(from the first orbits' energy to 10 times this pendulum's "
                           rf"potential range, {r.spread:.6g} J\), got {bad!r}$"):
            r.check(bad)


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


@pytest.mark.parametrize("value", ["0", "-1", "nan", "393", "inf", "0.0005"])
def test_a_bad_energy_max_is_one_line_and_writes_nothing(value, tmp_path, capsys):
    out, record = tmp_path / "out", tmp_path / "o.json"
    code, _, err = run(capsys, "orbits", RODS, "--out", out, "--json", record,
                       "--energy-max", value)
    assert code == 2
    assert one_line(err).startswith("spatial-pendulum: error: --energy-max must be a finite "
                                    "number in (0.000981, 392.4] J above the stable "
                                    "equilibrium")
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
        with pytest.raises(ConfigError, match=r"^--point must be an index of the 2 points of "
                           rf"family 'mode 1' \(0 to 1\), got {k}$"):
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
    assert one_line(err) == ("spatial-pendulum: error: --point chooses an orbit of --orbit "
                             "FILE; give --orbit too")
    code, _, err = run(capsys, "simulate", RODS, "--out", out, "--family", "m", "--point", "3")
    assert code == 2
    assert one_line(err) == ("spatial-pendulum: error: --family and --point choose an orbit "
                             "of --orbit FILE; give --orbit too")
    f = _orbit_file(tmp_path / "o.json", [{"name": "m", "points": [_point()]}])
    code, _, err = run(capsys, "simulate", RODS, "--out", out, "--orbit", f)
    assert code == 2
    assert one_line(err) == ("spatial-pendulum: error: --orbit needs --point K, the index of "
                             "the orbit in its family")
    assert not out.exists()


# ------------------------------------------------------------------ the command
#: --energy-max of the command's runs [J]: far enough up the rods' families (4 g =
#: 39.24 J of potential range) for the first period doubling of mode 1 (near 1.9 J).
E_MAX = 3.0
POINT_KEYS = {"energy", "period", "state", "multipliers", "stable"}
BIFURCATION_KEYS = {"kind", "energy", "period", "state"}
KINDS = {"fold", "branch-point", "period-doubling"}


@pytest.fixture(scope="module")
def orbits_run(tmp_path_factory):
    """The command as a process on the rods' double pendulum: (process, JSON path,
    figure path)."""
    folder = tmp_path_factory.mktemp("orbits")
    record, out = folder / "orbits.json", folder / "out"
    proc = cli("orbits", RODS, "--out", out, "--json", record, "--energy-max", E_MAX)
    return proc, record, out / "bifurcation_diagram.png"


def _linear_periods():
    """The rods' linear periods from the absolute angles a1 = theta, a2 = theta + phi
    (uniform rods of 1 kg and 1 m): T = (4/3 a1'^2 + 1/3 a2'^2 + a1' a2') / 2 and
    V = g (3/2 a1^2 + 1/2 a2^2) / 2 to second order, so omega^2 are the
    eigenvalues of M^-1 K with M = [[4/3, 1/2], [1/2, 1/3]], K = g diag(3/2, 1/2)."""
    M = np.array([[4 / 3, 1 / 2], [1 / 2, 1 / 3]])
    K = G * np.diag([1.5, 0.5])
    omega = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    return 2 * math.pi / omega  # mode 0 (the slow one) first


def test_the_command_writes_the_issues_schema(orbits_run):
    proc, record, figure = orbits_run
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no progress off a terminal
    assert f"wrote {record}, {figure}" in proc.stdout
    data = json.loads(record.read_text())
    assert set(data) == {"families", "reference_energy", "equilibrium", "energy_max", "units",
                         "metadata"}
    assert [f["name"] for f in data["families"]] == ["mode 0", "mode 1"]
    for fam in data["families"]:
        assert set(fam) == {"name", "points", "bifurcations"}
        assert len(fam["points"]) >= 3
        for p in fam["points"]:
            assert set(p) == POINT_KEYS
            assert len(p["state"]) == 4 and all(isinstance(v, float) for v in p["state"])
            assert len(p["multipliers"]) == 4 and all(len(m) == 2 for m in p["multipliers"])
            assert isinstance(p["stable"], bool) and p["period"] > 0
            # stable: every multiplier on the unit circle (the core's 1e-5)
            assert p["stable"] == (max(math.hypot(*m) for m in p["multipliers"]) <= 1 + 1e-5)
        for b in fam["bifurcations"]:
            assert set(b) == BIFURCATION_KEYS and b["kind"] in KINDS
    kinds = [b["kind"] for f in data["families"] for b in f["bifurcations"]]
    assert "period-doubling" in kinds  # mode 1's, below E_MAX
    assert data["energy_max"] == E_MAX
    meta = data["metadata"]
    assert meta["inputs"]["command"] == "orbits"
    assert meta["inputs"]["settings"]["energy_max"] == E_MAX
    assert meta["inputs"]["config"]["model"]["tilt"] == 90.0
    from PIL import Image

    with Image.open(figure) as im:
        assert json.loads(im.text["Description"])["input_sha256"] == meta["input_sha256"]


def test_energies_are_above_the_stable_equilibrium(orbits_run):
    """The reference is the hanging rods' energy, -(m1 c1 + m2 (l1 + c2)) g = -2 g;
    each point's energy is its state's energy (an independent formula, tests/helpers)
    less that, to the shooting's tolerance on the energy condition."""
    from helpers import independent_energy_p_theta
    from spatial_pendulum.io.config import load_config

    _, record, _ = orbits_run
    data = json.loads(record.read_text())
    assert data["reference_energy"] == pytest.approx(-2 * G, rel=1e-14)
    assert data["equilibrium"] == pytest.approx({"theta": 0.0, "phi": 0.0}, abs=1e-12)
    params = load_config(RODS).params
    for fam in data["families"]:
        states = [p["state"] for p in fam["points"]] + [b["state"] for b in fam["bifurcations"]]
        energies = [p["energy"] for p in fam["points"]] + [b["energy"] for b in
                                                            fam["bifurcations"]]
        absolute, _ = independent_energy_p_theta(params, np.array(states))
        # a few ulp of 20 J: the two formulas round differently
        np.testing.assert_allclose(absolute + 2 * G, energies, rtol=0, atol=1e-12)
        e = np.array([p["energy"] for p in fam["points"]])
        # the first orbit: 2.5e-5 of the 4 g range up (start_energy), as the shooting
        # keeps the energy of its linear guess, whose nonlinear potential is off by
        # O(a^2) relative, a ~ 0.01 rad the amplitude (measured 9e-6)
        assert e[0] == pytest.approx(2.5e-5 * 4 * G, rel=1e-4)
        # continued up to E_MAX and no further: the last orbit corrected at E_MAX
        # (its energy residual below 10 tol = 1e-10 J, continue_energy), the one
        # before below it; the JSON's energies round-trip exactly
        assert e[-1] == pytest.approx(E_MAX, rel=0, abs=1e-10)
        assert e.max() <= E_MAX + 1e-10 and e[-2] < E_MAX


def test_the_smallest_orbits_have_the_linear_periods(orbits_run):
    """The period grows linearly in the energy near 0 (T = T0 + c E + O(E^2)): the
    line through a family's first two orbits (1e-3 and a few 1e-3 J up) meets E = 0
    at the linear period, to the neglected c2 E1 E2 (measured slopes change by under
    1 % over the next orbits: below 1e-6 relative); the first orbit alone is off by
    c E, 2e-4 relative on mode 1, which is why the line is drawn."""
    _, record, _ = orbits_run
    data = json.loads(record.read_text())
    at_zero = []
    for fam in data["families"]:
        (e1, t1), (e2, t2) = ((p["energy"], p["period"]) for p in fam["points"][:2])
        assert t2 > t1  # the pendulum softens: longer periods higher up
        at_zero.append(t1 - e1 * (t2 - t1) / (e2 - e1))
    np.testing.assert_allclose(at_zero, _linear_periods(), rtol=1e-6)  # measured 1e-7


def test_every_state_is_on_its_orbit(orbits_run):
    """Each point's state, run for its period by scipy's DOP853 (an independent
    integrator) on the compiled field, returns to itself: the shooting's residual
    (below its tol, 1e-11) plus scipy's global error at rtol = atol = 1e-12 over a
    period (about 100 steps: ~1e-10), grown by at most the largest multiplier."""
    from scipy.integrate import solve_ivp

    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.model.compiled import Model

    _, record, _ = orbits_run
    data = json.loads(record.read_text())
    model = Model(load_config(RODS).params)
    worst, at = 0.0, None
    for fam in data["families"]:
        for p in fam["points"]:
            y0 = np.array(p["state"])
            sol = solve_ivp(lambda t, y: model.acceleration(y), (0.0, p["period"]), y0,
                            method="DOP853", rtol=1e-12, atol=1e-12)
            grow = max(math.hypot(*m) for m in p["multipliers"])
            miss = float(np.abs(sol.y[:, -1] - y0).max())
            assert miss <= 1e-9 * grow, (fam["name"], p["energy"], miss)
            # and it moved: half a period away it is elsewhere
            half = solve_ivp(lambda t, y: model.acceleration(y), (0.0, p["period"] / 2), y0,
                             method="DOP853", rtol=1e-10, atol=1e-10)
            assert np.abs(half.y[:, -1] - y0).max() > 1e-3
            if miss >= worst:
                worst, at = miss, (y0, p["period"], grow)
    # the return test can see a wrong period: the worst point run dT = 1e-5 T longer
    # is displaced by f(y0) dT (measured 8e-5, 1e5 times the return bound), up to
    # its miss (the bound) and the second-order term J f dT^2 / 2: 1e-3 of f dT for
    # abs(J) dT / 2 below 1e-3 (abs(J) ~ 10 1/s, dT ~ 1e-5 s; measured 4e-6 of it)
    y0, period, grow = at
    dt = 1e-5 * period
    longer = solve_ivp(lambda t, y: model.acceleration(y), (0.0, period + dt), y0,
                       method="DOP853", rtol=1e-12, atol=1e-12)
    shift = model.acceleration(y0) * dt
    assert np.abs(shift).max() > 1e3 * 1e-9 * grow
    np.testing.assert_allclose(longer.y[:, -1] - y0, shift, rtol=0,
                               atol=1e-9 * grow + 1e-3 * np.abs(shift).max())


def test_the_figure_draws_what_the_json_holds(tmp_path):
    """The job's figure: every orbit of every family drawn at its energy above the
    equilibrium, inside a stretch of its own stability (solid: stable, dashed: not;
    a stretch's first point may be the last of the one before, or a bifurcation), a
    marker per bifurcation found, of its kind."""
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.reports.orbits import figure, orbit_study
    study = orbit_study(load_config(RODS), E_MAX)
    ax = figure(study).axes[0]
    lines = [ln for ln in ax.get_lines() if ln.get_linestyle() != "None"]
    marks = [ln for ln in ax.get_lines() if ln.get_linestyle() == "None"]
    ref = study.reference_energy
    stable = {(round(o.energy - ref, 12), round(o.period, 12)): o.stable
              for f in study.families for o in f.orbits}
    drawn = set()
    for ln in lines:
        assert ln.get_linestyle() in ("-", "--")
        pts = [(round(x, 12), round(y, 12)) for x, y in zip(*ln.get_data(), strict=True)]
        for p in pts[1:]:
            if p in stable:
                assert stable[p] == (ln.get_linestyle() == "-"), p
        drawn.update(pts)
    assert set(stable) <= drawn
    styles = {ln.get_linestyle() for ln in lines}
    assert styles == ({"-", "--"} if not all(stable.values()) else {"-"})
    found = {b.kind for f in study.families for b in f.bifurcations}
    assert {m.get_marker() for m in marks} == {k.marker for k in found}
    assert len(marks) == len({(b.kind, f.name) for f in study.families
                              for b in f.bifurcations})


def test_a_failed_continuation_writes_nothing(tmp_path, capsys, monkeypatch):
    import spatial_pendulum.orbits.families as families
    from spatial_pendulum.errors import RunFailed

    def fails(*args, **kwargs):
        raise RunFailed("the shooting did not converge in 20 Newton iterations")

    monkeypatch.setattr(families, "normal_mode_families", fails)
    out, record = tmp_path / "out", tmp_path / "o.json"
    code, _, err = run(capsys, "orbits", RODS, "--out", out, "--json", record)
    assert code == 3
    assert one_line(err) == ("spatial-pendulum: failed: the shooting did not converge in 20 "
                             "Newton iterations")
    assert list(tmp_path.iterdir()) == []


def test_a_failed_figure_leaves_no_json(tmp_path, capsys, monkeypatch):
    """The JSON and the figure are one transaction: the figure's failure, after the
    JSON was written to its temporary file, leaves neither (nor a temporary file)."""
    import spatial_pendulum.viz.common as common

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(common, "save_figure", broken)
    out, record = tmp_path / "out", tmp_path / "o.json"
    code, _, err = run(capsys, "orbits", RODS, "--out", out, "--json", record,
                       "--energy-max", "0.5")
    assert code != 0 and "No space left on device" in one_line(err)
    assert sorted(p.name for p in tmp_path.rglob("*")) == [], list(tmp_path.rglob("*"))


# ------------------------------------------------------------------ simulate/animate an orbit
def test_simulate_runs_one_period_of_an_orbit_of_the_file(orbits_run, tmp_path, capsys):
    """``simulate CONFIG --orbit FILE --family NAME --point K``: the run starts on the
    file's state and ends at its period, back on the state, to the issue's 1e-10
    (the shooting's residual, below 1e-11, plus DOP853's error at the rods' rtol =
    atol = 1e-12 over one period, measured 4e-12 on mode 1)."""
    _, record, _ = orbits_run
    data = json.loads(record.read_text())
    k = len(data["families"][1]["points"]) - 1  # the last point passes (one past: above)
    p = data["families"][1]["points"][k]
    out = tmp_path / "orbit.csv"
    code, _, err = run(capsys, "simulate", RODS, "--orbit", record, "--family", "mode 1",
                            "--point", k, "--out", out)
    assert code == 0, err
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert rows.shape == (1001, 7)  # the default 1000 intervals over the period
    assert rows[0, 0] == 0.0 and rows[-1, 0] == p["period"]
    np.testing.assert_array_equal(rows[0, 1:5], p["state"])
    assert np.abs(rows[-1, 1:5] - rows[0, 1:5]).max() <= 1e-10
    assert np.abs(rows[500, 1:5] - rows[0, 1:5]).max() > 1e-3  # it went round
    meta = json.loads((tmp_path / "orbit.csv.json").read_text())
    assert meta["inputs"]["initial"] == dict(zip(("theta", "phi", "theta_dot", "phi_dot"),
                                                 p["state"], strict=True))
    assert meta["inputs"]["solver"]["t_end"] == p["period"]
    # one past the last point is refused, naming the range
    code, _, err = run(capsys, "simulate", RODS, "--orbit", record, "--family", "mode 1",
                       "--point", k + 1, "--out", tmp_path / "x.csv")
    assert code == 2
    assert one_line(err) == (f"spatial-pendulum: error: --point must be an index of the "
                             f"{k + 1} points of family 'mode 1' (0 to {k}), got {k + 1}")
    # the orbit of another pendulum is refused
    code, _, err = run(capsys, "simulate", PAPER, "--orbit", record, "--family", "mode 1",
                       "--point", 0, "--out", tmp_path / "x.csv")
    assert code == 2 and "was computed for another pendulum than" in one_line(err)
    assert not (tmp_path / "x.csv").exists()


def test_animate_plays_one_period_of_an_orbit(orbits_run, tmp_path):
    from spatial_pendulum.io.orbitfile import read_orbit
    from spatial_pendulum.reports.animation import animate

    _, record, _ = orbits_run
    orbit = read_orbit(record, family="mode 0", point=1)
    page = tmp_path / "orbit.html"
    result = animate(RODS, html=page, orbit=orbit)
    t = result.source.columns["t"]
    assert t[0] == 0.0 and t[-1] == orbit.period
    assert result.source.title.startswith("double_pendulum_rods.toml, mode 0 point 1: ")
    assert result.source.inputs["initial"]["theta"] == orbit.state[0]
    assert page.is_file() and "mode 0 point 1" in page.read_text()
    with pytest.raises(ConfigError, match=r"^--orbit runs an orbit in a configuration's "
                       "pendulum; SOURCE must be a configuration"):
        animate(tmp_path / "run.csv", html=tmp_path / "x.html", orbit=orbit)


# ------------------------------------------------------------------ the catalogue
def _two_families():
    from spatial_pendulum.io.config import load_config

    fam = [{"name": f"mode {i}", "points": [_point(), _point()], "bifurcations": []}
           for i in (0, 1)]
    return {"families": fam, "metadata": {"inputs": {"config": load_config(RODS).inputs()}}}


_ORBIT = ("--orbit", "o.json")
_RODS = "examples/double_pendulum_rods.toml"
#: (argv, the orbit file's content or None, the exact message after "error: "), as
#: docs/errors.md quotes them (its section "Periodic orbits").
CATALOGUE = [
    (("orbits", _RODS, "--out", "out", "--json", "o.json", "--energy-max", "0"), None,
     "--energy-max must be a finite number in (0.000981, 392.4] J above the stable "
     "equilibrium (from the first orbits' energy to 10 times this pendulum's potential "
     "range, 39.24 J), got 0.0"),
    (("orbits", "g0.toml", "--out", "out", "--json", "o.json"), None,
     "the potential energy is the same in every configuration (g = 0): no stable "
     "equilibrium whose normal modes the families continue"),
    (("orbits", "f.toml", "--out", "out", "--json", "o.json"), None,
     "f.toml: forces act on the joints; periodic-orbit families are those of the free "
     "pendulum (leave out [joints], [torque], [motor], ...)"),
    (("orbits", _RODS, "--out", "out", "--json", "out/bifurcation_diagram.png"), None,
     "--json 'out/bifurcation_diagram.png' is the figure's file; choose another name"),
    (("simulate", _RODS, "--out", "r.csv", "--point", "3"), None,
     "--point chooses an orbit of --orbit FILE; give --orbit too"),
    (("simulate", _RODS, "--out", "r.csv", *_ORBIT), "two",
     "--orbit needs --point K, the index of the orbit in its family"),
    (("simulate", _RODS, "--out", "r.csv", *_ORBIT, "--family", "mode 3", "--point", "0"),
     "two", "--family: orbit file 'o.json' has no family 'mode 3'; its families: mode 0, "
     "mode 1"),
    (("simulate", _RODS, "--out", "r.csv", *_ORBIT, "--point", "0"), "two",
     "orbit file 'o.json' holds 2 families; choose one with --family: mode 0, mode 1"),
    (("simulate", _RODS, "--out", "r.csv", *_ORBIT, "--family", "mode 1", "--point", "2"),
     "two", "--point must be an index of the 2 points of family 'mode 1' (0 to 1), got 2"),
    (("simulate", _RODS, "--out", "r.csv", *_ORBIT, "--point", "0"), {"exponents": []},
     "orbit file 'o.json' has no list of \"families\" (is it the --json of "
     "spatial-pendulum orbits?)"),
    (("simulate", _RODS, "--out", "r.csv", *_ORBIT, "--point", "0"),
     {"families": [{"name": "m", "points": [{"period": 0.0, "state": [0, 0, 0, 0]}]}]},
     "orbit file 'o.json': family 'm', point 0: \"period\" must be a finite number > 0 s, "
     "got 0.0"),
    (("simulate", "examples/paper.toml", "--out", "r.csv", *_ORBIT, "--family", "mode 1",
      "--point", "0"), "two",
     "--orbit: o.json was computed for another pendulum than examples/paper.toml (they "
     "differ in [model] tilt, [model] axis_angle); give the configuration the orbits were "
     "computed from"),
    (("simulate", "f.toml", "--out", "r.csv", *_ORBIT, "--family", "mode 1", "--point", "0"),
     "two", "--orbit: f.toml has forces on the joints; the orbit belongs to the free "
     "pendulum (leave out [joints], [torque], ...)"),
    (("animate", "run.csv", "--html", "x.html", *_ORBIT, "--family", "mode 1", "--point",
      "0"), "two", "--orbit runs an orbit in a configuration's pendulum; SOURCE must be a "
     "configuration (.toml), got 'run.csv'"),
]


@pytest.mark.parametrize("argv, content, message", CATALOGUE,
                         ids=[f"{c[0][0]}-{i}" for i, c in enumerate(CATALOGUE)])
def test_the_catalogue_of_errors(argv, content, message, tmp_path, capsys, monkeypatch):
    """Each message exactly, one line, exit 2, nothing written; and docs/errors.md
    quotes it."""
    import shutil

    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    rods = RODS.read_text()
    Path("g0.toml").write_text(rods.replace("g = 9.81", "g = 0.0"))
    Path("f.toml").write_text(rods + "\n[joints]\nb1 = 0.1\n")
    if content is not None:
        Path("o.json").write_text(json.dumps(_two_families() if content == "two" else content))
    before = sorted(p.name for p in tmp_path.iterdir())
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert one_line(err) == f"spatial-pendulum: error: {message}"
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert f"`{message}`" in (ROOT / "docs" / "errors.md").read_text(encoding="utf-8")


def test_the_help_names_the_shootings_solver(capsys):
    """The help text is static (cli modules import nothing heavy): it must say the
    solver the core shoots with."""
    from spatial_pendulum.orbits.shooting import DEFAULT_SOLVER

    with pytest.raises(SystemExit) as exc:
        main(["orbits", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    opts = DEFAULT_SOLVER.options()
    assert (f"{DEFAULT_SOLVER.name.upper()} at rtol = atol = {opts['rtol']:g}" in text
            and opts["rtol"] == opts["atol"])
    for option in ("--out", "--json", "--energy-max", "--format", "--force", "--quiet"):
        assert option in text
