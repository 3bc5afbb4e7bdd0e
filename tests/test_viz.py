"""The plotting convention of spatial_pendulum.viz: ``ax=None``/``fig=None``,
figures on their own Agg canvas (no pyplot, no global backend), labels with
units, the paper's figure titles defined once; and analysis/ free of plotting."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import SEED_Y0
from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.simulation.simulate import simulate
from spatial_pendulum.viz.common import PAPER_FIGURE_TITLES, save_png

SRC = Path(__file__).resolve().parent.parent / "src" / "spatial_pendulum"


def _imports(path: Path) -> set[str]:
    """Every module imported anywhere in a file, function bodies included."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_analysis_imports_neither_viz_nor_matplotlib():
    files = sorted((SRC / "analysis").glob("*.py"))
    assert len(files) >= 4
    for f in files:
        bad = {n for n in _imports(f)
               if n.split(".")[0] == "matplotlib"
               or n.startswith(("spatial_pendulum.viz", "spatial_pendulum.reports",
                                "spatial_pendulum.cli"))}
        assert not bad, f"{f.name} imports {sorted(bad)}"


def test_no_pyplot_and_no_global_backend_anywhere():
    for f in sorted(SRC.rglob("*.py")):
        names = _imports(f)
        assert "matplotlib.pyplot" not in names, f.name
        tree = ast.parse(f.read_text())
        uses = [n for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr == "use"
                and isinstance(n.value, ast.Name) and n.value.id == "matplotlib"]
        assert not uses, f"{f.name} calls matplotlib.use"


def test_paper_titles():
    # the paper: Fig. 4 shows the fixed joint's rate, Fig. 5 the mobile joint's
    assert PAPER_FIGURE_TITLES == {
        "theta_dot": "Fig. 4: angular velocity in the fixed joint",
        "phi_dot": "Fig. 5: angular velocity in the mobile joint",
    }


@pytest.fixture(scope="module")
def runs():
    """The paper's case under both models, the first 0.5 s at a coarser step."""
    return [simulate(paper_config(m).params, SEED_Y0, 0.5, method="rk4", dt=1e-3,
                     output_dt=0.01) for m in ("paper", "full")]


def test_plot_rate_draws_into_the_given_axes_or_a_new_figure(runs):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from spatial_pendulum.viz.plots import plot_rate

    lines = plot_rate(runs, ["a", "b"], "phi_dot")
    assert len(lines) == 2
    fig = lines[0].figure
    assert isinstance(fig, Figure) and isinstance(fig.canvas, FigureCanvasAgg)
    ax = Figure().subplots()
    lines = plot_rate(runs, ["a", "b"], "theta_dot", ax=ax)
    assert all(line.axes is ax for line in lines)
    np.testing.assert_array_equal(lines[1].get_ydata(), runs[1].theta_dot)
    assert ax.get_xlabel() == "t [s]"
    assert "[rad/s]" in ax.get_ylabel()
    with pytest.raises(ValueError, match="rate must be one of theta_dot, phi_dot"):
        plot_rate(runs, ["a", "b"], "theta")


def test_overlay_figure_takes_the_paper_title(runs):
    from matplotlib.figure import Figure

    from spatial_pendulum.viz.plots import overlay_figure

    fig = overlay_figure(runs, ["a", "b"], "phi_dot")
    assert fig.axes[0].get_title() == "Fig. 5: angular velocity in the mobile joint"
    given = Figure()
    assert overlay_figure(runs, ["a", "b"], "theta_dot", title="x", fig=given) is given
    assert given.axes[0].get_title() == "x"


def test_paper_figures_are_figs_4_and_5(runs):
    from spatial_pendulum.io.cases import PAPER_MODELS
    from spatial_pendulum.reports.paper import PaperResult, paper_figures

    result = PaperResult(configs={m: paper_config(m) for m in PAPER_MODELS},
                         runs=dict(zip(("paper", "full"), runs, strict=True)), summaries={})
    figs = paper_figures(result)
    assert figs["fig4"].get_suptitle() == "Fig. 4: angular velocity in the fixed joint"
    assert figs["fig5"].get_suptitle() == "Fig. 5: angular velocity in the mobile joint"
    ax_rate, ax_diff = figs["fig5"].axes
    np.testing.assert_array_equal(ax_rate.get_lines()[0].get_ydata(), runs[0].phi_dot)
    # (b): the paper model minus the thin rod, in its own panel
    assert [ax.get_title(loc="left") for ax in (ax_rate, ax_diff)] == ["(a)", "(b)"]
    assert ax_diff.get_title() == "paper model minus thin rod"
    np.testing.assert_array_equal(ax_diff.get_lines()[0].get_ydata(),
                                  runs[0].phi_dot - runs[1].phi_dot)
    assert ax_diff.get_ylabel() == r"$\Delta\dot\varphi$ [rad/s]"
    assert ax_rate.get_ylabel().startswith(r"$\dot\varphi$ [rad/s]")
    legend = [t.get_text() for t in ax_rate.get_legend().get_texts()]
    assert legend == [r"paper model (eq. 7: $J_{x2} = J_{y2} = 0$)",
                      r"thin rod ($J_{x2} = 0$, $J_{y2} = J_{z2}$)"]
    # the conditions: phi0, the method and its step
    caption = figs["fig4"].get_supxlabel()
    for part in (r"$\varphi_0$ = $\pi/3$", r"$\dot\varphi_0$ = 0", "RK4",
                 r"d$t$ = $10^{-4}$ s", "$m_1$ = 1 kg", "$L_2$ = 1 m"):
        assert part in caption, part


def test_comparison_figure_checks_its_runs(runs):
    from spatial_pendulum.simulation.simulate import simulate
    from spatial_pendulum.viz.plots import comparison_figure

    with pytest.raises(ValueError, match="at least two runs"):
        comparison_figure(runs[:1], ["a"], "phi_dot")
    other = simulate(paper_config("full").params, SEED_Y0, 0.4, method="rk4", dt=1e-3,
                     output_dt=0.01)
    with pytest.raises(ValueError, match="share their output times"):
        comparison_figure([runs[0], other], ["a", "b"], "phi_dot")


def test_caption_numbers_and_angles():
    import math

    from spatial_pendulum.viz.common import angle, label, number, unit_text

    assert number(1e-4) == "$10^{-4}$" and number(2.5e-10) == r"$2.5\times10^{-10}$"
    assert number(9.81) == "9.81" and number(10.0) == "10" and number(0.0) == "0"
    assert number(-1e-6) == "$-10^{-6}$"
    assert angle(math.pi / 3) == r"$\pi/3$" and angle(-2 * math.pi / 3) == r"$-2\pi/3$"
    assert angle(math.pi) == r"$\pi$" and angle(0.0) == "0" and angle(1.0) == "1 rad"
    assert angle(math.pi / 3 + 1e-9) == "1.0472 rad"
    assert angle(0.5, "rad/s") == "0.5 rad/s"
    assert unit_text("kg m^2/s") == "kg m$^{2}$/s"
    assert label("p_theta") == r"$p_\theta$ [kg m$^{2}$/s]"


@pytest.mark.parametrize("fmt", ["png", "pdf", "svg"])
def test_save_figure_keeps_the_metadata_in_every_format(tmp_path, runs, fmt):
    from spatial_pendulum.viz.common import save_figure
    from spatial_pendulum.viz.plots import overlay_figure

    path = tmp_path / "f.tmp"
    meta = {"Software": "spatial-pendulum x", "Description": json.dumps({"k": 1})}
    save_figure(overlay_figure(runs, ["a", "b"], "phi_dot"), path, fmt, meta)
    data = path.read_bytes()
    if fmt == "png":
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
    elif fmt == "pdf":
        assert data[:5] == b"%PDF-" and b"spatial-pendulum x" in data
    else:
        assert b"<svg" in data and b"spatial-pendulum x" in data and b'{"k": 1}' in data
    with pytest.raises(ValueError, match="fmt must be one of png, pdf, svg"):
        save_figure(overlay_figure(runs, ["a", "b"], "phi_dot"), path, "jpg")


def test_figure_format_follows_the_extension():
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.viz.common import figure_format

    assert [figure_format(n) for n in ("a.png", "b.PDF", "c.svg")] == ["png", "pdf", "svg"]
    with pytest.raises(ConfigError, match=r"^--out: the figure format follows the extension"):
        figure_format("a.jpeg")


def _comparison(traj, offset, name):
    from spatial_pendulum.validate.compare import Comparison, MujocoRun

    y = traj.y.copy()
    y[:, 2:] += offset
    mj = MujocoRun(t=traj.t, y=y, energy=traj.energy, steps=traj.t.size, version="x.y")
    return Comparison(name=name, mjcf=None, package=traj, mujoco=mj, static=None)  # type: ignore[arg-type]


def test_validate_rate_figure_panels(runs):
    from matplotlib.figure import Figure

    from spatial_pendulum.viz.validate import rate_figure

    comps = {"full": _comparison(runs[1], 1e-6, "full"),
             "paper": _comparison(runs[0], 2e-6, "paper")}
    fig = rate_figure(comps, "theta_dot", reference="full")
    ax_rate, ax_diff, ax_model = fig.axes
    # a title that names no paper unless the caller says it is the paper's case
    assert ax_rate.get_title() == ("Angular velocity in the fixed joint: spatial-pendulum "
                                   "vs MuJoCo")
    assert [ax.get_title(loc="left") for ax in fig.axes] == ["(a)", "(b)", "(c)"]
    assert all("[rad/s]" in ax.get_ylabel() for ax in fig.axes)
    assert ax_model.get_xlabel() == "t [s]"
    # |package - MuJoCo| of the stand-in MuJoCo runs offset by 1e-6 and 2e-6 rad/s
    diffs = [line.get_ydata() for line in ax_diff.get_lines()]
    np.testing.assert_allclose(diffs[0], 1e-6, rtol=1e-9, atol=0)
    np.testing.assert_allclose(diffs[1], 2e-6, rtol=1e-9, atol=0)
    (model_line,) = [ln for ln in ax_model.get_lines() if ln.get_label().startswith("paper")]
    np.testing.assert_array_equal(model_line.get_ydata(), runs[0].theta_dot - runs[1].theta_dot)
    given = Figure()
    assert rate_figure({"full": comps["full"]}, "phi_dot", fig=given, title="T") is given
    assert len(given.axes) == 2  # one case: no model-difference panel
    assert given.axes[0].get_title() == "T"


def test_save_png_writes_the_text_chunks(tmp_path, runs):
    from PIL import Image

    from spatial_pendulum.viz.plots import overlay_figure

    path = tmp_path / "f.tmp"  # any suffix: a Transaction's temporary file
    save_png(overlay_figure(runs, ["a", "b"], "phi_dot"), path,
             {"Software": "me", "Description": json.dumps({"k": 1})})
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.text["Software"] == "me" and json.loads(im.text["Description"]) == {"k": 1}


def test_drawing_leaves_pyplot_unimported_and_the_backend_alone(tmp_path):
    code = (
        "import sys\n"
        "from spatial_pendulum.model.params import PendulumParams\n"
        "from spatial_pendulum.simulation.simulate import simulate\n"
        "from spatial_pendulum.viz.plots import overlay_figure\n"
        "p = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)\n"
        "r = simulate(p, (0, 1, 0, 0), 0.1, method='rk4', dt=0.01)\n"
        "import matplotlib\n"
        "before = matplotlib.rcParams._get_backend_or_none()\n"
        "overlay_figure([r], ['a'], 'phi_dot').savefig(sys.argv[1], format='png')\n"
        "print('matplotlib.pyplot' in sys.modules, "
        "matplotlib.rcParams._get_backend_or_none() == before)\n"
    )
    res = subprocess.run([sys.executable, "-c", code, str(tmp_path / "f.png")],
                         capture_output=True, text=True, check=True)
    assert res.stdout.split() == ["False", "True"]
