"""The bifurcation diagram of families of periodic orbits
(:mod:`spatial_pendulum.orbits`): each family's period against its energy above a
reference (the stable equilibrium), its stable stretches drawn solid and its
unstable ones dashed, its bifurcations marked by kind (each kind declares its
marker and legend label).

Conventions (``ax=None`` / ``fig=None``, Agg canvas, no pyplot):
:mod:`~spatial_pendulum.viz.common`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.viz.common import new_axes

if TYPE_CHECKING:
    from spatial_pendulum.orbits.continuation import Family

#: Line styles of a family's stretches: stable orbits solid, unstable ones dashed.
STABLE_STYLE = "-"
UNSTABLE_STYLE = "--"
ENERGY_LABEL = "energy above the stable equilibrium [J]"
PERIOD_LABEL = "period $T$ [s]"


@dataclass(frozen=True)
class Diagram:
    """What :func:`plot_bifurcation_diagram` drew: the stretches of the families
    (Line2D, in the order of the families, ``stable`` telling which), the markers of
    the bifurcations (by kind: one Line2D per family that has one of that kind) and
    the legend. ``markers`` is keyed by the kind's ``name``."""

    stretches: tuple[Any, ...]
    stable: tuple[bool, ...]
    markers: dict[str, list[Any]]
    legend: Any


def stretches(stable: Sequence[bool]) -> list[tuple[int, int, bool]]:
    """The runs of equal stability of a family's points as (start, stop, stable),
    ``stop`` exclusive; each run after the first starts one point early, on the last
    point of the run before, so that the drawn curve has no gap where the stability
    changes."""
    runs: list[tuple[int, int, bool]] = []
    start = 0
    for i in range(1, len(stable) + 1):
        if i == len(stable) or stable[i] != stable[start]:
            runs.append((max(start - 1, 0) if runs else start, i, bool(stable[start])))
            start = i
    return runs


def curve(family: Any) -> tuple[list[Any], list[bool]]:
    """The orbits a family's curve passes through, in order, and the stability each
    is drawn with: the family's orbits with each bifurcation's located orbit put in
    its place (after ``orbits[index]``), drawn with the stability of the orbit
    before it, so that where the stability changes at a bifurcation the next
    stretch (which starts one point early, :func:`stretches`) starts on its marker."""
    orbits = list(family.orbits)
    after: dict[int, list[tuple[float, Any]]] = {}
    for b in family.bifurcations:
        if 0 <= b.index < len(orbits) - 1:
            after.setdefault(b.index, []).append(
                (_fraction(orbits[b.index], orbits[b.index + 1], b.orbit), b.orbit))
    path: list[Any] = []
    flags: list[bool] = []
    for i, o in enumerate(orbits):
        path.append(o)
        flags.append(bool(o.stable))
        for _, b in sorted(after.get(i, []), key=lambda x: x[0]):
            path.append(b)
            flags.append(bool(o.stable))
    return path, flags


def _fraction(a: Any, b: Any, x: Any) -> float:
    """Where the orbit ``x`` lies between the family's orbits ``a`` and ``b`` (0 at
    a, 1 at b): the projection of its state on the chord from a's state to b's (the
    family's arclength in the state, one unit: no joules added to seconds)."""
    chord = np.asarray(b.state, dtype=float) - np.asarray(a.state, dtype=float)
    length = float(chord @ chord)
    if length == 0.0:
        return 0.0
    return float(chord @ (np.asarray(x.state, dtype=float) - np.asarray(a.state)) / length)


def _energies(orbits: Sequence[Any], reference: float, name: str) -> np.ndarray:
    missing = [i for i, o in enumerate(orbits) if o.energy is None]
    if missing:
        raise ParameterError(f"family {name!r}: orbit {missing[0]} has no energy (a "
                             "system without one); the diagram plots period against "
                             "energy")
    return np.array([o.energy for o in orbits], dtype=float) - float(reference)


def plot_bifurcation_diagram(families: Sequence[Family], reference_energy: float, *,
                             ax: Any = None) -> Diagram:
    """The families' periods [s] against their energies above ``reference_energy``
    [J] (the stable equilibrium's), in ``ax`` (default: a new figure's).

    One colour per family; its curve through its orbits and its bifurcations' located
    orbits (:func:`curve`), its stable stretches solid (:data:`STABLE_STYLE`), its
    unstable ones dashed (:data:`UNSTABLE_STYLE`); each bifurcation marked at its
    orbit by the marker its kind declares (``kind.marker``, a
    :class:`~spatial_pendulum.orbits.bifurcations.BifurcationKind`), filled with the
    family's colour. The legend names the families, the two line styles and the kinds
    that occur (``kind.label``).

    Returns
    -------
    Diagram
        The artists drawn.
    """
    from matplotlib.lines import Line2D

    ax = new_axes(ax, figsize=(7.5, 5.0))
    colours = [f"C{i % 10}" for i in range(len(families))]
    drawn: list[Any] = []
    flags: list[bool] = []
    points: dict[Any, list[tuple[float, float, str]]] = {}
    for family, colour in zip(families, colours, strict=True):
        orbits, stability = curve(family)
        if not orbits:
            continue
        e = _energies(orbits, reference_energy, family.name)
        t = np.array([o.period for o in orbits], dtype=float)
        for start, stop, stable in stretches(stability):
            (line,) = ax.plot(e[start:stop], t[start:stop], color=colour, lw=1.4,
                              ls=STABLE_STYLE if stable else UNSTABLE_STYLE)
            drawn.append(line)
            flags.append(stable)
        for b in family.bifurcations:
            be = _energies([b.orbit], reference_energy, family.name)[0]
            points.setdefault(b.kind, []).append((be, float(b.orbit.period), colour))
    markers: dict[str, list[Any]] = {}
    for kind, where in points.items():
        for colour in dict.fromkeys(p[2] for p in where):
            mine = [p for p in where if p[2] == colour]
            (mark,) = ax.plot([p[0] for p in mine], [p[1] for p in mine], ls="",
                              marker=kind.marker, ms=7, color=colour,
                              markeredgecolor="black", markeredgewidth=0.8, zorder=3)
            markers.setdefault(kind.name, []).append(mark)
    handles = [Line2D([], [], color=c, lw=1.4, label=f.name)
               for f, c in zip(families, colours, strict=True)]
    handles += [Line2D([], [], color="0.2", ls=STABLE_STYLE, label="stable"),
                Line2D([], [], color="0.2", ls=UNSTABLE_STYLE, label="unstable")]
    handles += [Line2D([], [], ls="", marker=k.marker, color="0.5",
                       markeredgecolor="black", label=k.label) for k in points]
    legend = ax.legend(handles=handles, fontsize="small", loc="best")
    ax.set_xlabel(ENERGY_LABEL)
    ax.set_ylabel(PERIOD_LABEL)
    ax.grid(True, alpha=0.3)
    return Diagram(tuple(drawn), tuple(flags), markers, legend)
