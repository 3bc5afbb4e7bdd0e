"""spatial-pendulum: dynamics of two-joint (spatial, Furuta-type) pendulums.

The public API is re-exported here and imported lazily, so that ``import
spatial_pendulum`` (and ``spatial-pendulum --version``) stays fast.

>>> import spatial_pendulum as sp
>>> params = sp.PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
>>> run = sp.simulate(params, [0.0, 1.0471975511965976, 0.0, 0.0], 1.0, rtol=1e-12, atol=1e-12)
>>> run.success, abs(run.energy_drift) < 1e-10
(True, True)
"""

from importlib import import_module
from typing import Any

from spatial_pendulum import _cache
from spatial_pendulum._version import __version__

# numba's cache folder, chosen before any submodule imports numba (docs/errors.md,
# "A read-only installation"): a read-only install falls back to a writable
# folder, or runs uncached, instead of failing.
_cache.configure()

_EXPORTS = {
    "Body1": "spatial_pendulum.model.params",
    "Body2": "spatial_pendulum.model.params",
    "PendulumParams": "spatial_pendulum.model.params",
    "ParamsBatch": "spatial_pendulum.model.params",
    "Model": "spatial_pendulum.model.compiled",
    "Forces": "spatial_pendulum.model.forces",
    "Friction": "spatial_pendulum.model.forces",
    "Torque": "spatial_pendulum.model.forces",
    "Trajectory": "spatial_pendulum.simulation.trajectory",
    "simulate": "spatial_pendulum.simulation.simulate",
    "simulate_batch": "spatial_pendulum.simulation.batch",
    "load_config": "spatial_pendulum.io.config",
    "RunConfig": "spatial_pendulum.io.config",
    "ParameterError": "spatial_pendulum.errors",
    "ConfigError": "spatial_pendulum.errors",
    "SolverError": "spatial_pendulum.errors",
}

__all__ = ["__version__", *sorted(_EXPORTS)]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'spatial_pendulum' has no attribute {name!r}")


def __dir__() -> list[str]:
    return list(__all__)
