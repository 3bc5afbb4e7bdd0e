"""ParamsBatch: PendulumParams' checks done on arrays.

The independent source of every expectation is the scalar constructor
:class:`PendulumParams` (its Python loop over 720 points of det M, its messages) on
the same values: a batch must refuse exactly the sets it refuses, with its message
and the index of the first bad set, and accept the others with the same vectors.
"""

import math

import numpy as np
import pytest

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.model.params import (
    BATCH_FIELDS,
    Body1,
    Body2,
    ParamsBatch,
    PendulumParams,
)

#: A valid parameter set, as the keyword arguments of ParamsBatch.
GOOD = {
    "body1_mass": 0.7, "body1_length": 0.45, "body1_com": 0.2, "body1_inertia_z": 0.013,
    "body2_mass": 0.3, "body2_length": 0.6, "body2_com": 0.35,
    "body2_inertia": [0.002, 0.011, 0.012], "g": 9.81, "tilt": 0.4, "axis_angle": 1.2,
    "inertia_model": "full",
}


def scalar(v):
    """PendulumParams of one set given as ParamsBatch keywords (scalars)."""
    return PendulumParams(
        Body1(v["body1_mass"], v["body1_length"], v["body1_com"], v["body1_inertia_z"]),
        Body2(v["body2_mass"], v["body2_length"], v["body2_com"], v["body2_inertia"]),
        g=v["g"], tilt=v["tilt"], axis_angle=v["axis_angle"],
        inertia_model=v["inertia_model"])


#: Invalid sets: the changes to GOOD. Every check of PendulumParams, the det M
#: checks (singular, overflow, underflow) included, and several problems at once.
BAD = [
    {"body1_mass": -1.0}, {"body1_mass": 0.0}, {"body1_mass": math.nan},
    {"body1_mass": math.inf}, {"body1_mass": True}, {"body1_mass": "1"},
    {"body1_mass": None}, {"body1_mass": 10**400},
    {"body1_length": 0.0}, {"body1_length": -2.0}, {"body1_com": -0.1},
    {"body1_com": 0.5}, {"body1_inertia_z": -1e-3},
    {"body2_mass": -0.3}, {"body2_length": 0.0}, {"body2_com": 0.61},
    {"body2_inertia": [-1e-3, 0.011, 0.012]}, {"body2_inertia": [0.0, math.nan, 0.012]},
    {"body2_inertia": [0.0, 0.0, 0.012]},  # breaks the triangle inequality (full model)
    {"body2_inertia": [0.0, 0.011, True]},
    {"g": -9.81}, {"g": math.inf}, {"tilt": -0.1}, {"tilt": 3.2}, {"axis_angle": 4.0},
    {"axis_angle": math.nan}, {"inertia_model": "rigid"},
    {"body1_mass": -1.0, "body2_length": 0.0, "tilt": 7.0},  # three problems
    # det M(phi) singular: no moment of body 2 about its joint
    {"body2_com": 0.0, "body2_inertia": [0.0, 0.0, 0.0]},
    # det M out of the floating-point range: underflow, overflow
    {"body1_mass": 1e-300, "body2_mass": 1e-300, "body1_inertia_z": 0.0,
     "body2_inertia": [0.0, 0.0, 0.0]},
    {"body1_length": 1e200, "body1_com": 1e199, "body2_length": 1e200, "body2_com": 1e199},
]


def _with(value_sets, index_of_bad=None):
    """ParamsBatch keywords of several sets: lists of the values of every set."""
    keys = GOOD.keys()
    return {k: [v[k] for v in value_sets] for k in keys}


@pytest.mark.parametrize("change", BAD, ids=[str(sorted(c)) for c in BAD])
def test_refused_exactly_as_the_scalar_constructor(change):
    bad = {**GOOD, **change}
    with pytest.raises(ParameterError) as scalar_err:
        scalar(bad)
    sets = [GOOD, GOOD, bad, GOOD]
    with pytest.raises(ParameterError) as batch_err:
        ParamsBatch(**_with(sets))
    assert str(batch_err.value) == f"parameter set 2 (of 4): {scalar_err.value}"
    assert "\n" not in str(batch_err.value)


def test_first_bad_set_is_named():
    """Sets 1 (det M singular) and 3 (a negative mass) are bad: set 1 is reported,
    as a loop of PendulumParams over the sets would."""
    singular = {**GOOD, "body2_com": 0.0, "body2_inertia": [0.0, 0.0, 0.0]}
    negative = {**GOOD, "body1_mass": -1.0}
    with pytest.raises(ParameterError) as scalar_err:
        scalar(singular)
    with pytest.raises(ParameterError) as batch_err:
        ParamsBatch(**_with([GOOD, singular, GOOD, negative]))
    assert str(batch_err.value) == f"parameter set 1 (of 4): {scalar_err.value}"


def test_a_bad_scalar_is_bad_for_every_set():
    kw = _with([GOOD, GOOD, GOOD])
    kw["g"] = -1.0
    with pytest.raises(ParameterError) as scalar_err:
        scalar({**GOOD, "g": -1.0})
    with pytest.raises(ParameterError) as batch_err:
        ParamsBatch(**kw)
    assert str(batch_err.value) == f"parameter set 0 (of 3): {scalar_err.value}"


def test_numpy_arrays_as_input(rng):
    """Arrays of any numeric dtype; a bool array is refused as the scalar refuses True."""
    n = 5
    kw = {k: np.full(n, v) for k, v in GOOD.items()
          if k not in ("body2_inertia", "inertia_model")}
    kw["body2_inertia"] = np.tile(GOOD["body2_inertia"], (n, 1))
    b = ParamsBatch(**kw)
    assert np.array_equal(b.matrix, np.tile(scalar(GOOD).vector, (n, 1)))
    kw["body1_mass"] = np.ones(n, dtype=bool)
    with pytest.raises(ParameterError, match=r"^parameter set 0 \(of 5\): body1.mass must be a "
                                             r"real number, got True \(bool\)$"):
        ParamsBatch(**kw)
    kw["body1_mass"] = np.ones(n, dtype=np.int32)
    assert ParamsBatch(**kw)[0].body1.mass == 1.0


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"g": [9.81, 9.81]}, r"^model.g must have one entry per parameter set \(3, as "
                          r"body1.mass\) or one, got 2$"),
    ({"tilt": []}, r"^model.tilt must have at least one entry, got none$"),
    ({"body2_inertia": [[0.0, 0.1]] * 3}, r"^body2.inertia must have 3 entries"),
    ({"body2_inertia": np.zeros((3, 2))}, r"^body2.inertia must have shape \(3,\) or"),
    ({"body2_inertia": 0.1}, r"^body2.inertia must be a list of 3 numbers"),
    ({"body1_com": np.zeros((3, 1))}, r"^body1.com must be a number or a 1-D array"),
])
def test_shapes_refused_in_one_line(kwargs, message):
    kw = {**GOOD, "body1_mass": [0.7, 0.8, 0.9], **kwargs}
    with pytest.raises(ParameterError, match=message):
        ParamsBatch(**kw)


def test_matrix_and_sets_equal_the_scalar_constructor(rng):
    """Random valid sets (both inertia models, tilts and axis angles over [0, pi]):
    the matrix is the stack of PendulumParams.vector, bit for bit, and every set is
    the PendulumParams of its values."""
    n = 60
    sets = []
    for i in range(n):
        L1 = rng.uniform(0.1, 2.0)
        L2 = rng.uniform(0.1, 2.0)
        jy = rng.uniform(0.0, 0.1)
        sets.append({
            "body1_mass": rng.uniform(0.1, 3.0), "body1_length": L1,
            "body1_com": rng.uniform(0.0, L1), "body1_inertia_z": rng.uniform(0.0, 0.1),
            "body2_mass": rng.uniform(0.1, 3.0), "body2_length": L2,
            "body2_com": rng.uniform(0.05, L2),
            "body2_inertia": [rng.uniform(0.0, jy), jy, jy],
            "g": rng.uniform(0.0, 20.0), "tilt": rng.uniform(0.0, math.pi),
            "axis_angle": rng.uniform(0.0, math.pi),
            "inertia_model": "paper" if i % 3 == 0 else "full",
        })
    sets[0]["tilt"] = 0.0
    sets[1]["tilt"] = math.pi
    sets[2]["axis_angle"] = 0.0
    batch = ParamsBatch(**_with(sets))
    expected = [scalar(v) for v in sets]
    assert len(batch) == n
    assert np.array_equal(batch.matrix, np.array([p.vector for p in expected]))
    assert all(batch[i] == expected[i] for i in range(n))
    assert [p.vector for p in batch] == [p.vector for p in expected]
    assert np.array_equal(ParamsBatch.from_params(expected).matrix, batch.matrix)
    assert batch.columns["tilt"].tolist() == [v["tilt"] for v in sets]
    assert set(batch.columns) == {*BATCH_FIELDS, "inertia_model"}
    sub = batch[10:20]
    assert np.array_equal(sub.matrix, batch.matrix[10:20]) and sub[0] == expected[10]


def test_uniform_rods_as_the_scalar_constructor():
    masses = [0.5, 1.0, 2.0]
    b = ParamsBatch.uniform_rods(mass1=1.0, length1=[0.5, 1.0, 1.5], mass2=masses,
                                 length2=1.0, tilt=0.3, inertia_model="paper")
    for i, (m, L) in enumerate(zip(masses, [0.5, 1.0, 1.5], strict=True)):
        p = PendulumParams.uniform_rods(mass1=1.0, length1=L, mass2=m, length2=1.0, tilt=0.3,
                                        inertia_model="paper")
        assert b[i] == p and b[i].vector == p.vector
    with pytest.raises(ParameterError, match=r"^parameter set 1 \(of 2\): body2.mass must "
                                             r"be > 0 kg, got -1.0$"):
        ParamsBatch.uniform_rods(mass1=1.0, length1=1.0, mass2=[1.0, -1.0], length2=1.0)


def test_immutable_and_read_only():
    b = PendulumParams.batch(**_with([GOOD, GOOD]))
    assert isinstance(b, ParamsBatch)
    with pytest.raises(AttributeError, match="immutable"):
        b._matrix = None
    with pytest.raises(ValueError, match="read-only"):
        b.matrix[0, 0] = 2.0
    with pytest.raises(ValueError, match="read-only"):
        b.columns["g"][0] = 1.0
    with pytest.raises(TypeError):
        b.columns["g"] = np.zeros(2)  # a read-only mapping
    with pytest.raises(IndexError, match="parameter set 2 out of range for 2"):
        b[2]
