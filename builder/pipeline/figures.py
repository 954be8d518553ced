"""What the report's figures share (the build's and `gustrom validate`'s alike).

- :data:`PLOT_UNITS`: one plotted unit per trace column — angles deg, angular rates deg/s,
  forces kN, moments kN m, coefficients and the load-factor increment Δn_z dimensionless. The
  files stay SI; only the plots convert, with this table.
- :func:`gust_window`: the part of a gust case a figure shows — from just before the gust
  front to where every load (F_z, M_y, Δn_z) has fallen below :data:`DECAY_FRACTION` of its
  peak for good, plus a margin; the whole run when that is most of it. A short gust
  (H = 9 m: loads over ~0.2 s of an 8 s run) is then seen where it acts.
- :func:`save_figure`: a matplotlib ``Figure`` saved atomically.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .output import write_atomic

_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class PlotUnit:
    """How a column is plotted: ``scale`` × SI value, axis label ``symbol [unit]``."""

    scale: float
    symbol: str
    unit: str

    @property
    def label(self) -> str:
        return f"{self.symbol} [{self.unit}]"


PLOT_UNITS: dict[str, PlotUnit] = {
    "x": PlotUnit(1.0, "x", "m"), "y": PlotUnit(1.0, "y", "m"), "z": PlotUnit(1.0, "z", "m"),
    "phi": PlotUnit(_DEG, "φ", "deg"), "theta": PlotUnit(_DEG, "θ", "deg"), "psi": PlotUnit(_DEG, "ψ", "deg"),
    "x_dot": PlotUnit(1.0, "ẋ", "m/s"), "y_dot": PlotUnit(1.0, "ẏ", "m/s"), "z_dot": PlotUnit(1.0, "ż", "m/s"),
    "phi_dot": PlotUnit(_DEG, "φ̇", "deg/s"), "theta_dot": PlotUnit(_DEG, "θ̇", "deg/s"),
    "psi_dot": PlotUnit(_DEG, "ψ̇", "deg/s"),
    "Fx": PlotUnit(1e-3, "ΔF_x", "kN"), "Fy": PlotUnit(1e-3, "ΔF_y", "kN"), "Fz": PlotUnit(1e-3, "ΔF_z", "kN"),
    "Mx": PlotUnit(1e-3, "ΔM_x", "kN m"), "My": PlotUnit(1e-3, "ΔM_y", "kN m"), "Mz": PlotUnit(1e-3, "ΔM_z", "kN m"),
    "CL": PlotUnit(1.0, "ΔC_L", "-"), "Cm": PlotUnit(1.0, "ΔC_m", "-"), "load_factor": PlotUnit(1.0, "Δn_z", "-"),
}

LOAD_COLUMNS = ("Fz", "My", "load_factor")   #: the loads whose decay ends a (vertical) gust window
#: the loads whose decay ends the window of a gust of each direction
LOAD_COLUMNS_BY_DIRECTION = {"vertical": LOAD_COLUMNS, "lateral": ("Fy", "Mx", "Mz"),
                             "oblique": LOAD_COLUMNS + ("Fy", "Mx", "Mz")}
DECAY_FRACTION = 0.1         #: of the peak: below it for good, a load has decayed
MARGIN = 0.5                 #: of the response's duration, shown after it (and a fifth of that before the front)
MIN_MARGIN_S = 0.1           #: s, the least margin after the response
FULL_RUN_ABOVE = 0.6         #: a window longer than this fraction of the run: the whole run is shown


def symbol(column: str) -> str:
    """The symbol of a column in tables ('ΔF_z'), the column name if it has none."""
    unit = PLOT_UNITS.get(column)
    return unit.symbol if unit else column


def gust_window(time: np.ndarray, columns: Mapping[str, np.ndarray], t_front: float,
                loads: Sequence[str] = LOAD_COLUMNS) -> tuple[float, float]:
    """(t_start, t_end) a gust case's figure shows (module docstring); ``columns`` of the FOM reference, ``loads``
    those whose decay ends the window (:data:`LOAD_COLUMNS_BY_DIRECTION`)."""
    t_last = t_front
    for q in loads:
        y = np.abs(columns.get(q, np.zeros(0)))
        if y.size and y.max() > 0.0:
            t_last = max(t_last, float(time[np.nonzero(y > DECAY_FRACTION * y.max())[0][-1]]))
    duration = t_last - t_front
    start = max(float(time[0]), t_front - 0.2 * MARGIN * duration)
    end = min(float(time[-1]), t_last + max(MARGIN * duration, MIN_MARGIN_S))
    if end - start > FULL_RUN_ABOVE * (time[-1] - time[0]):
        return float(time[0]), float(time[-1])
    return start, end


def in_window(time: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """Mask of the samples inside ``window`` (what a figure plots, so that the y axis fits them)."""
    return (time >= window[0] - 1e-12) & (time <= window[1] + 1e-12)


def window_note(window: tuple[float, float], time: np.ndarray) -> str:
    """'' for the whole run, else ' — t = a–b s of the c s run'."""
    if window == (float(time[0]), float(time[-1])):
        return ""
    return f" — t = {window[0]:.2g}–{window[1]:.2g} s of the {time[-1] - time[0]:g} s run"


def save_figure(fig: Figure, path: Path, dpi: int = 100) -> Path:
    """Save ``fig`` to ``path`` (format from the suffix) atomically."""
    return write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=dpi))
