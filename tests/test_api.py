"""The public API is small, explicit and pinned (a change here is a decision)."""

import dataclasses

import pytest

import spatial_pendulum
from spatial_pendulum.model._equations import IDX_M1


def test_public_names():
    assert dir(spatial_pendulum) == [
        "Body1", "Body2", "ConfigError", "Forces", "Friction", "Model", "ParameterError",
        "ParamsBatch", "PendulumParams", "RunConfig", "SolverError", "Torque", "Trajectory",
        "__version__", "load_config", "simulate", "simulate_batch",
    ]
    for name in dir(spatial_pendulum):
        assert getattr(spatial_pendulum, name) is not None


def test_unknown_attribute():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        spatial_pendulum.nope  # noqa: B018


def test_value_objects_are_frozen(seed_params):
    with pytest.raises(dataclasses.FrozenInstanceError):
        seed_params.g = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        seed_params.body1.mass = 2.0
    run = spatial_pendulum.simulate(seed_params, [0, 1, 0, 0], 0.1)
    with pytest.raises(ValueError, match="read-only"):
        run.y[0, 0] = 1.0
    model = spatial_pendulum.Model(seed_params)
    model.p[IDX_M1] = 99.0  # a copy: the model cannot be changed through it
    assert model.p[IDX_M1] == seed_params.body1.mass


def test_trajectory_settings_are_read_only(seed_params):
    run = spatial_pendulum.simulate(seed_params, [0, 1, 0, 0], 0.1, method="rk4", dt=0.01)
    assert run.settings["dt"] == 0.01
    with pytest.raises(TypeError):
        run.settings["dt"] = 1.0  # type: ignore[index]


def test_every_error_of_the_package_is_a_spatial_pendulum_error(seed_params):
    """SolverError, the integration layer's own, is one too (it was a bare ValueError
    subclass: ``except SpatialPendulumError`` missed every bad step or tolerance)."""
    from spatial_pendulum import errors
    from spatial_pendulum.integrate import errors as integrate_errors

    assert errors.SolverError is integrate_errors.SolverError is spatial_pendulum.SolverError
    assert errors.SpatialPendulumError is integrate_errors.SpatialPendulumError
    for cls in (errors.SolverError, errors.ParameterError, errors.ConfigError,
                errors.MissingDependency, errors.RunFailed):
        assert issubclass(cls, errors.SpatialPendulumError), cls
    assert issubclass(errors.SolverError, ValueError)  # as before
    with pytest.raises(errors.SpatialPendulumError, match="t_end must be > 0"):
        spatial_pendulum.simulate(seed_params, [0, 1, 0, 0], -1.0)
    assert errors.USER_ERRORS == (errors.SpatialPendulumError,)
