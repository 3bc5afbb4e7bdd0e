"""Chaos maps (spatial_pendulum.chaos.chaos_map): the parallel map gives the values of
serial calls, point by point and bit for bit, with the grid's coordinates, NaN and the
reason where a point fails, progress reports, and a NetCDF round trip."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
import xarray as xr

from spatial_pendulum import integrate as I
from spatial_pendulum.chaos import chaos_map, largest_exponent, lyapunov_spectrum
from spatial_pendulum.errors import SolverError
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams

TILTS = np.array([0.0, 45.0, 90.0])  # degrees: the seed's vertical axis to horizontal
PHI0 = np.array([1.0, 2.5])  # rad: rod 2 released from rest
T_TOTAL = 10.0


def spatial(tilt_deg: float, phi0: float):
    """Module level, so that the worker processes can import it."""
    params = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                         tilt=math.radians(tilt_deg))
    return Model(params).system(), [0.0, phi0, 0.0, 0.0]


@numba.njit(I.RHS_SIGNATURE, error_model="numpy")
def _blowup(t, y, p, out):
    out[0] = p[0] * y[0] * y[0]


@numba.njit(I.JAC_SIGNATURE, error_model="numpy")
def _blowup_jac(t, y, p, J):
    J[0, 0] = 2.0 * p[0] * y[0]


def blowup(a: float, y0: float):
    """y' = a y^2 from y0: blows up at t = 1 / (a y0) where a y0 > 0."""
    return I.System(_blowup, 1, [a], jac=_blowup_jac), [y0]


@pytest.fixture(scope="module")
def serial():
    return np.array([[largest_exponent(*spatial(t, p), t_total=T_TOTAL) for t in TILTS]
                     for p in PHI0])


def test_parallel_map_equals_serial_calls(serial):
    calls = []
    ds = chaos_map(spatial, TILTS, PHI0, t_total=T_TOTAL, x_name="tilt", y_name="phi0",
                   workers=2, chunk=2, progress=lambda done, total: calls.append((done, total)))
    assert ds["lambda_max"].dims == ("phi0", "tilt")
    np.testing.assert_array_equal(ds["tilt"].values, TILTS)
    np.testing.assert_array_equal(ds["phi0"].values, PHI0)
    # the same computation in another process: the same bits
    np.testing.assert_array_equal(ds["lambda_max"].values, serial)
    assert (ds["failure"].values == "").all()
    assert ds["lambda_max"].attrs["units"] == "1/s"
    assert ds.attrs["t_total"] == T_TOTAL and ds.attrs["solver"] == "dop853"
    # progress: increasing, every chunk of 2 points, ending on (total, total)
    assert [d for d, _ in calls] == [2, 4, 6] and {t for _, t in calls} == {6}


def test_serial_map_and_the_spectrum(serial):
    ds = chaos_map(spatial, TILTS, PHI0, t_total=T_TOTAL, workers=1)
    assert ds["lambda_max"].dims == ("y", "x")
    np.testing.assert_array_equal(ds["lambda_max"].values, serial)
    # a map point is the spectrum's largest exponent with one tangent vector (the
    # same logs, summed in another order: to rounding)
    spec = lyapunov_spectrum(*spatial(TILTS[1], PHI0[0]), t_total=T_TOTAL, k=1)
    # measured relative difference 2.2e-16 (one ulp), bound 1e-12; abs=0 as the default
    # abs 1e-12 would be 5x the relative bound on lambda ~ 0.19
    assert serial[0, 1] == pytest.approx(spec.exponents[0], rel=1e-12, abs=0)


def test_map_writes_netcdf_with_its_coordinates(tmp_path, serial):
    ds = chaos_map(spatial, TILTS, PHI0, t_total=T_TOTAL, x_name="tilt", y_name="phi0",
                   workers=1)
    path = tmp_path / "map.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        np.testing.assert_array_equal(back["lambda_max"].values, serial)
        np.testing.assert_array_equal(back["tilt"].values, TILTS)
        assert back.attrs["solver"] == "dop853"


def test_a_failing_point_is_nan_with_its_reason():
    # a y0 = 1 blows up at t = 1 < t_total = 2; a = -1 decays like 1 / (1 + t)
    ds = chaos_map(blowup, [-1.0, 1.0], [1.0], t_total=2.0, workers=1)
    lam = ds["lambda_max"].values
    assert math.isnan(lam[0, 1]) and "failed" in ds["failure"].values[0, 1]
    # y' = -y^2: the tangent decays like (1 + t)^-2, lambda = -2 log(3) / 2
    # measured relative error 1.8e-11, bound 1e-6 (margin ~5e4x)
    assert lam[0, 0] == pytest.approx(-math.log(3.0), rel=1e-6, abs=0)
    assert ds["failure"].values[0, 0] == ""


def test_bad_map_inputs_are_refused():
    with pytest.raises(SolverError, match="grid_x"):
        chaos_map(spatial, [], PHI0, t_total=1.0)
    with pytest.raises(SolverError, match="workers"):
        chaos_map(spatial, TILTS, PHI0, t_total=1.0, workers=0)
    with pytest.raises(SolverError, match="two different names"):
        chaos_map(spatial, TILTS, PHI0, t_total=1.0, x_name="a", y_name="a")
    with pytest.raises(SolverError, match="mp_context"):
        chaos_map(spatial, TILTS, PHI0, t_total=1.0, mp_context="threads")
    with pytest.raises(SolverError, match="build"):
        chaos_map(lambda x, y: 1.0, [0.0], [0.0], t_total=1.0, workers=1)
