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


@pytest.mark.parametrize("status", sorted(__import__(
    "spatial_pendulum.integrate.signatures", fromlist=["MESSAGES"]).MESSAGES))
def test_success_means_the_same_on_solution_and_trajectory(seed_params, status):
    """SciPy's ``solve_ivp``: success is status >= 0, a terminal event (1) included;
    Trajectory.success said False for a terminal event, Solution.success True."""
    import numpy as np

    from spatial_pendulum.integrate import DOP853, Solution
    from spatial_pendulum.simulation.simulate import Stream

    t, y = np.zeros(1), np.zeros((1, 4))
    sol = Solution(t=t, y=y, status=status, message="", stats={}, t_final=0.0,
                   y_final=np.zeros(4), events=(), solver=DOP853())
    traj = spatial_pendulum.Trajectory(t=t, y=y, energy=np.zeros(1), p_theta=np.zeros(1),
                                       status=status, message="", method="dop853", nfev=0,
                                       nsteps=0, nrejected=0, params=seed_params)
    stream = Stream.__new__(Stream)
    stream.status = status
    assert sol.success is traj.success is stream.success is (status >= 0)


def test_a_terminal_event_is_a_success_of_a_run(seed_params):
    """A real run stopped by a terminal event (phi = 0, released at 1 rad): its
    Solution and the Trajectory of it agree."""
    import numba as nb
    import numpy as np

    from spatial_pendulum.integrate import DOP853, EVENT_SIGNATURE, Event, solve
    from spatial_pendulum.integrate.signatures import TERMINATED

    @nb.njit(EVENT_SIGNATURE)
    def phi(t, y, p):
        return y[1]

    sol = solve(spatial_pendulum.Model(seed_params).system(), DOP853(), [0, 1, 0, 0], 5.0,
                saveat=np.linspace(0, 5, 51), events=[Event(phi, terminal=True)])
    assert sol.status == TERMINATED and sol.success and sol.t_final < 5.0
    traj = spatial_pendulum.Trajectory(
        t=np.array(sol.t), y=np.array(sol.y), energy=np.zeros(sol.t.size),
        p_theta=np.zeros(sol.t.size), status=sol.status, message=sol.message,
        method="dop853", nfev=0, nsteps=0, nrejected=0, params=seed_params)
    assert traj.success
