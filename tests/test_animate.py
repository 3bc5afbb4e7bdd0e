"""``spatial-pendulum animate`` and what it builds on (issue 12): the kinematics over
samples against the compiled model, the camera, the frames (count, size, the tip
where the state puts it), the MP4 and the GIF, the self-contained page, and the
explorer's form and JSON endpoint (without a browser: tests/test_browser.py loads
both pages in Chromium)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.cli.main import EXIT_USAGE, main
from spatial_pendulum.errors import ConfigError, ParameterError
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.viz.animate import Animation, frame_times
from spatial_pendulum.viz.scene import Camera, kinematics, pixels, scene, view_limits

ROOT = Path(__file__).resolve().parents[1]
PAPER_TOML = ROOT / "examples" / "paper.toml"
#: The tip's colour in a frame (viz.scene.COLORS["tip"], #d62728).
TIP_RGB = (214, 39, 40)

#: A short run (1 s, 101 samples) of the paper's rods.
SHORT = """
[body1]
mass = 1.0
length = 1.0
[body2]
mass = 1.0
length = 1.0
[initial]
phi = 1.0471975511965976
theta_dot = 1.5
[solver]
method = "rk4"
dt = 1e-3
t_end = 1.0
output_dt = 0.01
"""


def rods(**kw) -> PendulumParams:
    return PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0, **kw)


def still(y, t_end: float = 1.0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A 'run' that stays at the state y (two samples), energy constant."""
    t = np.array([0.0, t_end])
    cols = {name: np.full(2, v) for name, v in zip(("theta", "phi", "theta_dot", "phi_dot"),
                                                   y, strict=True)}
    cols["energy"] = np.zeros(2)
    return t, cols


def red_centroid(rgb: np.ndarray, tol: int = 40) -> np.ndarray:
    """Centre (x, y) of the pixels of the tip's colour (pixel centres at +0.5)."""
    d = np.abs(rgb[:, :, :3].astype(int) - np.array(TIP_RGB)).max(axis=2)
    ys, xs = np.nonzero(d <= tol)
    assert xs.size > 10, "no tip in the frame"
    return np.array([xs.mean() + 0.5, ys.mean() + 0.5])


# ------------------------------------------------------------- kinematics, camera
def test_kinematics_over_samples_is_the_models_bit_for_bit(asym_params, rng):
    Y = rng.normal(size=(257, 4)) * 3
    K = kinematics(asym_params, Y)
    m = Model(asym_params)
    assert K.shape == (257, 4, 3)
    for i in range(0, 257, 16):
        assert np.array_equal(K[i], m.kinematics(Y[i]))


def test_scene_tip_and_axis(asym_params, rng):
    Y = rng.normal(size=(50, 4))
    sc = scene(asym_params, np.arange(50.0), Y)
    K = kinematics(asym_params, Y)
    np.testing.assert_allclose(sc.tip, K[:, 0] + asym_params.body2.length * K[:, 3],
                               rtol=0, atol=1e-15)
    # unit vectors: 1 ulp measured
    np.testing.assert_allclose(np.linalg.norm(sc.rod2, axis=1), 1.0, rtol=1e-14, atol=0)
    # O2 turns about the fixed axis at L1 from it: the axis is normal to rod 1
    np.testing.assert_allclose(sc.o2 @ sc.axis, 0.0, rtol=0, atol=1e-14)  # 3e-17 measured
    np.testing.assert_allclose(np.linalg.norm(sc.o2, axis=1), asym_params.body1.length,
                               rtol=0, atol=1e-15)  # 5.6e-17 measured, 18x


def test_known_states_by_hand():
    """tilt 0, axis angle 90: rod 1 along x0 at theta = 0; rod 2 hangs down at phi = 0
    and lies along +y0 at phi = pi/2 (docs/theory.md, section 1)."""
    sc = scene(rods(), [0.0, 1.0, 2.0], [[0, 0, 0, 0], [0, math.pi / 2, 0, 0],
                                         [math.pi / 2, 0, 0, 0]])
    np.testing.assert_allclose(sc.o2, [[1, 0, 0], [1, 0, 0], [0, 1, 0]], rtol=0, atol=1e-15)
    # cos(pi/2) = 6.1e-17: 16x margin
    np.testing.assert_allclose(sc.tip, [[1, 0, -1], [1, 1, 0], [0, 1, -1]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(sc.axis, [0, 0, 1], rtol=0, atol=1e-16)  # tilt 0: measured exact
    tilted = scene(rods(tilt=math.pi / 2), [0.0], [[0, 0, 0, 0]])
    np.testing.assert_allclose(tilted.axis, [1, 0, 0], rtol=0, atol=1e-16)  # cos(pi/2) = 6.1e-17
    np.testing.assert_allclose(tilted.o2, [[0, 0, -1]], rtol=0, atol=1e-15)  # hangs down


def test_camera_projection():
    cam = Camera(azimuth=90.0, elevation=0.0)  # from +y0: across is -x0, up is z0
    np.testing.assert_allclose(cam.project([[1, 0, -1], [0, 5, 0]]), [[-1, -1], [0, 0]],
                               rtol=0, atol=1e-15)  # 3.1e-16 measured
    cam = Camera(azimuth=0.0, elevation=90.0)  # from above: across is +y0, up is -x0
    # 2.2e-16 measured
    np.testing.assert_allclose(cam.project([1.0, 2.0, 3.0]), [2.0, -1.0], rtol=0, atol=1e-15)
    right, up, back = Camera(35, 20).basis()
    np.testing.assert_allclose(np.array([right, up, back]) @ np.array([right, up, back]).T,
                               np.eye(3), rtol=0, atol=1e-15)  # 1.1e-16 measured
    (x0, x1), (y0, y1) = view_limits(2.0, (640, 480))
    assert (x1 - x0) / (y1 - y0) == pytest.approx(640 / 480, rel=1e-15, abs=0)  # exact measured


def test_frame_times():
    assert frame_times(0.0, 10.0, fps=25, speed=1).size == 251
    assert frame_times(0.0, 10.0, fps=10, speed=2).size == 51
    np.testing.assert_allclose(frame_times(0.0, 1.0, fps=4, speed=0.5)[:3], [0, 0.125, 0.25],
                               rtol=0, atol=1e-15)  # dyadic steps: exact measured
    with pytest.raises(ConfigError, match="fps must be a finite number > 0"):
        frame_times(0, 1, fps=0)


def _animation(**kw):
    """An Animation of a still 'run' (two samples, 1 s), with ``kw`` replacing its
    arguments (params, t, columns and the keywords)."""
    t, cols = still((0.0, 1.0, 0.0, 0.0))
    if "t" in kw:  # columns of its length (t is checked first)
        t = kw.pop("t")
        cols = {k: np.full(np.size(t), v[0]) for k, v in cols.items()}
    args = {"params": rods(), "t": t, "columns": cols, "fps": 4, "trace": 0.0,
            "size": (16, 16), **kw}
    return Animation(args.pop("params"), args.pop("t"), args.pop("columns"), **args)


#: Arguments of Animation at their bound (accepted), each with one just past it
#: (refused: the error and the start of its one line).
ANIMATION_BOUNDS = [
    ({"fps": 5e-324}, {"fps": 0.0}, ConfigError,
     "fps must be a finite number > 0 (frames per second), got 0.0"),
    ({"fps": 4}, {"fps": math.inf}, ConfigError, "fps must be a finite number > 0"),
    ({"speed": 1.7976931348623157e308}, {"speed": -5e-324}, ConfigError,
     "speed must be a finite number > 0 (simulated seconds per second), got -5e-324"),
    ({"trace": 0.0}, {"trace": -5e-324}, ConfigError,
     "trace must be a finite number >= 0 (seconds of the tip's path), got -5e-324"),
    ({"trace": 1.0}, {"trace": "1"}, ConfigError, "trace must be a finite number >= 0"),
    ({"size": (16, 16)}, {"size": (15, 16)}, ConfigError,
     "size must be (width, height) in pixels, two integers from 16 to 4096, got (15, 16)"),
    ({"size": (16, 16)}, {"size": (16, 15)}, ConfigError, "size must be (width, height)"),
    ({"size": (4096, 16)}, {"size": (4097, 16)}, ConfigError,
     "size must be (width, height) in pixels, two integers from 16 to 4096, got (4097, 16)"),
    ({"size": (640, 480)}, {"size": (640.0, 480)}, ConfigError,
     "size must be (width, height) in pixels"),
    ({"size": (640, 480)}, {"size": 640}, ConfigError, "size must be (width, height)"),
    ({"t": np.array([0.0])}, {"t": np.array([])}, ConfigError,
     "t must be a non-empty 1-d array of finite times [s] that do not decrease, got "
     "shape (0,)"),
    ({"t": np.array([0.0, 0.0])}, {"t": np.array([0.0, -5e-324])}, ConfigError,
     "t must be a non-empty 1-d array of finite times [s] that do not decrease, got "
     "t[1] = -5e-324 after 0.0"),
    ({"t": np.array([0.0, 1.0])}, {"t": np.array([0.0, math.nan])}, ConfigError,
     "t must be a non-empty 1-d array of finite times [s] that do not decrease, got "
     "t[1] = nan"),
    ({"t": np.array([0.0, 1.0])}, {"t": np.zeros((2, 1))}, ConfigError,
     "t must be a non-empty 1-d array of finite times [s] that do not decrease, got "
     "shape (2, 1)"),
    ({"camera": None}, {"camera": "top"}, ConfigError,
     "camera must be a Camera or None, got str"),
    ({"title": None}, {"title": 3}, ConfigError, "title must be a str or None, got int"),
    ({"params": rods()}, {"params": {"mass1": 1.0}}, ParameterError,
     "params must be a PendulumParams, got dict"),
]


@pytest.mark.parametrize(("ok", "past", "error", "message"), ANIMATION_BOUNDS,
                         ids=[next(iter(c[1])) + str(i) for i, c in
                              enumerate(ANIMATION_BOUNDS)])
def test_animation_refuses_each_argument_one_past_its_bound(ok, past, error, message):
    """The package's errors, in one line naming the argument, what was expected and
    what came (were ValueError, TypeError or KeyError, some with no line at all)."""
    assert _animation(**ok).frames >= 1
    with pytest.raises(error) as info:
        _animation(**past)
    text = str(info.value)
    assert type(info.value) is error and text.startswith(message), text
    assert "\n" not in text


@pytest.mark.parametrize("kw", [{"speed": 5e-324}, {"fps": 1.7976931348623157e308}])
def test_animation_refuses_more_frames_than_memory_holds(kw):
    """2**53 frames of a 1 s run: the budget's one line before any array (was a
    MemoryError of 64 PiB in frame_times)."""
    from spatial_pendulum.errors import SolverError
    from spatial_pendulum.viz.animate import FRAME_VALUES

    with pytest.raises(SolverError, match=rf"^Animation: 9\.007e\+15 frames x "
                                          rf"{FRAME_VALUES} values of 8 bytes need .* change "
                                          r"fps or speed$"):
        _animation(**kw)


def test_animation_refuses_columns_it_cannot_draw():
    _, cols = still((0.0, 1.0, 0.0, 0.0))
    assert _animation(columns=cols).frames == 5
    with pytest.raises(ConfigError, match=r"^columns must be a mapping holding theta, phi, "
                                          r"theta_dot, phi_dot, energy, got no 'energy'"):
        _animation(columns={k: v for k, v in cols.items() if k != "energy"})
    with pytest.raises(ConfigError, match=r"^columns\['phi'\] must have the shape of t, "
                                          r"\(2,\), got \(3,\)$"):
        _animation(columns={**cols, "phi": np.zeros(3)})
    with pytest.raises(ConfigError, match=r"^columns\['theta'\] must be an array of "
                                          r"numbers, got \['a', 'b'\]$"):
        _animation(columns={**cols, "theta": ["a", "b"]})
    with pytest.raises(ConfigError, match=r"^columns must be a mapping holding"):
        _animation(columns=[1, 2])


# ------------------------------------------------------------------------ frames
@pytest.mark.parametrize("size", [(640, 480), (300, 400)])
def test_a_frame_shows_the_tip_where_the_state_says(size):
    """Rods hanging at rest (theta = phi = 0): the tip at (1, 0, -1) m. Seen from
    +y0 (azimuth 90, elevation 0) it is at (-1, -1) m in the picture; the pixel is
    computed here from the picture's limits, by hand."""
    t, cols = still((0.0, 0.0, 0.0, 0.0))
    anim = Animation(rods(), t, cols, fps=4, trace=0.0, size=size,
                     camera=Camera(azimuth=90.0, elevation=0.0))
    rgb = anim.frame(0)
    assert rgb.shape == (size[1], size[0], 3) and rgb.dtype == np.uint8
    width, height = size
    reach = 2.0 * 1.12  # the view's margin
    half_h, half_w = ((reach, reach * width / height) if width >= height
                      else (reach * height / width, reach))
    expected = np.array([(-1 + half_w) / (2 * half_w) * width,
                         (half_h - (-1)) / (2 * half_h) * height])
    # disc centroid vs projection: 0.64 px measured
    np.testing.assert_allclose(red_centroid(rgb), expected, rtol=0, atol=1.0)
    # same formula: 0 measured
    np.testing.assert_allclose(anim.pixel([1, 0, -1]), expected, rtol=0, atol=1e-9)


def test_frames_of_a_run_follow_its_states():
    """Frames of a real run: the tip's pixel from the compiled model's kinematics
    (not the vectorised one) at the frame's state."""
    from spatial_pendulum.io.config import from_dict
    from spatial_pendulum.io.runs import run_config

    cfg = from_dict(_toml(SHORT))
    traj = run_config(cfg)
    cols = traj.columns()
    anim = Animation(cfg.params, cols["t"], cols, fps=25, trace=0.0)
    assert anim.frames == 26
    m = Model(cfg.params)
    cam = anim.camera
    for i in (0, 10, 25):  # frames on samples: 0.4 s and 1.0 s are samples 40, 100
        k = round(anim.times[i] / 0.01)
        o2, _, _, x2 = m.kinematics(traj.y[k])
        tip = o2 + cfg.params.body2.length * x2
        expected = pixels(cam.project(tip), anim.size, 2.0)
        # 0.88 px measured
        np.testing.assert_allclose(red_centroid(anim.frame(i)), expected, rtol=0, atol=1.0)


def test_trace_and_clock(tmp_path):
    from spatial_pendulum.io.config import from_dict
    from spatial_pendulum.io.runs import run_config

    cfg = from_dict(_toml(SHORT))
    cols = run_config(cfg).columns()
    anim = Animation(cfg.params, cols["t"], cols, fps=25, trace=0.5)
    anim.draw(20)
    segs = anim.artists["trace"].get_segments()
    assert 45 <= len(segs) <= 51  # 0.5 s of samples every 0.01 s
    alpha = anim.artists["trace"].get_colors()[:, 3]
    assert alpha[-1] > 0.9 and alpha[0] < 0.05  # fading with age
    assert anim.clock_text(20).startswith("t = 0.800 s\nE - E0 = ")


def _toml(text: str) -> dict:
    import tomllib

    return tomllib.loads(text)


# ------------------------------------------------------------- the command line
@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("anim")
    (root / "short.toml").write_text(SHORT)
    assert main(["simulate", str(root / "short.toml"), "--out", str(root / "run.csv"),
                 "--quiet"]) == 0
    return root / "run.csv"


def test_gif_frame_count_size_and_timing(short_run, tmp_path):
    from PIL import Image

    out = tmp_path / "a.gif"
    assert main(["animate", str(short_run), "--out", str(out), "--fps", "20",
                 "--size", "320x240", "--quiet"]) == 0
    with Image.open(out) as im:
        assert im.size == (320, 240)
        assert im.n_frames == 21
        assert im.info["duration"] == 50 and im.info["loop"] == 0
        meta = json.loads(im.info["comment"])
        assert meta["inputs"]["animation"]["fps"] == 20
        assert meta["inputs"]["run_inputs"]["body2"]["length"] == 1.0


def test_mp4_frame_count_size_and_tip(short_run, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "a.mp4"
    assert main(["animate", str(short_run), "--out", str(out), "--speed", "0.5",
                 "--quiet"]) == 0
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == 51  # 1 s at half speed, 25 fps
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = reader.__next__()
    assert tuple(meta["size"]) == (640, 480) and meta["fps"] == 25
    first = np.frombuffer(reader.__next__(), dtype=np.uint8).reshape(480, 640, 3)
    reader.close()
    from spatial_pendulum.io.config import from_dict

    params = from_dict(_toml(SHORT)).params
    sc = scene(params, [0.0], [[0.0, math.pi / 3, 1.5, 0.0]])
    expected = pixels(Camera().project(sc.tip[0]), (640, 480), 2.0)
    # the trace is red too, but it starts at the tip: at t = 0 there is none
    # 1.1 px measured (video codec)
    np.testing.assert_allclose(red_centroid(first, tol=60), expected, rtol=0, atol=1.5)


def test_html_is_self_contained(short_run, tmp_path):
    out = tmp_path / "a.html"
    assert main(["animate", str(short_run), "--html", str(out), "--quiet"]) == 0
    text = out.read_text(encoding="utf-8")
    assert "<script src" not in text and "<link rel=\"stylesheet\"" not in text
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert "SPPlayer" in text and 'id="sp-data"' in text
    data = json.loads(re.search(r'<script type="application/json" id="sp-data">(.*?)</script>',
                                text, flags=re.S).group(1))
    assert len(data["t"]) == 101 and len(data["tip"]) == 3 * 101
    assert data["labels"]["phi_dot"] == "dφ/dt [rad/s]"
    assert [p["id"] for p in data["plots"]] == ["angles", "theta_dot", "phi_dot",
                                                  "energy_error"]


def test_a_config_is_simulated_and_both_outputs_written(tmp_path, capsys):
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT)
    assert main(["animate", str(cfg), "--out", str(tmp_path / "a.gif"), "--html",
                 str(tmp_path / "a.html"), "--fps", "5", "--size", "160x120"]) == 0
    out = capsys.readouterr().out
    assert "wrote " + str(tmp_path / "a.gif") + " (GIF, 6 frames, 160x120, 5 fps)" in out
    assert (tmp_path / "a.html").exists()


@pytest.mark.parametrize(("args", "message"), [
    (["--out", "{d}/a.avi"], "--out: the video format follows the extension, one of .mp4, .gif"),
    ([], "give --out VIDEO (.mp4 or .gif), --html PAGE (.html), or both"),
    (["--html", "{d}/a.txt"], "--html: the page's name must end in .html"),
    (["--out", "{d}/a.gif", "--fps", "0"], "--fps must be a number > 0"),
    (["--out", "{d}/a.gif", "--size", "big"], "--size must be WIDTHxHEIGHT"),
    (["--out", "{d}/a.mp4", "--size", "321x240"], "an MP4 (yuv420p) needs an even width"),
    (["--out", "{d}/a.gif", "--speed", "0.001"], "frames"),
    (["--out", "{d}/a.gif", "--elevation", "95"], "--elevation must be in [-90, 90]"),
])
def test_bad_options_are_one_line_and_write_nothing(short_run, tmp_path, capsys, args,
                                                    message):
    argv = ["animate", str(short_run), *(a.format(d=tmp_path) for a in args)]
    assert main(argv) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith("spatial-pendulum: error: ") and err.count("\n") == 1
    assert message in err
    assert list(tmp_path.iterdir()) == []


def test_outputs_are_never_clobbered(short_run, tmp_path, capsys):
    out = tmp_path / "a.gif"
    out.write_bytes(b"mine")
    assert main(["animate", str(short_run), "--out", str(out), "--fps", "2"]) == EXIT_USAGE
    assert "exists" in capsys.readouterr().err and out.read_bytes() == b"mine"
    assert main(["animate", str(short_run), "--out", str(out), "--fps", "2", "--force",
                 "--quiet"]) == 0
    assert out.read_bytes()[:6] == b"GIF89a"


def test_a_run_without_metadata_is_refused(short_run, tmp_path, capsys):
    bare = tmp_path / "bare.csv"
    bare.write_bytes(short_run.read_bytes())
    assert main(["animate", str(bare), "--out", str(tmp_path / "a.gif")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "has no metadata ('bare.csv.json' or 'bare.json')" in err
    assert main(["animate", str(tmp_path / "x.txt"), "--html", str(tmp_path / "a.html")]) \
        == EXIT_USAGE
    assert "expected a run file (.csv or .nc" in capsys.readouterr().err


def test_a_netcdf_run_is_animated(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT)
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "run.nc"), "--quiet"]) == 0
    assert main(["animate", str(tmp_path / "run.nc"), "--html", str(tmp_path / "a.html"),
                 "--quiet"]) == 0


# --------------------------------------------------------------------- explorer
def test_form_values_are_read_as_toml_never_evaluated():
    from spatial_pendulum.explore.form import config_from_form, defaults, tables, toml_value

    assert toml_value("1e-4") == 1e-4 and toml_value("2") == 2
    assert toml_value("[0, 0.1, 0.1]") == [0, 0.1, 0.1]
    for raw in ("pi/3", "__import__('os')", "1\nx = 2", "true", "{a = 1}", "1 2"):
        assert toml_value(raw) == raw
    t = tables({"body1": {"mass": " 2 ", "com": ""}, "solver": {"method": "rk4", "dt": "1e-3",
                                                                "rtol": "1e-9"}})
    assert t == {"body1": {"mass": 2}, "solver": {"method": "rk4", "dt": 1e-3}}
    cfg = config_from_form(defaults())
    from spatial_pendulum.io.cases import paper_config

    assert cfg.params == paper_config("full").params and cfg.y0 == paper_config("full").y0
    assert dict(cfg.solver) == dict(paper_config("full").solver)


@pytest.mark.parametrize(("section", "key", "value"), [
    ("body1", "mass", "-1"), ("body1", "mass", "pi/3"), ("model", "tilt", "200"),
    ("solver", "dt", "0"), ("body2", "inertia", "[1, 2]"), ("model", "inertia", "rigid"),
])
def test_form_errors_are_the_messages_of_a_config_file(section, key, value, tmp_path, capsys):
    """The same value in a TOML file gets the same message from the command line (text
    that is no TOML value, such as pi/3, is the string "pi/3" in a file)."""
    from spatial_pendulum.explore.form import config_from_form, defaults

    form = defaults()
    form[section][key] = value
    with pytest.raises(ConfigError) as page_error:
        config_from_form(form)
    # the same text in a file: as written where it is a TOML value, else as a string
    from spatial_pendulum.explore.form import toml_value as parse

    toml_value = value if parse(value) is not value else json.dumps(value)
    cfg = tmp_path / "c.toml"
    cfg.write_text(_with(PAPER_TOML.read_text(), section, key, toml_value))
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "r.csv")]) == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert err == f"spatial-pendulum: error: {cfg}: {page_error.value}"


def _with(text: str, section: str, key: str, value: str) -> str:
    """``text`` (TOML) with ``key = value`` in ``[section]`` (replaced or added)."""
    head, _, rest = text.partition(f"[{section}]\n")
    body, sep, tail = rest.partition("\n[")
    lines = [line for line in body.splitlines() if not line.startswith(f"{key} =")]
    lines.insert(0, f"{key} = {value}")
    return f"{head}[{section}]\n" + "\n".join(lines) + sep + tail


def test_form_limits():
    from spatial_pendulum.explore.form import config_from_form, defaults

    form = defaults()
    form["solver"]["dt"] = "1e-7"
    with pytest.raises(ConfigError, match=r"gives 1e\+08 steps; the explorer runs at most"):
        config_from_form(form)
    form = defaults()
    form["solver"]["output_dt"] = "1e-5"
    with pytest.raises(ConfigError, match="samples; the explorer shows at most"):
        config_from_form(form)


def test_the_form_offers_every_solver_with_its_own_options():
    """The method field's choices are SOLVERS (no list of the form's own); each
    method gets the form's options its solver takes (a fixed step dt, or the
    tolerances), the others dropped."""
    from spatial_pendulum.explore.form import FIELDS, METHOD_OPTIONS, SOLVER_OPTIONS, tables
    from spatial_pendulum.integrate import SOLVERS

    (method,) = [f for f in FIELDS if f.name == "solver.method"]
    assert method.choices == tuple(SOLVERS)
    assert tuple(METHOD_OPTIONS) == tuple(SOLVERS)
    for name, cls in SOLVERS.items():
        expected = ("dt",) if cls.fixed_step else ("rtol", "atol")
        assert METHOD_OPTIONS[name] == expected, name
        sent = {"method": name, **{k: "0.001" for k in SOLVER_OPTIONS}}
        assert set(tables({"solver": sent})["solver"]) == {"method", *expected}


@pytest.mark.parametrize("method", ["rk4", "dop853", "midpoint", "gauss4", "gauss6",
                                    "gauss8", "vern9", "taylor"])
def test_the_explorer_runs_every_method(method):
    """The run of a form (the worker's ``compute``) with each method: the run of
    that method, captioned with its solver's label; the parametrisation is SOLVERS
    (checked)."""
    from spatial_pendulum.explore.form import defaults
    from spatial_pendulum.explore.worker import compute
    from spatial_pendulum.integrate import SOLVERS

    assert list(SOLVERS) == ["rk4", "dop853", "midpoint", "gauss4", "gauss6", "gauss8",
                             "vern9", "taylor"]
    form = defaults()
    form["solver"].update(method=method, t_end="0.5", output_dt="0.01", dt="0.01")
    data = compute(form)
    assert data["inputs"]["solver"]["method"] == method
    assert data["summary"]["samples"] == 51 and len(data["t"]) == 51
    parts = data["caption"].split("; ")
    (shown,) = [p for p in parts if p.startswith(SOLVERS[method].label + ", ")]
    assert ("dt = 0.01 s" in shown) == SOLVERS[method].fixed_step


@pytest.fixture(scope="module")
def explorer():
    """The explorer's server on a free port of 127.0.0.1, in a thread."""
    import threading

    pytest.importorskip("uvicorn")
    from spatial_pendulum.explore.server import make_server

    server, sock, url = make_server(0)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    try:
        yield url
    finally:
        server.should_exit = True
        thread.join(timeout=10)
        sock.close()


def request(url: str, body: bytes | None = None) -> tuple[int, bytes]:
    import urllib.error
    import urllib.request

    req = urllib.request.Request(url, data=body, method="GET" if body is None else "POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def post(url: str, payload) -> tuple[int, dict]:
    status, body = request(url + "api/run", json.dumps(payload).encode())
    return status, json.loads(body)


def test_endpoint(explorer):
    from spatial_pendulum.explore.form import defaults

    assert explorer.startswith("http://127.0.0.1:")
    status, page = request(explorer)
    assert status == 200 and b"spatial-pendulum explorer" in page
    assert not re.search(rb"""(src|href)\s*=\s*["']?(https?:)?//""", page)
    status, spec = request(explorer + "api/defaults")
    assert json.loads(spec)["values"] == defaults()
    from spatial_pendulum.explore.form import METHOD_OPTIONS, SOLVER_OPTIONS

    # the page hides the options a method does not take by these (explorer.js)
    assert json.loads(spec)["method_options"] == {k: list(v) for k, v in METHOD_OPTIONS.items()}
    assert json.loads(spec)["solver_options"] == list(SOLVER_OPTIONS)
    form = defaults()
    form["solver"]["t_end"] = "2"
    status, data = post(explorer, form)
    assert status == 200
    assert len(data["t"]) == 201 and data["summary"]["samples"] == 201
    assert data["invariants"]["p_theta_conserved"] is True
    assert data["invariants"]["energy_drift"] < 1e-9
    assert [p["id"] for p in data["plots"]] == ["theta_dot", "phi_dot", "angles", "phase",
                                                  "phase_rates", "energy_error"]
    form["body1"]["mass"] = "-1"
    assert post(explorer, form) == (400, {"error": "body1.mass must be > 0 kg, got -1.0"})
    status, body = request(explorer + "api/run", b"not json")
    assert status == 400 and "must be JSON" in json.loads(body)["error"]
    status, body = post(explorer, {"body1": {"mass": 1}})
    assert status == 400 and "the form sends text" in body["error"]
    form = defaults()  # RK4 with a step far too long: a failed run, not bad input
    form["initial"]["phi_dot"], form["solver"]["dt"], form["solver"]["t_end"] = "1e3", "0.1", "5"
    assert post(explorer, form) == (422, {"failed": "the state became non-finite at t = 0.2 s "
                                                    "(last finite sample 0.1 s)"})


def test_missing_extras_name_them(short_run, tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    assert main(["animate", str(short_run), "--out", str(tmp_path / "a.mp4")]) == EXIT_USAGE
    assert capsys.readouterr().err == (
        "spatial-pendulum: error: MP4 needs the package imageio-ffmpeg (it ships ffmpeg): "
        "pip install 'spatial-pendulum[animate]', or write a .gif\n")
    monkeypatch.setitem(sys.modules, "uvicorn", None)
    assert main(["explore", "--port", "0"]) == EXIT_USAGE
    assert capsys.readouterr().err == (
        "spatial-pendulum: error: the explorer needs the packages starlette and uvicorn: "
        "pip install 'spatial-pendulum[explore]'\n")
    assert list(tmp_path.iterdir()) == []


def test_port_taken_is_one_line(capsys):
    pytest.importorskip("uvicorn")
    from spatial_pendulum.explore.server import listen

    sock = listen(0)
    try:
        port = sock.getsockname()[1]
        assert main(["explore", "--port", str(port)]) == EXIT_USAGE
        err = capsys.readouterr().err
        assert err == (f"spatial-pendulum: error: --port {port}: 127.0.0.1:{port} is in use "
                       "(choose another with --port, or 0 for any free one)\n")
    finally:
        sock.close()
