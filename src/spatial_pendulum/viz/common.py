"""What every figure of the package shares: the labels of the joint rates, the
titles of the paper's Figs. 4 and 5, panel letters, the caption of a run's
parameters, how a figure is made and how it is saved (PNG, PDF or SVG).

The convention of :mod:`spatial_pendulum.viz`: a plot function takes ``ax=None``
(it draws into those axes) or ``fig=None`` (it lays out its panels in that
figure) and returns what it drew (the artists, or the figure). Figures are
:class:`matplotlib.figure.Figure` objects on their own Agg canvas: no pyplot, no
global backend (``matplotlib.use``), nothing to close. matplotlib is imported
inside the functions, so that importing a viz module stays cheap.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from spatial_pendulum.errors import ConfigError
from spatial_pendulum.model._equations import STATE, STATE_UNITS

#: The joint rates and their column in a state (the order of ``_equations.STATE``).
RATE_COLUMNS = {name: STATE.index(name) for name in ("theta_dot", "phi_dot")}
#: Symbols of the rates (mathtext).
RATE_SYMBOLS = {"theta_dot": r"$\dot\theta$", "phi_dot": r"$\dot\varphi$"}
#: Axis labels of the rates, with units.
RATE_LABELS = {
    "theta_dot": f"{RATE_SYMBOLS['theta_dot']} [{STATE_UNITS['theta_dot']}] (fixed joint)",
    "phi_dot": f"{RATE_SYMBOLS['phi_dot']} [{STATE_UNITS['phi_dot']}] (mobile joint)",
}
#: What each rate is, in words (the titles of the paper's Figs. 4 and 5 without
#: the figure number).
RATE_TITLES = {
    "theta_dot": "angular velocity in the fixed joint",
    "phi_dot": "angular velocity in the mobile joint",
}
#: The paper's figures of the rates: Fig. 4 is theta_dot, Fig. 5 phi_dot. Only a
#: figure of the paper's case takes these titles.
PAPER_FIGURE_TITLES = {
    "theta_dot": f"Fig. 4: {RATE_TITLES['theta_dot']}",
    "phi_dot": f"Fig. 5: {RATE_TITLES['phi_dot']}",
}
#: Symbols (mathtext) of the columns of a run.
SYMBOLS = {"t": "$t$", "theta": r"$\theta$", "phi": r"$\varphi$", **RATE_SYMBOLS,
           "energy": "$E$", "p_theta": r"$p_\theta$"}
TIME_LABEL = "t [s]"
#: Resolution of the PNG files [dots per inch].
DPI = 120
#: The figure formats, named by the output's extension.
FORMATS = ("png", "pdf", "svg")


def check_rate(rate: str) -> int:
    """The state column of ``rate``; ValueError naming the valid ones otherwise."""
    if rate not in RATE_COLUMNS:
        raise ValueError(f"rate must be one of {', '.join(RATE_COLUMNS)}, got {rate!r}")
    return RATE_COLUMNS[rate]


def unit_text(unit: str) -> str:
    """A unit for a label, powers in mathtext: ``"kg m^2/s"`` -> ``"kg m$^2$/s"``."""
    import re

    return re.sub(r"\^(-?\d+)", r"$^{\1}$", unit)


def label(name: str, unit: str | None = None) -> str:
    """The axis label of a column of a run: its symbol and unit, e.g.
    ``label("phi")`` is ``"$\\varphi$ [rad]"``."""
    from spatial_pendulum.simulation.trajectory import UNITS

    return f"{SYMBOLS[name]} [{unit_text(UNITS[name] if unit is None else unit)}]"


def panel_letters(axes: Sequence[Any], *, start: int = 0) -> list[Any]:
    """Letter the panels (a), (b), ... in their top left corner (the left title);
    returns the Text artists."""
    return [ax.set_title(f"({chr(ord('a') + start + i)})", loc="left", fontweight="bold",
                         fontsize="medium")
            for i, ax in enumerate(axes)]


def number(value: float, digits: int = 6) -> str:
    """A number for a caption: ``1e-4`` -> ``"$10^{-4}$"``, ``2.5e-10`` ->
    ``"$2.5\\times10^{-10}$"``, ``9.81`` -> ``"9.81"``."""
    v = float(value)
    if v == 0 or not math.isfinite(v) or 1e-3 <= abs(v) < 1e5:
        return f"{v:.{digits}g}"
    mantissa, exponent = f"{v:.{digits - 1}e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    power = f"10^{{{int(exponent)}}}"
    if mantissa in ("1", "-1"):
        return f"${'-' if mantissa == '-1' else ''}{power}$"
    return rf"${mantissa}\times{power}$"


def angle(value: float, unit: str = "rad") -> str:
    """A value of the state for a caption, with its unit: an angle (``unit`` "rad")
    that is a simple multiple of pi as such (``math.pi / 3`` -> ``"$\\pi/3$"``, to
    1e-12 relative); 0 as ``"0"``."""
    v = float(value)
    if v == 0:
        return "0"
    if unit == "rad":
        for den in range(1, 13):
            num = v / math.pi * den
            k = round(num)
            if k != 0 and abs(num - k) <= 1e-12 * abs(num) and math.gcd(k, den) == 1:
                sign = "-" if k < 0 else ""
                top = r"\pi" if abs(k) == 1 else rf"{abs(k)}\pi"
                return f"${sign}{top}{'' if den == 1 else f'/{den}'}$"
    return f"{number(v)} {unit_text(unit)}"


#: The inertia models in a caption.
INERTIA_MODELS = {"paper": r"inertia paper (eq. 7: $J_{x2} = J_{y2} = 0$)",
                  "full": "inertia full"}


def method_label(name: Any) -> str:
    """The caption's name of the method ``name`` of a run's metadata: the ``label``
    its solver declares in :data:`~spatial_pendulum.integrate.SOLVERS`, or the name
    itself, as text, for a method that is not registered."""
    from spatial_pendulum.integrate.solvers import SOLVERS

    cls = SOLVERS.get(name) if isinstance(name, str) else None
    return cls.label if cls is not None and cls.label else str(name)


def run_caption(inputs: Mapping[str, Any], *, inertia: bool = True) -> list[str]:
    """The parameters of a run as caption parts (join them with ``"; "``), from the
    ``inputs`` of its metadata (the configuration as written: bodies, model with
    angles in degrees, initial state in radians, solver): masses and lengths,
    the inertia model (unless ``inertia`` is False), g, tilt and axis angle, the
    method with dt or rtol/atol, and the initial state. Missing entries are left
    out."""
    parts: list[str] = []
    bodies = []
    for i, key in ((1, "body1"), (2, "body2")):
        body = inputs.get(key) or {}
        if "mass" in body:
            bodies.append(f"$m_{i}$ = {number(body['mass'])} kg")
        if "length" in body:
            bodies.append(f"$L_{i}$ = {number(body['length'])} m")
    if bodies:
        parts.append(", ".join(bodies))
    model = inputs.get("model") or {}
    geometry = []
    if inertia and "inertia" in model:
        kind = model["inertia"]
        text = INERTIA_MODELS.get(kind, f"inertia {kind}")
        moments = (inputs.get("body2") or {}).get("inertia")
        if kind == "full" and isinstance(moments, list | tuple) and len(moments) == 3:
            text += (" ($J_{x2}, J_{y2}, J_{z2}$ = "
                     + ", ".join(number(j, 3) for j in moments) + " kg m$^2$)")
        geometry.append(text)
    if "g" in model:
        geometry.append(f"$g$ = {number(model['g'])} m/s$^2$")
    if "tilt" in model:
        geometry.append(f"tilt = {number(model['tilt'])}°")
    if "axis_angle" in model:
        geometry.append(f"axis angle = {number(model['axis_angle'])}°")
    if geometry:
        parts.append(", ".join(geometry))
    solver = inputs.get("solver") or {}
    if "method" in solver:
        method = [method_label(solver["method"])]
        if "dt" in solver:
            method.append(f"d$t$ = {number(solver['dt'])} s")
        for tol in ("rtol", "atol"):
            if tol in solver:
                method.append(f"{tol} = {number(solver[tol])}")
        parts.append(", ".join(method))
    initial = inputs.get("initial") or {}
    if initial:
        state = []
        for name in STATE:
            if name in initial:
                sym = SYMBOLS[name].strip("$")
                unit = STATE_UNITS[name]
                state.append(f"${sym}_0$ = {angle(initial[name], unit)}")
        parts.append("initial " + ", ".join(state))
    return parts


def caption_text(parts: Sequence[str], width: int = 120) -> str:
    """Caption parts joined with ``"; "`` into lines of about ``width`` characters
    (mathtext markup not counted)."""
    import re

    def visible(text: str) -> int:
        return len(re.sub(r"\\[a-zA-Z]+|[${}^_]", "", text))

    lines: list[str] = []
    for part in parts:
        if lines and visible(lines[-1]) + 2 + visible(part) <= width:
            lines[-1] += "; " + part
        else:
            lines.append(part)
    return "\n".join(lines)


def figure_format(path: str | os.PathLike[str], name: str = "--out") -> str:
    """The figure format that the extension of ``path`` names (one of
    :data:`FORMATS`); a one-line ConfigError naming ``name`` otherwise."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise ConfigError(f"{name}: the figure format follows the extension, one of "
                          f"{', '.join('.' + f for f in FORMATS)}; got {str(path)!r}")
    return suffix


def new_figure(figsize: tuple[float, float]) -> Any:
    """An empty :class:`matplotlib.figure.Figure` (constrained layout) attached to
    its own Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def new_axes(ax: Any = None, figsize: tuple[float, float] = (7.0, 3.6)) -> Any:
    """``ax``, or the single axes of a new figure when ``ax`` is None."""
    return new_figure(figsize).subplots() if ax is None else ax


def save_png(fig: Any, path: str | os.PathLike[str],
             metadata: Mapping[str, str] | None = None) -> None:
    """Write ``fig`` as PNG to ``path`` (any suffix, e.g. a temporary file of a
    :class:`~spatial_pendulum.io.output.Transaction`), with ``metadata`` as PNG text
    chunks (see :func:`~spatial_pendulum.io.output.png_metadata`)."""
    save_figure(fig, path, "png", metadata)


def save_figure(fig: Any, path: str | os.PathLike[str], fmt: str = "png",
                metadata: Mapping[str, str] | None = None) -> None:
    """Write ``fig`` to ``path`` (any suffix) as ``fmt``, one of :data:`FORMATS`.

    ``metadata`` (``Software`` and ``Description``, as made by
    :func:`~spatial_pendulum.io.output.png_metadata`) goes where each format keeps
    it: PNG text chunks, the PDF's Creator and Subject, the SVG's Dublin Core
    creator and description. Vector files keep their text as text (SVG
    ``svg.fonttype = "none"``, PDF TrueType fonts, which journals accept), carry
    no date and the same element ids, so that the same figure gives the same
    bytes."""
    import matplotlib

    if fmt not in FORMATS:
        raise ValueError(f"fmt must be one of {', '.join(FORMATS)}, got {fmt!r}")
    meta = dict(metadata or {})
    software, description = meta.get("Software"), meta.get("Description")
    file_meta: dict[str, str | None]
    if fmt == "png":
        file_meta = dict(meta)
    elif fmt == "pdf":
        file_meta = {"CreationDate": None}
        if software is not None:
            file_meta["Creator"] = software
        if description is not None:
            file_meta["Subject"] = description
    else:
        file_meta = {"Date": None}
        if software is not None:
            file_meta["Creator"] = software
        if description is not None:
            file_meta["Description"] = description
    rc: dict[Any, Any] = {"svg.fonttype": "none", "svg.hashsalt": "spatial-pendulum",
                          "pdf.fonttype": 42}
    with matplotlib.rc_context(rc):
        fig.savefig(path, format=fmt, dpi=DPI, metadata=file_meta)
