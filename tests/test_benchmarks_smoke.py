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

    # The C baseline (rk4_compact.c, hand-written) integrates the same equations in
    # their compact form with the same RK4 arithmetic, so both end in the same state up
    # to rounding: 1e5 steps (--quick) of a few 1e-16 each, amplified by at most a
    # modest Lyapunov growth over 1 s, stay far below 1e-9 (measured: 1.8e-15, and
    # 1.3e-14 after the CLI's 1e6 steps).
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


BATCH = ROOT / "benchmarks" / "batch.py"
#: Top-level keys of the batch results JSON (benchmarks/batch.py: RESULT_KEYS).
BATCH_KEYS = ("meta", "machine", "rk4", "users", "dop853", "memory", "summary")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None,
                    reason="gcc not found: the C baseline of the benchmarks cannot be built")
def test_quick_batch_benchmark_run_writes_all_results(tmp_path: Path) -> None:
    out = tmp_path / "batch.json"
    proc = subprocess.run([sys.executable, str(BATCH), "--quick", "--json", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    res = json.loads(out.read_text())
    assert set(BATCH_KEYS) <= set(res), set(BATCH_KEYS) - set(res)
    rk4 = res["rk4"]
    for key in ("c@2", "c@1", "c_per_params@2", "c_fast_math@2", "numba_prange@2",
                "simulate_batch@2", "simulate_batch@1", "simulate_batch_per_params@2"):
        assert rk4["rate"][key] > 0, key
    for key in ("ratio", "scaling"):
        assert rk4[key] > 0, key

    # The premise of the comparison: the C program integrates the same problem. Its
    # right-hand side is the package's generated one translated operation by operation
    # (same order, libm's sin/cos, no FMA contraction), so its final states equal
    # simulate's to the bit (measured 0.0, shared and per-trajectory parameters);
    # 1e-12 relative is the "to rounding" allowance: a few ulp per step over
    # the 200 steps of --quick stay below 1e-13.
    ch = rk4["checks"]
    assert ch["c_vs_simulate_max_rel_diff"] < 1e-12
    assert ch["c_per_params_vs_simulate_max_rel_diff"] < 1e-12
    assert ch["params_batch_rows_equal_pendulum_params"]
    # every other implementation does the same work (measured: 0.0 for numba and
    # simulate_batch; 3e-16 for the fast-math and libmvec builds, whose sin/cos
    # differ from libm's by a few ulp)
    for key in ("simulate_batch@2", "simulate_batch@1", "simulate_batch_per_params@2",
                "numba_prange@2", "numba_soa_blocks@2", "c_fast_math@2", "c_libmvec@2"):
        assert ch[f"{key}_vs_c_max_rel_diff"] < 1e-12, key
    # the numpy and JAX versions (numpy's and XLA's own sin/cos; measured 0.0 and
    # 2e-19 over 20 steps)
    users = res["users"]
    assert users["numpy"]["vs_simulate_max_rel_diff"] < 1e-12
    jax = users["jax"]
    assert "rate" in jax or jax["status"].startswith(("not installed", "does not import")), jax
    if "rate" in jax:
        assert jax["vs_simulate_max_rel_diff"] < 1e-12

    # The adaptive comparison is of the same runs: each trajectory of simulate_batch
    # is simulate's to the bit (the package's contract).
    dop = res["dop853"]
    assert dop["batch_vs_serial_bit_identical"], dop["batch_vs_serial_max_abs_diff"]
    assert dop["speedup"] > 0

    # Memory: the Dataset holds the predicted n * samples * 6 float64 plus the
    # per-trajectory variables and coordinates, and the process grew while it ran.
    mem = res["memory"]
    assert mem["dataset_nbytes"] >= mem["predicted_bytes"]
    assert mem["peak_rss_bytes"] >= mem["rss_before_bytes"]
