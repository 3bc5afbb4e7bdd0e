"""The pendulum's own entry points to the continuation of
:mod:`~spatial_pendulum.orbits.continuation`: the families of the normal modes of a
model's stable equilibrium (:func:`normal_mode_families`) and the systems of a
model with one parameter changed, for the continuation in a parameter
(:func:`pendulum_builder`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.integrate import System
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.orbits.continuation import Family, continue_energy
from spatial_pendulum.orbits.shooting import (
    Energy,
    _positive,
    normal_mode_guess,
    periodic_orbit,
)

__all__ = ["normal_mode_families", "pendulum_builder"]


def pendulum_builder(model: Model, parameter: str) -> Callable[[float], tuple[System, Energy]]:
    """``build(value) -> (system, energy)`` of ``model`` with one parameter changed:
    ``"tilt"``, ``"axis_angle"``, ``"g"`` (the fields of PendulumParams) or
    ``"body1.mass"``-style fields of a body, as stored. A body's ``mass`` changes the
    body, not its material: its central moments of inertia (``inertia_z``,
    ``inertia``) scale with the mass, ``J * value / mass`` (a body of the same shape
    and size: a uniform rod of M1 keeps J = M1 L1^2 / 12); its length and centre of
    mass stay. Change an inertia field itself for another shape."""
    import dataclasses

    params = model.params
    names = [f.name for f in dataclasses.fields(params)]
    owner, _, attr = parameter.rpartition(".")
    if owner:
        if owner not in ("body1", "body2") or attr not in \
                [f.name for f in dataclasses.fields(getattr(params, owner))]:
            raise ParameterError(f"parameter must be a field of PendulumParams or of "
                                 f"body1/body2, got {parameter!r}")
    elif attr not in names:
        raise ParameterError(f"parameter must be one of {names} or body1.<field>, "
                             f"body2.<field>, got {parameter!r}")

    def build(value: float) -> tuple[System, Energy]:
        changes: dict[str, Any] = {attr: float(value)}
        if owner:
            body = getattr(params, owner)
            if attr == "mass":  # the same body of another mass: J scales with m
                ratio = float(value) / body.mass
                for f in dataclasses.fields(body):
                    if f.name.startswith("inertia"):
                        j = getattr(body, f.name)
                        changes[f.name] = (tuple(ratio * v for v in j)
                                           if isinstance(j, tuple) else ratio * j)
            changes = {owner: dataclasses.replace(body, **changes)}
        p = dataclasses.replace(params, **changes)
        mdl = Model(p)
        return mdl.system(), Energy.of_model(mdl)

    return build



def normal_mode_families(model: Model, energy_max: float, *, start_energy: float = 1e-3,
                         step: float = 0.02, step_max: float = 0.2,
                         max_points: int = 200, segments: int = 1,
                         equilibrium: Any = None, resonances: bool = False
                         ) -> tuple[Family, ...]:
    """The families of the normal modes of ``model``'s stable equilibrium (default
    the hanging one), each continued from ``start_energy`` up to ``energy_max`` J
    above it. Named ``"mode 0"``, ``"mode 1"`` (ascending linear frequency).

    The reference energy of
    :meth:`~spatial_pendulum.orbits.continuation.Family.to_dict` is the
    equilibrium's potential, ``linearize(model).equilibrium.potential``.
    """
    from spatial_pendulum.analysis.linear import linearize

    if not isinstance(model, Model):
        raise ParameterError(f"model must be a Model, got {type(model).__name__}")
    if model.forced:
        raise ParameterError("the model has forces on its joints, which do not conserve "
                             "its energy: the normal-mode families are those of the free "
                             "pendulum, Model(model.params)")
    e_max = _positive("energy_max", energy_max)
    e0 = _positive("start_energy", start_energy)
    if e0 >= e_max:
        raise ParameterError(f"start_energy ({e0:g} J) must be below energy_max "
                             f"({e_max:g} J)")
    lin = linearize(model, equilibrium)
    if not lin.stable:
        raise ParameterError("the equilibrium is unstable: its normal modes are not all "
                             "oscillations")
    energy = Energy.of_model(model)
    system = model.system()
    ref = lin.equilibrium.potential
    families = []
    for k, kind in enumerate(lin.kinds):
        if kind != "oscillatory":
            continue
        y0, T = normal_mode_guess(model, k, e0, equilibrium=lin.equilibrium)
        orbit = periodic_orbit(system, y0, T, energy=energy, energy_level=ref + e0,
                               segments=segments)
        families.append(continue_energy(system, orbit, energy=energy,
                                        energy_max=ref + e_max, step=step,
                                        step_max=step_max, max_points=max_points,
                                        segments=segments, resonances=resonances,
                                        name=f"mode {k}"))
    return tuple(families)

