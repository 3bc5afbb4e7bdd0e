"""Parameter objects: constructors and the inertia models."""

import math

import pytest

from spatial_pendulum.model.params import PendulumParams


def test_uniform_rods_keep_the_rod_moments_under_either_model():
    """A rod's moments are (0, J, J) whatever the model; eq. 7 acts only in the
    dynamics, so the same bodies switch between the models."""
    paper = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=2, length2=0.5,
                                        inertia_model="paper")
    j = 2 * 0.5**2 / 12
    assert paper.body2.inertia == (0.0, j, j)
    assert paper.effective_inertia2 == (0.0, 0.0, j)
    full = paper.with_inertia_model("full")
    assert full.effective_inertia2 == (0.0, j, j)
    assert full.with_inertia_model("paper") == paper


def test_point_masses():
    p = PendulumParams.point_masses(mass1=1, length1=2, mass2=3, length2=4)
    assert p.body1.com == 2 and p.body1.inertia_z == 0
    assert p.body2.com == 4 and p.body2.inertia == (0.0, 0.0, 0.0)


def test_triangle_inequality_only_under_full():
    from spatial_pendulum.errors import ParameterError
    from spatial_pendulum.model.params import Body1, Body2

    b1 = Body1(1.0, 1.0, 0.5, 1 / 12)
    b2 = Body2(1.0, 1.0, 0.5, (0.0, 0.0, 1 / 12))  # eq. 7's moments
    assert PendulumParams(b1, b2, inertia_model="paper").effective_inertia2[2] == 1 / 12
    with pytest.raises(ParameterError, match="triangle inequality"):
        PendulumParams(b1, b2)


def test_angles_in_radians():
    p = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                    tilt=math.pi / 6)
    # cos and sin of the tilt, to an ulp (sin(pi/6) is 0.5 - 5.6e-17 in floating point)
    assert p.vector[10] == pytest.approx(math.cos(math.pi / 6), rel=0, abs=1e-15)
    assert p.vector[11] == pytest.approx(0.5, rel=0, abs=1e-15)
