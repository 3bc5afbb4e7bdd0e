"""The chaos commands: lyapunov, poincare, divergence, chaos-map. CONFIG | --preset,
their outputs (JSON with units and metadata, figures with metadata, CSV, NetCDF),
the output rules of io/output.py, one-line errors, help text, and no progress bar
off a terminal."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.cli.main import main
from spatial_pendulum.io.cases import PRESETS, preset_names

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = ("lyapunov", "poincare", "divergence", "chaos-map")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def png_description(path: Path) -> dict:
    from PIL import Image

    with Image.open(path) as im:
        return json.loads(im.text["Description"])


def test_the_help_lists_the_presets():
    from spatial_pendulum.cli.lyapunov import PRESET_NAMES

    assert PRESET_NAMES == preset_names()


@pytest.mark.parametrize("command", COMMANDS)
def test_help_of_every_option(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in preset_names():
        assert name in out
    for option in ("--preset", "--out", "--force", "--quiet", "--method"):
        assert option in out


# ------------------------------------------------------------------ lyapunov
def test_lyapunov_of_the_double_pendulum(tmp_path, capsys):
    out_json, fig = tmp_path / "l.json", tmp_path / "l.png"
    code, out, err = run(capsys, "lyapunov", "--preset", "double-physical", "--t-total", "150",
                         "--json", str(out_json), "--out", str(fig), "--two-trajectory")
    assert code == 0, err
    assert err == ""  # no progress bar off a terminal
    rec = json.loads(out_json.read_text())
    assert set(rec) >= {"exponents", "pair_sums", "t_total", "error", "units", "metadata",
                        "settings", "max_lyapunov_two_trajectory"}
    lam = rec["exponents"]
    assert len(lam) == 4 and lam == sorted(lam, reverse=True)
    assert lam[0] > 0.5  # clearly chaotic
    assert max(abs(s) for s in rec["pair_sums"]) < 0.05 * lam[0]  # +/- pairs
    # the span asked for (measured difference 0)
    assert len(rec["error"]) == 4 and rec["t_total"] == pytest.approx(150.0, rel=0, abs=1e-12)
    assert rec["units"]["exponents"] == "1/s"
    assert rec["max_lyapunov_two_trajectory"] > 0.5
    meta = rec["metadata"]
    assert meta["package"] == "spatial-pendulum" and len(meta["input_sha256"]) == 64
    assert meta["inputs"]["preset"] == "double-physical"
    assert meta["inputs"]["config"]["model"]["tilt"] == 90.0
    assert meta["inputs"]["solver"]["method"] == "dop853"
    assert png_description(fig)["input_sha256"] == meta["input_sha256"]
    assert "Lyapunov exponents [1/s] over 150 s" in out and f"wrote {out_json}" in out


def test_lyapunov_of_a_config_file_and_the_method_override(tmp_path, capsys):
    config = ROOT / "examples" / "paper.toml"
    out_json = tmp_path / "seed.json"
    code, out, err = run(capsys, "lyapunov", str(config), "--method", "dop853", "--rtol",
                         "1e-10", "--atol", "1e-10", "--t-total", "100", "--json",
                         str(out_json), "--quiet")
    assert code == 0, err
    assert out == ""
    rec = json.loads(out_json.read_text())
    assert rec["metadata"]["inputs"]["preset"] is None
    assert rec["metadata"]["inputs"]["solver"] == {"method": "dop853", "rtol": 1e-10,
                                                   "atol": 1e-10, "max_steps": 10**9}
    # the seed is integrable: its largest exponent is a finite-time one, ~ ln(t)/t
    assert 0 <= rec["exponents"][0] < 2 * math.log(100) / 100


def test_the_configurations_own_solver(tmp_path, capsys):
    """rk4 with the configuration's dt unless told otherwise; --dt replaces it."""
    out_json = tmp_path / "rk4.json"
    code, _, err = run(capsys, "lyapunov", "--preset", "seed", "--dt", "1e-3", "--t-total",
                       "5", "--json", str(out_json), "--quiet")
    assert code == 0, err
    solver = json.loads(out_json.read_text())["metadata"]["inputs"]["solver"]
    assert solver == {"method": "rk4", "dt": 1e-3}


@pytest.mark.parametrize("command", COMMANDS)
def test_method_takes_every_solver_of_the_registry(command):
    """--method of every chaos command takes each name of SOLVERS (no list of its own:
    argparse's choices were dop853 and rk4) and makes that solver, with the step or
    tolerances given."""
    from spatial_pendulum.cli.lyapunov import load_source, solver_of
    from spatial_pendulum.cli.main import build_parser
    from spatial_pendulum.integrate import SOLVERS

    parser = build_parser()
    for name, cls in SOLVERS.items():
        option = ["--dt", "0.01"] if cls.fixed_step else ["--rtol", "1e-9"]
        extra = {"poincare": ["--out", "p.png"], "divergence": ["--out", "d.png"],
                 "chaos-map": ["--x", "tilt:0:90:3", "--y", "energy:1:2:2", "--out",
                               "m.nc"]}.get(command, [])
        args = parser.parse_args([command, "--preset", "seed", "--method", name, *option,
                                  *extra])
        assert args.method == name
        solver = solver_of(load_source(args), args, 2.0)
        assert type(solver) is cls
        assert solver.options()["dt" if cls.fixed_step else "rtol"] == float(option[1])


def test_lyapunov_with_a_method_the_old_choices_refused(tmp_path, capsys):
    out_json = tmp_path / "v.json"
    code, _, err = run(capsys, "lyapunov", "--preset", "double-physical", "--method", "vern9",
                       "--t-total", "5", "--json", str(out_json), "--quiet")
    assert code == 0, err
    rec = json.loads(out_json.read_text())
    assert rec["metadata"]["inputs"]["solver"]["method"] == "vern9"
    assert len(rec["exponents"]) == 4


@pytest.mark.parametrize(("argv", "message"), [
    (["--preset", "seed", str(ROOT / "examples" / "paper.toml")], "not both"),
    ([], "give a configuration file CONFIG or --preset NAME (one of seed, "),
    (["--preset", "sed"], "unknown preset 'sed'; did you mean 'seed'?"),
    (["--preset", "seed", "--t-total", "-1"], "--t-total must be a finite number > 0"),
    (["--preset", "seed", "--method", "dop853", "--dt", "0.1"],
     "dt is not used by method 'dop853'"),
    (["--preset", "seed", "--out", "x.gif"], "--out: the figure format follows the extension"),
    (["--preset", "seed", "--method", "dop853", "--k", "7", "--t-total", "2"], "k"),
])
def test_lyapunov_errors_are_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "lyapunov", *argv)
    assert code == 2
    assert err.startswith("spatial-pendulum: error: ") and err.count("\n") == 1
    assert message in err
    assert list(tmp_path.iterdir()) == []


def test_outputs_are_not_replaced_without_force(tmp_path, capsys):
    out_json = tmp_path / "l.json"
    out_json.write_text("{}")
    argv = ["lyapunov", "--preset", "double-physical", "--t-total", "5", "--json",
            str(out_json), "--quiet"]
    code, _, err = run(capsys, *argv)
    assert code == 2 and "exists; pass --force to overwrite it" in err
    assert out_json.read_text() == "{}"
    code, _, err = run(capsys, *argv, "--force")
    assert code == 0, err
    assert "exponents" in json.loads(out_json.read_text())


def test_the_input_is_never_an_output(tmp_path, capsys):
    config = tmp_path / "c.toml"
    config.write_text((ROOT / "examples" / "tilted.toml").read_text())
    code, _, err = run(capsys, "lyapunov", str(config), "--json", str(config), "--force",
                       "--t-total", "2")
    assert code == 2 and "is the input file" in err


# ------------------------------------------------------------------ poincare
def test_poincare_figure_and_data(tmp_path, capsys):
    fig, csv, nc = tmp_path / "p.svg", tmp_path / "p.csv", tmp_path / "p.nc"
    code, out, err = run(capsys, "poincare", "--preset", "double-physical", "--orbits", "3",
                         "--t-total", "300", "--out", str(fig), "--data", str(csv))
    assert code == 0, err
    assert err == ""
    text = fig.read_text()
    assert "<svg" in text and "spatial-pendulum" in text  # metadata in the SVG
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert data.dtype.names == ("orbit", "t", "theta", "phi", "theta_dot", "phi_dot",
                                "p_theta", "p_phi", "energy")
    assert set(data["orbit"].astype(int)) == {0, 1, 2}
    assert np.max(np.abs(np.sin(data["phi"]))) < 1e-10 and np.all(data["phi_dot"] > 0)
    assert np.ptp(data["energy"]) < 1e-8
    lines = out.splitlines()
    assert lines[0].startswith(f"{data.size} crossings of phi = 0 (phi_dot > 0) by 3 orbits")
    orbits = [line for line in lines if line.strip().startswith("orbit")]
    # fewer than the 4096 crossings of 4 grid sizes each: no box-counting dimension
    assert len(orbits) == 3 and all(line.endswith(" crossings") for line in orbits)
    assert "box-counting" not in out and "box-counting" not in text
    code, _, err = run(capsys, "poincare", "--preset", "double-physical", "--orbits", "2",
                       "--t-total", "50", "--out", str(tmp_path / "q.png"), "--data", str(nc),
                       "--quiet")
    assert code == 0, err
    import xarray as xr

    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        assert ds["p_theta"].attrs["units"] == "kg m^2/s"
        meta = json.loads(ds.attrs["metadata_json"])
    assert meta["inputs"]["settings"]["orbits"] == 2
    assert png_description(tmp_path / "q.png")["input_sha256"] == meta["input_sha256"]


def test_poincare_of_the_seed_keeps_p_theta(tmp_path, capsys):
    """A vertical axis: the drawn orbits have the initial state's p_theta (0, from
    rest), so all lie on p_theta = 0; --p-theta free draws it too."""
    csv = tmp_path / "s.csv"
    code, out, err = run(capsys, "poincare", "--preset", "seed", "--method", "dop853",
                         "--orbits", "3", "--t-total", "50", "--out", str(tmp_path / "s.png"),
                         "--data", str(csv))
    assert code == 0, err
    assert "p_theta = 0 kg m^2/s" in out.splitlines()[0]
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert np.max(np.abs(data["p_theta"])) < 1e-7  # dop853 at its default 1e-10
    code, out, err = run(capsys, "poincare", "--preset", "seed", "--method", "dop853",
                         "--orbits", "3", "--t-total", "50", "--p-theta", "free",
                         "--out", str(tmp_path / "f.png"), "--data", str(tmp_path / "f.csv"))
    assert code == 0, err
    free = np.genfromtxt(tmp_path / "f.csv", delimiter=",", names=True)
    assert np.ptp(free["p_theta"]) > 0.1


@pytest.mark.parametrize(("argv", "message"), [
    (["--data", "x.txt"], "--data must end in .csv or .nc"),
    (["--orbits", "0"], "--orbits must be >= 1"),
    (["--energy", "-100"], "poincare: no state on the section phi = 0 has the energy"),
    (["--p-theta", "abc"], "--p-theta must be a number [kg m^2/s] or 'free'"),
    (["--out", "x.jpg"], "the figure format follows the extension"),
])
def test_poincare_errors(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = ["poincare", "--preset", "tilted", "--t-total", "1"]
    if "--out" not in argv:
        base += ["--out", "p.png"]
    code, _, err = run(capsys, *base, *argv)
    assert code == 2 and err.count("\n") == 1 and message in err
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- divergence
def test_divergence(tmp_path, capsys):
    fig, out_json = tmp_path / "d.pdf", tmp_path / "d.json"
    code, out, err = run(capsys, "divergence", "--preset", "double-mathematical",
                         "--t-total", "25", "--out", str(fig), "--json", str(out_json))
    assert code == 0, err
    assert fig.read_bytes().startswith(b"%PDF")
    rec = json.loads(out_json.read_text())
    # d0 = 1e-9 at t = 0: measured |log10 d - (-9)| 9.0e-9, bound 1e-6 (margin ~100x)
    assert rec["log10_separation"][0] == pytest.approx(-9.0, rel=0, abs=1e-6)
    assert 0 < rec["predictability_time"] < 25
    assert rec["growth_rate"] == pytest.approx(
        math.log(rec["threshold"] / rec["d0"]) / rec["predictability_time"],
        rel=1e-12, abs=0)  # the same formula: measured difference 0
    assert len(rec["t"]) == len(rec["log10_separation"]) == 1001
    assert "predictability time" in out
    # the seed: never reaches the threshold; the JSON says null, not NaN
    code, out, err = run(capsys, "divergence", "--preset", "seed", "--method", "dop853",
                         "--t-total", "20", "--out", str(tmp_path / "s.png"), "--json",
                         str(tmp_path / "s.json"))
    assert code == 0, err
    rec = json.loads((tmp_path / "s.json").read_text())
    assert rec["predictability_time"] is None and rec["growth_rate"] is None
    assert "threshold 0.01 not reached in 20 s" in out


def test_divergence_needs_out(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["divergence", "--preset", "seed"])
    assert exc.value.code == 2
    assert "--out" in capsys.readouterr().err


# ------------------------------------------------------------------ chaos-map
def test_chaos_map(tmp_path, capsys):
    nc = tmp_path / "map.nc"
    code, out, err = run(capsys, "chaos-map", "--preset", "tilted", "--x", "tilt:0:60:3",
                         "--y", "energy:2:16:2", "--t-total", "60", "--workers", "1",
                         "--one-orbit", "--out", str(nc))
    assert code == 0, err
    assert err == ""
    import xarray as xr

    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        lam = ds["lambda_max"]
        assert lam.dims == ("energy", "tilt") and lam.shape == (2, 3)
        np.testing.assert_array_equal(ds["tilt"].values, [0.0, 30.0, 60.0])
        assert ds["tilt"].attrs["units"] == "deg" and ds["energy"].attrs["units"] == "J"
        assert lam.attrs["units"] == "1/s"
        meta = json.loads(ds.attrs["metadata_json"])
        values = lam.values
    assert np.all(np.isfinite(values))
    # the vertical axis with both joints kicked: integrable, a finite-time exponent
    assert np.all(values[:, 0] < 2 * math.log(60) / 60)
    # at 16 J on the 60-degree axis: chaotic
    assert values[1, 2] > 0.2
    png = tmp_path / "map.png"
    assert png_description(png)["input_sha256"] == meta["input_sha256"]
    assert meta["inputs"]["settings"]["x"] == "tilt:0:60:3"
    assert "6 points, 60 s each" in out and "tilt =       60 deg" in out


def test_chaos_map_of_the_energy_surface(tmp_path, capsys):
    """The issue's case: at tilt 50 deg and 15.8 J the one orbit of hanging_kick is
    regular, while most states sampled on the same surface are chaotic; the vertical
    axis (integrable) has none. The map's figure is the fraction."""
    nc = tmp_path / "s.nc"
    argv = ["chaos-map", "--preset", "tilted", "--x", "tilt:0:50:2", "--y",
            "energy:15.8:15.8:1", "--t-total", "200", "--workers", "2"]
    code, out, err = run(capsys, *argv, "--samples", "8", "--out", str(nc))
    assert code == 0, err
    import xarray as xr

    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        assert ds["lambda_max"].dims == ("energy", "tilt", "sample")
        assert ds["initial_state"].dims == ("energy", "tilt", "sample", "component")
        assert ds["component"].values.tolist() == ["theta", "phi", "theta_dot", "phi_dot"]
        fraction = ds["chaotic_fraction"].values
        lam = ds["lambda_max"].values
        level = ds.attrs["level"]
        meta = json.loads(ds.attrs["metadata_json"])
    # the default level: 4 ln(1 + T) / T
    assert level == pytest.approx(4 * math.log(201) / 200, rel=1e-15)
    np.testing.assert_array_equal(fraction, (lam > level).mean(axis=-1))
    assert fraction[0, 0] == 0.0  # integrable: every state regular
    assert fraction[0, 1] >= 0.5  # measured 7 of 8
    assert meta["inputs"]["settings"]["samples"] == 8
    assert meta["inputs"]["settings"]["start"] == "surface"
    assert "2 cells x 8 states, 200 s each" in out
    # the one orbit of the same cell reads regular
    code, _, err = run(capsys, *argv, "--one-orbit", "--out", str(tmp_path / "k.nc"))
    assert code == 0, err
    with xr.open_dataset(tmp_path / "k.nc", engine="h5netcdf") as ds:
        assert ds["lambda_max"].dims == ("energy", "tilt")
        assert float(ds["lambda_max"].values[0, 1]) < level
    png = tmp_path / "s.png"
    assert png_description(png)["input_sha256"] == meta["input_sha256"]


def test_chaos_map_help_says_how_it_samples(capsys):
    with pytest.raises(SystemExit):
        main(["chaos-map", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "p_theta = 0" not in text
    for phrase in ("uniformly in the canonical coordinates (theta, p_theta)",
                   "shared equally by the two joints", "--one-orbit", "--samples", "--seed"):
        assert phrase in text, phrase


def test_chaos_map_of_the_initial_state(tmp_path, capsys):
    """Axes of the initial state (phi, phi_dot) replace the configuration's values;
    --figure names the picture (here an SVG)."""
    code, _, err = run(capsys, "chaos-map", "--preset", "double-physical", "--x",
                       "phi:0:1:2", "--y", "phi_dot:0:2:2", "--t-total", "20", "--workers",
                       "1", "--out", str(tmp_path / "m.nc"), "--figure",
                       str(tmp_path / "m.svg"), "--quiet")
    assert code == 0, err
    assert (tmp_path / "m.svg").exists() and not (tmp_path / "m.png").exists()


@pytest.mark.parametrize(("argv", "message"), [
    (["--x", "tilt:0:90", "--y", "energy:1:2:2"], "--x must be NAME:START:STOP:N"),
    (["--x", "mass:0:1:2", "--y", "energy:1:2:2"], "NAME one of tilt, axis_angle, energy"),
    (["--x", "tilt:0:a:2", "--y", "energy:1:2:2"], "START and STOP must be numbers"),
    (["--x", "tilt:0:90:3", "--y", "energy:-1:2:2"], "must be >= 0 J"),
    (["--x", "tilt:0:90:3", "--y", "tilt:1:2:2"], "two different things"),
    (["--x", "phi:0:1:3", "--y", "energy:1:2:2"], "an energy axis sets the whole initial"),
    (["--x", "tilt:0:200:3", "--y", "energy:1:2:2"], "tilt"),
    (["--x", "tilt:0:90:3", "--y", "energy:1:2:2", "--out", "m.csv"], "--out must end in .nc"),
    (["--x", "tilt:0:90:3", "--y", "axis_angle:0:90:2", "--samples", "4"],
     "--samples needs an energy axis"),
    (["--x", "tilt:0:90:3", "--y", "energy:1:2:2", "--samples", "4", "--one-orbit"],
     "--samples and --one-orbit exclude each other"),
    (["--x", "tilt:0:90:3", "--y", "energy:1:2:2", "--samples", "0"],
     "--samples must be an integer >= 1, got 0"),
    (["--x", "tilt:0:90:3", "--y", "energy:1:2:2", "--seed", "-1"],
     "--seed must be an integer >= 0, got -1"),
])
def test_chaos_map_errors(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = ["chaos-map", "--preset", "seed", "--t-total", "1", "--workers", "1"]
    if "--out" not in argv:
        base += ["--out", "m.nc"]
    code, _, err = run(capsys, *base, *argv)
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert list(tmp_path.iterdir()) == []


def test_every_preset_runs_in_every_command(tmp_path, capsys):
    for name in PRESETS:
        code, _, err = run(capsys, "divergence", "--preset", name, "--method", "dop853",
                           "--t-total", "2", "--out", str(tmp_path / f"{name}.png"), "--quiet")
        assert code == 0, (name, err)


# ------------------------------------------------------ the catalogue of errors
PAPER = str(ROOT / "examples" / "paper.toml")
#: (argv, the exact message after "spatial-pendulum: error: "), as docs/errors.md
#: quotes them.
MESSAGES = [
    (["lyapunov", "--preset", "seed", PAPER],
     "give a configuration file CONFIG or --preset NAME (one of seed, double-mathematical, "
     "double-physical, tilted), not both"),
    (["lyapunov"], "give a configuration file CONFIG or --preset NAME (one of seed, "
     "double-mathematical, double-physical, tilted)"),
    (["lyapunov", "--preset", "sed"], "unknown preset 'sed'; did you mean 'seed'? presets: "
     "seed, double-mathematical, double-physical, tilted"),
    (["lyapunov", "--preset", "seed", "--t-total", "-1"],
     "--t-total must be a finite number > 0, got -1.0"),
    (["lyapunov", "--preset", "seed", "--method", "dop853", "--dt", "0.1"],
     "dt is not used by method 'dop853' (it chooses its steps); its options are rtol, atol, "
     "max_steps"),
    (["lyapunov", "--preset", "seed", "--method", "dop853", "--k", "7", "--t-total", "2"],
     "k (the number of tangent vectors) must be an integer in [1, n = 4], got 7"),
    (["lyapunov", "--preset", "seed", "--t-total", "60", "--indicators"],
     "--t-total / --dt-orth must give at least 100 samples for the 0-1 test, got 60 "
     "(--t-total = 60.0, --dt-orth = 1.0): raise --t-total or lower --dt-orth"),
    (["lyapunov", "--preset", "seed", "--method", "euler"],
     "method must be one of rk4, dop853, midpoint, gauss4, gauss6, gauss8, vern9, taylor, "
     "got 'euler'"),
    (["divergence", "--preset", "seed", "--out", "d.png", "--d0", "0"],
     "--d0 must be a finite number > 0, got 0.0"),
    (["poincare", "--preset", "tilted", "--out", "p.jpg"],
     "--out: the figure format follows the extension, one of .png, .pdf, .svg; got 'p.jpg'"),
    (["poincare", "--preset", "tilted", "--out", "p.png", "--data", "p.txt"],
     "--data must end in .csv or .nc (the format follows the extension), got 'p.txt'"),
    (["poincare", "--preset", "tilted", "--out", "p.png", "--orbits", "0"],
     "--orbits must be >= 1, got 0"),
    (["poincare", "--preset", "tilted", "--out", "p.png", "--p-theta", "abc"],
     "--p-theta must be a number [kg m^2/s] or 'free', got 'abc'"),
    (["poincare", "--preset", "tilted", "--out", "p.png", "--energy", "-100"],
     "poincare: no state on the section phi = 0 has the energy -100 J: the least energy "
     "there is -11.6054 J"),
    (["poincare", "--preset", "seed", "--out", "p.png", "--p-theta", "9"],
     "poincare: no state on the section phi = 0 has the energy -2.4525 J and p_theta = 9 "
     "kg m^2/s: the least energy there is 25.47 J"),
    (["chaos-map", "--preset", "seed", "--x", "tilt:0:90:3", "--y", "energy:1:2:2", "--out",
      "m.csv"], "--out must end in .nc (a NetCDF-4 file), got 'm.csv'"),
    (["chaos-map", "--preset", "seed", "--x", "tilt:0:90", "--y", "energy:1:2:2", "--out",
      "m.nc"], "--x must be NAME:START:STOP:N with NAME one of tilt, axis_angle, energy, "
     "theta, phi, theta_dot, phi_dot, got 'tilt:0:90'"),
    (["chaos-map", "--preset", "seed", "--x", "tilt:0:a:2", "--y", "energy:1:2:2", "--out",
      "m.nc"], "--x: START and STOP must be numbers and N an integer, got 'tilt:0:a:2'"),
    (["chaos-map", "--preset", "seed", "--x", "tilt:0:90:3", "--y", "energy:-1:2:2", "--out",
      "m.nc"], "--y: the energy above the hanging equilibrium must be >= 0 J, got "
     "'energy:-1:2:2'"),
    (["chaos-map", "--preset", "seed", "--x", "tilt:0:90:3", "--y", "tilt:1:2:2", "--out",
      "m.nc"], "--x and --y must vary two different things, got 'tilt' twice"),
    (["chaos-map", "--preset", "seed", "--x", "phi:0:1:3", "--y", "energy:1:2:2", "--out",
      "m.nc"], "an energy axis sets the whole initial state; it cannot be combined with an "
     "axis of the state (phi)"),
    (["chaos-map", "--preset", "seed", "--x", "tilt:0:200:3", "--y", "energy:1:2:2", "--out",
      "m.nc"], "chaos-map point tilt = 200, energy = 1: model.tilt must lie in [0, 180] "
     "degrees, got 200 degrees (3.490658504 rad)"),
    (["chaos-map", "--preset", "seed", "--x", "tilt:0:90:3", "--y", "axis_angle:0:90:2",
      "--samples", "4", "--out", "m.nc"], "--samples needs an energy axis (--x or --y "
     "energy:START:STOP:N), got tilt and axis_angle"),
    (["chaos-map", "--preset", "seed", "--x", "tilt:0:90:3", "--y", "energy:1:2:2",
      "--samples", "4", "--one-orbit", "--out", "m.nc"],
     "--samples and --one-orbit exclude each other, got --samples 4 and --one-orbit"),
]


@pytest.mark.parametrize(("argv", "message"), MESSAGES, ids=[" ".join(a[:3]) for a, _ in
                                                               MESSAGES])
def test_the_catalogue_of_errors(argv, message, capsys, tmp_path, monkeypatch):
    """Each message exactly, one line, exit 2, nothing written; and docs/errors.md
    quotes it."""
    midpoint = tmp_path / "cfg" / "midpoint.toml"
    midpoint.parent.mkdir()
    midpoint.write_text('[body1]\nmass = 1.0\nlength = 1.0\n[body2]\nmass = 1.0\n'
                        'length = 1.0\n[solver]\nmethod = "midpoint"\ndt = 0.01\n')
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    argv = [str(midpoint) if a == "MIDPOINT" else a for a in argv]
    code, _, err = run(capsys, *argv)
    assert (code, err) == (2, f"spatial-pendulum: error: {message}\n")
    assert list(work.iterdir()) == []
    assert f"`{message}`" in (ROOT / "docs" / "errors.md").read_text(encoding="utf-8")


# ------------------------------------------------------------ lyapunov --indicators
def test_lyapunov_indicators_tell_the_torus_from_the_chaotic_sea(tmp_path, capsys):
    """--indicators over 300 s: the seed's pendulum (vertical axis, integrable) keeps
    SALI and GALI_2 of order 1 (they tend to constants on a torus; measured 0.77 and
    0.71) and its 0-1 test near 0 (0.03); the plane double pendulum with both rods
    horizontal (lambda_1 = 1 1/s) drives SALI below 1e-12 within log(1e12) / lambda_1
    = 28 s times a factor for the finite-time rate (measured 30 s: below 100 s) and
    its K near 1 (0.997). Both above 0.9 / below 0.2, the thresholds of
    tests/test_chaos_indicators.py widened for 300 samples."""
    results = {}
    for name in ("seed", "double-mathematical"):
        path = tmp_path / f"{name}.json"
        code, out, err = run(capsys, "lyapunov", "--preset", name, "--t-total", "300",
                             "--indicators", "--json", str(path))
        assert code == 0, err
        assert "0-1 test of theta_dot (every 1 s): K = " in out and "GALI_4" in out
        results[name] = json.loads(path.read_text())["indicators"]
    seed, dbl = results["seed"], results["double-mathematical"]
    assert [g["name"] for g in seed["gali"]] == ["GALI_2", "GALI_3", "GALI_4"]
    assert not seed["sali"]["stopped"] and seed["sali"]["final"] > 0.1
    assert seed["gali"][0]["final"] > 0.1 and seed["sali"]["t_end"] == 300.0
    assert dbl["sali"]["stopped"] and dbl["sali"]["t_end"] < 100.0
    assert all(g["stopped"] for g in dbl["gali"])
    assert abs(seed["zero_one"]["K"]) < 0.2 and dbl["zero_one"]["K"] > 0.9
    assert dbl["zero_one"]["n_samples"] == 300 and dbl["zero_one"]["observable"] == "theta_dot"


def test_lyapunov_indicators_refuse_too_short_a_run_before_any_work(tmp_path, capsys,
                                                                    monkeypatch):
    """The 0-1 test needs N = round(--t-total / --dt-orth) >= 100 samples: at the
    limit (10 s every 0.1 s: N = 100) the command runs and its test has 100 samples;
    one past (9.9 s: N = 99) it stops in one line naming the command's options,
    before the spectrum (stubbed to fail here) or any indicator runs."""
    path = tmp_path / "at.json"
    code, _, err = run(capsys, "lyapunov", "--preset", "seed", "--t-total", "10",
                       "--dt-orth", "0.1", "--indicators", "--json", str(path), "--quiet")
    assert code == 0, err
    assert json.loads(path.read_text())["indicators"]["zero_one"]["n_samples"] == 100

    import spatial_pendulum.chaos as chaos

    def no_work(*args, **kwargs):
        raise AssertionError("the spectrum ran before the 0-1 test's length was checked")

    monkeypatch.setattr(chaos, "lyapunov_spectrum", no_work)
    monkeypatch.setattr(chaos, "sali", no_work)
    code, _, err = run(capsys, "lyapunov", "--preset", "seed", "--t-total", "9.9",
                       "--dt-orth", "0.1", "--indicators", "--json",
                       str(tmp_path / "past.json"))
    assert code == 2
    assert err == ("spatial-pendulum: error: --t-total / --dt-orth must give at least 100 "
                   "samples for the 0-1 test, got 99 (--t-total = 9.9, --dt-orth = 0.1): "
                   "raise --t-total or lower --dt-orth\n")
    assert not (tmp_path / "past.json").exists()
