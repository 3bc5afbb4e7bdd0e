"""Write Vern9's stage sums into ``integrate/verner.py`` from the tableau.

The manner of :mod:`spatial_pendulum.integrate.dop853_codegen`, whose sum writer it
uses: the non-zero coefficients of :mod:`spatial_pendulum.integrate._verner_tableau`
as literals, in stage order, straight into the body of ``verner._vern9_steps``
between the lines ``# BEGIN GENERATED <name>`` and ``# END GENERATED <name>``; the
rest of that file is written by hand. ``tests/test_verner.py`` checks that the regions
equal what this generator writes now. Every stage of the step feeds the solution or
the error estimate through a non-zero coefficient (checked here), so a non-finite
stage makes the trial step non-finite, and it is rejected.

Run ``python -m spatial_pendulum.integrate.verner_codegen`` to rewrite the regions
(``--check`` to only compare).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

from spatial_pendulum._generated_files import generator_main
from spatial_pendulum.integrate import _verner_tableau as T
from spatial_pendulum.integrate.dop853_codegen import _REGION, _STEP, _lit, sum_expression

TARGET = Path(__file__).resolve().with_name("verner.py")
COMMAND = "python -m spatial_pendulum.integrate.verner_codegen"
REGIONS = ("stages", "error_terms", "dense_stages", "dense_terms")


def _stage(s: int, indent: str) -> list[str]:
    """The state of stage s, then its derivative into K[s].

    The term of the newest stage r it uses is added last, outside the sum of the
    others, as ``+ hh * a * K[r, j]`` ((hh a) computed before K[r] is known): one
    multiplication and one addition between K[r] and the state of stage s, on the
    chain of evaluations that a step is, instead of the four of y + hh * (... + a K[r]).
    """
    row = np.array(T.A[s, :s], dtype=float)
    last = int(np.flatnonzero(row)[-1])
    a = float(row[last])
    newest = f"{'-' if a < 0.0 else '+'} hh * {_lit(abs(a))} * K[{last}, j]"
    head = f"{indent}{_STEP}ytmp[j] = "
    rest = row.copy()
    rest[last] = 0.0
    if not np.any(rest != 0.0):
        state = f"{head}y[j] {newest}"
    else:
        prefix = f"{head}(y[j] + hh * "
        fits = prefix + " " * (len(newest) + 2)  # one line only with the newest term
        state = f"{prefix}{sum_expression(rest, indent + _STEP, fits)}) {newest}"
    return [
        f"{indent}for j in range(n):",
        state,
        f"{indent}rhs(t + {_lit(T.C[s])} * hh, ytmp, p, K[{s}])",
    ]


def check_tableau() -> None:
    """Explicit (strictly lower-triangular A); the first interpolation stage is
    f(t + h, y_new) (its row of A is B); every stage of the step feeds a later sum."""
    ns, ne = T.N_STAGES, T.N_STAGES_EXTENDED
    A = np.asarray(T.A)
    if A.shape != (ne, ne) or np.any(np.triu(A) != 0.0):
        raise ValueError("the Vern9 tableau is not explicit")
    if not (np.array_equal(A[T.FSAL_STAGE], T.B) and T.C[T.FSAL_STAGE] == 1.0):
        raise ValueError("the first interpolation stage of Vern9 is not f(t + h, y_new)")
    for r in range(1, ns):
        if not (np.any(A[r + 1:ns, r] != 0.0) or T.B[r] != 0.0 or T.E[r] != 0.0):
            raise ValueError(f"stage {r} feeds no later sum: a non-finite K[{r}] "
                             "would be dropped")


def region(name: str, indent: str) -> list[str]:
    """The lines of one generated region (without its BEGIN and END lines)."""
    ns, ne = T.N_STAGES, T.N_STAGES_EXTENDED
    if name == "stages":  # stages 1..15, then the 9th-order increment
        lines = [line for s in range(1, ns) for line in _stage(s, indent)]
        prefix = f"{indent}{_STEP}dy[j] = hh * "
        return [*lines, f"{indent}for j in range(n):",
                prefix + sum_expression(T.B, indent + _STEP, prefix)]
    if name == "error_terms":  # (y9 - y8) / hh of component j
        return [f"{indent}a9 = {sum_expression(T.E, indent, f'{indent}a9 = ')}"]
    if name == "dense_stages":  # stages 17..25 of the interpolant (16 is f_new)
        return [line for s in range(T.FSAL_STAGE + 1, ne) for line in _stage(s, indent)]
    if name == "dense_terms":  # F[k, j] = hh * sum_r CHEB[r, k] K[r, j]
        return [f"{indent}F[{k}, j] = hh * {sum_expression(T.CHEB[:, k], indent, indent)}"
                for k in range(T.INTERPOLANT_DEGREE + 1)]
    raise ValueError(f"unknown generated region {name!r}")


def generate(source: str) -> str:
    """``source`` (the text of verner.py) with every generated region rewritten."""
    check_tableau()
    found: list[str] = []

    def fill(m: re.Match[str]) -> str:
        indent, name = m["indent"], m["name"]
        found.append(name)
        body = "\n".join(region(name, indent))
        return (f"{indent}# BEGIN GENERATED {name} (verner_codegen.py)\n{body}\n"
                f"{indent}# END GENERATED {name}")

    text = _REGION.sub(fill, source)
    if sorted(found) != sorted(REGIONS):
        raise ValueError(f"{TARGET.name}: expected the generated regions {REGIONS}, "
                         f"found {tuple(found)}")
    return text


def main(argv: list[str] | None = None) -> int:
    return generator_main(TARGET, generate, COMMAND, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    sys.exit(main())
