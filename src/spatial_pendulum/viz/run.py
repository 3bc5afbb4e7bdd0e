"""The figure of one run, whatever its configuration (``spatial-pendulum plot``):
the joint rates against t (the view of the paper's Figs. 4 and 5), the angles, the
energy error E(t) - E(0) and the change of p_theta, and the phase portraits (phi, phi_dot) and
(theta_dot, phi_dot), with the run's parameters in a caption.

The data is a mapping of the columns of a run (``t, theta, phi, theta_dot,
phi_dot, energy, p_theta``), as :meth:`Trajectory.columns()
<spatial_pendulum.simulation.trajectory.Trajectory.columns>` gives it or
:func:`spatial_pendulum.io.runfile.read_run` reads it.

A line of more points than the figure has pixel columns is drawn decimated
(:mod:`~spatial_pendulum.viz.decimate`: the same picture from at most 4 points a
column); shorter lines are drawn as they are.

Conventions (``ax=None`` / ``fig=None``, Agg canvas, no pyplot):
:mod:`~spatial_pendulum.viz.common`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from spatial_pendulum.viz.common import (
    RATE_TITLES,
    SYMBOLS,
    TIME_LABEL,
    label,
    new_axes,
    new_figure,
    number,
    panel_letters,
    unit_text,
)
from spatial_pendulum.viz.decimate import cell_segments, envelope

#: Colours of the two joints (fixed: theta, mobile: phi).
COLOURS = {"theta": "tab:blue", "phi": "tab:orange", "theta_dot": "tab:blue",
           "phi_dot": "tab:orange"}
_CHANGE_COLOURS = {"energy": "tab:green", "p_theta": "tab:purple"}
_JOINT = {"theta": "fixed joint", "phi": "mobile joint"}


def plot_series(data: Mapping[str, np.ndarray], names: Sequence[str], *, ax: Any = None,
                ylabel: str | None = None) -> list[Any]:
    """The columns ``names`` of ``data`` against ``data["t"]`` in ``ax`` (default: a
    new figure's); with several columns, a legend names them.

    Returns the list of Line2D artists."""
    ax = new_axes(ax)
    t = np.asarray(data["t"])
    lines = []
    for name in names:
        joint = _JOINT.get(name.removesuffix("_dot"))
        text = f"{SYMBOLS[name]} ({joint})" if joint else SYMBOLS[name]
        (line,) = ax.plot(*envelope(t, np.asarray(data[name])), lw=1.0,
                          color=COLOURS.get(name), label=text)
        lines.append(line)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(label(names[0]) if ylabel is None else ylabel)
    ax.grid(True, alpha=0.3)
    if len(names) > 1:
        ax.legend(fontsize="small", loc="best")
    return lines


def plot_change(data: Mapping[str, np.ndarray], name: str, *, ax: Any = None) -> list[Any]:
    """The change of column ``name`` (``"energy"``: the energy error, ``"p_theta"``)
    since t = 0, ``data[name] - data[name][0]``, against t in ``ax`` (default: a new
    figure's). Small or large changes are drawn in a power of ten that the axis
    label states (``[$10^{-9}$ J]``), instead of an offset above the axis; the
    legend gives the largest change and the initial value in the column's unit.

    Returns the list of Line2D artists (one)."""
    from spatial_pendulum.simulation.trajectory import UNITS

    ax = new_axes(ax)
    x = np.asarray(data[name])
    largest = float(max(x.max() - x[0], x[0] - x.min()))  # max |x - x[0]|, no copy of x
    unit = unit_text(UNITS[name])
    exponent = int(np.floor(np.log10(largest))) if largest > 0 else 0
    if -2 <= exponent <= 3:
        exponent = 0
    sym = SYMBOLS[name].strip("$")
    t, drawn = envelope(np.asarray(data["t"]), x)  # the extremes of x are the change's
    (line,) = ax.plot(t, (drawn - x[0]) / 10.0**exponent, lw=1.0, color=_CHANGE_COLOURS[name],
                      label=f"max $|{sym}(t) - {sym}(0)|$ = {number(largest, 3)} {unit}, "
                      f"${sym}(0)$ = {number(float(x[0]))} {unit}")
    ax.set_xlabel(TIME_LABEL)
    scale = f"$10^{{{exponent}}}$ " if exponent else ""
    ax.set_ylabel(f"${sym}(t) - {sym}(0)$ [{scale}{unit}]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    return [line]


def plot_phase(data: Mapping[str, np.ndarray], x: str, y: str, *, ax: Any = None) -> list[Any]:
    """The phase portrait (``x``, ``y``) of ``data`` in ``ax`` (default: a new
    figure's), the initial state marked.

    Returns the list of artists: the curve and the marker of the start."""
    ax = new_axes(ax, figsize=(5.0, 4.5))
    xs, ys = np.asarray(data[x]), np.asarray(data[y])
    (curve,) = ax.plot(*cell_segments(xs, ys), lw=0.8, color="0.25")
    (start,) = ax.plot(xs[:1], ys[:1], ls="none", marker="o", ms=6, color="tab:red",
                       label="$t = 0$")
    ax.set_xlabel(label(x))
    ax.set_ylabel(label(y))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    return [curve, start]


def run_figure(data: Mapping[str, np.ndarray], *, title: str | None = None,
               caption: str | None = None, fig: Any = None) -> Any:
    """The figure of one run in ``fig`` (default: a new 12.5 x 10.5 in figure).

    Left, against t: (a) theta_dot, (b) phi_dot (the paper's Figs. 4 and 5 view),
    (c) theta and phi, (d) E(t) - E(0), (e) p_theta(t) - p_theta(0) (the legend gives
    p_theta(0)). Right: the phase portraits
    (f) (phi, phi_dot) and (g) (theta_dot, phi_dot). ``title`` goes above,
    ``caption`` (e.g. the run's parameters,
    :func:`~spatial_pendulum.viz.common.run_caption`) below.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure((12.5, 10.5)) if fig is None else fig
    left, right = fig.subfigures(1, 2, width_ratios=(1.55, 1.0))
    series = left.subplots(5, 1, sharex=True)
    phases = right.subplots(2, 1)
    plot_series(data, ["theta_dot"], ax=series[0])
    plot_series(data, ["phi_dot"], ax=series[1])
    plot_series(data, ["theta", "phi"], ax=series[2], ylabel=r"$\theta$, $\varphi$ [rad]")
    plot_change(data, "energy", ax=series[3])
    plot_change(data, "p_theta", ax=series[4])
    for ax in series[:-1]:
        ax.set_xlabel("")
    series[0].set_title(RATE_TITLES["theta_dot"], fontsize="medium")
    series[1].set_title(RATE_TITLES["phi_dot"], fontsize="medium")
    series[2].set_title("joint angles", fontsize="medium")
    series[3].set_title("energy error", fontsize="medium")
    series[4].set_title(r"change of the momentum $p_\theta = \partial T / \partial\dot\theta$",
                        fontsize="medium")
    plot_phase(data, "phi", "phi_dot", ax=phases[0])
    plot_phase(data, "theta_dot", "phi_dot", ax=phases[1])
    phases[0].set_title(r"phase portrait ($\varphi$, $\dot\varphi$)", fontsize="medium")
    phases[1].set_title(r"phase portrait ($\dot\theta$, $\dot\varphi$)", fontsize="medium")
    panel_letters([*series, *phases])
    if title:
        fig.suptitle(title)
    if caption:
        fig.supxlabel(caption, fontsize="small")
    return fig
