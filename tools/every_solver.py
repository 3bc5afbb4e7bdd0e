"""Each registered solver in each place a user reaches it (issue 23's 40 combinations).

Run from the repository root: ``.venv/bin/python tools/every_solver.py``. For every
method of ``integrate.SOLVERS``: a user's ``System`` without a Jacobian (Lorenz),
events on the pendulum, the Lyapunov spectrum, ``simulate_batch`` and a sweep file
(with record ``lyapunov``). Prints one row per method, ``ok`` or the refusal, and the
count. The one refusal left is ``taylor`` on a user's system given as a compiled rhs
alone: the Taylor method needs the series of the field, which ``compile_taylor``
builds from the user's expressions.
"""

from __future__ import annotations

import math
import pathlib
import tempfile
from collections.abc import Callable
from typing import Any

import numba as nb

import spatial_pendulum as sp
from spatial_pendulum import integrate as I
from spatial_pendulum.chaos.lyapunov import lyapunov_spectrum
from spatial_pendulum.cli.main import main
from spatial_pendulum.model.compiled import Model


@nb.njit(I.RHS_SIGNATURE)
def lorenz(t: float, x: Any, p: Any, out: Any) -> None:
    out[0] = 10.0 * (x[1] - x[0])
    out[1] = x[0] * (28.0 - x[2]) - x[1]
    out[2] = x[0] * x[1] - 8.0 / 3.0 * x[2]


@nb.njit(I.EVENT_SIGNATURE)
def phi_one(t: float, x: Any, p: Any) -> float:
    return x[1] - 1.0


def _options(cls: type[I.Solver]) -> dict[str, float]:
    return {"dt": 1e-3} if cls.fixed_step else {"rtol": 1e-9, "atol": 1e-9}


def _attempt(run: Callable[..., object], *args: Any, **kwargs: Any) -> str:
    try:
        run(*args, **kwargs)
    except Exception as exc:  # the refusal is the result
        return "REFUSED: " + str(exc)[:90]
    return "ok"


def _sweep(name: str, cls: type[I.Solver]) -> None:
    d = pathlib.Path(tempfile.mkdtemp())
    options = "\n".join(f"{k} = {v}" for k, v in _options(cls).items())
    (d / "s.toml").write_text(
        f'preset = "seed"\n[solver]\nmethod = "{name}"\n{options}\nt_end = 0.5\n'
        '[sweep]\nrecord = ["final_state", "lyapunov"]\n'
        'lyapunov = {d0 = 1e-8, dt_renorm = 0.25}\n[sweep.vary]\ninitial.phi = [0.3, 1.2]\n',
        encoding="utf-8")
    if main(["sweep", str(d / "s.toml"), "--out", str(d / "o"), "--quiet"]) != 0:
        raise RuntimeError("the sweep failed")


def main_() -> int:
    plane = sp.PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                           tilt=math.pi / 2, axis_angle=0.0)
    y0 = [0.1, 2.0, 0.0, 0.0]
    works = total = 0
    for name, cls in I.SOLVERS.items():
        s = I.make_solver(name, **_options(cls))
        row = [
            _attempt(I.solve, I.System(lorenz, 3), s, [1.0, 1.0, 1.0], 1.0),
            _attempt(I.solve, Model(plane).system(), s, y0, 1.0, events=(I.Event(phi_one),)),
            _attempt(lyapunov_spectrum, Model(plane).system(), y0, t_total=2.0, dt_orth=0.5,
                     solver=s),
            _attempt(sp.simulate_batch, plane, [y0, [0.2, 1.0, 0.0, 0.0]], 0.5, solver=s),
            _attempt(_sweep, name, cls),
        ]
        works += sum(c == "ok" for c in row)
        total += len(row)
        print(" | ".join([name, *row]), flush=True)
    print(f"{works} of {total} work")
    return 0


if __name__ == "__main__":
    raise SystemExit(main_())
