"""The pages of issue 12 in a real browser: the self-contained page of ``animate
--html`` and the explorer of ``explore``, loaded in headless Chromium (Debian's
``chromium``, driven by Playwright for Python with ``executable_path``: no browser
is downloaded). Each test presses play, moves a slider, runs, and checks what the
page shows against the run; screenshots are kept in ``build/test-artifacts/``
(ignored by git) as the tests' artefacts.

Without /usr/bin/chromium or playwright the tests are skipped, except in CI
(``CI`` set), where they fail: ``make test`` installs chromium (as root)."""

from __future__ import annotations

import math
import os
import re
import select
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path(os.environ.get("SPATIAL_PENDULUM_CHROMIUM", "/usr/bin/chromium"))
ARTIFACTS = ROOT / "build" / "test-artifacts"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu"]
TIP_RGB = (214, 39, 40)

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
t_end = 2.0
output_dt = 0.01
"""


def _unavailable(why: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{why}: CI must run the browser tests (make test installs chromium as root)")
    pytest.skip(why)


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        _unavailable(f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install 'spatial-pendulum[test]')")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


def artefact(name: str) -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS / name


def open_page(browser, allowed: str):
    """A page that may load only URLs starting with ``allowed`` (and data: URLs);
    every other request is aborted and recorded in ``page.refused``."""
    page = browser.new_page(viewport={"width": 1500, "height": 1000})
    refused: list[str] = []
    errors: list[str] = []

    def route(r):
        url = r.request.url
        if url.startswith(allowed) or url.startswith("data:"):
            r.continue_()
        else:
            refused.append(url)
            r.abort()

    page.route("**/*", route)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.refused, page.errors = refused, errors
    return page


def red_centroid(png: Path, tol: int = 12) -> np.ndarray:
    """Centre (x, y) of the tip's disc: the pixels of its colour whose 5 x 5
    neighbourhood is all of it (the trace, a thin line of the same colour where it
    is newest, has none)."""
    from PIL import Image

    with Image.open(png) as im:
        rgb = np.asarray(im.convert("RGB")).astype(int)
    mask = np.abs(rgb - np.array(TIP_RGB)).max(axis=2) <= tol
    core = mask.copy()
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            core[2:-2, 2:-2] &= mask[2 + dy:mask.shape[0] - 2 + dy, 2 + dx:mask.shape[1] - 2 + dx]
    core[:2], core[-2:], core[:, :2], core[:, -2:] = False, False, False, False
    ys, xs = np.nonzero(core)
    assert xs.size > 10, "no tip in the screenshot"
    return np.array([xs.mean() + 0.5, ys.mean() + 0.5])


def wait_time_past(page, t: float) -> None:
    page.wait_for_function(f"window.spPlayer && window.spPlayer.time > {t}", timeout=10_000)


def clock(page) -> float:
    text = page.inner_text("#sp-clock")
    m = re.fullmatch(r"t = (-?\d+\.\d{3}) s", text)
    assert m, text
    return float(m.group(1))


# ------------------------------------------------------------ the exported page
@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    from spatial_pendulum.cli.main import main
    from spatial_pendulum.io.runfile import read_run

    root = tmp_path_factory.mktemp("page")
    (root / "short.toml").write_text(SHORT)
    assert main(["simulate", str(root / "short.toml"), "--out", str(root / "run.csv"),
                 "--quiet"]) == 0
    assert main(["animate", str(root / "run.csv"), "--html", str(root / "run.html"),
                 "--quiet"]) == 0
    return root / "run.html", read_run(root / "run.csv")


def test_the_page_plays_seeks_and_shows_the_state(browser, exported):
    from spatial_pendulum.io.config import from_dict
    from spatial_pendulum.viz.scene import Camera, pixels, scene

    path, run = exported
    page = open_page(browser, path.as_uri())
    page.goto(path.as_uri())
    page.wait_for_selector("#sp-scene")
    assert clock(page) == 0.0 and page.get_attribute("#sp-player", "data-playing") is None
    # play, then pause: the time moves, then stops
    page.click("#sp-play")
    wait_time_past(page, 0.3)
    assert page.inner_text("#sp-play") == "Pause"
    page.click("#sp-play")
    assert page.inner_text("#sp-play") == "Play"
    stopped = page.evaluate("spPlayer.index")
    page.wait_for_timeout(300)
    assert page.evaluate("spPlayer.index") == stopped and clock(page) > 0.0
    # the time slider: sample 123 and its state
    page.fill("#sp-time", "123")
    # the clock shows "t = 1.230 s": the parsed decimal is the float 1.23 itself
    assert clock(page) == pytest.approx(1.23, rel=0, abs=1e-12)
    readout = page.inner_text("#sp-readout")
    assert f"φ = {run.data['phi'][123]:.4f} rad" in readout
    assert f"dθ/dt = {run.data['theta_dot'][123]:.4f} rad/s" in readout
    # the tip where the state says: the page's projection is the package's
    import tomllib

    params = from_dict(tomllib.loads(SHORT)).params
    state = [run.data[k][123] for k in ("theta", "phi", "theta_dot", "phi_dot")]
    tip = scene(params, [0.0], [state]).tip[0]
    expected = pixels(Camera().project(tip), (640, 480), 2.0)
    np.testing.assert_allclose(page.evaluate("spPlayer.tipPixel()"), expected, rtol=0,
                               atol=0.01)  # 0.01 px
    shot = artefact("page-scene.png")
    page.locator("#sp-scene").screenshot(path=str(shot))
    # 1 px border; the centroid of the rasterised bob within 2 px
    np.testing.assert_allclose(red_centroid(shot) - 1, expected, rtol=0, atol=2.0)
    # a click on a plot moves to its time (t = 0.505 s: sample 50)
    box = page.evaluate("spPlayer.plots[2].box")
    x = box[0] + 0.505 / 2.0 * (box[2] - box[0])
    page.locator("#sp-plot-phi_dot canvas").click(position={"x": x, "y": 100})
    assert page.evaluate("spPlayer.index") == 50 and clock(page) == 0.5
    page.screenshot(path=str(artefact("page.png")), full_page=True)
    assert page.refused == [] and page.errors == []
    page.close()


# ------------------------------------------------------------------ the explorer
@pytest.fixture(scope="module")
def explorer_url():
    pytest.importorskip("uvicorn")
    proc = subprocess.Popen([sys.executable, "-m", "spatial_pendulum", "explore", "--port",
                             "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 60)
        assert ready, "the explorer printed no address within 60 s"
        line = proc.stdout.readline()
        m = re.fullmatch(r"spatial-pendulum explorer on (http://127\.0\.0\.1:\d+/) "
                         r"\(Ctrl-C stops it\)\n", line)
        assert m, (line, proc.stderr.read() if proc.poll() is not None else "")
        yield m.group(1), proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        proc.stdout.close()
        proc.stderr.close()


def wait_state(page, state: str) -> None:
    page.wait_for_function(f"document.body.getAttribute('data-state') === '{state}'",
                           timeout=60_000)


def run_form(page, state: str = "done") -> None:
    page.evaluate("document.body.setAttribute('data-state', 'submitted')")
    page.click("#sp-run")
    wait_state(page, state)


def test_the_explorer_runs_what_the_form_says(browser, explorer_url):
    from spatial_pendulum.explore.form import config_from_form, defaults

    url, proc = explorer_url
    page = open_page(browser, url)
    page.goto(url)
    wait_state(page, "done")  # the paper's case, run on load, playing
    assert page.evaluate("spPlayer.n") == 1001
    assert "φ₀ = π/3" in page.inner_text("#sp-caption")
    wait_time_past(page, 0.2)
    page.click("#sp-play")  # pause
    assert page.inner_text("#sp-play") == "Play"
    paused = page.evaluate("spPlayer.time")
    page.wait_for_timeout(250)
    assert page.evaluate("spPlayer.time") == paused
    page.click("#sp-play")  # play again
    wait_time_past(page, paused + 0.1)
    page.click("#sp-play")
    invariants = page.inner_text("#sp-invariants")
    assert "max |p_θ − p_θ(0)|" in invariants and "E(0)\t-2.452500000 J" in invariants
    # a slider moves its field; a run takes both
    page.fill("#sp-s-initial-phi", "0.5")
    assert page.input_value("#sp-f-initial-phi") == "0.5"
    page.fill("#sp-f-solver-t_end", "3")
    assert page.input_value("#sp-s-solver-t_end") == "3"
    run_form(page)
    assert page.evaluate("spPlayer.n") == 301
    assert page.inner_text("#sp-message").startswith("ran 301 samples (rk4) in ")
    assert "φ₀ = 0.5 rad" in page.inner_text("#sp-caption")
    page.click("#sp-play")  # it plays after a run: pause it
    page.fill("#sp-time", "0")
    assert "φ = 0.5000 rad" in page.inner_text("#sp-readout")
    # the energy of the state typed, by the package
    form = defaults()
    form["initial"]["phi"], form["solver"]["t_end"] = "0.5", "3"
    from spatial_pendulum.model.compiled import Model

    cfg = config_from_form(form)
    e0 = Model(cfg.params).energy(np.array(cfg.y0))
    assert f"E(0)\t{e0:.10g} J" in page.inner_text("#sp-invariants")
    # at rest: rod 2's weight, to rounding (one product, rel 1e-12)
    assert e0 == pytest.approx(-9.81 * 0.5 * math.cos(0.5), rel=1e-12, abs=0)
    page.screenshot(path=str(artefact("explorer.png")), full_page=True)
    # a tilted axis: p_theta is not conserved, and the table says so
    page.fill("#sp-f-model-tilt", "30")
    run_form(page)
    assert "p_θ range (not conserved)" in page.inner_text("#sp-invariants")
    # every method of SOLVERS is offered, each showing only the options it takes
    from spatial_pendulum.integrate import SOLVERS

    offered = page.eval_on_selector_all("#sp-f-solver-method option",
                                        "os => os.map(o => o.value)")
    assert offered == list(SOLVERS)
    page.select_option("#sp-f-solver-method", "vern9")
    assert page.is_hidden("#sp-f-solver-dt-row")
    assert page.is_visible("#sp-f-solver-rtol-row") and page.is_visible("#sp-f-solver-atol-row")
    run_form(page)
    assert page.inner_text("#sp-message").startswith("ran 301 samples (vern9) in ")
    page.select_option("#sp-f-solver-method", "gauss6")
    assert page.is_visible("#sp-f-solver-dt-row") and page.is_hidden("#sp-f-solver-rtol-row")
    page.select_option("#sp-f-solver-method", "rk4")
    # a bad value: the command line's message, on one line
    page.fill("#sp-f-body1-mass", "pi/3")
    run_form(page, "error")
    form["body1"]["mass"] = "pi/3"
    with pytest.raises(Exception) as exc:
        config_from_form(form)
    assert page.inner_text("#sp-message") == f"error: {exc.value}"
    assert str(exc.value) == ("[body1] mass must be a number, got 'pi/3' (str); "
                              "expressions are not evaluated")
    page.fill("#sp-f-body1-mass", "-2")
    run_form(page, "error")
    assert page.inner_text("#sp-message") == "error: body1.mass must be > 0 kg, got -2.0"
    page.screenshot(path=str(artefact("explorer-error.png")), full_page=True)
    assert page.refused == [] and page.errors == []
    page.close()
    # the server stops on SIGTERM as every command does
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=15) == 128 + signal.SIGTERM
    err = proc.stderr.read()
    assert "Traceback" not in err and err.strip().endswith("stopped by SIGTERM; no output "
                                                            "written")
