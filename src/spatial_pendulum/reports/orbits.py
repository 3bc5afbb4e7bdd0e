"""The job of ``spatial-pendulum orbits``: the normal-mode families of a
configuration's stable equilibrium continued in energy
(:func:`spatial_pendulum.orbits.families.normal_mode_families`), written as the
bifurcation diagram (:mod:`spatial_pendulum.viz.orbits`) and as JSON, together or
not at all.

The JSON (:func:`record`)::

    {"families": [{"name": ..., "points": [{"energy": E, "period": T,
                   "state": [theta, phi, theta_dot, phi_dot],
                   "multipliers": [[re, im], x4], "stable": ...}],
                   "bifurcations": [{"kind": ..., "energy": ..., "period": ...,
                                     "state": [...]}]}],
     "reference_energy": V, "equilibrium": {"theta": ..., "phi": ...},
     "energy_max": E_max, "units": {...}, "metadata": {...}}

Every ``energy`` of a family is in J above the stable equilibrium, whose absolute
energy is ``reference_energy``; every ``state`` is a point on its orbit, so that the
state run for one period returns to itself (``simulate`` and ``animate`` take one
with ``--orbit``: :mod:`spatial_pendulum.io.orbitfile`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from spatial_pendulum.analysis.linear import Equilibrium
    from spatial_pendulum.io.config import RunConfig
    from spatial_pendulum.orbits.continuation import Family

#: The figure's name in the output folder, without its extension (the format's).
FIGURE_STEM = "bifurcation_diagram"
#: The units of the JSON's numbers.
UNITS = {"energy": "J above the stable equilibrium", "reference_energy": "J",
         "energy_max": "J above the stable equilibrium", "period": "s",
         "state": ["rad", "rad", "rad/s", "rad/s"], "multipliers": "1 (complex: [re, im])"}


@dataclass(frozen=True)
class OrbitStudy:
    """The families of one configuration's stable equilibrium.

    Attributes
    ----------
    families : tuple of Family
        The continued normal-mode families.
    equilibrium : Equilibrium
        The stable equilibrium they start from.
    reference_energy : float
        Its energy [J] (absolute), from which the energies are counted.
    energy_max : float
        How far above it the families were continued [J].
    source : str
        The configuration, for titles.
    """

    families: tuple[Family, ...]
    equilibrium: Equilibrium
    reference_energy: float
    energy_max: float
    source: str


def output_paths(out_dir: str | os.PathLike[str], json_path: str | os.PathLike[str], *,
                 fmt: str = "png", force: bool = False) -> tuple[Path, Path]:
    """The figure in ``out_dir`` and the JSON file, checked before any work (a
    folder that cannot be made, a taken name without ``force``, the two the same
    file: one-line ConfigError)."""
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.output import check_output_dir, check_output_path

    figure = Path(out_dir) / f"{FIGURE_STEM}.{fmt}"
    check_output_dir(out_dir, files=[figure], force=force)
    record = check_output_path(json_path, force=force, name="--json")
    if os.path.abspath(record) == os.path.abspath(figure):
        raise ConfigError(f"--json {str(json_path)!r} is the figure's file; choose another "
                          "name")
    return figure, record


#: How far above the stable equilibrium the families may be continued, in units of
#: the potential's range (its highest equilibrium above its lowest): well past the
#: energy where the pendulum first goes over the top, where the normal modes have
#: long turned into rotations, and a bound on the continuation's length.
ENERGY_MAX_FACTOR = 10.0
#: The default ``energy_max``, in the same units: half way up to the highest
#: equilibrium, below the first separatrix, where the periods grow without bound.
ENERGY_MAX_DEFAULT = 0.5
#: The energy of each family's first orbit, in the same units (``start_energy`` of
#: ``normal_mode_families``): amplitudes of about 1 % of a radian, where the
#: periods are the linear ones to about 1e-4; ``energy_max`` must lie above it.
START_FRACTION = 2.5e-5


@dataclass(frozen=True)
class EnergyRange:
    """The energies [J above the stable equilibrium] of a pendulum's families: the
    first orbits' ``start``, the largest ``energy_max`` (``limit``) and the
    potential's range ``spread`` they are counted in."""

    start: float
    limit: float
    spread: float

    @classmethod
    def of(cls, model: Any) -> EnergyRange:
        """The range of ``model``: its potential's range is the highest equilibrium's
        potential less the lowest's."""
        from spatial_pendulum.analysis.linear import equilibria

        found = equilibria(model)
        spread = float(max(e.potential for e in found) - min(e.potential for e in found))
        return cls(START_FRACTION * spread, ENERGY_MAX_FACTOR * spread, spread)

    def check(self, value: Any = None) -> float:
        """``value`` as a float in (``start``, ``limit``] (None:
        :data:`ENERGY_MAX_DEFAULT` times the range), or a one-line ConfigError naming
        ``--energy-max``, the interval and what came."""
        import math

        from spatial_pendulum.errors import ConfigError

        if not self.spread > 0:
            raise ConfigError("the potential energy is the same in every configuration "
                              "(g = 0): no stable equilibrium whose normal modes the "
                              "families continue")
        if value is None:
            return ENERGY_MAX_DEFAULT * self.spread
        try:
            e = float(value)
        except (TypeError, ValueError):
            e = math.nan
        if not (math.isfinite(e) and self.start < e <= self.limit):
            raise ConfigError(
                f"--energy-max must be a finite number in ({self.start:.6g}, "
                f"{self.limit:.6g}] J above the stable equilibrium (from the first orbits' "
                f"energy to {ENERGY_MAX_FACTOR:g} times this pendulum's potential range, "
                f"{self.spread:.6g} J), got {value!r}")
        return e


def check_energy_max(model: Any, value: Any = None) -> float:
    """``EnergyRange.of(model).check(value)``."""
    return EnergyRange.of(model).check(value)


def orbit_study(cfg: RunConfig, energy_max: float | None = None) -> OrbitStudy:
    """Continue the normal-mode families of ``cfg``'s stable equilibrium up to
    ``energy_max`` J above it.

    Raises
    ------
    ConfigError
        Forces act on the joints (the families are those of the free, conservative
        pendulum), or what ``normal_mode_families`` refuses (``energy_max``, a
        pendulum without a stable isolated equilibrium).
    RunFailed
        The continuation failed.
    """
    from spatial_pendulum.errors import ConfigError

    if cfg.forces is not None and cfg.forces.acts:
        raise ConfigError(f"{cfg.source}: forces act on the joints; periodic-orbit families "
                          "are those of the free pendulum (leave out [joints], [torque], "
                          "[motor], ...)")
    from spatial_pendulum.analysis.linear import linearize
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.orbits.families import normal_mode_families

    model = Model(cfg.params)
    energies = EnergyRange.of(model)
    energy_max = energies.check(energy_max)
    families = tuple(normal_mode_families(model, energy_max, start_energy=energies.start))
    eq = linearize(model).equilibrium  # the families' (the hanging one)
    return OrbitStudy(families, eq, float(eq.potential), float(energy_max), cfg.source)


def record(study: OrbitStudy, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON of a study: the families (energies above the equilibrium), the
    equilibrium, the units and the metadata ``meta``."""
    return {"families": [f.to_dict(study.reference_energy) for f in study.families],
            "reference_energy": study.reference_energy,
            "equilibrium": {"theta": study.equilibrium.theta, "phi": study.equilibrium.phi},
            "energy_max": study.energy_max, "units": UNITS, "metadata": dict(meta)}


def figure(study: OrbitStudy) -> Any:
    """The bifurcation diagram of a study, titled with its configuration."""
    from spatial_pendulum.viz.chaos import figure as titled
    from spatial_pendulum.viz.orbits import plot_bifurcation_diagram

    fig, ax = titled(f"Normal-mode families of {study.source}",
                     f"continued up to {study.energy_max:g} J above the stable equilibrium "
                     f"(E = {study.reference_energy:.6g} J); solid: stable, dashed: unstable")
    plot_bifurcation_diagram(study.families, study.reference_energy, ax=ax)
    return fig


def write_orbits(study: OrbitStudy, figure_path: str | os.PathLike[str],
                 json_path: str | os.PathLike[str], inputs: Mapping[str, Any], *,
                 fmt: str = "png", force: bool = False) -> list[Path]:
    """Write the bifurcation diagram (``fmt``: png, pdf or svg) and the JSON, in one
    transaction: both or neither. The figure carries the version, the inputs and
    their hash, as the JSON's metadata does."""
    from spatial_pendulum.io.output import Transaction, metadata, png_metadata, write_json
    from spatial_pendulum.viz.common import save_figure

    meta = metadata(inputs)
    data = record(study, meta)
    fig = figure(study)
    with Transaction(force=force) as tx:
        write_json(tx.path(json_path, name="--json"), data)
        save_figure(fig, tx.path(figure_path), fmt, png_metadata(meta))
    return [Path(json_path), Path(figure_path)]
