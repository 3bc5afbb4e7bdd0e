"""Figures of the chaos indicators (:mod:`spatial_pendulum.chaos`): the Poincaré
section, the divergence of two nearby trajectories, the convergence of the Lyapunov
exponents and a chaos map (the finite-time largest exponent over a grid).

Conventions (``ax=None`` / ``fig=None``, Agg canvas, no pyplot):
:mod:`~spatial_pendulum.viz.common`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from spatial_pendulum.chaos.divergence import Divergence
from spatial_pendulum.chaos.lyapunov import LyapunovSpectrum
from spatial_pendulum.chaos.poincare import PoincareSection, wrapped_theta
from spatial_pendulum.viz.common import TIME_LABEL, new_axes, new_figure, number

#: Labels of the section's canonical plane of the pendulum (phi = 0).
SECTION_LABELS = (r"$\theta$ [rad] (wrapped to $[-\pi, \pi]$)",
                  r"$p_\theta = \partial T / \partial\dot\theta$ [kg m$^2$/s]")


def plot_section(section: PoincareSection, *, coords: Any = None,
                 labels: Sequence[str] | None = None, ax: Any = None,
                 size: float = 1.5) -> list[Any]:
    """The crossings of a Poincaré section as points, one colour per orbit, in ``ax``
    (default: a new figure's).

    ``coords`` (k, 2): the plane's coordinates of each crossing (for the pendulum
    on phi = 0, theta and p_theta of
    :func:`~spatial_pendulum.chaos.poincare.canonical_coordinates`); default the
    state's columns 0 (wrapped to [-pi, pi]) and 2. ``labels``: the axis labels.

    Returns the list of PathCollection artists, one per orbit that crossed."""
    ax = new_axes(ax, figsize=(6.5, 5.5))
    if coords is None:
        xy = np.c_[wrapped_theta(section.y), section.y[:, 2]] if len(section) else \
            np.empty((0, 2))
    else:
        xy = np.asarray(coords, dtype=float).reshape(-1, 2)
        if xy.shape[0] != len(section):
            raise ValueError(f"coords must have one row per crossing ({len(section)}), got "
                             f"{xy.shape[0]}")
    drawn = []
    colours = _orbit_colours(section.n_orbits)
    for i in range(section.n_orbits):
        mask = section.orbit == i
        if not np.any(mask):
            continue
        drawn.append(ax.scatter(xy[mask, 0], xy[mask, 1], s=size, color=colours[i],
                                linewidths=0, rasterized=len(section) > 20000))
    xlabel, ylabel = SECTION_LABELS if labels is None else labels
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return drawn


def _orbit_colours(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "turbo"]
    return [cmap(i if n <= 10 else i / max(n - 1, 1)) for i in range(n)]


def plot_divergence(div: Divergence, *, ax: Any = None, label: str | None = None) -> list[Any]:
    """log10 of the separation of the two trajectories against t, the threshold and
    the predictability time (a vertical line, where reached), in ``ax`` (default: a
    new figure's).

    Returns the list of artists: the curve, the threshold line and, where reached,
    the line of the predictability time."""
    ax = new_axes(ax)
    (curve,) = ax.plot(div.t, div.log10_separation, lw=1.0, color="tab:blue",
                       label=label or f"$d_0$ = {number(div.d0)}")
    level = ax.axhline(math.log10(div.threshold), color="0.4", ls="--", lw=0.8,
                       label=f"threshold {number(div.threshold)}")
    drawn = [curve, level]
    if math.isfinite(div.predictability_time):
        drawn.append(ax.axvline(div.predictability_time, color="tab:red", lw=0.8, ls=":",
                                label=f"predictability time {div.predictability_time:.3g} s"))
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(r"$\log_{10} |\delta y(t)|$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    return drawn


def plot_convergence(spec: LyapunovSpectrum, *, ax: Any = None, log_t: bool = True,
                     reference: bool = True) -> list[Any]:
    """The running estimates of the exponents against t (the convergence curve), one
    line per exponent, labelled with its final value and error, in ``ax`` (default:
    a new figure's). ``log_t``: a logarithmic time axis. ``reference``: the curve
    ln(t) / t of a finite-time estimate of an exponent that is 0 (how the
    exponents of a regular orbit decay), dashed.

    Returns the list of Line2D artists (the exponents, then the reference)."""
    ax = new_axes(ax)
    t = np.asarray(spec.t) - float(spec.settings.get("t_transient", 0.0))
    final = np.asarray(spec.curve)[-1]
    order = np.argsort(-final, kind="stable")
    lines = []
    for rank, j in enumerate(order):
        err = spec.error[rank]
        text = f"$\\lambda_{rank + 1}$ = {spec.exponents[rank]:.4g}"
        if np.isfinite(err):
            text += f" $\\pm$ {err:.2g}"
        (line,) = ax.plot(t, spec.curve[:, j], lw=1.0, label=text + " 1/s")
        lines.append(line)
    if reference and t.size and t[-1] > 1.0:
        ts = t[t > 1.0]
        (ref,) = ax.plot(ts, np.log(ts) / ts, color="0.3", ls="--", lw=0.8,
                         label=r"$\ln t / t$")
        lines.append(ref)
    if log_t and t.size and t[0] > 0:
        ax.set_xscale("log")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(r"running estimate of $\lambda_i$ [1/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    return lines


#: Axis labels of the grid's coordinates (``chaos-map``'s axes), by name.
MAP_LABELS = {"tilt": "tilt of the fixed axis [deg]", "axis_angle": "axis angle [deg]",
              "energy": "energy above the hanging equilibrium [J]",
              "theta": r"$\theta_0$ [rad]", "phi": r"$\varphi_0$ [rad]",
              "theta_dot": r"$\dot\theta_0$ [rad/s]", "phi_dot": r"$\dot\varphi_0$ [rad/s]"}


def plot_chaos_map(ds: Any, *, ax: Any = None, level: float | None = None,
                   variable: str = "lambda_max") -> list[Any]:
    """A chaos map (the Dataset of :func:`~spatial_pendulum.chaos.chaos_map`): the
    finite-time largest exponent as colours over the grid, with a colour bar and,
    for ``level``, its contour (the border of the chaotic region), in ``ax``
    (default: a new figure's). Failed points (NaN) stay blank. ``variable=
    "chaotic_fraction"`` (a map of sampled states) draws the fraction of each cell's
    states that are chaotic, from 0 to 1, and ``level`` is then a fraction (0.5:
    the border where half the states are chaotic).

    Returns the list of artists: the mesh, the colour bar and, where drawn, the
    contour set."""
    ax = new_axes(ax, figsize=(7.5, 5.6))
    da = ds[variable]
    y_name, x_name = da.dims
    x, y = np.asarray(ds[x_name].values, float), np.asarray(ds[y_name].values, float)
    values = np.asarray(da.values, dtype=float)
    fraction = variable == "chaotic_fraction"
    top = float(np.nanmax(values)) if np.isfinite(values).any() else 1.0
    mesh = ax.pcolormesh(x, y, values, shading="nearest", cmap="magma",
                         vmin=0.0, vmax=1.0 if fraction else max(top, 1e-12))
    units = da.attrs.get("units", "1/s")
    if fraction:
        bound = ds.attrs.get("level", math.nan)
        label = f"fraction of the states with $\\lambda_{{max}}$ > {bound:.3g} 1/s"
        name = "fraction"
    else:
        label = f"$\\lambda_{{max}}$ [{units}]"
        name = "$\\lambda_{max}$"
    bar = ax.figure.colorbar(mesh, ax=ax, label=label)
    drawn = [mesh, bar]
    if (level is not None and x.size > 1 and y.size > 1 and np.nanmin(values) < level < top):
        drawn.append(ax.contour(x, y, values, levels=[level], colors="cyan", linewidths=1.0))
        ax.plot([], [], color="cyan",
                label=f"{name} = {level:g}" + ("" if fraction else f" {units}"))
        ax.legend(fontsize="small", loc="upper left")
    ax.set_xlabel(MAP_LABELS.get(x_name, x_name))
    ax.set_ylabel(MAP_LABELS.get(y_name, y_name))
    return drawn


def figure(title: str | None = None, caption: str | None = None,
           figsize: tuple[float, float] = (7.5, 5.0)) -> tuple[Any, Any]:
    """A new figure with one axes, ``title`` above and ``caption`` below (for the
    commands' single-panel figures). Returns (figure, axes)."""
    fig = new_figure(figsize)
    ax = fig.subplots()
    if title:
        fig.suptitle(title, fontsize="medium")
    if caption:
        fig.supxlabel(caption, fontsize="small")
    return fig, ax
