"""Identification (spatial_pendulum.analysis.identify, ``spatial-pendulum identify``).

References: a record made by MuJoCo (tools/identify_record.py: the independent
engine, its own joint damping, seeded Gaussian noise; committed as
tests/data/identify_furuta.csv so that every run reads it, and checked against
MuJoCo where it is installed), finite differences of whole runs for the
sensitivities, and exact degeneracies of the equations (a pendulum that never
moves; masses scaled together) for what a record cannot determine.
"""

import importlib.util
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.analysis.identify import Setup, fit_names, identify, parse_fit, read_record
from spatial_pendulum.analysis.identify import fit as fit_module
from spatial_pendulum.cli.main import main
from spatial_pendulum.errors import ConfigError, ParameterError, SolverError
from spatial_pendulum.integrate import DOP853
from spatial_pendulum.io.config import load_config
from spatial_pendulum.io.runfile import read_run
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.forces import Forces, Friction
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.simulate import simulate

DATA = Path(__file__).resolve().parent / "data"
RECORD = DATA / "identify_furuta.csv"
CONFIG = DATA / "identify_furuta.toml"
TRUTH = json.loads((DATA / "identify_furuta_truth.json").read_text())
STATE = ("theta", "phi", "theta_dot", "phi_dot")


def _noisy(traj, sd, seed):
    rng = np.random.default_rng(seed)
    return {"t": traj.t, **{n: traj.y[:, i] + rng.normal(0.0, sd, traj.t.size)
                            for i, n in enumerate(STATE)}}


def _qube():
    return PendulumParams.uniform_rods(mass1=0.095, length1=0.085, mass2=0.024, length2=0.129)


# ----------------------------------------------------------------- recovery
def test_recovers_the_mujoco_record_within_its_own_uncertainty():
    fit = ["body2.mass", "body2.com", "joints.b1", "joints.b2"]
    res = identify(load_config(CONFIG), RECORD, fit, fit_initial=True)
    assert res.success
    assert res.names[:4] == tuple(fit) and res.names[4:] == tuple(f"initial.{s}" for s in STATE)
    truth = [TRUTH[n] for n in fit] + [TRUTH["initial"][s] for s in STATE]
    for name, value, se, true in zip(res.names, res.values, res.standard_errors, truth,
                                     strict=True):
        assert res.estimate(name) is not None, name
        # the estimate within 4 of its own standard errors of the truth (a 4-sigma
        # event has probability 6e-5 per parameter)
        assert abs(value - true) < 4 * se, (name, value, true, se)
        # and the error bar not vacuous: 5 % of a parameter, below the noise of one
        # sample for the initial state (which the whole record determines)
        bound = TRUTH["noise"] if name.startswith("initial.") else 0.05 * abs(true)
        assert 0 < se < bound, name
    # s estimates the noise: an RMS of m - k = 596 residuals has a relative standard
    # error 1/sqrt(2 * 596) = 2.9 %, so 10 % is 3.4 of those; one channel's 151
    # samples: 5.8 %, 15 % is 2.6 of those
    assert res.residuals == 4 * 151
    assert abs(res.residual_std / TRUTH["noise"] - 1) < 0.10
    for c, rms in res.channel_rms.items():
        assert abs(rms / TRUTH["noise"] - 1) < 0.15, c
    assert not res.null_directions and not res.weak and not res.advice
    # the covariance is s^2 (J^T J)^-1 of the weighted Jacobian: symmetric, positive
    cov = res.covariance
    assert np.allclose(cov, cov.T, rtol=1e-10, atol=0)
    assert np.all(np.linalg.eigvalsh(cov / np.outer(res.standard_errors,
                                                    res.standard_errors)) > 0)
    # the fitted model is a checked PendulumParams with the estimates in place
    assert res.params.body2.mass == res.values[0] and res.forces.friction.b2 == res.values[3]


@pytest.mark.mujoco
def test_the_reference_record_is_what_mujoco_makes():
    spec = importlib.util.spec_from_file_location(
        "identify_record", Path(__file__).resolve().parents[1] / "tools" / "identify_record.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    rows = tool.record()
    kept = np.loadtxt(RECORD, delimiter=",", skiprows=1)
    assert kept.shape == rows.shape == (151, 5)
    # 7 significant digits of values up to 3: 5e-7 rounding; another MuJoCo version
    # may change the last bits of RK4: a tenth of the noise is the bound that matters
    assert np.max(np.abs(kept - rows)) < TRUTH["noise"] / 10
    assert tool.truth_json() == TRUTH


# ----------------------------------------------------------- sensitivities
@pytest.mark.parametrize("forced, names, y0", [
    # a tilted, damped pendulum (J_y: the generated jac plus the inputs' automatic
    # one): a body number, a friction number, the tilt (through cos and sin), an angle
    (True, ("body2.com", "joints.b1", "model.tilt", "initial.phi"), (0.1, 0.8, 1.0, -0.5)),
    # the free pendulum (its generated jac alone): moments, a mass, a rate
    (False, ("body1.inertia_z", "body2.mass", "initial.theta_dot"), (0.0, 2.0, -1.0, 0.5)),
])
def test_sensitivities_match_finite_differences_of_whole_runs(forced, names, y0):
    """The tangent (forward sensitivity) dynamics against central differences of
    whole runs at rtol 1e-13, at every sample of two runs."""
    params = PendulumParams.uniform_rods(mass1=0.3, length1=0.2, mass2=0.1, length2=0.25,
                                         tilt=0.4 if forced else 0.0)
    forces = Forces(friction=Friction(b1=2e-3, b2=5e-4)) if forced else Forces()
    t = np.linspace(0.0, 1.5, 16)
    chosen = parse_fit(names)
    setup = Setup(params, forces, y0)
    data = {"t": t, **{s: np.zeros(t.size) for s in STATE}}
    solver = DOP853(rtol=1e-13, atol=1e-13)
    problem = fit_module._Problem(setup, chosen, read_record(data), solver,
                                  dict.fromkeys(STATE, 1.0), forced)
    x0 = np.array([p.value(setup) for p in chosen])
    r, J = problem.run(x0)
    S = np.zeros((t.size, 4, len(names)))
    S[problem.mask] = J  # at t0 only the fitted initial value has a residual
    S = S[1:]

    def run(x):
        s = setup.with_values(chosen, x)
        tr = simulate(Model(s.params, s.forces), s.y0, t[-1], t_eval=t, rtol=1e-13,
                      atol=1e-13)
        return tr.y[1:]

    for j, name in enumerate(names):
        h = 1e-4 * abs(x0[j])
        up, down = x0.copy(), x0.copy()
        up[j] += h
        down[j] -= h
        fd = (run(up) - run(down)) / (up[j] - down[j])
        # central differences: truncation h^2/6 y''' ~ 1e-8 relative, rounding
        # 1e-13 / 1e-4 = 1e-9; the sensitivities: the run's tolerance and the
        # field's differences (4e-11): 1e-6 of the column's largest entry is a
        # hundredfold margin
        scale = np.max(np.abs(fd))
        assert scale > 0, name
        assert np.max(np.abs(S[:, :, j] - fd)) < 1e-6 * scale, name
    # the residuals are the model minus the record (all zeros here): the same run to
    # the tolerance (two runs at 1e-13 on different steps, over a few periods)
    i = STATE.index(names[-1].split(".")[1])
    assert np.max(np.abs(r[1:] - run(x0).ravel())) < 1e-10 and r[0] == y0[i]


def test_a_trial_outside_the_admissible_set_gets_non_finite_residuals():
    rod = _qube()
    jy = rod.body2.inertia[1]
    params = replace(rod, body2=replace(rod.body2, inertia=(0.3 * jy, jy, jy)))
    setup = Setup(params, Forces(), (0.0, 0.5, 0.0, 0.0))
    chosen = parse_fit("body2.inertia[2],body2.mass")
    t = np.linspace(0, 0.2, 5)
    problem = fit_module._Problem(setup, chosen, read_record(
        {"t": t, "theta": t * 0, "phi": t * 0}), DOP853(), {"theta": 1.0, "phi": 1.0}, False)
    # J_z2 > J_x2 + J_y2 breaks the triangle inequality: PendulumParams refuses it
    with pytest.raises(ParameterError, match="triangle inequality"):
        setup.with_values(chosen, [2.5 * jy, 0.024])
    assert np.all(np.isnan(problem.residuals(np.array([2.5 * jy, 0.024]))))
    assert np.all(np.isnan(problem.residuals(np.array([jy, -0.01]))))  # mass < 0
    assert np.all(np.isfinite(problem.residuals(np.array([jy, 0.03]))))
    # a thin rod's J_z2 = J_y2 with J_x2 = 0 sits on the triangle inequality: no value
    # beside it is admissible, so it cannot be fitted alone (said in one line)
    with pytest.raises(ParameterError, match=r"body2.inertia\[2\] = .* no admissible value"):
        identify(rod, {"t": t, "theta": t * 0, "phi": t * 0 + 0.5}, ["body2.inertia[2]"])


# ----------------------------------------------------- what it cannot determine
def test_the_friction_of_a_pendulum_that_hangs_still_is_not_determined():
    """The arm spins freely, the pendulum hangs: phi stays 0 and b2 acts on nothing,
    so the record cannot determine it, however small its error bar would be."""
    params = _qube()
    traj = simulate(params, [0.0, 0.0, 3.0, 0.0], 2.0, output_dt=0.02)
    data = _noisy(traj, 1e-3, seed=3)
    res = identify(Model(params, Forces(friction=Friction(b2=1e-5))), data, ["joints.b2"],
                   fit_initial=True, max_evaluations=8)
    assert res.determined[0] is False and res.estimate("joints.b2") is None
    assert "joints.b2" in res.weak
    # its error bar exceeds every plausible value (the criterion), and the others stay
    assert res.standard_errors[0] >= max(abs(res.values[0]), 1e-5)
    assert res.estimate("initial.theta_dot") is not None
    assert abs(res.estimate("initial.theta_dot")[0] - 3.0) < 4 * res.estimate(
        "initial.theta_dot")[1]
    (advice,) = res.advice
    assert "joint 2 (phi, the pendulum) barely moves" in advice and "free swing" in advice
    d = res.to_dict()["parameters"][0]
    assert d["value"] is None and d["determined"] is False


def test_masses_scaled_together_are_a_null_direction():
    """Point masses without friction: scaling both masses leaves M^-1 f unchanged,
    so the Jacobian has the exact null direction (m1, m2) and only the ratio is
    determined."""
    truth = PendulumParams.point_masses(mass1=0.1, length1=0.1, mass2=0.03, length2=0.12)
    data = _noisy(simulate(truth, [0.0, 1.0, 2.0, 0.0], 2.0, output_dt=0.02), 1e-3, seed=5)
    guess = PendulumParams.point_masses(mass1=0.12, length1=0.1, mass2=0.025, length2=0.12)
    res = identify(guess, data, ["body1.mass", "body2.mass"], max_evaluations=20)
    (null,) = res.null_directions
    # exact degeneracy: what is left is the sensitivities' own error (tolerance 1e-10)
    assert null.singular_value < 1e-8 and res.rcond == 1e-6  # a hundredfold below it
    # in column-scaled units the direction theta_j ||J_j|| is (1, 1)/sqrt 2
    assert set(null.components) == {"body1.mass", "body2.mass"}
    assert np.allclose(list(null.components.values()), [2 ** -0.5] * 2, atol=1e-6)
    assert res.estimate("body1.mass") is None and res.estimate("body2.mass") is None
    assert np.all(np.isnan(res.standard_errors))
    assert "fix all but one" in null.advice and "body1.mass and body2.mass" in null.advice
    # the ratio is what the record determines: kept from the truth
    assert res.values[0] / res.values[1] == pytest.approx(0.1 / 0.03, rel=1e-2)
    assert res.to_dict()["parameters"][0]["value"] is None


# ------------------------------------------------------------------ names
def test_names_are_the_fields_of_their_owners():
    names = [p.name for p in fit_names()]
    for n in ("body1.mass", "body1.com", "body1.inertia_z", "body2.mass", "body2.com",
              "body2.inertia[0]", "body2.inertia[2]", "model.g", "model.tilt",
              "joints.b1", "joints.coulomb2", "joints.smoothing1", "initial.phi_dot"):
        assert n in names
    assert "model.inertia_model" not in names and len(names) == len(set(names))
    setup = Setup(_qube(), Forces(), (0.0,) * 4)
    by = {p.name: p for p in fit_names()}
    assert setup.entries(by["body2.mass"]) == ("M2",)
    assert setup.entries(by["model.tilt"]) == ("cos_tau", "sin_tau")
    assert setup.entries(by["joints.b2"]) == ("b2",)
    assert setup.entries(by["body2.length"]) == ()  # drawings only
    assert setup.unit(by["model.tilt"]) == "rad" and setup.unit(by["joints.b1"]) == "N m s/rad"
    assert by["joints.coulomb2"].joint() == 1 and by["joints.b1"].joint() == 0
    # the stencils' vectors, checked all at once by ParamsBatch, are those that
    # PendulumParams builds one by one; a refused set (com beyond the rod) is None
    forced = Setup(_qube(), Forces(friction=Friction(b1=1e-4)), (0.0,) * 4)
    for name, values in (("body2.com", [0.05, 0.06]), ("body1.inertia_z", [1e-4, 2e-4]),
                         ("model.tilt", [0.1, 0.2]), ("joints.b1", [0.0, 2e-4])):
        rows = forced.vectors_at(by[name], values, True)
        one = [forced.with_values((by[name],), (v,)).vector(True) for v in values]
        assert np.array_equal(rows, np.array(one)), name
    assert forced.vectors_at(by["body2.com"], [0.05, 0.2], False) is None
    assert forced.vectors_at(by["joints.b2"], [-1e-6], True) is None


# ------------------------------------------------------------- bad input
def _data(n=20):
    t = np.linspace(0, 1, n)
    return {"t": t, "theta": 0 * t, "phi": 0.1 * np.cos(t)}


@pytest.mark.parametrize("fit, match", [
    (["body2.mas"], r"unknown parameter 'body2.mas'; valid names: body1.mass, .*joints.b1"),
    (["joints.b1", "joints.b1"], "named twice"),
    ([], "at least one parameter"),
    (["body2.length"], "body2.length enters no equation of motion"),
])
def test_bad_names_are_one_line_errors(fit, match):
    with pytest.raises(ParameterError, match=match) as info:
        identify(_qube(), _data(), fit)
    assert "\n" not in str(info.value)


def test_bad_records_are_one_line_errors(tmp_path):
    csv = tmp_path / "rec.csv"
    csv.write_text("t,theta\n0,0\n1,0\n")
    with pytest.raises(ConfigError, match=r"lacks the column\(s\) phi; expected t,theta,phi"):
        identify(_qube(), csv, ["joints.b1"])
    bad = _data()
    bad["phi"] = bad["phi"].copy()
    bad["phi"][3] = np.nan
    with pytest.raises(ConfigError, match="column 'phi' is not finite at sample 3"):
        identify(_qube(), bad, ["joints.b1"])
    with pytest.raises(ParameterError, match="2 residuals for 3 fitted"):
        identify(_qube(), _data(2), ["joints.b1", "joints.b2", "body2.mass"])
    with pytest.raises(ParameterError, match="noise must give every channel"):
        identify(_qube(), _data(), ["joints.b1"], noise={"theta": 1e-3})


@pytest.mark.parametrize("n, ok", [(0, False), (1, True), (10**6, True), (10**6 + 1, False)])
def test_max_evaluations_bounds(n, ok):
    if ok:
        assert fit_module._evaluations(n) == n
    else:
        with pytest.raises(ParameterError, match=r"max_evaluations must be an integer in"):
            identify(_qube(), _data(), ["joints.b1"], max_evaluations=n)


def test_one_evaluation_is_honoured():
    res = identify(_qube(), _data(), ["joints.b1"], max_evaluations=1)
    assert res.evaluations == 1


def test_unequal_noise_is_noted_and_weights_remove_the_note():
    """Rates 30 times noisier than angles: equal weights are wrong, and said so; the
    noise given, the weighted residual std is 1 (the noise in its own units)."""
    params = _qube()
    traj = simulate(params, [0.0, 0.5, 1.0, 0.0], 1.0, output_dt=0.01)
    rng = np.random.default_rng(7)
    sd = {"theta": 1e-3, "phi": 1e-3, "theta_dot": 3e-2, "phi_dot": 3e-2}
    data = {"t": traj.t, **{n: traj.y[:, i] + rng.normal(0, sd[n], traj.t.size)
                            for i, n in enumerate(STATE)}}
    plain = identify(params, data, ["body2.mass"], fit_initial=True, max_evaluations=5)
    assert any("RMS differ by" in n for n in plain.notes)
    weighted = identify(params, data, ["body2.mass"], fit_initial=True, noise=sd,
                        max_evaluations=5)
    assert not any("RMS differ by" in n for n in weighted.notes)
    # 404 residuals of unit variance less 5 parameters: std error of s 3.5 %
    assert abs(weighted.residual_std - 1) < 0.15
    for c, rms in weighted.channel_rms.items():  # in each channel's own units
        assert abs(rms / sd[c] - 1) < 0.3, c


def test_memory_is_checked_before_any_run(monkeypatch):
    from spatial_pendulum.integrate import budget

    monkeypatch.setattr(budget, "memory_limit", lambda: 1000)
    monkeypatch.setattr(fit_module._Problem, "run", lambda *a: pytest.fail("ran"))
    with pytest.raises(SolverError, match=r"identify: 20 samples x \(4 \+ 4 x 1\) "
                       r"sensitivities .* change the record's samples"):
        identify(_qube(), _data(), ["joints.b1"])


def test_the_run_reader_takes_a_records_columns(tmp_path):
    csv = tmp_path / "rec.csv"
    csv.write_text("t,phi,theta,extra\n0,1,2,3\n1,4,5,6\n")
    r = read_run(csv, columns=("t", "theta", "phi"), optional=("theta_dot", "phi_dot"))
    assert set(r.data) == {"t", "theta", "phi"} and r.data["theta"].tolist() == [2, 5]
    csv.write_text("t,phi,theta,phi_dot\n0,1,2,3\n1,4,5,6\n")
    r = read_run(csv, columns=("t", "theta", "phi"), optional=("theta_dot", "phi_dot"))
    assert set(r.data) == {"t", "theta", "phi", "phi_dot"}
    # a NetCDF record: the same columns, by the same reader
    xr = pytest.importorskip("xarray")
    nc = tmp_path / "rec.nc"
    xr.Dataset({"theta": ("t", [2.0, 5.0]), "phi": ("t", [1.0, 4.0])},
               coords={"t": [0.0, 1.0]}).to_netcdf(nc, engine="h5netcdf")
    rec = read_record(nc)
    assert rec.names == ("theta", "phi") and rec.channels["theta"].tolist() == [2.0, 5.0]
    xr.Dataset({"theta": ("t", [2.0, 5.0])}, coords={"t": [0.0, 1.0]}).to_netcdf(
        nc, engine="h5netcdf")
    with pytest.raises(ConfigError, match=r"lacks the variable\(s\) phi; expected t, theta, phi"):
        read_record(nc)


# ---------------------------------------------------------------- command
def test_command_writes_json_and_nothing_on_failure(tmp_path, capsys):
    out = tmp_path / "fit.json"
    code = main(["identify", str(CONFIG), str(RECORD), "--fit", "joints.b1,joints.b2",
                 "--max-evaluations", "3", "--json", str(out)])
    assert code == 0
    got = json.loads(out.read_text())
    assert [p["name"] for p in got["parameters"]] == ["joints.b1", "joints.b2"]
    assert got["evaluations"] == 3 and got["metadata"]["inputs"]["fit"] == "joints.b1,joints.b2"
    assert "joints.b1 = " in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    code = main(["identify", str(CONFIG), str(RECORD), "--fit", "joints.b3", "--json", str(bad)])
    err = capsys.readouterr().err
    assert code == 2 and not bad.exists() and list(tmp_path.iterdir()) == [out]
    assert err.count("\n") == 1 and "unknown parameter 'joints.b3'" in err
    assert math.isfinite(got["residual_std"])
