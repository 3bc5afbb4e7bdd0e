"""CPU time of Vern9 per evaluation of the field on the seed's case over 10 s.

Usage (from the repository root)::

    .venv/bin/python benchmarks/vern9_step.py

``integrate.solve`` with ``Vern9(rtol=tol, atol=tol)`` at tol 1e-10 and 1e-14 on
``Model.system()`` (the specialised equations inlined), the minimum over 200 runs of
``time.process_time``, divided by the run's nfev. Run it with ``PYTHONPATH`` at
another checkout's ``src`` to compare kernels at the same step sequence (the nfev
printed must agree).
"""

from __future__ import annotations

import time

from spatial_pendulum import integrate as I
from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.model.compiled import Model

ROUNDS = 200


def main() -> None:
    case = paper_config("full")
    system = Model(case.params).system()
    for tol in (1e-10, 1e-14):
        solver = I.Vern9(rtol=tol, atol=tol)
        nfev = int(I.solve(system, solver, case.y0, 10.0).stats["nfev"])  # compiles
        best = float("inf")
        for _ in range(ROUNDS):
            t0 = time.process_time()
            I.solve(system, solver, case.y0, 10.0)
            best = min(best, time.process_time() - t0)
        print(f"tol {tol:g}: nfev {nfev}, {best * 1e9 / nfev:.2f} ns per evaluation")


if __name__ == "__main__":
    main()
