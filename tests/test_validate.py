"""The package against MuJoCo (spatial_pendulum.validate) and ``spatial-pendulum
validate``.

Reference: MuJoCo, an independent multibody engine, fed the same parameters through
an MJCF model. Tolerances are derived in the comments; "measured" values are those
of MuJoCo 4.0.1 on x86-64 and are quoted only to show the margin.
"""

import json
import math
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from helpers import SEED, SEED_Y0
from spatial_pendulum.cli.main import main
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import Body1, Body2, PendulumParams
from spatial_pendulum.validate import (
    FLOOR,
    INSTALL_HINT,
    MissingDependency,
    build_mjcf,
    compare,
    random_states,
    seed_cases,
    simulate_mujoco,
    static_check,
)
from spatial_pendulum.validate._mujoco import import_mujoco

#: An unequal, asymmetric state with all four initial values non-zero.
ASYM_Y0 = (0.3, 1.1, -0.7, 1.5)
#: The issue's agreement target on the rates over 10 s at RK4 dt = 1e-4 s.
RATE_TARGET = 1e-8


def _cases(asym_params):
    seed = seed_cases()
    return {
        "seed full": seed["full"],
        "seed paper": seed["paper"],
        "asym full": asym_params,
        "asym paper (tendon)": asym_params.with_inertia_model("paper"),
    }


# ------------------------------------------------------------ without MuJoCo
def test_missing_mujoco_names_the_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # makes `import mujoco` fail
    with pytest.raises(MissingDependency, match=r"spatial-pendulum\[mujoco\]"):
        import_mujoco()
    assert main(["validate", "--out", str(tmp_path / "v")]) == 2
    assert INSTALL_HINT in capsys.readouterr().err
    assert not (tmp_path / "v").exists()  # nothing written


def _inertial(xml, body):
    root = ET.fromstring(xml)
    b = root.find(f".//body[@name='{body}']")
    inertial = b.find("inertial")
    return b, [float(v) for v in inertial.get("diaginertia").split()]


def test_mjcf_full_model_floors_only_what_mujoco_refuses(seed_params):
    mj = build_mjcf(seed_params)
    assert mj.construction == "bodies"
    _, moments = _inertial(mj.xml, "pendulum")
    jx, jy, jz = seed_params.body2.inertia
    assert jx == 0.0 and moments == [FLOOR, jy, jz]  # only J_x2 = 0 is raised
    assert any("body2.inertia[0]" in n and "MJCF only" in n for n in mj.notes)
    assert "balanceinertia" not in mj.xml.replace("balanceinertia is", "")


def test_mjcf_paper_model_is_point_mass_plus_joint_armature(seed_params):
    paper = seed_params.with_inertia_model("paper")
    mj = build_mjcf(paper)
    assert mj.construction == "joint"
    body, moments = _inertial(mj.xml, "pendulum")
    assert moments == [FLOOR, FLOOR, FLOOR]
    jz = paper.effective_inertia2[2]
    assert float(body.find("joint").get("armature")) == jz
    assert ET.fromstring(mj.xml).find("tendon") is None
    assert any("armature" in n and "balanceinertia is not used" in n for n in mj.notes)


def test_mjcf_paper_model_off_perpendicular_uses_a_tendon(asym_params):
    paper = asym_params.with_inertia_model("paper")
    mj = build_mjcf(paper)
    assert mj.construction == "tendon"
    fixed = ET.fromstring(mj.xml).find("tendon/fixed")
    coefs = {j.get("joint"): float(j.get("coef")) for j in fixed.findall("joint")}
    assert coefs == {"theta": math.cos(paper.axis_angle), "phi": 1.0}
    assert float(fixed.get("armature")) == paper.effective_inertia2[2]
    forced = build_mjcf(paper, paper_armature="joint")
    assert forced.equivalent_vector is None
    assert any("NOT the paper's model" in n for n in forced.notes)


def test_mjcf_closes_a_rounding_gap_of_the_triangle_inequality():
    # PendulumParams accepts J_x + J_y >= J_z up to a relative 1e-9; MuJoCo is exact.
    j = 0.1
    p = PendulumParams(Body1(1.0, 1.0, 0.5, 0.08), Body2(1.0, 1.0, 0.5, (0.0, j, j * (1 + 5e-10))))
    mj = build_mjcf(p)
    jx, jy, jz = mj.inertia2
    # measured relative difference 2.0e-4 on jx = 5e-11, bound 1e-3 (margin 5x); abs=0: the
    # default abs 1e-12 was 20x the relative bound here
    assert jx + jy >= jz and jx == pytest.approx(FLOOR + 5e-11, rel=1e-3, abs=0)
    assert any("triangle inequality" in n for n in mj.notes)


# --------------------------------------------------------------- with MuJoCo
@pytest.mark.mujoco
def test_mujoco_refuses_what_the_construction_avoids(seed_params):
    # The two facts that shape the MJCF: pin them, so a MuJoCo that changes them
    # is noticed.
    mj = build_mjcf(seed_params)
    jz = repr(seed_params.body2.inertia[2])
    moments = f"{FLOOR!r} {jz} {jz}"
    assert moments in mj.xml
    import mujoco

    with pytest.raises(ValueError, match=r"A \+ B >= C"):  # eq. 7 as a body
        mujoco.MjModel.from_xml_string(mj.xml.replace(moments, f"{FLOOR!r} {FLOOR!r} {jz}"))
    with pytest.raises(ValueError, match="mjMINVAL"):  # a thin rod's J_x2 = 0
        mujoco.MjModel.from_xml_string(mj.xml.replace(moments, f"0 {jz} {jz}"))


@pytest.mark.mujoco
@pytest.mark.parametrize("case", ["seed full", "seed paper", "asym full", "asym paper (tendon)"])
def test_static_agreement(case, asym_params):
    params = _cases(asym_params)[case]
    mj = build_mjcf(params)
    st = static_check(mj, random_states(100, seed=1))
    # Positions: a few products of O(1) numbers per coordinate, |r| <= 2 m, so
    # rounding is a few ulp(2 m) = 4.4e-16; 1e-14 m allows ~20 ulp (measured 3e-16).
    for name in ("com1", "com2", "joint2"):
        assert getattr(st, name) < 1e-14, name
    assert st.rod2 < 1e-14
    # Mass matrix: the issue's 1e-12. The MJCF differs from the parameters only by
    # the floors (<= 3 moments of 1e-14 kg m^2 with unit-bounded direction
    # cosines: <= 3e-14); measured 1e-14.
    assert st.mass_matrix < 1e-12
    # Against the package's equations with the MJCF's exact moments (floors and
    # armature folded in), only rounding of sums of O(1) terms remains:
    # ~10 terms x eps = 2e-15; measured 9e-16.
    assert st.mass_matrix_equivalent < 1e-14
    # Accelerations M^-1 f at these states: |qacc| <= ~100 rad/s^2, cond(M) <= ~12;
    # rounding of forming and solving, ~ cond x eps x |qacc| x (tens of operations)
    # ~ 1e-11 (measured 1.3e-13).
    assert st.acceleration_equivalent < 1e-11
    # With the floors unaccounted for, |dqacc| <= |M^-1| (|dM| |qacc| + |df|) with
    # |M^-1| <= ~100 kg^-1 m^-2 (asym), |dM| <= 3e-14 and |df| <= 3e-14 theta'^2
    # (theta' <= 12 rad/s): <= ~1e-9 (measured 2.4e-11).
    assert st.acceleration < 1e-9
    # Energy: rounding of |E| <= 100 J is 2e-14; the floors add <= 3e-14 theta'^2 / 2
    # <= 2e-12 J (measured 6.5e-13).
    assert st.energy < 1e-11


@pytest.mark.mujoco
def test_joint_armature_misses_exactly_the_spin_coupling(asym_params):
    # With non-perpendicular axes body 2 spins about z2 at theta' cos a + phi', and a
    # joint armature adds J_z2 to M[phi, phi] only: MuJoCo's M then lacks exactly
    # J_z2 [[cos^2 a, cos a], [cos a, 0]] (to the floors, 1e-14, and rounding).
    import mujoco

    paper = asym_params.with_inertia_model("paper")
    mj = build_mjcf(paper, paper_armature="joint")
    m = mj.compile()
    d = mujoco.MjData(m)
    model = Model(paper)
    jz, c = paper.effective_inertia2[2], math.cos(paper.axis_angle)
    missing = jz * np.array([[c * c, c], [c, 0.0]])
    M = np.zeros((2, 2))
    for y in random_states(20):
        d.qpos[:] = y[:2]
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        np.testing.assert_allclose(model.mass_matrix(y[1]) - M, missing, rtol=0, atol=1e-13)


@pytest.mark.mujoco
@pytest.mark.parametrize(
    ("case", "y0"),
    [("seed full", SEED_Y0), ("seed paper", SEED_Y0), ("asym full", ASYM_Y0),
     ("asym paper (tendon)", ASYM_Y0)],
)
def test_dynamic_agreement_rk4_10s(case, y0, asym_params):
    params = _cases(asym_params)[case]
    c = compare(params, y0, **SEED.solver, static_states=10)  # RK4, dt 1e-4 s, 10 s
    assert c.package.t.size == c.mujoco.t.size == 1001
    # same instants: MuJoCo samples after k*100 steps of 1e-4 s, the grid is k*0.01
    np.testing.assert_allclose(c.mujoco.t, c.package.t, rtol=0, atol=1e-9 * 1e-4)
    d = c.max_abs_diff
    # The issue's target. Both engines apply the classical RK4 tableau to the same
    # ODE, so the difference is rounding plus the floors' perturbation (<= 3e-14 in
    # M), carried by the flow: measured <= 4.4e-11 rad/s (asym, paper model, whose
    # small moments ~0.01 kg m^2 make the floors relatively largest).
    assert d["theta_dot"] < RATE_TARGET and d["phi_dot"] < RATE_TARGET, d
    assert d["theta"] < RATE_TARGET and d["phi"] < RATE_TARGET, d
    # With the floors folded into the package's equations only rounding remains:
    # ~1e5 steps x eps x |y| <= 1e5 x 2.2e-16 x 6 = 1.3e-10 even if every rounding
    # error added up (measured <= 1.3e-12).
    eq = c.equivalent_max_abs_diff
    assert max(eq.values()) < 1.3e-10, eq
    # Energy: RK4's error per step ~ h^5 |y^(5)| <= 1e-20 x 6^5 ~ 1e-16, over 1e5
    # steps <= 1e-11 x |E|-scale; both engines measured ~1e-13 J.
    e = c.energy_drift
    assert e["package"] < 1e-10 and e["mujoco"] < 1e-10, e
    # Both engines start from the same energy (their definitions agree): rounding
    # and the floors, as in the static check.
    assert abs(c.package.energy[0] - c.mujoco.energy[0]) < 1e-11


@pytest.mark.mujoco
def test_dop853_against_mujoco_rk4(asym_params):
    # DOP853 at rtol = atol = 1e-13 against MuJoCo's RK4 at dt = 1e-4: the
    # difference is DOP853's own error at this tolerance (~1e-13 per unit time,
    # times the flow's sensitivity over 10 s; its energy drift is ~5e-12 J against
    # RK4's 1e-13 J) plus RK4's truncation error (<= 1e5 steps x ~1e-16); measured
    # 7e-12 rad/s, bound 1e-9 rad/s.
    c = compare(asym_params, ASYM_Y0, t_end=10.0, dt=1e-4, method="dop853", rtol=1e-13,
                atol=1e-13, static_states=5)
    assert max(c.max_abs_diff.values()) < 1e-9, c.max_abs_diff


@pytest.mark.mujoco
def test_mujoco_failure_is_reported(seed_params, capfd, tmp_path, monkeypatch):
    # A state that overflows: MuJoCo's warning goes into the error, not to the
    # terminal or to MUJOCO_LOG.TXT (auto-reset is disabled, so nothing is hidden).
    from spatial_pendulum.errors import RunFailed

    monkeypatch.chdir(tmp_path)
    with pytest.raises(RunFailed, match=r"MuJoCo failed.*QVEL"):
        simulate_mujoco(build_mjcf(seed_params), (0.0, 0.0, 1e11, 0.0), np.arange(3) * 0.01)
    out = capfd.readouterr()
    assert "WARNING" not in out.out + out.err
    assert list(tmp_path.iterdir()) == []
    import mujoco

    assert mujoco.get_mju_user_warning() is None  # the handler is restored


@pytest.mark.mujoco
def test_output_grid_must_be_multiples_of_the_step(seed_params):
    from spatial_pendulum.errors import SolverError

    with pytest.raises(SolverError, match="not a multiple of the MuJoCo time step"):
        compare(seed_params, SEED_Y0, t_end=0.1, dt=1e-4, output_dt=0.00015)


# ------------------------------------------------------------------------ CLI
@pytest.mark.mujoco
def test_cli_default_case(tmp_path, capsys):
    out, js = tmp_path / "v", tmp_path / "v.json"
    assert main(["validate", "--out", str(out), "--json", str(js)]) == 0
    printed = capsys.readouterr().out
    assert "armature" in printed and "paper vs full" in printed
    names = sorted(p.name for p in out.iterdir())
    assert names == ["fig4_theta_dot.png", "fig5_phi_dot.png", "mujoco_full.xml",
                     "mujoco_paper.xml"]
    for png in ("fig4_theta_dot.png", "fig5_phi_dot.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = json.loads(js.read_text())
    assert set(report["max_abs_diff"]) == {"theta", "phi", "theta_dot", "phi_dot"}
    assert set(report["energy_drift"]) == {"package", "mujoco"}
    assert max(report["max_abs_diff"].values()) < RATE_TARGET
    assert set(report["cases"]) == {"full", "paper"}
    assert report["cases"]["paper"]["mjcf"]["construction"] == "joint"
    # the paper's case: from rest at phi = pi/3, RK4 dt = 1e-4 s over 10 s, every 0.01 s
    meta = report["metadata"]["inputs"]
    assert meta["y0"] == [0.0, math.pi / 3, 0.0, 0.0]
    assert meta["settings"] == {"method": "rk4", "dt": 1e-4, "t_end": 10.0, "output_dt": 0.01}
    assert meta["cases"]["paper"]["model"]["inertia"] == "paper"
    assert meta["cases"]["full"]["body2"] == {"mass": 1.0, "length": 1.0, "com": 0.5,
                                              "inertia": [0.0, 1 / 12, 1 / 12]}
    # The paper's eq. 7 model against thin rods: visibly different (0.40 rad/s in
    # theta_dot over 10 s, measured), far above the engines' agreement.
    assert report["paper_vs_full"]["max_abs_diff"]["theta_dot"] > 0.1
    # existing outputs are refused without --force, and nothing is changed
    before = js.read_text()
    assert main(["validate", "--out", str(out), "--json", str(js), "--quiet"]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert js.read_text() == before


@pytest.mark.mujoco
def test_cli_config(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        "[body1]\nmass = 1.3\nlength = 0.8\ncom = 0.35\ninertia_z = 0.05\n"
        "[body2]\nmass = 0.7\nlength = 1.2\ncom = 0.5\ninertia = [0.002, 0.09, 0.091]\n"
        "[model]\ntilt = 20.0\naxis_angle = 60.0\n"
        "[initial]\ntheta = 0.3\nphi = 1.1\ntheta_dot = -0.7\nphi_dot = 1.5\n"
        '[solver]\nmethod = "rk4"\ndt = 1e-4\nt_end = 1.0\noutput_dt = 0.01\n'
    )
    out, js = tmp_path / "v", tmp_path / "v.json"
    assert main(["validate", str(cfg), "--out", str(out), "--json", str(js), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    report = json.loads(js.read_text())
    assert list(report["cases"]) == ["full"] and "paper_vs_full" not in report
    assert max(report["max_abs_diff"].values()) < RATE_TARGET
    assert (out / "mujoco_full.xml").exists()
    # --force rewrites
    assert main(["validate", str(cfg), "--out", str(out), "--json", str(js), "--quiet",
                 "--force"]) == 0
    # a grid MuJoCo cannot sample is an error with a message, exit 2
    cfg.write_text(cfg.read_text().replace("output_dt = 0.01", "output_dt = 0.00015"))
    assert main(["validate", str(cfg), "--out", str(out), "--quiet", "--force"]) == 2
    assert "multiple of the MuJoCo time step" in capsys.readouterr().err


@pytest.mark.mujoco
def test_midpoint_against_mujoco(seed_params):
    """The package's midpoint rule (2nd order) at dt = 1e-4 against MuJoCo's RK4 over
    1 s: the midpoint error C dt^2 dominates (measured 1.1e-7 rad/s in phi_dot, RK4's
    own ~1e-13); the bound 1e-6 leaves a factor 10 and fails for a wrong step."""
    c = compare(seed_params, SEED_Y0, t_end=1.0, dt=1e-4, output_dt=0.01, method="midpoint",
                static_states=5)
    assert c.settings["method"] == "midpoint" and "rtol" not in c.settings
    assert c.max_abs_diff["phi_dot"] < 1e-6
