"""Taylor coefficients of an ODE's solution, generated from its sympy right-hand side.

The right-hand side, a straight-line program of sympy assignments, is decomposed
into elementary operations on truncated power series (automatic differentiation of
the solution, Jorba & Zou 2005, the decomposition heyoka makes): linear
combinations with constant coefficients, products (squares apart), quotients, real
powers, exp, and sin/cos pairs of one argument. A subexpression free of the state is
a constant of the step: it is computed once, as a scalar. Each operation has its
recurrence for the normalised coefficient ``c_k = x^(k)(t) / k!`` of order k from the
coefficients of order <= k of its arguments:

* product ``c = a b``: ``c_k = sum_{j=0..k} a_j b_{k-j}`` (a square sums half);
* quotient ``c = a / b``: ``c_k = (a_k - sum_{j=1..k} b_j c_{k-j}) / b_0``;
* power ``c = a^r``: ``c_k = sum_{j=0..k-1} (r (k - j) - j) a_{k-j} c_j / (k a_0)``;
* exp ``e = exp(u)``: ``e_k = sum_{j=1..k} j u_j e_{k-j} / k``;
* sin/cos ``s, co`` of ``u``: ``s_k = sum_{j=1..k} j u_j co_{k-j} / k``,
  ``co_k = -sum_{j=1..k} j u_j s_{k-j} / k``;
* the state ``x_{k+1} = f_k / (k + 1)``, f the right-hand side.

The generated function ``taylor(t, y, p, order, c)`` (numba-compilable plain Python on
``math``; the signature ``integrate.signatures.TAYLOR_SIGNATURE``) fills the rows of
the (rows, order + 1) array ``c``: row i < n holds the coefficients 0..order of state
component i through ``y`` at ``t``; the rows after it are the operations' series
(work space, :attr:`TaylorProgram.rows` in all).

**The Jacobian along the solution.** For the tangent dynamics (y, Q), dQ/dt = J(y) Q
(``chaos.tangent``), a second function per equations, ``taylor_jac_<name>``, also
writes the series of the n^2 entries of J(y(t)) = df/dy into rows n .. n + n^2 - 1
(row by row: J[i, m] in row n + i n + m), at orders 0 .. order - 1, the ones the
recurrence Q_{k+1} = sum_{m <= k} J_m Q_{k-m} / (k + 1) reads
(:func:`jacobian_program`). J is differentiated in sympy through the straight-line
program itself, in forward mode: each assignment x = e gets the n partial
derivatives dx/dy_m = sum_s de/ds ds/dy_m over the symbols s of e (numbers where
they are constant, 0 and 1 included, new assignments otherwise), so J costs
operations of the size of the program, not of the expanded expressions.

``python -m spatial_pendulum.symbolic.taylor`` writes ``model/_taylor.py``, the
coefficient functions of the package's equations (the general family and the
specialised geometries of ``codegen.GEOMETRIES``), each with its ``taylor_jac_``
twin; ``--check`` only compares. :func:`compile_taylor` compiles the function of a
user's own expressions (``jacobian=True``: its ``taylor_jac`` twin).
"""

from __future__ import annotations

import linecache
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sympy as sp

from spatial_pendulum._generated_files import generator_main

TARGET = Path(__file__).resolve().parent.parent / "model" / "_taylor.py"


class TaylorError(ValueError):
    """An expression the Taylor generator cannot decompose (one line, naming it)."""


@dataclass
class _Op:
    kind: str  # "lin", "mul", "sqr", "div", "pow", "exp", "sincos"
    row: int  # the result's row (sincos: the sine's; the cosine's is row + 1)
    args: tuple[Any, ...]


@dataclass
class TaylorProgram:
    """A decomposed right-hand side: constants, series operations and the outputs."""

    n: int
    state_names: tuple[str, ...]
    constants: list[tuple[str, str]] = field(default_factory=list)  # (name, python expr)
    ops: list[_Op] = field(default_factory=list)
    outputs: list[int] = field(default_factory=list)  # the row of f_i
    time_row: int = -1
    rows: int = 0

    def counts(self) -> dict[str, int]:
        """How many operations of each kind (the cost is in the nonlinear ones)."""
        out: dict[str, int] = {}
        for op in self.ops:
            out[op.kind] = out.get(op.kind, 0) + 1
        return out


class _Decomposer:
    def __init__(self, state: list[sp.Symbol], params: dict[sp.Symbol, str],
                 time: sp.Symbol | None):
        self.state = list(state)
        self.state_rows = {s: i for i, s in enumerate(state)}
        self.params = params
        self.time = time
        self.prog = TaylorProgram(n=len(state), state_names=tuple(str(s) for s in state))
        self.next_row = len(state)
        self.series: dict[sp.Expr, int] = {}  # expression -> row
        self.const: dict[sp.Expr, str] = {}  # constant expression -> scalar name
        self.temp_nodes: dict[sp.Symbol, tuple[str, Any]] = {}
        self.sincos: dict[int, int] = {}  # argument row -> sine row
        self.varying = set(state) | ({time} if time is not None else set())

    # --------------------------------------------------------------- helpers
    def _row(self, count: int = 1) -> int:
        r = self.next_row
        self.next_row += count
        return r

    def _is_const(self, e: sp.Expr) -> bool:
        return not (e.free_symbols & self.varying) and not any(
            s in self.temp_nodes and self.temp_nodes[s][0] == "series"
            for s in e.free_symbols)

    def constant(self, e: sp.Expr) -> str:
        """The scalar name of the constant ``e`` (in parameters and constant temps)."""
        e = sp.sympify(e)
        if e.is_Number:
            v = float(e)
            return repr(v)
        if e in self.const:
            return self.const[e]
        for s in e.free_symbols:
            if s not in self.params and s not in self.temp_nodes:
                raise TaylorError(f"the symbol {s} is neither a state component, a parameter "
                                  f"nor an assigned name (in {e})")
        subs = {s: sp.Symbol(self.temp_nodes[s][1]) for s in e.free_symbols
                if s in self.temp_nodes}
        for f in e.atoms(sp.Function):
            if not isinstance(f, sp.sin | sp.cos | sp.exp | sp.log | sp.tan | sp.atan
                              | sp.sqrt | sp.Abs):
                raise TaylorError(f"unsupported function {f.func} in the constant {e}")
        name = f"k{len(self.prog.constants)}"
        code = sp.pycode(e.subs(subs), fully_qualified_modules=True)
        self.prog.constants.append((name, code))
        self.const[e] = name
        return name

    def _emit(self, kind: str, args: tuple[Any, ...], key: Any, width: int = 1) -> int:
        if key is not None and key in self.series:
            return self.series[key]
        row = self._row(width)
        self.prog.ops.append(_Op(kind, row, args))
        if key is not None:
            self.series[key] = row
        return row

    # ------------------------------------------------------------- decompose
    def node(self, e: sp.Expr) -> tuple[str, Any]:
        """("const", name) or ("series", row) of the expression ``e``."""
        e = sp.sympify(e)
        if isinstance(e, sp.Symbol) and e in self.temp_nodes:
            return self.temp_nodes[e]
        if self._is_const(e):
            return ("const", self.constant(e))
        return ("series", self.series_row(e))

    def series_row(self, e: sp.Expr) -> int:
        if e in self.series:
            return self.series[e]
        if isinstance(e, sp.Symbol):
            if e in self.state_rows:
                return self.state_rows[e]
            if self.time is not None and e == self.time:
                if self.prog.time_row < 0:
                    self.prog.time_row = self._row()
                return self.prog.time_row
            if e in self.temp_nodes:
                kind, v = self.temp_nodes[e]
                assert kind == "series"
                return int(v)
            raise TaylorError(f"unknown symbol {e}")
        if isinstance(e, sp.Add):
            return self._linear(e)
        if isinstance(e, sp.Mul):
            return self._product(e)
        if isinstance(e, sp.Pow):
            return self._power(e.base, e.exp, e)
        if isinstance(e, sp.sin | sp.cos):
            u = self.series_row(e.args[0])
            s = self.sincos.get(u)
            if s is None:
                s = self._emit("sincos", (u,), None, width=2)
                self.sincos[u] = s
            row = s if isinstance(e, sp.sin) else s + 1
            self.series[e] = row
            return row
        if isinstance(e, sp.exp):
            return self._emit("exp", (self.series_row(e.args[0]),), e)
        raise TaylorError(f"unsupported term {e} ({type(e).__name__}): the Taylor generator "
                          "knows +, -, *, /, powers, exp, sin and cos")

    def _split(self, e: sp.Expr) -> tuple[sp.Expr, int]:
        """A term of a sum as (constant coefficient, series row)."""
        if isinstance(e, sp.Mul):
            consts = [a for a in e.args if self._is_const(a)]
            rest = [a for a in e.args if not self._is_const(a)]
            if consts and rest:
                return sp.Mul(*consts), self.series_row(sp.Mul(*rest))
        return sp.Integer(1), self.series_row(e)

    def _linear(self, e: sp.Expr) -> int:
        const = [a for a in e.args if self._is_const(a)]
        by_row: dict[int, sp.Expr] = {}
        for a in e.args:  # terms of one row (the same series, other forms) summed
            if not self._is_const(a):
                k, row = self._split(a)
                by_row[row] = by_row.get(row, sp.Integer(0)) + k
        terms = tuple((self.constant(k), row) for row, k in by_row.items() if k != 0)
        c = self.constant(sp.Add(*const)) if const else None
        return self._emit("lin", (terms, c), e)

    def _product(self, e: sp.Expr) -> int:
        consts = [a for a in e.args if self._is_const(a)]
        num: list[int] = []
        den: list[int] = []
        for a in e.args:
            if self._is_const(a):
                continue
            if isinstance(a, sp.Pow) and a.exp.is_Integer and int(a.exp) < 0:
                den.append(self._power(a.base, -a.exp, a.base ** (-a.exp)))
            else:
                num.append(self.series_row(a))
        k = self.constant(sp.Mul(*consts)) if consts else None
        row: int | None = None
        for r in num:
            row = r if row is None else self._emit("mul", (row, r), ("mul", row, r))
        dr: int | None = None
        for r in den:
            dr = r if dr is None else self._emit("mul", (dr, r), ("mul", dr, r))
        if dr is not None:
            if row is None:  # k / den
                return self._emit("div", (None, dr, k or "1.0"), e)
            row = self._emit("div", (row, dr, None), ("div", row, dr))
        assert row is not None
        if k is not None:
            row = self._emit("lin", (((k, row),), None), e)
        return row

    def _power(self, base: sp.Expr, ex: sp.Expr, e: sp.Expr) -> int:
        if not self._is_const(ex) or ex.free_symbols:
            raise TaylorError(f"unsupported power {e}: the exponent must be a number")
        b = self.series_row(base)
        if ex.is_Integer:
            m = int(ex)
            if m == 0:
                raise TaylorError(f"unsupported power {e}: exponent 0")
            if m < 0:
                return self._emit("div", (None, self._power(base, -ex, base ** (-ex)), "1.0"),
                                  e)
            if m == 1:
                return b
            half = self._power(base, sp.Integer(m // 2), base ** (m // 2))
            sq = self._emit("sqr", (half,), ("sqr", half))
            if m % 2:
                return self._emit("mul", (sq, b), ("mul", sq, b))
            return sq
        return self._emit("pow", (b, repr(float(ex))), e)

    def assign(self, name: sp.Symbol, e: sp.Expr) -> None:
        kind, v = self.node(e)
        self.temp_nodes[name] = (kind, v)

    def output(self, e: sp.Expr) -> int:
        kind, v = self.node(e)
        if kind == "const":  # a constant rate: the series (v, 0, 0, ...)
            return self._emit("lin", ((), v), None)
        return int(v)


def decompose(assignments: list[tuple[sp.Symbol, sp.Expr]], outputs: list[sp.Expr],
              state: list[sp.Symbol], params: dict[sp.Symbol, str],
              time: sp.Symbol | None = None) -> TaylorProgram:
    """Decompose the program ``assignments`` then ``outputs`` (dy_i/dt) into operations.

    ``params`` maps each parameter symbol to the Python expression that reads it
    (``"p[3]"``); ``time`` is the symbol of t where the field depends on it.
    """
    if len(outputs) != len(state):
        raise TaylorError(f"outputs must have one right-hand side per state component "
                          f"({len(state)}), got {len(outputs)}")
    dec = _Decomposer(state, params, time)
    for name, e in assignments:
        dec.assign(name, e)
    dec.prog.outputs = [dec.output(e) for e in outputs]
    dec.prog.rows = dec.next_row
    return dec.prog


def _derivative(e: sp.Expr, partials: dict[sp.Symbol, list[sp.Expr]], m: int) -> sp.Expr:
    """d e / d y_m by the chain rule over the symbols of ``e`` whose partials are known."""
    total: sp.Expr = sp.Integer(0)
    for s in sorted(e.free_symbols, key=str):  # sorted: the same program every run
        ds = partials.get(s)
        if ds is None or ds[m] == 0:
            continue
        total += sp.diff(e, s) * ds[m]
    return total


def jacobian_program(assignments: list[tuple[sp.Symbol, sp.Expr]], outputs: list[sp.Expr],
                     state: list[sp.Symbol], prefix: str = "_dj",
                     ) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[list[sp.Expr]]]:
    """The program extended by its partial derivatives, and the Jacobian of its outputs.

    Forward mode through the straight-line program (module docstring): returns the
    assignments with, after each, the assignments of its non-constant partial
    derivatives (named ``<prefix><i>``), and the (n, n) entries d outputs_i / d y_m
    in terms of them. ``prefix`` must start no name of the program.
    """
    n = len(state)
    partials: dict[sp.Symbol, list[sp.Expr]] = {
        s: [sp.Integer(1 if i == m else 0) for m in range(n)] for i, s in enumerate(state)}
    out: list[tuple[sp.Symbol, sp.Expr]] = []
    for name, e in assignments:
        out.append((name, e))
        row = []
        for m in range(n):
            de = _derivative(sp.sympify(e), partials, m)
            if de.is_Number:
                row.append(de)
            else:
                sym = sp.Symbol(f"{prefix}{len(out)}")
                out.append((sym, de))
                row.append(sym)
        partials[name] = row
    jac = [[_derivative(sp.sympify(e), partials, m) for m in range(n)] for e in outputs]
    return out, jac


def decompose_with_jacobian(assignments: list[tuple[sp.Symbol, sp.Expr]],
                            outputs: list[sp.Expr], state: list[sp.Symbol],
                            params: dict[sp.Symbol, str], time: sp.Symbol | None = None,
                            ) -> TaylorProgram:
    """:func:`decompose`, with the series of the Jacobian df/dy along the solution in
    rows n .. n + n^2 - 1 (J[i, m] in row n + i n + m; module docstring)."""
    n = len(state)
    if len(outputs) != n:
        raise TaylorError(f"outputs must have one right-hand side per state component "
                          f"({n}), got {len(outputs)}")
    names = {str(s) for s in state} | {str(a) for a, _ in assignments}
    prefix = "_dj"
    while any(nm.startswith(prefix) for nm in names):
        prefix = "_" + prefix
    extended, jac = jacobian_program(assignments, outputs, state, prefix)
    dec = _Decomposer(state, params, time)
    dec.next_row = n + n * n  # the Jacobian's rows, filled by copies after the program
    for name, e in extended:
        dec.assign(name, e)
    dec.prog.outputs = [dec.output(e) for e in outputs]
    for i in range(n):
        for m in range(n):
            kind, v = dec.node(jac[i][m])
            args = ((), v) if kind == "const" else ((("1.0", int(v)),), None)
            dec.prog.ops.append(_Op("lin", n + i * n + m, args))
    dec.prog.rows = dec.next_row
    return dec.prog


# ------------------------------------------------------------------- emitter
def _sum_lines(head: str, parts: list[tuple[str, str]], width: int = 100) -> list[str]:
    """``head`` and the signed terms, wrapped in parentheses within ``width`` columns."""
    if not parts:
        return [f"{head}0.0"]
    words = [("-" if parts[0][0] == "-" else "") + parts[0][1],
             *[f"{sign} {term}" for sign, term in parts[1:]]]
    one = f"{head}{' '.join(words)}"
    if len(one) <= width:
        return [one]
    pad = " " * (len(head) + 1)
    lines = [f"{head}({words[0]}"]
    for w in words[1:]:
        if len(lines[-1]) + 1 + len(w) + 1 <= width:
            lines[-1] += f" {w}"
        else:
            lines.append(f"{pad}{w}")
    lines[-1] += ")"
    return lines


def _op_lines(op: _Op, first: bool, ind: str) -> list[str]:
    """Order 0 of ``op`` (``first``, scalar), or order k of a ``lin`` (inside the loop).

    Orders k >= 1 of the other operations are :func:`_sums` and :func:`_finish`.
    """
    r = op.row
    kk = "0" if first else "k"
    if op.kind == "lin":
        terms, const = op.args
        parts = []
        for coef, a in terms:
            term = f"c[{a}, {kk}]" if coef in ("1.0", "-1.0") else f"{coef} * c[{a}, {kk}]"
            parts.append(("-" if coef == "-1.0" else "+", term))
        if first and const is not None:
            parts.append(("+", const))
        return _sum_lines(f"{ind}c[{r}, {kk}] = ", parts)
    if not first:
        raise AssertionError(f"order k of {op.kind} is _sums and _finish")
    if op.kind == "mul":
        a, b = op.args
        return [f"{ind}c[{r}, 0] = c[{a}, 0] * c[{b}, 0]"]
    if op.kind == "sqr":
        (a,) = op.args
        return [f"{ind}c[{r}, 0] = c[{a}, 0] * c[{a}, 0]"]
    if op.kind == "div":
        a, b, knum = op.args
        num = f"c[{a}, 0]" if a is not None else knum
        return [f"{ind}c[{r}, 0] = {num} / c[{b}, 0]"]
    if op.kind == "pow":
        a, ex = op.args
        return [f"{ind}c[{r}, 0] = c[{a}, 0] ** {ex}"]
    if op.kind == "exp":
        (u,) = op.args
        return [f"{ind}c[{r}, 0] = math.exp(c[{u}, 0])"]
    if op.kind == "sincos":
        (u,) = op.args
        return [f"{ind}c[{r}, 0] = math.sin(c[{u}, 0])",
                f"{ind}c[{r + 1}, 0] = math.cos(c[{u}, 0])"]
    raise AssertionError(op.kind)


def _sums(op: _Op) -> list[tuple[str, str]]:
    """The interior sums over j = 1..k-1 of ``op``'s recurrence: (name, term in j)."""
    r = op.row
    if op.kind in ("mul", "sqr"):
        a, b = (op.args[0], op.args[0]) if op.kind == "sqr" else op.args
        return [(f"s{r}", f"c[{a}, j] * c[{b}, k - j]")]
    if op.kind == "div":
        b = op.args[1]
        return [(f"s{r}", f"c[{b}, j] * c[{r}, k - j]")]
    if op.kind == "pow":
        a, ex = op.args
        return [(f"s{r}", f"({ex} * (k - j) - j) * c[{a}, k - j] * c[{r}, j]")]
    if op.kind == "exp":
        (u,) = op.args
        return [(f"s{r}", f"j * c[{u}, j] * c[{r}, k - j]")]
    if op.kind == "sincos":
        (u,) = op.args
        return [(f"s{r}", f"j * c[{u}, j] * c[{r + 1}, k - j]"),
                (f"s{r + 1}", f"j * c[{u}, j] * c[{r}, k - j]")]
    return []


def _finish(op: _Op, ind: str) -> list[str]:
    """Order k >= 1 of ``op`` from its interior sum and the terms j = 0 and j = k."""
    r = op.row
    if op.kind == "lin":
        return _op_lines(op, False, ind)
    if op.kind == "mul":
        a, b = op.args
        return [f"{ind}c[{r}, k] = s{r} + c[{a}, 0] * c[{b}, k] + c[{a}, k] * c[{b}, 0]"]
    if op.kind == "sqr":
        (a,) = op.args
        return [f"{ind}c[{r}, k] = s{r} + 2.0 * (c[{a}, 0] * c[{a}, k])"]
    if op.kind == "div":
        a, b, _ = op.args
        num = f"c[{a}, k] - " if a is not None else "-"
        return [f"{ind}c[{r}, k] = ({num}s{r} - c[{b}, k] * c[{r}, 0]) / c[{b}, 0]"]
    if op.kind == "pow":
        a, ex = op.args
        return [f"{ind}c[{r}, k] = (s{r} + {ex} * k * c[{a}, k] * c[{r}, 0]) / (k * c[{a}, 0])"]
    if op.kind == "exp":
        (u,) = op.args
        return [f"{ind}c[{r}, k] = (s{r} + k * c[{u}, k] * c[{r}, 0]) / k"]
    if op.kind == "sincos":
        (u,) = op.args
        return [f"{ind}c[{r}, k] = (s{r} + k * c[{u}, k] * c[{r + 1}, 0]) / k",
                f"{ind}c[{r + 1}, k] = -(s{r + 1} + k * c[{u}, k] * c[{r}, 0]) / k"]
    raise AssertionError(op.kind)


#: Interior sums per loop over j: the sums of one order are independent, so that one
#: loop carries several chains of additions at once instead of one per operation (a
#: latency-bound chain each); more would spill registers.
GROUP = 8


def emit(prog: TaylorProgram, name: str, params: list[tuple[str, str]],
         doc: str) -> list[str]:
    """The source lines of ``def name(t, y, p, order, c)`` for ``prog``.

    ``params``: (local name, Python expression reading it from p) for the parameters
    the program's constants read. At each order k >= 1 the sums over j = 1..k-1 of
    every recurrence (they read orders < k only) run first, in loops of at most
    :data:`GROUP` sums; then each operation adds its terms j = 0 and j = k in order.
    """
    ind = "    "
    lines = [f"def {name}(t, y, p, order, c):", f'{ind}"""{doc}"""']
    lines += [f"{ind}{n} = {src}" for n, src in params]
    lines += [f"{ind}{n} = {code}" for n, code in prog.constants]
    lines += [f"{ind}c[{i}, 0] = y[{i}]" for i in range(prog.n)]
    if prog.time_row >= 0:
        tr = prog.time_row
        lines += [f"{ind}c[{tr}, 0] = t",
                  f"{ind}if order >= 1:",
                  f"{ind}    c[{tr}, 1] = 1.0",
                  f"{ind}for k in range(2, order + 1):",
                  f"{ind}    c[{tr}, k] = 0.0"]
    lines.append(f"{ind}# order 0: the right-hand side")
    for op in prog.ops:
        lines += _op_lines(op, True, ind)
    lines.append(f"{ind}if order < 1:")
    lines.append(f"{ind}    return")
    lines += [f"{ind}c[{i}, 1] = c[{f}, 0]" for i, f in enumerate(prog.outputs)]
    lines.append(f"{ind}for k in range(1, order):")
    sums = [s for op in prog.ops for s in _sums(op)]
    i2 = ind + ind
    for g in range(0, len(sums), GROUP):
        group = sums[g:g + GROUP]
        lines += [f"{i2}{n} = 0.0" for n, _ in group]
        lines.append(f"{i2}for j in range(1, k):")
        lines += [f"{i2}    {n} += {term}" for n, term in group]
    for op in prog.ops:
        lines += _finish(op, i2)
    lines.append(f"{i2}q = 1.0 / (k + 1)")
    lines += [f"{i2}c[{i}, k + 1] = c[{f}, k] * q" for i, f in enumerate(prog.outputs)]
    return lines


# ------------------------------------------------------------ the pendulum's
def pendulum_program(geometry: str | None, *, jacobian: bool = False,
                     ) -> tuple[TaylorProgram, list[tuple[str, str]]]:
    """The decomposed equations of motion (``None``: the general family); with
    ``jacobian``, with the series of their Jacobian (:func:`decompose_with_jacobian`)."""
    from spatial_pendulum.symbolic import codegen as cg
    from spatial_pendulum.symbolic import derive as d

    eq = d.derive()
    M, f = eq.M, eq.f
    exprs = [cg.numeric(e) for e in (M[0, 0], M[0, 1], M[1, 1], f[0], f[1])]
    if geometry is not None:
        exprs = [e.subs(cg.GEOMETRIES[geometry]) for e in exprs]
        temps, reduced = cg._specialised_cse(exprs)
        skip = {str(s) for s in cg.GEOMETRIES[geometry]}
    else:
        temps, reduced = cg._cse(exprs)
        skip = set()
    a, b, c, f0, f1, det = sp.symbols("a b c f0 f1 det")
    assignments = [*temps, *zip((a, b, c, f0, f1), reduced, strict=True),
                   (det, a * c - b**2)]
    outputs = [d.theta_d, d.phi_d, (c * f0 - b * f1) / det, (a * f1 - b * f0) / det]
    symbols = {str(s): s for s in cg.NUMERIC_PARAMETERS}
    params = {symbols[n]: f"p[{i}]" for i, n in enumerate(cg.PARAMETER_NAMES) if n not in skip}
    prog = (decompose_with_jacobian if jacobian else decompose)(
        assignments, outputs, list(cg._STATE), params)
    used = {n for _, code in prog.constants for n in _names(code)}
    unpack = [(n, f"p[{i}]") for i, n in enumerate(cg.PARAMETER_NAMES)
              if n not in skip and n in used]
    return prog, unpack


def _names(code: str) -> set[str]:
    import re

    return set(re.findall(r"[A-Za-z_][A-Za-z_0-9]*", code))


#: The functions of ``model/_taylor.py``: name -> geometry (None: the general family).
FUNCTIONS = {"general": None, "vertical": "vertical", "planar": "planar"}


def generate() -> str:
    out = [
        '"""Taylor coefficients of the pendulum\'s solution: the equations of motion',
        "decomposed into series operations.",
        "",
        "GENERATED by ``python -m spatial_pendulum.symbolic.taylor`` from",
        "``spatial_pendulum.symbolic.derive``; do not edit. ``taylor_<name>(t, y, p, order, c)``",
        "writes into rows 0..3 of the (ROWS[name], order + 1) array c the normalised",
        "Taylor coefficients y_i^(k)(t) / k!, k = 0..order, of the solution through y",
        "(the rows after them are work space); ``general`` is the two-axis family, the",
        "others its specialised geometries (``_equations.SPECIALISED``).",
        "``taylor_jac_<name>`` also writes the series of the Jacobian df/dy along the",
        "solution into rows 4..19 (J[i, m] in row 4 + 4 i + m) at orders 0..order - 1",
        "(the tangent dynamics' Taylor method, ``chaos.tangent``).",
        '"""',
        "",
        "import math",
        "from types import MappingProxyType",
        "",
    ]
    rows = {}
    counts = {}
    bodies: list[str] = []
    for name, geometry in FUNCTIONS.items():
        prog, unpack = pendulum_program(geometry)
        rows[name] = prog.rows
        counts[name] = prog.counts()
        what = "the general family" if geometry is None else f"the geometry {geometry!r}"
        bodies += ["", "", *emit(prog, f"taylor_{name}", unpack,
                                 f"Taylor coefficients of {what} into c[0:4, 0:order + 1].")]
    jac_rows = {}
    for name, geometry in FUNCTIONS.items():
        prog, unpack = pendulum_program(geometry, jacobian=True)
        jac_rows[name] = prog.rows
        what = "the general family" if geometry is None else f"the geometry {geometry!r}"
        bodies += ["", "", *emit(prog, f"taylor_jac_{name}", unpack,
                                 f"taylor_{name} and the Jacobian's series in c[4:20, :order].")]
    out += ["#: Rows of the coefficient array of each function (state, then work space).",
            "ROWS = MappingProxyType({",
            *[f"    {k!r}: {v}," for k, v in rows.items()],
            "})",
            "#: Rows of the coefficient array of each taylor_jac_ function.",
            "JAC_ROWS = MappingProxyType({",
            *[f"    {k!r}: {v}," for k, v in jac_rows.items()],
            "})",
            "#: Operations of each kind per function (the nonlinear ones cost O(order^2)).",
            "OPERATIONS = MappingProxyType({",
            *[f"    {k!r}: {dict(sorted(v.items()))!r}," for k, v in counts.items()],
            "})",
            *bodies, ""]
    return "\n".join(out)


# --------------------------------------------------------------- users' own
_COMPILED: dict[str, Any] = {}


def compile_taylor(rhs: Sequence[Any], state: Sequence[sp.Symbol],
                   params: Sequence[sp.Symbol] = (),
                   time: sp.Symbol | None = None, *, name: str = "taylor_user",
                   jacobian: bool = False) -> Any:
    """Compile the Taylor coefficient function of ``dy/dt = rhs(t, y; p)``.

    ``rhs``: one sympy expression per state symbol of ``state``; ``params``: the
    symbols of p in order (``p[i]`` is ``params[i]``); ``time``: the symbol of t if
    the field depends on it. Returns an
    :class:`~spatial_pendulum.integrate.taylor.TaylorCoefficients` for
    ``System(..., taylor=...)``. Compiled in memory (numba, not cached on disk: the
    compilation, about a second, is repeated in every process); the same expressions
    in one process compile once. With ``jacobian``, the function also writes the
    series of the Jacobian d rhs / dy along the solution into rows n .. n + n^2 - 1
    (:func:`decompose_with_jacobian`), for ``System(..., taylor_jac=...)``: the
    tangent dynamics' Taylor method (``chaos.tangent``).
    """
    import numba as nb

    from spatial_pendulum.integrate.signatures import TAYLOR_SIGNATURE
    from spatial_pendulum.integrate.taylor import FASTMATH, TaylorCoefficients

    state = list(state)
    params = list(params)
    for s in (*state, *params, *([time] if time is not None else [])):
        if not isinstance(s, sp.Symbol):
            raise TaylorError(f"state, params and time must be sympy Symbols, got {s!r}")
    names = [str(s) for s in (*state, *params, *([time] if time is not None else []))]
    if len(set(names)) != len(names):
        raise TaylorError(f"state, params and time must have distinct names, got {names}")
    exprs = [sp.sympify(e) for e in rhs]
    # locals named after the parameters' indices, <prefix><i>, with a prefix that no
    # name of the user's starts with (a state named p_0 is not the first parameter)
    prefix = "p_"
    while any(nm.startswith(prefix) for nm in names):
        prefix = "_" + prefix
    psyms = {s: sp.Symbol(f"{prefix}{i}") for i, s in enumerate(params)}
    exprs = [e.subs(psyms, simultaneous=True) for e in exprs]
    prog = (decompose_with_jacobian if jacobian else decompose)(
        [], exprs, state, {v: f"p[{i}]" for i, v in enumerate(psyms.values())}, time)
    used = {n for _, code in prog.constants for n in _names(code)}
    unpack = [(f"{prefix}{i}", f"p[{i}]") for i in range(len(params))
              if f"{prefix}{i}" in used]
    source = "\n".join(["import math", "", "",
                        *emit(prog, name, unpack, "Generated by compile_taylor."), ""])
    fn = _COMPILED.get(source)
    if fn is None:
        filename = f"<spatial_pendulum.symbolic.taylor:{len(_COMPILED)}>"
        linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
        glb: dict[str, Any] = {}
        exec(compile(source, filename, "exec"), glb)  # generated from the expressions
        fn = nb.njit(TAYLOR_SIGNATURE, error_model="numpy", fastmath=set(FASTMATH))(glb[name])
        _COMPILED[source] = fn
    return TaylorCoefficients(fn, prog.rows)


def main(argv: list[str] | None = None) -> int:
    return generator_main(TARGET, lambda _current: generate(),
                          "python -m spatial_pendulum.symbolic.taylor",
                          __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    sys.exit(main())
