"""Hand-written mutation testing: does the fast suite catch each of these bugs?

    .venv/bin/python tools/mutate.py                 # all mutants (make mutate)
    .venv/bin/python tools/mutate.py --list          # the mutants, nothing run
    .venv/bin/python tools/mutate.py --only rhs-cramer-sign dense-top-term
    .venv/bin/python tools/mutate.py --worktree      # the working tree, not HEAD

Every mutant is one exact edit of the source: ``old`` -> ``new`` in ``file`` (the
first occurrence after ``anchor``, where one is given), applied to a temporary copy
of the tree (``git archive HEAD``, or with ``--worktree`` the working tree's
tracked and untracked files), never to the checkout. The copy's
tests that the mutant names run with ``-x -m "not slow"``, the copy's ``src`` first
on ``PYTHONPATH``, under a per-mutant time limit. Outcomes:

* ``killed``: a test failed (or errored, or the run timed out); the first one is named;
* ``SURVIVED``: every selected test passed: a gap in the suite;
* ``stale``: the anchor or the snippet is no longer in the file (the code changed
  since the mutant was written): neither killed nor survived, reported to be updated.

After the mutants, every test that killed one runs on the unmutated copy: a kill
by a test that fails there too is reported as ``invalid`` (``--baseline`` runs
the union of all selections unmutated first instead, slower). numba caches
compiled code by source file and time stamp but does not track the functions a
kernel inlines from other files, so a mutant of a compiled file runs on a copy of
the baseline's warm cache without the entries of that file and of every module
that imports it, directly or not (they compile afresh); the others share the
warm cache. Bytecode is not written (``PYTHONDONTWRITEBYTECODE``), and the mutated file
gets a fresh time stamp, so no stale cache can hide a mutant.

Exit status: 0 if no mutant survived, 1 otherwise. The table (Markdown) is printed
and written to ``--out`` (default ``out/mutation.md``).
"""

from __future__ import annotations

import argparse
import ast
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = "src/spatial_pendulum/"


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str  # relative to src/spatial_pendulum
    old: str
    new: str
    tests: tuple[str, ...]  # pytest arguments: files, or file::test
    anchor: str = ""  # the edit is the first ``old`` after this text
    numba: bool = False  # the file is compiled by numba: run on an empty cache
    what: str = ""


EQ = "model/_equations.py"
# selections, the sharpest and cheapest tests first (-x stops at the first failure)
PHYSICS = ("tests/test_properties.py::test_energy_bound_is_tight",
           "tests/test_properties.py::test_p_theta_bound_is_tight",
           "tests/test_properties.py::test_the_independent_mass_matrix_is_the_generated_one",
           "tests/test_specialised.py", "tests/test_exact.py")
KERNELS = ("tests/test_tableau.py", "tests/test_integrators.py", "tests/test_kernels.py")
WRITERS = ("tests/test_outputs_independent.py", "tests/test_output.py", "tests/test_cli.py",
           "tests/test_netcdf_cf.py", "tests/test_reproducible.py")
VALIDATORS = ("tests/test_mutants_killed.py", "tests/test_params.py", "tests/test_bad_inputs.py",
              "tests/test_config_fuzz.py")
CONFIG = ("tests/test_config_fuzz.py::test_valid_configurations_are_accepted_as_written",
          "tests/test_config_roundtrip.py", "tests/test_presets.py", "tests/test_cases.py")

MUTANTS: tuple[Mutant, ...] = (
    # ---------------------------------------------------------------- equations
    Mutant("rhs-cramer-sign", EQ, "out[2] = (c * f0 - b * f1) / det",
           "out[2] = (c * f0 + b * f1) / det", PHYSICS, anchor="def rhs(t, y, p, out):",
           numba=True, what="Cramer's rule sign in theta_ddot (general rhs)"),
    Mutant("rhs-det-sign", EQ, "det = a * c - b * b", "det = a * c + b * b", PHYSICS,
           anchor="def rhs(t, y, p, out):", numba=True, what="det M = ac + b^2"),
    Mutant("rhs-gravity-1e-9", EQ, "x11 = g*sin_tau", "x11 = g*(1 + 1e-9)*sin_tau",
           PHYSICS, anchor="def rhs(t, y, p, out):", numba=True,
           what="gravity of the tilted axis 1e-9 too large in the rhs (not the energy)"),
    Mutant("rhs-gravity-f1-sign", EQ, "- cos_tau*g*sin_alpha*x15", "+ cos_tau*g*sin_alpha*x15",
           PHYSICS, anchor="def rhs(t, y, p, out):", numba=True,
           what="sign of rod 2's weight in f1 (general rhs)"),
    Mutant("rhs-inertia-c", EQ, "c = J_z2 + x2", "c = J_z2 + 1.0000001*x2", PHYSICS,
           anchor="def rhs(t, y, p, out):", numba=True, what="M22 1e-7 off (general rhs)"),
    Mutant("rhs-vertical-term", EQ, "out[3] = ", "out[3] = 1.000000001 * ", PHYSICS,
           anchor="def rhs_vertical(t, y, p, out):", numba=True,
           what="phi_ddot 1e-9 too large in the paper's specialised rhs"),
    Mutant("rhs-planar-term", EQ, "out[2] = ", "out[2] = -", PHYSICS,
           anchor="def rhs_planar(t, y, p, out):", numba=True,
           what="theta_ddot sign in the plane double pendulum's rhs"),
    Mutant("jac-entry", EQ, "out[2, 1] = (c * g01 - b * g11) / det",
           "out[2, 1] = (c * g01 + b * g11) / det",
           ("tests/test_specialised.py", "tests/test_linear.py", "tests/test_midpoint.py"),
           anchor="def jac(t, y, p, out):", numba=True, what="sign in d theta_ddot / d phi"),
    Mutant("energy-sign", EQ, "- M1*x7*xi1", "+ M1*x7*xi1", PHYSICS,
           anchor="def energy(y, p):", numba=True, what="sign of rod 1's potential in E"),
    Mutant("p-theta-term", EQ, "+ J_z2*x1 +", "- J_z2*x1 +",
           (*PHYSICS, "tests/test_mutants_killed.py::"
            "test_p_theta_equals_the_independent_kinematics_off_the_right_angle"),
           anchor="def p_theta(y, p):", numba=True, what="sign of J_z2 phi_dot cos(a) in p_theta"),
    Mutant("mass-matrix-b", EQ, "b = J_z2*cos_alpha + cos_alpha*x1 + x6",
           "b = J_z2*cos_alpha + cos_alpha*x1 - x6", (*PHYSICS, *VALIDATORS),
           anchor="def mass_matrix(phi, p):", numba=True,
           what="sign of M12's L1 M2 xi2 cos(phi) in mass_matrix"),
    # ---------------------------------------------------------------- DOP853
    Mutant("tableau-7th-decimal", "integrate/_dop853_tableau.py",
           "A[4, 3] = 9.24834003261792003115737966543e-1",
           "A[4, 3] = 9.24834103261792003115737966543e-1", KERNELS,
           what="a tableau coefficient off in the 7th decimal (the tableau module)"),
    Mutant("generated-coefficient", "integrate/dop853.py", "+ 0.924834003261792 * K[3, j]",
           "+ 0.924834103261792 * K[3, j]", KERNELS, numba=True,
           what="the same coefficient in the generated kernel only"),
    Mutant("generated-error-weight", "integrate/dop853.py", "0.01312004499419488",
           "0.01312005499419488", KERNELS, numba=True,
           what="a weight of the 5th-order error estimate off in the 7th digit"),
    Mutant("dense-top-term", "integrate/_common.py", "for i in range(7):",
           "for i in range(6):", KERNELS, numba=True,
           what="the top term of the 7th-order dense output dropped"),
    Mutant("dense-F2", "integrate/dop853.py", "F[2, j] = 2.0 * dy - hh * (f_new[j] + f[j])",
           "F[2, j] = 2.0 * dy - hh * (f_new[j] + 1.0000001 * f[j])", KERNELS, numba=True,
           what="a dense-output coefficient 1e-7 off"),
    Mutant("hermite-h10", "integrate/_common.py", "h10 = x * (1.0 - x) ** 2",
           "h10 = x * (1.0 - x)", (*KERNELS, "tests/test_midpoint.py"), numba=True,
           what="cubic Hermite (RK4, midpoint samples) wrong"),
    # ---------------------------------------------------------------- other kernels
    Mutant("rk4-weight", "integrate/rk4.py",
           "y1[j] = y[j] + h / 6.0 * (f[j] + 2.0 * (k2[j] + k3[j]) + k4[j])",
           "y1[j] = y[j] + h / 6.0 * (f[j] + 2.0 * (k2[j] + k3[j]) + 1.000001 * k4[j])",
           KERNELS, numba=True, what="an RK4 weight 1e-6 off"),
    Mutant("rk4-stage-time", "integrate/rk4.py", "rhs(t + 0.5 * h, tmp, p, k3)",
           "rhs(t + 0.25 * h, tmp, p, k3)", ("tests/test_mutants_killed.py::"
                                             "test_rk4_evaluates_its_stages_at_their_times",
                                             "tests/test_integrate.py", "tests/test_forces.py",
                                             *KERNELS), numba=True,
           what="RK4's third stage at the wrong time (seen by time-dependent systems)"),
    Mutant("midpoint-half", "integrate/midpoint.py", "half = 0.5 * h", "half = 0.5000001 * h",
           ("tests/test_midpoint.py",), numba=True,
           what="the implicit midpoint's half step 2e-7 off"),
    Mutant("event-direction", "integrate/_common.py", "return g1 <= 0.0 and direction <= 0",
           "return g1 <= 0.0 and direction < 0",
           ("tests/test_integrate.py",), numba=True,
           what="events of direction 0 miss falling zeros"),
    Mutant("event-illinois", "integrate/_common.py", "fa *= 0.5", "fa *= 1.0",
           ("tests/test_integrate.py",), numba=True,
           what="Illinois step dropped: regula falsi (slower; same roots?)"),
    # ---------------------------------------------------------------- writers
    Mutant("csv-dropped-row", "io/stream.py", "for row in block.tolist())",
           "for row in block.tolist()[:-1])", WRITERS, what="the last row of each CSV block lost"),
    Mutant("runs-swapped-columns", "io/runs.py", "**{n: chunk.y[:, i] for i, n in",
           "**{n: chunk.y[:, (1, 0, 2, 3)[i]] for i, n in", WRITERS,
           what="theta and phi swapped in the streamed CSV/NetCDF"),
    Mutant("runs-energy-in-p-theta", "io/runs.py", '"p_theta": chunk.p_theta,',
           '"p_theta": chunk.energy,', WRITERS,
           what="the energy written into the p_theta column (the audit's survivor)"),
    Mutant("traj-energy-in-p-theta", "simulation/trajectory.py",
           'cols["p_theta"] = self.p_theta', 'cols["p_theta"] = self.energy', WRITERS,
           what="Trajectory.columns() puts the energy under p_theta"),
    Mutant("netcdf-scaled", "io/stream.py",
           "self._vars[c][self.rows:self.rows + m] = np.asarray(data[c], dtype=np.float64)",
           "self._vars[c][self.rows:self.rows + m] = np.asarray(data[c], dtype=np.float32)",
           WRITERS, what="NetCDF values rounded to single precision"),
    # ---------------------------------------------------------------- validators
    Mutant("mass-nonpositive", "model/params.py", "if m is not None and m <= 0:",
           "if m is not None and m < 0:", VALIDATORS, what="a zero mass accepted"),
    Mutant("com-beyond-rod", "model/params.py", "not 0 <= c <= L", "not 0 <= c <= 2 * L",
           VALIDATORS, what="a centre of mass beyond the rod's end accepted"),
    Mutant("triangle-rtol", "model/params.py", "if a + b < cc * (1 - TRIANGLE_RTOL):",
           "if a + b < cc * (1 - 1e-3):", VALIDATORS,
           what="the triangle inequality of the moments loosened to 1e-3"),
    Mutant("triangle-off", "model/params.py", "if rigid and min(jx, jy, jz) >= 0:",
           "if False and rigid and min(jx, jy, jz) >= 0:", VALIDATORS,
           what="the triangle inequality not checked at all"),
    Mutant("singular-rtol", "model/params.py", "if not rel > SINGULAR_RTOL:",
           "if not rel > -1.0:", VALIDATORS, what="a singular mass matrix accepted"),
    Mutant("negative-g", "model/params.py", "if gv is not None and gv < 0:",
           "if gv is not None and gv < -1.0:", VALIDATORS, what="g = -0.5 accepted"),
    Mutant("angle-range", "model/params.py", "not 0 <= v <= math.pi",
           "not 0 <= v <= 2 * math.pi", VALIDATORS, what="tilt / axis_angle up to 2 pi accepted"),
    # ---------------------------------------------------------------- config defaults
    Mutant("default-g", "io/config.py", '"g": 9.81,', '"g": 9.80665,', CONFIG,
           what="the default g changed"),
    Mutant("default-axis-angle", "io/config.py", '"axis_angle": 90.0}', '"axis_angle": 89.0}',
           CONFIG, what="the default axis angle changed"),
    Mutant("default-com", "model/params.py", "return L / 2.0 if", "return L / 3.0 if", CONFIG,
           what="the default centre of mass (half the length) changed"),
    Mutant("default-moment", "io/config.py", "j = mass * length * length / 12.0",
           "j = mass * length * length / 3.0", CONFIG,
           what="the default moment about the centre (m L^2/12) changed"),
    Mutant("default-initial", "io/config.py", "INITIAL_DEFAULT = 0.0", "INITIAL_DEFAULT = 1e-9",
           CONFIG, what="an omitted initial value is not 0"),
)


def _tree(worktree: bool) -> Path:
    tmp = Path(tempfile.mkdtemp(prefix="mutate-"))
    if worktree:
        files = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard"],
                               check=True, capture_output=True, text=True).stdout.split()
        for name in files:
            if (ROOT / name).is_file():
                (tmp / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(ROOT / name, tmp / name)
    else:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", "HEAD"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive, check=True)
    return tmp


def _env(tree: Path, cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree / "src") + os.pathsep + str(tree / "tests")
    env["NUMBA_CACHE_DIR"] = str(cache)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.pop("CI", None)  # the mutants' runs are not CI: the suite's CI-only checks stay off
    return env


def _pytest(tree: Path, cache: Path, args: tuple[str, ...], timeout: float
            ) -> tuple[str, str, float]:
    """Return (outcome, first failing test or reason, seconds)."""
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-m", "not slow and not mujoco",
           "-p", "no:cacheprovider", "--no-header", "-o", "addopts=-ra --strict-markers",
           *[a for a in args if (tree / a.split("::")[0]).exists()]]
    start = time.monotonic()
    try:
        proc = subprocess.run(cmd, cwd=tree, env=_env(tree, cache), capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "killed", f"timeout after {timeout:.0f} s", time.monotonic() - start
    took = time.monotonic() - start
    out = proc.stdout + proc.stderr
    if proc.returncode == 0:
        return "passed", "", took
    if proc.returncode == 5:
        return "no tests", "no test selected", took
    first = re.search(r"^(FAILED|ERROR) (\S+)", out, re.M)
    return "killed", first.group(2) if first else f"exit {proc.returncode}", took


def _failing(tree: Path, cache: Path, ids: tuple[str, ...], timeout: float) -> set[str]:
    """The tests among ``ids`` that fail on the unmutated tree."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--no-header",
           "-o", "addopts=-ra --strict-markers", *ids]
    try:
        proc = subprocess.run(cmd, cwd=tree, env=_env(tree, cache), capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return set(ids)
    return set(re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, re.M))


def _dependents(tree: Path, file: str) -> set[str]:
    """Stems of the package's modules that import ``file`` (a path below the
    package), directly or through other modules (not packages), and its own."""
    src = tree / "src"
    names = {}
    imports: dict[str, set[str]] = {}
    for path in (src / "spatial_pendulum").rglob("*.py"):
        mod = ".".join(path.relative_to(src).with_suffix("").parts)
        names[mod] = path.stem
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                found.add(node.module)
                found.update(f"{node.module}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
        imports[mod] = found
    target = "spatial_pendulum." + file.removesuffix(".py").replace("/", ".")
    closure = {target}
    grew = True
    while grew:
        grew = False
        for mod, found in imports.items():
            # a package's __init__ re-exports names: numba inlines functions, not
            # packages, so the chain goes through modules only
            if mod not in closure and not mod.endswith("__init__") and found & closure:
                closure.add(mod)
                grew = True
    return {names[m] for m in closure if m in names}


def _pruned_cache(tree: Path, warm: Path, file: str) -> Path:
    """A copy of the warm numba cache without the entries that ``file`` may reach."""
    stems = _dependents(tree, file)
    cache = Path(tempfile.mkdtemp(prefix="numba-", dir=tree))
    if warm.exists():
        shutil.copytree(warm, cache, dirs_exist_ok=True,
                        ignore=lambda _, files: [f for f in files
                                                 if f.split(".", 1)[0] in stems])
    return cache


def _apply(path: Path, m: Mutant) -> str | None:
    """Write the mutant into ``path``; return the original text, None if stale."""
    text = path.read_text()
    start = 0
    if m.anchor:
        start = text.find(m.anchor)
        if start < 0:
            return None
    pos = text.find(m.old, start)
    if pos < 0:
        return None
    path.write_text(text[:pos] + m.new + text[pos + len(m.old):])
    stamp = time.time() + 10.0  # a fresh stamp: no bytecode or numba index matches it
    os.utime(path, (stamp, stamp))
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run these mutants only")
    ap.add_argument("--list", action="store_true", help="list the mutants and stop")
    ap.add_argument("--worktree", action="store_true", help="mutate the working tree's copy")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per mutant")
    ap.add_argument("--baseline", action="store_true",
                    help="run all the selected tests unmutated first")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "mutation.md")
    args = ap.parse_args(argv)
    mutants = [m for m in MUTANTS if not args.only or m.name in args.only]
    mutants.sort(key=lambda m: m.numba)  # the cheap ones first (a warm numba cache)
    if args.only and len(mutants) != len(set(args.only)):
        unknown = set(args.only) - {m.name for m in MUTANTS}
        ap.error(f"unknown mutants: {sorted(unknown)}")
    if args.list:
        for m in mutants:
            print(f"{m.name:26} {m.file:32} {m.what}")
        return 0

    tree = _tree(args.worktree)
    warm = tree / "numba-warm"
    rows: list[tuple[str, str, str, str, float]] = []
    try:
        if args.baseline:
            union = tuple(dict.fromkeys(t for m in mutants for t in m.tests))
            outcome, detail, took = _pytest(tree, warm, union, 4 * args.timeout)
            print(f"baseline ({len(union)} test files): {outcome} {detail} ({took:.0f} s)",
                  flush=True)
            if outcome != "passed":
                print("the unmutated tests fail: fix them first", file=sys.stderr)
                return 2
        for m in mutants:
            path = tree / PKG / m.file
            original = _apply(path, m) if path.exists() else None
            if original is None:
                rows.append((m.name, m.file, "stale", "snippet not found", 0.0))
            else:
                try:
                    if m.numba:
                        cache = _pruned_cache(tree, warm, m.file)
                    else:
                        cache = warm
                    outcome, detail, took = _pytest(tree, cache, m.tests, args.timeout)
                    if m.numba:
                        shutil.rmtree(cache, ignore_errors=True)
                finally:
                    path.write_text(original)
                    stamp = time.time() + 20.0
                    os.utime(path, (stamp, stamp))
                result = {"passed": "SURVIVED"}.get(outcome, outcome)
                rows.append((m.name, m.file, result, detail, took))
            r = rows[-1]
            print(f"{r[0]:26} {r[2]:9} {r[3]} ({r[4]:.0f} s)", flush=True)
        killers = sorted({r[3] for r in rows if r[2] == "killed" and "::" in r[3]})
        if killers:  # the killing tests must pass unmutated
            failing = _failing(tree, warm, tuple(killers), 4 * args.timeout)
            rows = [(*r[:2], "invalid", f"{r[3]} fails unmutated", r[4])
                    if r[2] == "killed" and r[3] in failing else r for r in rows]
            print(f"checked the {len(killers)} killing tests unmutated: "
                  f"{len(failing)} fail there", flush=True)
    finally:
        shutil.rmtree(tree, ignore_errors=True)

    table = ["| mutant | file | what | result | by |", "|---|---|---|---|---|"]
    by_name = {m.name: m for m in mutants}
    for name, file, result, detail, _ in rows:
        table.append(f"| {name} | {file} | {by_name[name].what} | {result} | `{detail}` |")
    counts = {k: sum(r[2] == k for r in rows)
              for k in ("killed", "SURVIVED", "stale", "invalid", "no tests")}
    summary = (f"{len(rows)} mutants: {counts['killed']} killed, {counts['SURVIVED']} survived, "
               f"{counts['stale']} stale, {counts['invalid']} invalid, "
               f"{counts['no tests']} without tests")
    text = "\n".join(table) + "\n\n" + summary + "\n"
    print("\n" + text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 1 if counts["SURVIVED"] or counts["invalid"] else 0


if __name__ == "__main__":
    sys.exit(main())
