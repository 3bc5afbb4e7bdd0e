"""The energy and p_theta kernel with both functions inlined (model.kernels).

``evaluate_invariants`` (what simulate, stream and the writers report) must give the
bits of the path it replaced: ``integrate.evaluate.evaluate_pair`` calling the
compiled ``energy`` and ``p_theta`` by address.
"""

from __future__ import annotations

import numpy as np
import pytest

from spatial_pendulum.integrate.evaluate import evaluate_pair
from spatial_pendulum.integrate.signatures import SCALAR_SIGNATURE, addressed
from spatial_pendulum.io.cases import PRESETS
from spatial_pendulum.model.compiled import Model, energy, evaluate_invariants, p_theta


def _old_path(Y: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    E, P = np.empty(Y.shape[0]), np.empty(Y.shape[0])
    evaluate_pair(addressed(energy, SCALAR_SIGNATURE), addressed(p_theta, SCALAR_SIGNATURE),
                  Y, p, E, P)
    return E, P


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_invariants_kernel_gives_the_bits_of_evaluate_pair(preset: str) -> None:
    model = Model(PRESETS[preset].config().params)
    rng = np.random.default_rng(15)
    # angles over several turns, rates up to 50 rad/s, and a few exact values
    Y = np.concatenate([
        rng.uniform([-20, -20, -50, -50], [20, 20, 50, 50], size=(2000, 4)),
        np.array([[0.0, 0.0, 0.0, 0.0], [-0.0, np.pi, 0.0, -0.0], [1e-300, -1e-300, 1e300,
                                                                     0.0]]),
    ])
    E, P = evaluate_invariants(Y, model.p)
    E0, P0 = _old_path(Y, model.p)
    assert np.array_equal(E, E0, equal_nan=True)
    assert np.array_equal(P, P0, equal_nan=True)
    assert np.isfinite(E[:2000]).all()  # the random states exercise the arithmetic


def test_invariants_of_no_rows_and_refusals() -> None:
    p = Model(PRESETS["seed"].config().params).p
    E, P = evaluate_invariants(np.empty((0, 4)), p)
    assert E.shape == P.shape == (0,)
    with pytest.raises(TypeError, match="C-contiguous float64"):
        evaluate_invariants(np.zeros((4, 3)).T, p)
    # a wrong width or parameter vector would be read out of bounds by the kernel
    with pytest.raises(TypeError, match=r"shape \(n, 4\), got shape \(3, 2\)"):
        evaluate_invariants(np.zeros((3, 2)), p)
    with pytest.raises(TypeError, match=r"^p must be the model's parameter vector \(14 "
                                        r"numbers\), got shape \(3,\)$"):
        evaluate_invariants(np.zeros((3, 4)), p[:3])
