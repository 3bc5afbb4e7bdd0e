"""Write ``model/_lanes.py``: the generated right-hand sides as lanes of SoA RK4 kernels.

For every equations of :mod:`spatial_pendulum.model._equations` (``rhs``,
``rhs_<name>`` of ``SPECIALISED``) the generated body is transformed (Python's
``ast``, the transform of ``benchmarks/batch.py``'s ``lane_function``) into a *lane*:
a scalar function of one trajectory's state components, the sines and cosines of its
angles and its column of a block of parameter vectors, returning the four
derivatives. The assignments are the generated ones, unchanged, so that the lane's
operations are exactly the right-hand side's (the same bits); only the loads
(``y[j]`` -> ``yj``, ``p[j]`` -> ``p[j, l]``), the stores (``out[j] = ...`` -> a
returned tuple) and the trigonometric calls of the angles (computed by the kernel in
a loop of their own, as ``rhs`` computes them: the prologue's test included) differ.

Each equations gets a module-level ``njit(cache=True, parallel=True)`` kernel
``rk4_soa_<name>`` that names its lane as a module global: blocks of
:data:`BLOCK` trajectories over ``prange``, per stage one loop of libm sin/cos and
one loop of the inlined lane over the block (that LLVM vectorises). The kernels call
nothing outside the generated file, so numba's cache (which checks the source file of
a cached function only) notices every change.

Run ``python -m spatial_pendulum.model.lanes_codegen`` to rewrite the file
(``--check`` to only compare); ``tests/test_batch_soa.py`` checks that it is current.
"""

from __future__ import annotations

import ast
import inspect
import sys
import textwrap
from pathlib import Path
from typing import Any

from spatial_pendulum._generated_files import generator_main
from spatial_pendulum.model import _equations as _eq

TARGET = Path(__file__).resolve().with_name("_lanes.py")
COMMAND = "python -m spatial_pendulum.model.lanes_codegen"
#: Trajectories per block (the working set of a block stays in L1/L2).
BLOCK = 128
LANE_ARGS = ("p", "l", "y0", "y1", "y2", "y3", "sin_theta", "cos_theta", "sin_phi", "cos_phi")


class _LaneSource(ast.NodeTransformer):
    """Loads of y and p, and the angles' sin/cos, as the lane's names."""

    def __init__(self, y: str, p: str):
        self.y, self.p = y, p

    def visit_Call(self, node: ast.Call) -> Any:
        if (isinstance(node.func, ast.Attribute) and node.func.attr in ("sin", "cos")
                and isinstance(node.func.value, ast.Name) and node.func.value.id == "math"
                and isinstance(node.args[0], ast.Name)
                and node.args[0].id in ("theta", "phi")):
            return ast.Name(f"{node.func.attr}_{node.args[0].id}", ast.Load())
        if isinstance(node.func, ast.Attribute) and node.func.attr in ("sin", "cos"):
            raise ValueError(f"a trigonometric call of {ast.unparse(node.args[0])} in the "
                             "generated rhs: the lanes take only those of theta and phi")
        return self.generic_visit(node)

    def visit_Subscript(self, node: ast.Subscript) -> Any:
        if isinstance(node.value, ast.Name) and isinstance(node.slice, ast.Constant) \
                and isinstance(node.slice.value, int):
            if node.value.id == self.y:
                return ast.Name(f"y{node.slice.value}", ast.Load())
            if node.value.id == self.p:
                return ast.Subscript(ast.Name("p", ast.Load()),
                                     ast.Tuple([node.slice, ast.Name("l", ast.Load())],
                                               ast.Load()), ast.Load())
        return self.generic_visit(node)


def _theta_prologue(st: ast.If, params: dict[str, int]) -> int:
    """The index in p of the prologue's test ``sin_tau != 0.0``, checked to be
    ``sin_theta, cos_theta = sin(theta), cos(theta)`` else ``0.0, 1.0``."""
    text = ast.unparse(st)
    expected = ("if {v} != 0.0:\n    sin_theta = math.sin(theta)\n    cos_theta = "
                "math.cos(theta)\nelse:\n    sin_theta = 0.0\n    cos_theta = 1.0")
    test = st.test
    if not (isinstance(test, ast.Compare) and isinstance(test.left, ast.Name)
            and test.left.id in params and text == expected.format(v=test.left.id)):
        raise ValueError(f"unexpected prologue in the generated rhs:\n{text}")
    return params[test.left.id]


def lane(fn: Any, name: str) -> tuple[str, str, int]:
    """``(source of lane_<name>, trig mode, tilt index)``: mode ``"none"`` (no trig of
    theta), ``"always"`` or ``"tilted"`` (where ``p[tilt index] != 0.0``)."""
    src = textwrap.dedent(inspect.getsource(fn))
    func = ast.parse(src).body[0]
    assert isinstance(func, ast.FunctionDef)
    t_name, y_name, p_name, out_name = (a.arg for a in func.args.args)
    tr = _LaneSource(y_name, p_name)
    params: dict[str, int] = {}
    body: list[ast.stmt] = []
    mode, tilt = "none", -1
    for st in func.body:
        if isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant):
            continue  # the docstring
        if isinstance(st, ast.If):
            if mode != "none":
                raise ValueError(f"{fn.__name__}: more than one prologue")
            tilt, mode = _theta_prologue(st, params), "tilted"
            continue
        if not isinstance(st, ast.Assign) or len(st.targets) != 1:
            raise ValueError(f"{fn.__name__}: unexpected statement {ast.unparse(st)}")
        target = st.targets[0]
        if (isinstance(target, ast.Name) and isinstance(st.value, ast.Subscript)
                and isinstance(st.value.value, ast.Name) and st.value.value.id == p_name
                and isinstance(st.value.slice, ast.Constant)
                and isinstance(st.value.slice.value, int)):
            params[target.id] = st.value.slice.value
        if (isinstance(target, ast.Subscript) and isinstance(target.value, ast.Name)
                and target.value.id == out_name):
            k = target.slice.value  # type: ignore[attr-defined]
            st = ast.Assign([ast.Name(f"out{k}", ast.Store())], st.value)
        body.append(tr.visit(st))
    used = {n.id for n in ast.walk(ast.Module(body, type_ignores=[]))
            if isinstance(n, ast.Name)}
    if mode == "none" and ("sin_theta" in used or "cos_theta" in used):
        mode = "always"
    if t_name in used:
        raise ValueError(f"{fn.__name__} depends on t: the lanes take no time")
    body.append(ast.Return(ast.Tuple([ast.Name(f"out{k}", ast.Load()) for k in range(4)],
                                     ast.Load())))
    doc = ast.Expr(ast.Constant(f"``{fn.__name__}`` of one trajectory: lane ``l`` of the "
                                "block ``p`` (m, BLOCK)."))
    extra: dict[str, Any] = {"type_params": []} if sys.version_info >= (3, 12) else {}
    node = ast.FunctionDef(name=f"lane_{name}", args=ast.arguments(
        posonlyargs=[], args=[ast.arg(a) for a in LANE_ARGS], kwonlyargs=[],
        kw_defaults=[], defaults=[]), body=[doc, *body], decorator_list=[], returns=None,
        **extra)
    code = ast.unparse(ast.fix_missing_locations(ast.Module([node], type_ignores=[])))
    return code, mode, tilt


def _trig(mode: str, tilt: int, s: str) -> list[str]:
    lines = ["for l in range(nl):",
             f"    sp[l] = math.sin({s}[1, l])",
             f"    cp[l] = math.cos({s}[1, l])"]
    if mode == "always":
        lines += [f"    st[l] = math.sin({s}[0, l])", f"    ct[l] = math.cos({s}[0, l])"]
    elif mode == "tilted":
        lines += [f"    if pp[{tilt}, l] != 0.0:",
                  f"        st[l] = math.sin({s}[0, l])",
                  f"        ct[l] = math.cos({s}[0, l])",
                  "    else:", "        st[l] = 0.0", "        ct[l] = 1.0"]
    return lines


def _stage(name: str, mode: str, tilt: int, s: str, assign: list[str]) -> list[str]:
    lines = _trig(mode, tilt, s)
    lines += ["for l in range(nl):",
              f"    o = _lane_{name}(pp, l, {s}[0, l], {s}[1, l], {s}[2, l], {s}[3, l], "
              "st[l], ct[l], sp[l], cp[l])",
              "    for j in range(4):"]
    lines += [f"        {a}" for a in assign]
    return lines


def kernel(name: str, mode: str, tilt: int) -> str:
    """The SoA RK4 kernel of the equations ``name`` (the operations of ``rk4_chunk``)."""
    body = [
        f'"""RK4 of the runs ``rows`` with ``lane_{name}``; see the module docstring."""',
        "n = rows.size",
        "m = P.shape[1]",
        "S = m_out.size",
        "for b in nb.prange((n + BLOCK - 1) // BLOCK):",
    ]
    inner = [
        "i0 = b * BLOCK",
        "nl = min(BLOCK, n - i0)",
        "y = np.empty((4, BLOCK))",
        "f = np.empty((4, BLOCK))",
        "tmp = np.empty((4, BLOCK))",
        "k2 = np.empty((4, BLOCK))",
        "k3 = np.empty((4, BLOCK))",
        "pp = np.zeros((m, BLOCK))",
        "acc = np.zeros(BLOCK)",
        "st = np.zeros(BLOCK)",
        "ct = np.ones(BLOCK)",
        "sp = np.empty(BLOCK)",
        "cp = np.empty(BLOCK)",
        "for l in range(nl):",
        "    i = rows[i0 + l]",
        "    for j in range(4):",
        "        y[j, l] = Y0[i, j]",
        "    for j in range(m):",
        "        pp[j, l] = P[i, j]",
        "h2 = 0.5 * h",
        "h6 = h / 6.0",
        "k = 0",
        "while k < S and m_out[k] == 0:",
        "    for l in range(nl):",
        "        for j in range(4):",
        "            Y_out[rows[i0 + l], k, j] = y[j, l]",
        "    k += 1",
        "# f = rhs(0, y0), then f = rhs(t + h, y1) after every step (rk4_chunk's FSAL)",
        *_stage(name, mode, tilt, "y", ["f[j, l] = o[j]", "acc[l] += o[j] - o[j]"]),
        "for s in range(steps):",
    ]
    step = [
        "for j in range(4):",
        "    for l in range(nl):",
        "        tmp[j, l] = y[j, l] + h2 * f[j, l]",
        *_stage(name, mode, tilt, "tmp", ["k2[j, l] = o[j]",
                                          "tmp[j, l] = y[j, l] + h2 * o[j]"]),
        *_stage(name, mode, tilt, "tmp", ["k3[j, l] = o[j]",
                                          "tmp[j, l] = y[j, l] + h * o[j]"]),
        *_stage(name, mode, tilt, "tmp", [
            "y[j, l] = y[j, l] + h6 * (f[j, l] + 2.0 * (k2[j, l] + k3[j, l]) + o[j])",
            "acc[l] += y[j, l] - y[j, l]"]),
        *_stage(name, mode, tilt, "y", ["f[j, l] = o[j]", "acc[l] += o[j] - o[j]"]),
        "while k < S and m_out[k] == s + 1:",
        "    for l in range(nl):",
        "        for j in range(4):",
        "            Y_out[rows[i0 + l], k, j] = y[j, l]",
        "    k += 1",
    ]
    inner += ["    " + x for x in step]
    inner += ["for l in range(nl):",
              "    failed[rows[i0 + l]] = not (acc[l] == 0.0)"]
    body += ["    " + x for x in inner]
    lines = [
        '@nb.njit(cache=True, parallel=True, error_model="numpy")',
        f"def rk4_soa_{name}(rows, Y0, P, h, steps, m_out, Y_out, failed):",
        *["    " + x for x in body],
    ]
    return "\n".join(lines)


HEADER = '''# ruff: noqa: E501, F841
"""RK4 across trajectories (structure of arrays) for each generated right-hand side.

GENERATED by ``python -m spatial_pendulum.model.lanes_codegen`` from
``spatial_pendulum.model._equations``; do not edit (see that module's docstring).

``rk4_soa_<name>(rows, Y0, P, h, steps, m_out, Y_out, failed)``: for the runs
``rows`` of ``Y0`` (N, 4) and ``P`` (N, m), ``steps`` RK4 steps of ``h`` from t = 0;
sample k of ``Y_out`` (N, S, 4) receives the state after ``m_out[k]`` steps (0: the
initial state). ``failed[i]`` is set where a stage value of run i was not finite (its
samples are then not those of ``rk4_chunk``: the caller reruns it), cleared elsewhere.
"""

import math

import numba as nb
import numpy as np

#: Trajectories per block.
BLOCK = {block}
#: The equations with a kernel, and the trigonometric mode of theta of each lane.
EQUATIONS = {modes!r}
'''


def _functions() -> dict[str, Any]:
    return {"general": _eq.rhs,
            **{name: getattr(_eq, f"rhs_{name}") for name in _eq.SPECIALISED}}


def generate(current: str = "") -> str:
    parts: list[str] = []
    modes: dict[str, str] = {}
    for name, fn in _functions().items():
        code, mode, tilt = lane(fn, name)
        modes[name] = mode
        parts += [code, f'_lane_{name} = nb.njit(inline="always", error_model="numpy")'
                        f"(lane_{name})", kernel(name, mode, tilt)]
    return HEADER.format(block=BLOCK, modes=modes) + "\n\n" + "\n\n\n".join(parts) + "\n"


def main(argv: list[str] | None = None) -> int:
    return generator_main(TARGET, generate, COMMAND, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    sys.exit(main())
