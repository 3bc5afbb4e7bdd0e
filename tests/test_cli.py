"""The command line on good input: files, columns, metadata, printed output."""

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from helpers import independent_energy_p_theta, independent_mass_matrix
from spatial_pendulum import __version__, simulate
from spatial_pendulum.cli.main import main
from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.io.config import load_config

ROOT = Path(__file__).resolve().parent.parent
PAPER_TOML = ROOT / "examples" / "paper.toml"
COLUMNS = ["t", "theta", "phi", "theta_dot", "phi_dot", "energy", "p_theta"]


def test_version_prints_without_importing_numerics():
    code = (
        "import sys; from spatial_pendulum.cli.main import main; main(['--version']); "
        "assert 'numba' not in sys.modules and 'numpy' not in sys.modules"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == f"spatial-pendulum {__version__}"


def _by_name(traj) -> dict[str, np.ndarray]:
    """The columns by name from the Trajectory's attributes (not traj.columns(), the
    writers' own source)."""
    return {"t": traj.t, "theta": traj.theta, "phi": traj.phi, "theta_dot": traj.theta_dot,
            "phi_dot": traj.phi_dot, "energy": traj.energy, "p_theta": traj.p_theta}


def _check_invariant_columns(cols: dict[str, np.ndarray], params) -> None:
    """Energy and p_theta recomputed from the state columns with the independent
    formulas of tests/helpers.py: they agree to rounding (|E| <= 5 J here, measured
    differences <= 1.8e-15), so 1e-13 catches any wrong or swapped column."""
    y = np.column_stack([cols[n] for n in COLUMNS[1:5]])
    energy, p_theta = independent_energy_p_theta(params, y)
    np.testing.assert_allclose(cols["energy"], energy, rtol=0, atol=1e-13)
    np.testing.assert_allclose(cols["p_theta"], p_theta, rtol=0, atol=1e-13)


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    data = np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def test_simulate_csv_and_metadata(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", str(PAPER_TOML), "--out", str(out)]) == 0
    cols = _read_csv(out)
    assert list(cols) == COLUMNS
    cfg = load_config(PAPER_TOML)
    ref = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
    # repr() floats round-trip exactly: each column is the trajectory's bit for bit
    for name, values in _by_name(ref).items():
        np.testing.assert_array_equal(cols[name], values, err_msg=name)
    _check_invariant_columns(cols, cfg.params)
    meta = json.loads((tmp_path / "run.csv.json").read_text())
    assert meta["version"] == __version__
    assert meta["method"] == "rk4" and meta["settings"]["dt"] == 1e-4
    assert meta["inputs"]["initial"]["phi"] == 1.0471975511965976  # as in the file
    assert meta["summary"]["nsteps"] == 100_000 and meta["summary"]["samples"] == 1001
    e, p = cols["energy"], cols["p_theta"]
    assert meta["summary"]["energy_initial"] == e[0]
    assert meta["summary"]["energy_drift"] == np.max(np.abs(e - e[0]))
    # tilt 0: theta is cyclic, p_theta conserved, its drift an integration error
    assert meta["summary"]["p_theta_conserved"] is True
    assert meta["summary"]["p_theta_drift"] == np.max(np.abs(p - p[0]))
    assert meta["summary"]["p_theta_range"] == [p.min(), p.max()]
    assert len(meta["input_sha256"]) == 64
    assert "energy drift" in capsys.readouterr().out


def test_simulate_netcdf(tmp_path):
    out = tmp_path / "run.nc"
    assert main(["simulate", str(PAPER_TOML), "--out", str(out), "--format", "netcdf",
                 "--quiet"]) == 0
    cfg = load_config(PAPER_TOML)
    ref = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert list(ds.data_vars) == COLUMNS[1:]
        assert ds.sizes["t"] == 1001
        assert ds["theta_dot"].attrs["units"] == "rad/s"
        assert json.loads(ds.attrs["metadata_json"])["method"] == "rk4"
        cols = {"t": ds["t"].values, **{n: ds[n].values for n in COLUMNS[1:]}}
        assert ds.attrs["energy_drift"] == np.max(np.abs(cols["energy"] - cols["energy"][0]))
    for name, values in _by_name(ref).items():  # float64: exact
        np.testing.assert_array_equal(cols[name], values, err_msg=name)
    _check_invariant_columns(cols, cfg.params)


def test_paper_writes_figures_csvs_and_summary(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["fig4_theta_dot.png", "fig5_phi_dot.png", "summary.json",
                            "paper_paper.csv", "paper_paper.json", "paper_full.csv",
                            "paper_full.json"])
    for fig in ("fig4_theta_dot.png", "fig5_phi_dot.png"):
        assert (out / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the paper's case: 10 s sampled every 0.01 s (header + 1001 rows), RK4 dt = 1e-4 s
    for m in ("paper", "full"):
        assert len((out / f"paper_{m}.csv").read_text().splitlines()) == 1 + 1001
        meta = json.loads((out / f"paper_{m}.json").read_text())
        assert meta["inputs"]["solver"] == {"method": "rk4", "t_end": 10.0, "dt": 1e-4,
                                            "output_dt": 0.01}
        assert meta["inputs"]["initial"]["phi"] == math.pi / 3
    printed = capsys.readouterr().out
    assert "T_phi [s]" in printed and "paper" in printed and "full" in printed
    summary = json.loads((out / "summary.json").read_text())
    # the thin rod's extra moment J_y2 about the axis normal to it slows the swing
    assert summary["full"]["phi_period"] > summary["paper"]["phi_period"]
    # released from rest: theta_dot = 0 at t = 0 and phi oscillates within +-pi/3
    for m in ("paper", "full"):
        # sampled at t = 0, where phi = pi/3 is its largest value (energy bound)
        assert summary[m]["phi_amplitude"] == math.pi / 3
        assert summary[m]["energy_drift"] < 1e-12
        cfg = paper_config(m)
        ref = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
        cols = _read_csv(out / f"paper_{m}.csv")
        assert list(cols) == COLUMNS
        for name, values in _by_name(ref).items():
            np.testing.assert_array_equal(cols[name], values, err_msg=f"{m}: {name}")
        _check_invariant_columns(cols, cfg.params)
        # the other fields of summary.json, recomputed from the columns
        assert summary[m]["theta_final"] == cols["theta"][-1]
        assert summary[m]["theta_dot_amplitude"] == np.max(np.abs(cols["theta_dot"]))
        assert summary[m]["phi_dot_amplitude"] == np.max(np.abs(cols["phi_dot"]))
        e, p = cols["energy"], cols["p_theta"]
        assert summary[m]["energy_drift"] == np.max(np.abs(e - e[0]))
        assert summary[m]["p_theta_drift"] == np.max(np.abs(p - p[0]))
        # the period against the exact one (quadrature), measured differences
        # 4e-10 s (paper) and 1.1e-8 s (full: linear interpolation of the crossings
        # of phi_dot on the 0.01 s grid): 5e-8 s; the models differ by 5e-3 s
        np.testing.assert_allclose(summary[m]["phi_period"], _exact_period(cfg), rtol=0,
                                   atol=5e-8)
    # a second run without --force refuses
    assert main(["paper", "--out", str(out)]) == 2


def _exact_period(cfg) -> float:
    """The period of phi released from rest at phi0 with tilt 0: theta is cyclic and
    p_theta = A theta_dot + B phi_dot = 0, so E = 1/2 (C - B^2/A) phi_dot^2 + V(phi)
    and T = 2 int_{-phi0}^{phi0} sqrt((C - B^2/A) / (2 (V(phi0) - V(phi)))) dphi,
    with phi = phi0 sin(u) to remove the end-point singularities; M and V from the
    independent formulas of tests/helpers.py."""
    from scipy.integrate import quad

    params, phi0 = cfg.params, float(cfg.y0[1])
    assert cfg.y0[0] == cfg.y0[2] == cfg.y0[3] == 0.0 and params.tilt == 0.0

    def potential(phi):
        return independent_energy_p_theta(params, [[0.0, phi, 0.0, 0.0]])[0][0]

    def integrand(u):
        phi = phi0 * math.sin(u)
        m = independent_mass_matrix(params, 0.0, phi)
        m_eff = m[1, 1] - m[0, 1] ** 2 / m[0, 0]
        return math.sqrt(m_eff / (2 * (potential(phi0) - potential(phi)))) * phi0 * math.cos(u)

    value, err = quad(integrand, -math.pi / 2, math.pi / 2, epsabs=1e-13, epsrel=1e-13,
                      limit=200)
    assert err < 1e-11
    return 2 * value


def test_equations_prints_the_seed_equations(capsys):
    assert main(["equations"]) == 0
    text = capsys.readouterr().out
    assert "Mass matrix" in text and "L1*M2*xi2*cos(phi)" in text
    assert "-M2*g*xi2*cos(phi)" in text  # V of the paper's geometry


def test_equations_latex_and_numeric(tmp_path, capsys):
    assert main(["equations", str(PAPER_TOML), "--latex", "--numeric"]) == 0
    text = capsys.readouterr().out
    assert "\\ddot\\theta" in text and "\\frac" in text
    assert "J_{x2}" not in text  # all parameters substituted


def test_figures_carry_the_metadata(tmp_path):
    """Every output carries version and inputs: PNG figures as text chunks."""
    from PIL import Image

    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--quiet"]) == 0
    with Image.open(out / "fig4_theta_dot.png") as im:
        text = dict(im.text)
    assert text["Software"] == f"spatial-pendulum {__version__}"
    meta = json.loads(text["Description"])
    assert meta["inputs"]["paper"]["model"]["inertia"] == "paper"
    assert len(meta["input_sha256"]) == 64


def test_equations_without_sympy_is_one_line(capsys, monkeypatch):
    for name in list(sys.modules):
        if name == "sympy" or name.startswith(("sympy.", "spatial_pendulum.symbolic")):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "sympy", None)  # import sympy now fails
    assert main(["equations"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'spatial-pendulum[symbolic]'" in err


def test_simulate_taylor_reports_coefficient_evaluations(tmp_path, capsys):
    """Method taylor never evaluates the rhs in a step: the summary line names what
    nfev counts (one coefficient call a step, and the first slope), and the end state
    is the exact reduction's (tol 1e-12: measured 1.1e-13 at 2 s; bound 1e-11)."""
    conf = tmp_path / "taylor.toml"
    text = PAPER_TOML.read_text().replace('method = "rk4"',
                                          'method = "taylor"\nrtol = 1e-12\natol = 1e-12')
    conf.write_text("\n".join(line for line in text.splitlines()
                              if not line.startswith(("dt =", "t_end ="))).replace(
        "[solver]", "[solver]\nt_end = 2.0"))
    out = tmp_path / "run.csv"
    assert main(["simulate", str(conf), "--out", str(out)]) == 0
    meta = json.loads((tmp_path / "run.csv.json").read_text())
    assert meta["method"] == "taylor"
    s = meta["summary"]
    assert s["nfev"] == s["nsteps"] + 1
    printed = capsys.readouterr().out
    assert (f"steps {s['nsteps']}, evaluations (Taylor coefficients a step, the rhs at "
            f"the start) {s['nfev']},") in printed
    assert "rhs evaluations" not in printed
    from spatial_pendulum.analysis.exact import orbit
    cfg = load_config(conf)
    cols = _read_csv(out)
    ref = orbit(cfg.params, cfg.y0).state(2.0)
    got = np.array([cols[n][-1] for n in ("theta", "phi", "theta_dot", "phi_dot")])
    err = np.max(np.abs(got - np.asarray(ref, dtype=float).reshape(4)))
    assert err <= 1e-11, err
