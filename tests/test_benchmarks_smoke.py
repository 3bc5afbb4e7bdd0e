"""Smoke test of ``benchmarks/run.py --quick``: it runs end to end and writes every
result key. No timing is asserted here (figures are reported by benchmarks/, never
tested); what is asserted are the premises of the comparisons."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "benchmarks" / "run.py"

#: Top-level keys of the results JSON (benchmarks/run.py: RESULT_KEYS).
KEYS = ("meta", "machine", "rk4", "rk4_diagnosis", "dop853", "cli", "paper", "version",
        "summary")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None,
                    reason="gcc not found: the C baseline of the benchmarks cannot be built")
def test_quick_benchmark_run_writes_all_results(tmp_path: Path) -> None:
    out = tmp_path / "results.json"
    proc = subprocess.run([sys.executable, str(RUN), "--quick", "--json", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    res = json.loads(out.read_text())
    assert set(KEYS) <= set(res), set(KEYS) - set(res)
    for key in ("rk4", "dop853", "cli", "paper", "version"):
        assert "meets_target" in res[key], key
    for key in ("package_ns_per_step", "c_ns_per_step", "ratio"):
        assert res["rk4"][key] > 0, key
    assert res["machine"]["nproc"] >= 1 and res["machine"]["cpu_model"]

    # The C baseline integrates the same generated equations with the same RK4
    # arithmetic, so both end in the same state up to rounding: 1e5 steps (--quick) of
    # a few 1e-16 each, amplified by at most a modest Lyapunov growth over 1 s, stay far
    # below 1e-9 (measured: bit-identical, 0.0).
    assert res["rk4"]["final_state_max_abs_diff_vs_c"] < 1e-9
    assert res["cli"]["final_state_max_abs_diff_vs_c"] < 1e-9

    # The speed comparison with scipy is at the same accuracy: the package's DOP853
    # takes scipy's step sequence, so the two errors against the tight reference agree
    # to rounding (measured: 2.1987e-10 vs 2.1975e-10 over 10 s); a factor 2 either way
    # would mean different methods. The reference (DOP853 at the smallest rtol allowed)
    # must be well below both: its distance to a run at 10x its tolerance, an upper
    # estimate of its error, is measured at 1/8 of the compared errors over 1 s
    # (--quick) and 1/18 over 10 s; 1/5 leaves room for rounding differences.
    dop = res["dop853"]
    e_pkg = dop["package"]["max_abs_error_vs_reference"]
    for name in ("scipy_python_rhs", "scipy_model_acceleration", "scipy_compiled_rhs"):
        assert 0.5 < dop[name]["max_abs_error_vs_reference"] / e_pkg < 2.0, name
    assert dop["reference"]["self_error_bound"] < e_pkg / 5
