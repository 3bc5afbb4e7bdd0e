"""The workers of chaos_map run a ``build`` defined in ``__main__`` (a script's, a
notebook's) and never run the caller's script again: a real script without an ``if
__name__ == "__main__":`` guard, run as a process, maps with 2 workers the same bits
as in this process; code with no file (``python -c``, as a notebook) with a lambda;
a build that cannot be pickled is refused in one line before any worker starts."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from spatial_pendulum.chaos import chaos_map
from spatial_pendulum.chaos import workers as W
from spatial_pendulum.errors import SolverError

SRC = Path(__file__).resolve().parents[1] / "src"

#: A script without a guard: a numba right-hand side and a build in __main__ that reads
#: a global of the script; the map with 2 workers and in this process.
SCRIPT = '''
import json
import sys
import numba
import numpy as np
from spatial_pendulum import integrate as I
from spatial_pendulum.chaos import chaos_map

print("top level", flush=True)
SIGMA = 10.0  # a global of the script, read by build


@numba.njit(I.RHS_SIGNATURE)
def lorenz(t, y, p, out):
    out[0] = p[0] * (y[1] - y[0])
    out[1] = y[0] * (p[1] - y[2]) - y[1]
    out[2] = y[0] * y[1] - p[2] * y[2]


def build(rho, beta):
    return I.System(lorenz, 3, [SIGMA, rho, beta]), [1.0, 1.0, 1.0]


grid = dict(t_total=5.0, x_name="rho", y_name="beta")
serial = chaos_map(build, [28.0, 10.0], [8 / 3], workers=1, **grid)
parallel = chaos_map(build, [28.0, 10.0], [8 / 3], workers=2, chunk=1,
                     mp_context=sys.argv[1], **grid)
print("equal", np.array_equal(serial["lambda_max"].values, parallel["lambda_max"].values))
print("values", json.dumps(parallel["lambda_max"].values.tolist()))
'''


def run_python(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(SRC), NUMBA_NUM_THREADS="1")
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


@pytest.mark.slow
def test_a_script_without_a_guard_runs_its_map_once(tmp_path):
    script = tmp_path / "unguarded.py"
    script.write_text(SCRIPT)
    proc = run_python([str(script), "forkserver"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    # the script ran once: its workers did not run it again
    assert lines.count("top level") == 1
    assert "equal True" in lines
    # rho = 10 lies below the Lorenz system's onset of chaos (rho ~ 24.74): its orbit
    # falls onto a stable fixed point, a negative exponent; rho = 28 a larger one
    values = json.loads(lines[-1].removeprefix("values "))
    assert values[0][1] < 0 < values[0][0] - values[0][1]


@pytest.mark.slow
def test_code_without_a_file_maps_with_a_lambda(tmp_path):
    """As in a notebook: __main__ has no file; build is a lambda; spawned workers."""
    code = SCRIPT.replace(
        "def build(rho, beta):\n    return I.System(lorenz, 3, [SIGMA, rho, beta]), "
        "[1.0, 1.0, 1.0]",
        "build = lambda rho, beta: (I.System(lorenz, 3, [SIGMA, rho, beta]), [1.0, 1.0, 1.0])")
    assert "build = lambda" in code
    proc = run_python(["-c", code, "spawn"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.splitlines().count("top level") == 1
    assert "equal True" in proc.stdout


def test_a_build_that_cannot_be_pickled_is_refused_in_one_line(tmp_path):
    lock = threading.Lock()

    def build(x, y):  # closes over a lock: no pickle of it exists
        with lock:
            raise AssertionError("never built")

    with pytest.raises(SolverError) as exc:
        W.by_value(build)
    message = str(exc.value)
    assert "\n" not in message and "workers=1" in message and "cannot be sent" in message


def test_the_preparation_data_leave_the_main_module_out():
    """The mechanism: while a pool process starts, multiprocessing's preparation data
    lack the main module's path or name (here pytest's __main__, which has both on
    some runs), in this thread only; afterwards they are the stdlib's again."""
    from multiprocessing import spawn

    original = spawn.get_preparation_data
    with W._main_left_out():
        assert spawn.get_preparation_data is not original
        data = spawn.get_preparation_data("x")
        assert not set(W._MAIN_KEYS) & set(data)
        seen = {}
        other = threading.Thread(target=lambda: seen.update(spawn.get_preparation_data("y")))
        other.start()
        other.join()
    assert spawn.get_preparation_data is original
    assert seen == original("y")  # another thread: unchanged


def test_the_start_methods():
    assert W.context(None).get_start_method() == "forkserver"
    assert W.context("spawn").Process is W._SpawnProcess
    assert W.context("fork").get_start_method() == "fork"
    with pytest.raises(SolverError, match="mp_context must be one of"):
        W.context("threads")
    with pytest.raises(SolverError, match="mp_context must be one of"):
        chaos_map(lambda x, y: None, [0.0], [0.0], t_total=1.0, workers=2, mp_context="x")
