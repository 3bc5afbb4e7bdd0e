"""The presets of spatial_pendulum.io.cases: loadable by name, one source with their
files in examples/, the double pendulum's angle conventions checked against the
textbook's geometry (computed here), and the command line's CONFIG | --preset."""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.errors import ConfigError
from spatial_pendulum.io import cases
from spatial_pendulum.io.config import load_config
from spatial_pendulum.model.compiled import Model

ROOT = Path(__file__).resolve().parents[1]
NAMES = ("seed", "double-mathematical", "double-physical", "tilted")


def test_the_names_and_their_order():
    assert cases.preset_names() == NAMES
    assert tuple(cases.PRESETS) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_each_preset_is_its_example_file(name):
    """The preset's tables and its file in examples/ are the same data, and load to
    the same configuration (parameters, state, solver, inputs)."""
    p = cases.PRESETS[name]
    path = ROOT / "examples" / p.example
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    tables = {s: {k: list(v) if isinstance(v, tuple) else v for k, v in body.items()}
              for s, body in p.tables.items()}
    assert data == tables
    from_file, from_name = load_config(path), cases.preset(name)
    assert from_file.params == from_name.params
    assert from_file.y0 == from_name.y0
    assert dict(from_file.solver) == dict(from_name.solver)
    assert from_file.inputs() == from_name.inputs()
    assert from_name.source == f"preset {name!r}"


def test_the_seed_is_the_papers_case():
    seed, paper = cases.preset("seed"), cases.paper_config("full")
    assert seed.params == paper.params and seed.y0 == paper.y0
    assert dict(seed.solver) == dict(paper.solver)
    assert cases.PRESETS["seed"].tables is cases.PAPER_CASE


def test_what_each_preset_is():
    seed = cases.preset("seed").params
    # the angles are set from math constants: equal to an ulp (abs 1e-15 on pi/2)
    assert (seed.tilt, seed.axis_angle) == (0.0, pytest.approx(math.pi / 2, rel=0, abs=1e-15))
    tilted = cases.preset("tilted").params
    assert tilted.tilt == pytest.approx(math.radians(30), rel=0, abs=1e-15)  # ulp-level
    assert (tilted.body1, tilted.body2) == (seed.body1, seed.body2)  # the seed's rods
    assert Model(seed).p_theta_conserved and not Model(tilted).p_theta_conserved
    for name in ("double-mathematical", "double-physical"):
        p = cases.preset(name).params
        assert (p.tilt, p.axis_angle) == (pytest.approx(math.pi / 2, rel=0, abs=1e-15), 0.0)
    point = cases.preset("double-mathematical").params
    assert point.body1.com == point.body1.length and point.body1.inertia_z == 0.0
    assert point.body2.com == point.body2.length and point.body2.inertia == (0.0, 0.0, 0.0)
    rods = cases.preset("double-physical").params
    assert rods.body1 == seed.body1 and rods.body2 == seed.body2  # two identical rods


def test_presets_are_read_only():
    with pytest.raises(TypeError):
        cases.PRESETS["tilted"].tables["model"]["tilt"] = 45.0  # type: ignore[index]
    with pytest.raises(TypeError):
        cases.PRESETS["new"] = cases.PRESETS["seed"]  # type: ignore[index]


def test_an_unknown_preset_names_the_nearest_and_the_list():
    with pytest.raises(ConfigError, match=r"unknown preset 'sed'; did you mean 'seed'\? "
                                          r"presets: seed, double-mathematical"):
        cases.preset("sed")
    with pytest.raises(ConfigError, match="unknown preset 'xyz'; presets: seed"):
        cases.preset("xyz")


def test_load_takes_a_file_or_a_preset_not_both():
    assert cases.load(preset_name="tilted").params == cases.preset("tilted").params
    path = ROOT / "examples" / "tilted.toml"
    assert cases.load(str(path)).params == cases.preset("tilted").params
    with pytest.raises(ConfigError, match=r"CONFIG or --preset NAME .*, not both"):
        cases.load(str(path), "tilted")
    with pytest.raises(ConfigError, match=r"give a configuration file CONFIG or --preset NAME "
                                          r"\(one of seed, double-mathematical"):
        cases.load()


# ----------------------------------------------- the double pendulum's angles
@pytest.mark.parametrize("name", ["double-mathematical", "double-physical"])
def test_absolute_angles_are_the_textbooks(name, rng):
    """theta1 = theta and theta2 = theta + phi are the angles of the rods from the
    downward vertical: the rods' positions of the package (its kinematics) are
    those of the textbook, l1 (sin theta1, -cos theta1) + c2 (sin theta2, -cos
    theta2) in the plane of motion, up to the orientation of that plane."""
    cfg = cases.preset(name)
    model = Model(cfg.params)
    l1, c2 = cfg.params.body1.length, cfg.params.body2.com
    signs = set()
    for _ in range(20):
        y = np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.uniform(-3, 3, 2)])
        t1, t2, w1, w2 = cases.to_absolute(y)
        assert (t1, t2, w1, w2) == pytest.approx((y[0], y[0] + y[1], y[2], y[2] + y[3]),
                                                 rel=0, abs=1e-14)  # sums of |.| < 7: ulps
        assert cases.from_absolute((t1, t2, w1, w2)) == pytest.approx(tuple(y), rel=0, abs=1e-14)
        rows = model.kinematics(y)
        o2, g2 = rows[0], rows[2]
        assert abs(o2[0]) < 1e-12 and abs(g2[0]) < 1e-12  # the plane x0 = 0
        horizontal = l1 * math.sin(t1) + c2 * math.sin(t2)
        assert g2[2] == pytest.approx(-(l1 * math.cos(t1) + c2 * math.cos(t2)),
                                      rel=0, abs=1e-12)  # O(1) lengths: rounding only
        assert abs(g2[1]) == pytest.approx(abs(horizontal), rel=0, abs=1e-12)
        assert o2[2] == pytest.approx(-l1 * math.cos(t1), rel=0, abs=1e-12)
        if abs(horizontal) > 1e-3:
            signs.add(math.copysign(1.0, g2[1] * horizontal))
    assert len(signs) == 1  # one orientation of the plane for every state


def test_the_presets_initial_state_in_textbook_angles():
    """Both rods horizontal, at rest: theta1 = theta2 = pi / 2."""
    for name in ("double-mathematical", "double-physical"):
        assert cases.to_absolute(cases.preset(name).y0) == (math.pi / 2, math.pi / 2, 0.0, 0.0)


def test_the_docs_list_the_presets():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    chaos = (ROOT / "docs" / "chaos.md").read_text(encoding="utf-8")
    for name in NAMES:
        assert f"`{name}`" in readme, name
        assert name in chaos, name
    assert "theta2 = theta + phi" in chaos
