"""The paper's case, defined once in spatial_pendulum.io.cases: its values against
the paper's text (Sec. 3: two identical rods released from rest at phi = pi/3,
RK4), examples/paper.toml against it, and its users taking it from there."""

import importlib.util
import math
import sys
import tomllib
from pathlib import Path

import pytest

from spatial_pendulum.errors import ConfigError
from spatial_pendulum.io.cases import PAPER_CASE, PAPER_MODELS, paper_config
from spatial_pendulum.io.config import from_dict, load_config

ROOT = Path(__file__).resolve().parent.parent
PAPER_TOML = ROOT / "examples" / "paper.toml"


@pytest.mark.parametrize("model", ["full", "paper"])
def test_the_paper_case_values(model):
    cfg = paper_config(model)
    p = cfg.params
    assert p.inertia_model == model
    # two identical uniform rods of 1 kg and 1 m, pivoted at one end; abs=0 (the default
    # 1e-12 would dwarf rel 1e-15 on 1/12): measured differences 0
    for body in (p.body1, p.body2):
        assert (body.mass, body.length, body.com) == (1.0, 1.0, 0.5)
    assert p.body1.inertia_z == pytest.approx(1 / 12, rel=1e-15, abs=0)
    assert p.body2.inertia == pytest.approx((0.0, 1 / 12, 1 / 12), rel=1e-15, abs=0)
    # the paper's geometry: vertical fixed axis, joint axes perpendicular
    assert (p.g, p.tilt) == (9.81, 0.0)
    assert p.axis_angle == pytest.approx(math.pi / 2, rel=1e-15, abs=0)
    # released from rest at phi = pi/3 (bit for bit)
    assert cfg.y0 == (0.0, math.pi / 3, 0.0, 0.0)
    assert dict(cfg.solver) == {"method": "rk4", "dt": 1e-4, "t_end": 10.0, "output_dt": 0.01}


def test_models_and_bad_model():
    assert PAPER_MODELS == ("paper", "full")
    assert paper_config("paper").params.body2 == paper_config("full").params.body2
    with pytest.raises(ConfigError, match='inertia must be "full" or "paper", got \'thin\''):
        paper_config("thin")  # type: ignore[arg-type]


def test_the_constant_is_read_only():
    with pytest.raises(TypeError):
        PAPER_CASE["solver"]["dt"] = 1e-3  # type: ignore[index]
    with pytest.raises(TypeError):
        PAPER_CASE["extra"] = {}  # type: ignore[index]


def test_examples_paper_toml_is_the_same_case():
    data = tomllib.loads(PAPER_TOML.read_text())
    assert data == {section: dict(keys) for section, keys in PAPER_CASE.items()}
    from_file, case = load_config(PAPER_TOML), paper_config("full")
    assert from_file.params == case.params
    assert from_file.y0 == case.y0
    assert dict(from_file.solver) == dict(case.solver)
    assert from_file.inputs() == case.inputs()


def test_the_benchmarks_take_the_case():
    spec = importlib.util.spec_from_file_location("bench_run", ROOT / "benchmarks" / "run.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    sys.modules["bench_run"] = bench
    try:
        spec.loader.exec_module(bench)
    finally:
        del sys.modules["bench_run"]
    assert bench.Y0 == (0.0, math.pi / 3, 0.0, 0.0)
    assert bench.CASE.params == paper_config("full").params
    # the CLI benchmark's configuration template describes the same pendulum
    text = bench.CONFIG.format(n=10, phi0=bench.f17(bench.PHI0), dt="1e-3", t_end="1e-2",
                               output_dt="1e-2")
    cfg = from_dict(tomllib.loads(text))
    assert cfg.params == paper_config("full").params and cfg.y0 == bench.Y0


def test_validate_takes_the_case():
    from spatial_pendulum.validate.compare import seed_cases

    cases = seed_cases()
    assert list(cases) == ["full", "paper"]
    assert cases == {m: paper_config(m).params for m in ("full", "paper")}
