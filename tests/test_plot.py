"""``spatial-pendulum plot``: the figure of a run written by ``simulate`` (CSV or
NetCDF) in PNG, PDF or SVG, its caption from the run's metadata, and its errors;
the reader of run files (io/runfile.py); the --format of the figure commands."""

from __future__ import annotations

import json
import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.cli.main import EXIT_USAGE, main
from spatial_pendulum.errors import ConfigError
from spatial_pendulum.io.runfile import COLUMNS, metadata_candidates, read_run

DOCS = Path(__file__).resolve().parent.parent / "docs" / "errors.md"

#: A short tilted run with every kind of parameter set (DOP853: rtol and atol).
CONFIG = """
[body1]
mass = 1.5
length = 0.8
[body2]
mass = 0.5
length = 1.2
[model]
inertia = "full"
tilt = 10.0
axis_angle = 80.0
[initial]
phi = 1.0471975511965976
phi_dot = 0.5
[solver]
method = "dop853"
rtol = 1e-10
atol = 1e-12
t_end = 1.0
output_dt = 0.01
"""
SAMPLES = 101
#: Size of the PNG: the figure's 12.5 x 10.5 in at viz.common.DPI = 120.
PNG_SIZE = (1500, 1260)


def _meta_file(run: Path) -> Path:
    """The metadata simulate wrote beside ``run`` (run.csv.json, or the older run.json)."""
    found = [p for p in metadata_candidates(run) if p.exists()]
    assert found, f"simulate wrote no metadata beside {run}"
    return found[0]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """The config simulated through the CLI, as CSV and as NetCDF (in folders of
    their own: their metadata files must not meet)."""
    root = tmp_path_factory.mktemp("runs")
    cfg = root / "short.toml"
    cfg.write_text(CONFIG)
    (root / "csv").mkdir()
    (root / "nc").mkdir()
    csv, nc = root / "csv" / "run.csv", root / "nc" / "run.nc"
    assert main(["simulate", str(cfg), "--out", str(csv), "--quiet"]) == 0
    assert main(["simulate", str(cfg), "--out", str(nc), "--format", "netcdf", "--quiet"]) == 0
    return {"csv": csv, "nc": nc, "config": cfg}


def _plot(*argv) -> int:
    return main(["plot", *map(str, argv)])


def _one_line_error(capsys, *fragments: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("spatial-pendulum: error: "), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in err, err
    return err


# ------------------------------------------------------------------ the figures
def test_plot_png(runs, tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "fig.png"
    assert _plot(runs["csv"], "--out", out) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}" in printed and f"{SAMPLES} samples" in printed
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == PNG_SIZE
        text = dict(im.text)
    assert text["Software"].startswith("spatial-pendulum ")
    meta = json.loads(text["Description"])
    assert meta["inputs"]["run_file"] == "run.csv"
    assert meta["inputs"]["run_inputs"]["model"]["tilt"] == 10.0
    assert len(meta["inputs"]["run_file_sha256"]) == 64
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]  # no temporary left


def test_plot_pdf(runs, tmp_path):
    out = tmp_path / "fig.pdf"
    assert _plot(runs["csv"], "--out", out, "--quiet") == 0
    data = out.read_bytes()
    assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    assert b"/Subject" in data and b"spatial-pendulum" in data  # the metadata block
    assert b"/FontFile2" in data  # TrueType fonts embedded (pdf.fonttype 42), not Type 3
    assert b"/CreationDate" not in data  # no date: the same figure gives the same bytes


def _svg_texts(path: Path) -> tuple[set[str], str]:
    """The <text> strings and the comments of an SVG (matplotlib writes the source
    of every mathtext label as a comment beside its glyphs)."""
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.parse(path, parser=parser).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    texts = {"".join(el.itertext()).strip() for el in root.iter("{http://www.w3.org/2000/svg}text")}
    comments = "\n".join(el.text or "" for el in root.iter(ET.Comment))
    return texts, comments


def test_plot_svg_parses_and_holds_the_labels(runs, tmp_path):
    out = tmp_path / "fig.svg"
    assert _plot(runs["csv"], "--out", out, "--quiet") == 0
    texts, comments = _svg_texts(out)
    # text kept as text (svg.fonttype "none"), not as paths
    for label in ("t [s]", "(a)", "(g)", "angular velocity in the fixed joint",
                  "angular velocity in the mobile joint", "energy error", "joint angles"):
        assert label in texts, label
    for label in (r"$\dot\theta$ [rad/s]", r"$\dot\varphi$ [rad/s]", r"$\varphi$ [rad]",
                  r"$\theta$, $\varphi$ [rad]", "$E(t) - E(0)$", r"$p_\theta(t) - p_\theta(0)$",
                  "tilt = 10°", "axis angle = 80°", "DOP853"):
        assert label in comments or label in texts, label
    # the same figure twice: the same bytes (no date, fixed ids)
    again = tmp_path / "again.svg"
    assert _plot(runs["csv"], "--out", again, "--quiet") == 0
    assert again.read_bytes() == out.read_bytes()


def test_plot_netcdf_run(runs, tmp_path):
    from PIL import Image

    pytest.importorskip("xarray")
    out = tmp_path / "nc.png"
    assert _plot(runs["nc"], "--out", out, "--quiet") == 0
    with Image.open(out) as im:
        assert im.size == PNG_SIZE
    run = read_run(runs["nc"])
    assert run.metadata_source == f"{runs['nc']}:metadata_json"  # the embedded copy first
    np.testing.assert_array_equal(run.data["t"], read_run(runs["csv"]).data["t"])


def test_the_figure_draws_the_run(runs):
    from spatial_pendulum.viz.run import run_figure

    run = read_run(runs["csv"])
    d = run.data
    fig = run_figure(d)
    axes = fig.get_axes()
    assert len(axes) == 7
    letters = [ax.get_title(loc="left") for ax in axes]
    assert letters == ["(a)", "(b)", "(c)", "(d)", "(e)", "(f)", "(g)"]
    ydata = [[line.get_ydata() for line in ax.get_lines()] for ax in axes]
    np.testing.assert_array_equal(ydata[0][0], d["theta_dot"])  # Fig. 4's view
    np.testing.assert_array_equal(ydata[1][0], d["phi_dot"])  # Fig. 5's view
    np.testing.assert_array_equal(ydata[2][0], d["theta"])
    np.testing.assert_array_equal(ydata[2][1], d["phi"])
    # the energy error, drawn in the power of ten its label states
    label = axes[3].get_ylabel()
    assert label.startswith("$E(t) - E(0)$ [$10^{")
    exponent = int(label.split("10^{")[1].split("}")[0])
    np.testing.assert_allclose(ydata[3][0] * 10.0**exponent, d["energy"] - d["energy"][0],
                               rtol=1e-12, atol=0)
    np.testing.assert_array_equal(ydata[4][0], d["p_theta"] - d["p_theta"][0])  # O(1): unscaled
    # phase portraits (phi, phi_dot) and (theta_dot, phi_dot), the start marked
    np.testing.assert_array_equal(axes[5].get_lines()[0].get_xdata(), d["phi"])
    np.testing.assert_array_equal(axes[5].get_lines()[0].get_ydata(), d["phi_dot"])
    np.testing.assert_array_equal(axes[6].get_lines()[0].get_xdata(), d["theta_dot"])
    assert axes[6].get_lines()[1].get_xdata()[0] == d["theta_dot"][0]
    assert axes[5].get_xlabel() == r"$\varphi$ [rad]"
    assert axes[6].get_ylabel() == r"$\dot\varphi$ [rad/s]"
    assert axes[4].get_xlabel() == "t [s]"


# ------------------------------------------------------------------ the caption
def test_caption_names_the_parameters(runs):
    from spatial_pendulum.reports.plot import caption

    text = caption(read_run(runs["csv"]))
    for part in ("$m_1$ = 1.5 kg", "$L_1$ = 0.8 m", "$m_2$ = 0.5 kg", "$L_2$ = 1.2 m",
                 "inertia full", "$g$ = 9.81 m/s$^2$", "tilt = 10°", "axis angle = 80°",
                 "DOP853", "rtol = $10^{-10}$", "atol = $10^{-12}$",
                 r"$\theta_0$ = 0", r"$\varphi_0$ = $\pi/3$", r"$\dot\varphi_0$ = 0.5 rad/s"):
        assert part in text, part
    assert len(text.splitlines()) <= 3
    # RK4 shows its step
    from spatial_pendulum.viz.common import caption_text, run_caption

    rk4 = caption_text(run_caption({"solver": {"method": "rk4", "dt": 1e-4},
                                    "model": {"inertia": "paper"}}))
    assert r"RK4, d$t$ = $10^{-4}$ s" in rk4 and "eq. 7" in rk4


@pytest.mark.parametrize("method", ["rk4", "dop853", "midpoint", "gauss4", "gauss6",
                                    "gauss8", "vern9", "taylor"])
def test_caption_names_the_method_by_its_solvers_label(method, monkeypatch):
    """The caption's method is the ``label`` its solver declares (changed there, the
    caption follows); a method no solver has is shown by its name."""
    from spatial_pendulum.integrate import SOLVERS
    from spatial_pendulum.viz.common import caption_text, run_caption

    label = SOLVERS[method].label
    assert label
    assert caption_text(run_caption({"solver": {"method": method}})) == label
    monkeypatch.setattr(SOLVERS[method], "label", "Some Label")
    assert caption_text(run_caption({"solver": {"method": method}})) == "Some Label"


def test_caption_of_an_unregistered_method_is_its_name():
    from spatial_pendulum.integrate import SOLVERS
    from spatial_pendulum.viz.common import caption_text, run_caption

    assert list(SOLVERS) == ["rk4", "dop853", "midpoint", "gauss4", "gauss6", "gauss8",
                             "vern9", "taylor"]  # the list of the test above
    assert caption_text(run_caption({"solver": {"method": "heun", "dt": 0.5}})) == \
        "heun, d$t$ = 0.5 s"


def test_caption_without_metadata(runs, tmp_path):
    from spatial_pendulum.reports.plot import caption

    bare = tmp_path / "bare.csv"
    shutil.copy(runs["csv"], bare)
    run = read_run(bare)
    assert run.metadata is None and run.notes == ()
    assert caption(run) == ("parameters unknown: no metadata of this run (bare.csv.json or "
                            "bare.json) beside it")
    assert _plot(bare, "--out", tmp_path / "bare.png", "--quiet") == 0


def test_metadata_named_after_the_output_is_preferred(runs, tmp_path):
    meta = json.loads(_meta_file(runs["csv"]).read_text())
    run = tmp_path / "run.csv"
    shutil.copy(runs["csv"], run)
    old = json.loads(json.dumps(meta))
    old["inputs"]["model"]["tilt"] = 33.0
    (tmp_path / "run.json").write_text(json.dumps(old))
    assert read_run(run).metadata["inputs"]["model"]["tilt"] == 33.0  # only run.json
    (tmp_path / "run.csv.json").write_text(json.dumps(meta))
    got = read_run(run)
    assert got.metadata_source == str(tmp_path / "run.csv.json")
    assert got.metadata["inputs"]["model"]["tilt"] == 10.0
    # a broken run.json is not read when run.csv.json describes the run
    (tmp_path / "run.json").write_text("{not json")
    assert read_run(run).metadata_source == str(tmp_path / "run.csv.json")


def test_metadata_of_another_run_is_not_used(runs, tmp_path, capsys):
    meta = json.loads(_meta_file(runs["csv"]).read_text())
    meta["summary"]["samples"] = 5
    run = tmp_path / "run.csv"
    shutil.copy(runs["csv"], run)
    (tmp_path / "run.json").write_text(json.dumps(meta))
    got = read_run(run)
    assert got.metadata is None
    assert got.notes == (f"metadata {str(tmp_path / 'run.json')!r} is not this run's (it "
                         f"describes 5 samples, the run has {SAMPLES}); not used",)
    assert _plot(run, "--out", tmp_path / "f.png", "--quiet") == 0
    err = capsys.readouterr().err
    assert err.startswith("spatial-pendulum: note: metadata") and err.count("\n") == 1


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize("name", ["fig.jpg", "fig", "fig.png.txt", "fig.eps"])
def test_bad_extension(runs, tmp_path, capsys, name):
    out = tmp_path / name
    assert _plot(runs["csv"], "--out", out) == EXIT_USAGE
    _one_line_error(capsys, "--out", ".png, .pdf, .svg", repr(str(out)))
    assert list(tmp_path.iterdir()) == []


def test_upper_case_extension(runs, tmp_path):
    out = tmp_path / "FIG.PNG"
    assert _plot(runs["csv"], "--out", out, "--quiet") == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_missing_run(tmp_path, capsys):
    missing = tmp_path / "nope.csv"
    assert _plot(missing, "--out", tmp_path / "f.png") == EXIT_USAGE
    _one_line_error(capsys, f"run file {str(missing)!r} does not exist")
    assert list(tmp_path.iterdir()) == []


def test_docs_list_the_other_messages():
    text = DOCS.read_text(encoding="utf-8")
    for message in (
        "run file 'run.csv' does not exist",
        "run file 'runs' is a folder, expected a .csv or .nc file",
        "run file 'run.txt': unknown format; expected a .csv or .nc file written by "
        "spatial-pendulum simulate",
        "run file 'run.nc' is not a NetCDF-4 file",
        "metadata 'run.csv.json' is not valid JSON: Expecting property name enclosed in "
        "double quotes at line 2; fix or remove it",
        "--out: the figure format follows the extension, one of .png, .pdf, .svg; got "
        "'fig.jpg'",
    ):
        assert message in text, message


def _malformed(tmp_path: Path, text: str | bytes, name: str = "bad.csv") -> Path:
    p = tmp_path / "in" / name
    p.parent.mkdir(exist_ok=True)
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


HEADER = ",".join(COLUMNS)
ROW = "0.0,0.0,1.0,0.0,0.0,-5.0,0.0"
ROW2 = "0.01,0.0,0.99,0.1,-0.1,-5.0,0.0"


#: Malformed CSV files and the message each gets, as docs/errors.md lists them (the
#: file named run.csv, in the current folder).
MALFORMED = [
    ("", "run file 'run.csv' is empty; expected a header "
         "t,theta,phi,theta_dot,phi_dot,energy,p_theta"),
    (HEADER + "\n", "run file 'run.csv' has a header but no samples"),
    (f"{HEADER}\n{ROW}\n", "run file 'run.csv' has 1 sample(s); a plot needs at least 2"),
    (f"{HEADER}\n{ROW}\n0.01,x,1,2,3,4,5\n",
     "run file 'run.csv' is not a CSV of numbers: line 3, column 'theta': 'x' is not a number"),
    (f"{HEADER}\n{ROW}\n0.01,1,2\n",
     "run file 'run.csv' is not a CSV of numbers: line 3 has 3 values, the header names 7"),
    (f"{HEADER}\n{ROW.rsplit(',', 1)[0]}\n{ROW2.rsplit(',', 1)[0]}\n",
     "run file 'run.csv': 6 values per row, the header names 7 columns"),
    ("t,theta,phi,theta_dot,phi_dot\n0,1,2,3,4\n0.1,1,2,3,4\n",
     "run file 'run.csv' lacks the column(s) energy, p_theta; expected "
     "t,theta,phi,theta_dot,phi_dot,energy,p_theta (as written by spatial-pendulum simulate)"),
    (f"{HEADER},phi\n{ROW},1\n{ROW2},1\n",
     "run file 'run.csv': column 'phi' appears more than once in the header"),
    (f"{HEADER}\n{ROW}\n{ROW}\n", "run file 'run.csv': times must increase, t = 0.0 s follows "
                                  "t = 0.0 s"),
    (f"{HEADER}\n{ROW}\n{ROW2.replace('0.99', 'nan')}\n",
     "run file 'run.csv': column 'phi' is not finite at sample 1 (t = 0.01 s)"),
    (b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x00", "run file 'run.csv' is not a text CSV file"),
]


@pytest.mark.parametrize(("text", "message"), MALFORMED)
def test_malformed_csv(tmp_path, capsys, monkeypatch, text, message):
    bad = _malformed(tmp_path, text, name="run.csv")
    monkeypatch.chdir(bad.parent)
    out = tmp_path / "f.png"
    assert _plot("run.csv", "--out", out) == EXIT_USAGE
    assert capsys.readouterr().err == f"spatial-pendulum: error: {message}\n"
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]
    assert message in DOCS.read_text(encoding="utf-8")


def test_malformed_netcdf_and_unknown_suffix(tmp_path, capsys):
    bad = _malformed(tmp_path, "t,theta\n", name="bad.nc")
    assert _plot(bad, "--out", tmp_path / "f.png") == EXIT_USAGE
    _one_line_error(capsys, f"run file {str(bad)!r}", "NetCDF")
    other = _malformed(tmp_path, HEADER + "\n", name="run.txt")
    assert _plot(other, "--out", tmp_path / "f.png") == EXIT_USAGE
    _one_line_error(capsys, "unknown format; expected a .csv or .nc file")


def test_broken_metadata_is_one_line(runs, tmp_path, capsys):
    run = tmp_path / "run.csv"
    shutil.copy(runs["csv"], run)
    (tmp_path / "run.csv.json").write_text("{\n  'inputs': 1\n")
    assert _plot(run, "--out", tmp_path / "f.png") == EXIT_USAGE
    _one_line_error(capsys, f"metadata {str(tmp_path / 'run.csv.json')!r} is not valid JSON",
                    "fix or remove it")
    assert not (tmp_path / "f.png").exists()


def test_existing_output_needs_force(runs, tmp_path, capsys):
    out = tmp_path / "f.svg"
    out.write_text("keep me")
    assert _plot(runs["csv"], "--out", out) == EXIT_USAGE
    _one_line_error(capsys, f"--out: {str(out)!r} exists; pass --force to overwrite it")
    assert out.read_text() == "keep me"
    assert _plot(runs["csv"], "--out", out, "--force", "--quiet") == 0
    assert out.read_text().lstrip().startswith("<?xml")


def test_out_in_a_missing_folder_makes_it(runs, tmp_path, capsys):
    """Missing folders above --out are made, like mkdir -p (as for every command)."""
    out = tmp_path / "missing" / "f.png"
    assert _plot(runs["csv"], "--out", out) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_read_run_api(runs):
    run = read_run(runs["csv"])
    assert set(run.data) == set(COLUMNS) and run.samples == SAMPLES
    assert run.data["t"][-1] == 1.0
    assert run.data["phi"][0] == math.pi / 3
    with pytest.raises(ValueError):
        run.data["t"][0] = 1.0  # read-only
    with pytest.raises(ConfigError, match="is a folder"):
        read_run(runs["csv"].parent)


# ------------------------------------------------------------------ --format
def test_figure_commands_take_the_vector_formats():
    from spatial_pendulum.cli.main import build_parser

    parser = build_parser()
    for argv in (["paper", "--out", "d"], ["validate", "--out", "d"],
                 ["accuracy", "c.toml", "--out", "d"]):
        assert parser.parse_args(argv).format == "png"
        for fmt in ("pdf", "svg"):
            assert parser.parse_args([*argv, "--format", fmt]).format == fmt
        with pytest.raises(SystemExit):
            parser.parse_args([*argv, "--format", "jpg"])


def test_accuracy_output_names():
    from spatial_pendulum.reports.accuracy import OUTPUT_FILES, output_names

    assert output_names() == OUTPUT_FILES
    assert output_names("svg") == ("accuracy.json", "work_precision.csv",
                                   "work_precision.svg", "energy_long_run.svg")


def test_paper_as_pdf_with_units(tmp_path):
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--format", "pdf", "--quiet"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["fig4_theta_dot.pdf", "fig5_phi_dot.pdf", "summary.json",
                            "paper_paper.csv", "paper_paper.json", "paper_full.csv",
                            "paper_full.json"])
    for fig in ("fig4_theta_dot.pdf", "fig5_phi_dot.pdf"):
        assert (out / fig).read_bytes()[:5] == b"%PDF-"
    summary = json.loads((out / "summary.json").read_text())
    units = summary["units"]
    assert units["phi_period"] == "s" and units["theta_dot_amplitude"] == "rad/s"
    assert units["energy_drift"] == "J" and units["p_theta_drift"] == "kg m^2/s"
    for model in ("paper", "full"):
        assert set(summary[model]) <= set(units)


def test_validate_titles_name_the_paper_only_for_its_case(tmp_path):
    import argparse

    from spatial_pendulum.cli.validate import _figure_title, _paper_case

    root = Path(__file__).resolve().parent.parent
    assert _paper_case(argparse.Namespace(config=None))
    assert _paper_case(argparse.Namespace(config=str(root / "examples" / "paper.toml")))
    other = tmp_path / "other.toml"
    other.write_text((root / "examples" / "paper.toml").read_text().replace(
        "t_end = 10.0", "t_end = 2.0"))
    assert "t_end = 2.0" in other.read_text()
    assert not _paper_case(argparse.Namespace(config=str(other)))
    assert _figure_title("theta_dot", True) == ("Counterpart of the paper's Fig. 4: angular "
                                                "velocity in the fixed joint")
    assert _figure_title("phi_dot", False) is None


@pytest.mark.mujoco
def test_validate_svg_of_another_config_names_no_paper(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        "[body1]\nmass = 1.0\nlength = 1.0\n[body2]\nmass = 1.0\nlength = 1.0\n"
        "[model]\ntilt = 90.0\naxis_angle = 0.0\n[initial]\nphi = 0.5\n"
        '[solver]\nmethod = "rk4"\ndt = 1e-3\nt_end = 0.2\noutput_dt = 0.01\n')
    out = tmp_path / "v"
    assert main(["validate", str(cfg), "--out", str(out), "--format", "svg", "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["fig4_theta_dot.svg", "fig5_phi_dot.svg",
                                                     "mujoco_full.xml"]
    for name, words in (("fig4_theta_dot.svg", "Angular velocity in the fixed joint"),
                        ("fig5_phi_dot.svg", "Angular velocity in the mobile joint")):
        texts, comments = _svg_texts(out / name)
        assert f"{words}: spatial-pendulum vs MuJoCo" in texts
        assert not any("paper" in t.lower() for t in texts), texts
        assert "paper" not in comments.lower()


def test_accuracy_writes_vector_figures(tmp_path):
    from spatial_pendulum.analysis import accuracy
    from spatial_pendulum.model.params import PendulumParams
    from spatial_pendulum.reports.accuracy import write_study
    from test_accuracy import T_END, TINY, Y0

    params = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)
    study = accuracy.work_precision(params, Y0, T_END, settings=TINY)
    paths = write_study(study, tmp_path / "acc", {"case": "tiny"}, fmt="svg")
    assert [p.name for p in paths][2:] == ["work_precision.svg", "energy_long_run.svg"]
    texts, _ = _svg_texts(paths[2])
    assert "wall time [s]" in texts
    paths = write_study(study, tmp_path / "acc_pdf", {"case": "tiny"}, fmt="pdf")
    assert paths[3].read_bytes()[:5] == b"%PDF-"
