"""Build report: a Markdown page and PNG figures from the files of one build output folder.

``write_report(out)`` reads only ``out/summary.json`` (:class:`~.documents.BuildSummary`), the
CSV traces it names (all inside ``out``) and, once `gustrom validate` has run,
``out/validation.json`` (:class:`~.documents.ValidationDocument`), and writes
``out/report/index.md`` with the figures beside it, each file atomically:

- one figure per validation case (paper Figs. 6, 7, 8, 10, 11): pitch angle and pitch rate,
  body-axis vertical force F_z and pitching moment M_y (the paper plots the vertical and pitch
  generalised forces), lift and pitching-moment coefficient increments, load-factor increment
  and vertical velocity — the FOM against every ROM variant that was run (for the nonlinear
  case: nonlinear FOM, linear FOM and the ROMs); gust cases over the window where the gust
  acts, every quantity in the unit of :data:`~.figures.PLOT_UNITS` (:mod:`.figures`);
- the POD energy spectrum (normalised σ² on a log scale, cumulative energy);
- continuous turbulence (:mod:`.turbulence`): Ā and N₀ of the ROM against the FOM, and a PSD
  figure per load (:mod:`.turbulence_figures`), read from ``out/turbulence/psd_<direction>.csv``;
- the eigenvalues of paper Fig. 9: traced flight-dynamics eigenvalues, the eigenvalues of each
  ROM variant's reduced matrix and of the POD-only projection of A_ff, in a global view and a
  zoom near the origin; negative imaginary parts are omitted, as in the paper.

A missing or corrupt summary.json, or a trace it names that is missing or lies outside
``out``, is an :class:`~gustrom.core.errors.InputError` naming the file; the FMU section is
"not available" until `gustrom validate` has run. Relative errors and tolerances are fractions
(0.01 = 1 %); the page shows them in per cent.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from .cases import STATION_ROUND_OFF
from .documents import (BuildSummary, CaseEntry, ComparisonRow, ModeRow, PodInfo, StationInfo, ValidationDocument,
                        condensed_rows)
from .figures import LOAD_COLUMNS_BY_DIRECTION, PLOT_UNITS, PlotUnit, gust_window, in_window, save_figure, symbol, \
    window_note
from .output import trace_file, write_text_atomic
from .turbulence import read_spectra
from .turbulence_figures import plot_psd, plot_unit

from gustrom.core.trace import read_csv

ROM_LABELS = {"combined": "ROM (combined)", "emd": "ROM (eigenmodes only)", "pod": "ROM (POD only)"}
ROM_STYLES = {"combined": dict(color="tab:red", ls="--"), "emd": dict(color="tab:green", ls="-."),
              "pod": dict(color="tab:purple", ls=":", lw=1.8)}
FOM_STYLE = dict(color="black", ls="-", lw=1.6)
LINEAR_FOM_STYLE = dict(color="tab:blue", ls="-", lw=1.2)
ZOOM_RE, ZOOM_IM = 2.0, 2.5
UNSTABLE_RE = 1e-6          # [1/s]: neutral roots (translations, heading) sit at round-off from zero
FMU_CONVERGENCE_FIGURE = "fmu_convergence.png"   #: written by `gustrom validate` (harness/validation_plots.py)

# (column, panel title) of the eight panels of a case figure; units from PLOT_UNITS.
CASE_PANELS: tuple[tuple[str, str], ...] = (
    ("theta", "pitch angle"),
    ("theta_dot", "pitch rate"),
    ("Fz", "vertical force (body axes, z down)"),
    ("My", "pitching moment about the CG (body axes)"),
    ("CL", "lift coefficient"),
    ("Cm", "pitching-moment coefficient"),
    ("load_factor", "load factor"),
    ("z_dot", "vertical velocity (z down)"),
)
#: the panels of a lateral gust case and of the gust from 45° (both directions' loads and rates)
LATERAL_CASE_PANELS: tuple[tuple[str, str], ...] = (
    ("phi", "roll angle"),
    ("phi_dot", "roll rate"),
    ("psi", "heading angle"),
    ("psi_dot", "yaw rate"),
    ("Fy", "side force (body axes, y right)"),
    ("Mx", "rolling moment about the CG (body axes)"),
    ("Mz", "yawing moment about the CG (body axes)"),
    ("y_dot", "lateral velocity (y right)"),
)
OBLIQUE_CASE_PANELS: tuple[tuple[str, str], ...] = (
    CASE_PANELS[1], CASE_PANELS[2], CASE_PANELS[3], CASE_PANELS[6],
    LATERAL_CASE_PANELS[1], LATERAL_CASE_PANELS[4], LATERAL_CASE_PANELS[5], LATERAL_CASE_PANELS[6],
)
PANELS_BY_DIRECTION = {"vertical": CASE_PANELS, "lateral": LATERAL_CASE_PANELS, "oblique": OBLIQUE_CASE_PANELS}


# ----------------------------------------------------------------------------------------- helpers
def fmt(value: Any, spec: str = ".3g", none: str = "–") -> str:
    """A number formatted with ``spec``; ``none`` for missing or non-numeric, 'inf'/'nan' spelled out."""
    if value is None:
        return none
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value or none
    if isinstance(value, (int, np.integer)) and spec.endswith("g"):
        return str(int(value))          # counts stay exact
    try:
        x = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    if isinstance(value, (int, np.integer)) and spec.endswith("d"):
        return format(int(value), spec)
    try:
        return format(x, spec)
    except ValueError:
        return format(x, ".3g")


def fmt_pct(fraction: Any, spec: str = ".3g") -> str:
    """A fraction shown in per cent (0.0123 → '1.23')."""
    try:
        return fmt(100.0 * float(fraction), spec)
    except (TypeError, ValueError):
        return fmt(None)


def fmt_complex(re_: Any, im: Any, spec: str = ".4g", pair: bool = False) -> str:
    """``re ± im i`` (``pair``: a conjugate pair), or ``re`` for a real value."""
    if re_ is None:
        return fmt(None)
    im = 0.0 if im is None else float(im)
    if abs(im) <= 1e-12 * max(1.0, abs(float(re_))):      # round-off on a real root
        im = 0.0
    if im == 0.0:
        return fmt(re_, spec)
    sign = "±" if pair else ("+" if im > 0 else "−")
    return f"{fmt(re_, spec)} {sign} {fmt(abs(im), spec)}i"


def _md_cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def md_table(header: Iterable[str], rows: Iterable[Iterable[Any]]) -> list[str]:
    """A Markdown table as lines."""
    header = list(header)
    lines = ["| " + " | ".join(_md_cell(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
    return lines


def not_available(what: str, why: str) -> str:
    """The line shown for a missing section."""
    return f"_{what}: not available ({why})._"


def safe_name(name: str) -> str:
    """A file-name stem from a case name."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)).strip("._")
    return stem or "case"


def fmu_figure_name(case: str) -> str:
    """File name (in OUT/report) of `gustrom validate`'s figure of ``case``."""
    return f"fmu_{safe_name(case)}.png"


def read_trace(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Columns (with 'time') and units of a trace CSV (:func:`gustrom.core.trace.read_csv`)."""
    trace = read_csv(path)
    return {"time": trace.time, **trace.columns}, {"time": "s", **trace.units}


# ----------------------------------------------------------------------------------------- figures
def case_curves(case: CaseEntry, out: Path) -> list[tuple[str, dict, dict[str, np.ndarray]]]:
    """(label, line style, columns) of every trace of a case, the FOM reference first."""
    curves = [("FOM (nonlinear)" if case.kind == "nonlinear" else "FOM", FOM_STYLE,
               read_trace(trace_file(out, case.reference))[0])]
    for key, rel in case.extra.items():
        style = LINEAR_FOM_STYLE if key == "linear" else dict(color="tab:gray", ls="-", lw=1.0)
        curves.append((f"FOM ({key})", style, read_trace(trace_file(out, rel))[0]))
    for variant, rel in case.roms.items():
        curves.append((ROM_LABELS.get(variant, f"ROM ({variant})"),
                       ROM_STYLES.get(variant, dict(color="tab:orange", ls="--")), read_trace(trace_file(out, rel))[0]))
    return curves


def case_window(case: CaseEntry, ref: dict[str, np.ndarray]) -> tuple[float, float]:
    """The time window a case's figures show: the whole run, or a gust's (:func:`.figures.gust_window`)."""
    if case.H_m is None:
        return float(ref["time"][0]), float(ref["time"][-1])
    return gust_window(ref["time"], ref, case.gust_front_s or 0.0, LOAD_COLUMNS_BY_DIRECTION[case.direction])


def plot_case(case: CaseEntry, out: Path, report_dir: Path, t_from: float = 0.0) -> str:
    """Figure of one case (FOM against the ROM variants), compared from ``t_from`` on (shaded before);
    returns its file name."""
    curves = case_curves(case, out)
    ref = curves[0][2]
    window = case_window(case, ref)
    fig = Figure(figsize=(11, 11))
    axes = fig.subplots(4, 2, sharex=True)
    for ax, (col, title) in zip(axes.flat, PANELS_BY_DIRECTION[case.direction]):
        unit = PLOT_UNITS[col]
        present = [(lab, style, cols) for lab, style, cols in curves if col in cols]
        for lab, style, cols in present:
            shown = in_window(cols["time"], window)
            ax.plot(cols["time"][shown], unit.scale * cols[col][shown], label=lab, **style)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(unit.label)
        style_axes(ax)
        if t_from > 0:
            ax.axvspan(window[0], t_from, color="0.9", zorder=0)
        if not any(np.any(cols[col] != 0.0) for _l, _s, cols in present):
            ax.text(0.5, 0.6, "zero in all traces", ha="center", va="center", transform=ax.transAxes, color="0.4")
    axes[0, 0].set_xlim(*window)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), frameon=False, bbox_to_anchor=(0.5, 0.995))
    fig.suptitle(case.title + (f" (compared from t = {t_from:g} s)" if t_from > 0 else "")
                 + window_note(window, ref["time"]), y=0.965)
    # fixed margins: tight_layout on eight panels costs about a second per figure
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.05, top=0.91, hspace=0.34, wspace=0.27)
    fname = f"case_{safe_name(case.name)}.png"
    save_figure(fig, report_dir / fname)
    return fname


STATION_PANELS = {"local": ("shear", "bending", "torque"), "body": ("F_z", "M_x", "M_y")}
"""The three components of a station the figures show, by the kind of its axes."""



def station_unit(component: str, components: list[str]) -> PlotUnit:
    """kN for a station force (the first three components), kN m for a moment."""
    force = components.index(component) < 3
    return PlotUnit(1e-3, component, "kN" if force else "kN m")


def plot_stations(case: CaseEntry, out: Path, report_dir: Path, stations: list[StationInfo],
                  t_from: float = 0.0) -> str | None:
    """Figure of the station-load increments of one case (FOM against the ROMs), compared from ``t_from``
    on (shaded before); None without stations."""
    curves = case_curves(case, out)
    ref = curves[0][2]
    shown_stations = [st for st in stations if f"{st.name}.{STATION_PANELS[st.axes][0]}" in ref]
    if not shown_stations:
        return None
    window = case_window(case, ref)
    fig = Figure(figsize=(12, 2.2 * len(shown_stations) + 1.2))
    axes = np.atleast_2d(fig.subplots(len(shown_stations), 3, sharex=True))
    units = {f"{st.name}.{c}": station_unit(c, st.components).unit for st in shown_stations
             for c in STATION_PANELS[st.axes]}
    peaks = {col: float(np.max(np.abs(ref[col]))) for col in units}
    largest = {u: max(p for col, p in peaks.items() if units[col] == u) for u in set(units.values())}
    for row, st in zip(axes, shown_stations):
        for ax, comp in zip(row, STATION_PANELS[st.axes]):
            col, unit = f"{st.name}.{comp}", station_unit(comp, st.components)
            ax.set_title(f"{st.name}: Δ{comp}", fontsize=10)
            ax.set_ylabel(f"Δ{comp} [{unit.unit}]")
            style_axes(ax)
            if t_from > 0:
                ax.axvspan(window[0], t_from, color="0.9", zorder=0)
            if peaks[col] <= STATION_ROUND_OFF * largest[unit.unit]:
                ax.text(0.5, 0.5, "zero by symmetry (round-off)", ha="center", va="center", transform=ax.transAxes,
                        color="0.4")
                continue
            for lab, style, cols in curves:
                if col in cols:
                    keep = in_window(cols["time"], window)
                    ax.plot(cols["time"][keep], unit.scale * cols[col][keep], label=lab, **style)
    axes[0, 0].set_xlim(*window)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), frameon=False, bbox_to_anchor=(0.5, 0.998))
    fig.suptitle(f"{case.title}: monitoring-station loads" + window_note(window, ref["time"]),
                 y=1.0 - 0.5 / fig.get_figheight())
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.6 / fig.get_figheight(), top=1.0 - 1.0 / fig.get_figheight(),
                        hspace=0.45, wspace=0.3)
    fname = f"stations_{safe_name(case.name)}.png"
    save_figure(fig, report_dir / fname)
    return fname


def section_stations(stations: list[StationInfo]) -> list[str]:
    """The monitoring stations and their 1 g trim loads."""
    if not stations:
        return []
    rows = []
    for st in stations:
        comps = STATION_PANELS[st.axes]
        values = [st.trim[st.components.index(c)] for c in comps]
        rows.append([st.name, st.surface, st.axes, fmt(1e-3 * st.mass_outboard_kg, ".4g"),
                     *(fmt(1e-3 * v, ".5g") for v in values)])
    lines = ["## Monitoring stations", ""]
    lines += md_table(["station", "surface", "axes", "mass outboard [t]", "1 g shear (F_z) [kN]",
                       "1 g bending (M_x) [kN m]", "1 g torque (M_y) [kN m]"], rows)
    lines += ["", "Station loads: the resultant of the aerodynamic and inertial loads on the part outboard of the "
              "cut, about the station point, in the station's axes (local: shear along the surface normal, bending "
              "about the chordwise axis, torque about the spanwise axis; body-axis stations show F_z, M_x, M_y). "
              "The time histories show the increments from these 1 g values."]
    return lines


def style_axes(ax: Axes) -> None:
    """Grid, zero line and scientific tick labels of a time-history panel."""
    ax.grid(True, alpha=0.3)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)


def pod_energy(pod: PodInfo) -> tuple[np.ndarray, np.ndarray] | None:
    """(σ²/Σσ², cumulative energy fraction) of the POD snapshots, or None without singular values."""
    sv = np.asarray(pod.singular_values, float)
    if not (sv.size and np.all(np.isfinite(sv)) and np.sum(sv**2) > 0):
        return None
    e = sv**2 / np.sum(sv**2)
    return e, np.cumsum(e)


def plot_pod(pod: PodInfo, report_dir: Path) -> str | None:
    """POD energy spectrum: normalised σ² (log) and cumulative energy; returns the file name."""
    energy = pod_energy(pod)
    if energy is None:
        return None
    e, cum = energy
    idx = np.arange(1, e.size + 1)
    fig = Figure(figsize=(11, 4.2), layout="tight")
    a1, a2 = fig.subplots(1, 2)
    pos = e > 0
    a1.semilogy(idx[pos], e[pos], "o-", ms=4, color="tab:blue")
    a1.set(xlabel="POD mode index i [-]", ylabel="σᵢ² / Σσ² [-]", title="normalised singular values (energy per mode)")
    a1.grid(True, which="both", alpha=0.3)
    a2.plot(idx, 100.0 * cum, "o-", ms=4, color="tab:blue")
    resid = 1.0 - cum
    a2b = a2.twinx()
    rpos = resid > 0
    a2b.semilogy(idx[rpos], resid[rpos], "s--", ms=3, color="tab:gray", label="unresolved 1 − E")
    a2b.set_ylabel("unresolved energy 1 − E [-]", color="tab:gray")
    a2.set(xlabel="number of POD modes r [-]", ylabel="cumulative energy E(r) [%]", title="cumulative energy")
    a2.grid(True, alpha=0.3)
    for ax in (a1, a2):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if 0 < pod.n_modes <= e.size:
        for ax in (a1, a2):
            ax.axvline(pod.n_modes, color="tab:red", lw=0.8, ls=":")
        a2.text(pod.n_modes, 100.0 * cum[0], f" r = {pod.n_modes} kept", color="tab:red", va="bottom", ha="right")
    fig.suptitle(f"POD of the gust response ({pod.kind} snapshots)")
    fname = "pod_energy.png"
    save_figure(fig, report_dir / fname)
    return fname


def eigenvalue_sets(summary: BuildSummary) -> list[tuple[str, np.ndarray, dict]]:
    """(label, eigenvalues, marker style) for the eigenvalue figure, the non-empty ones."""
    rom = summary.rom
    sets = [("traced (operator-based identification)", np.array(rom.traced_eigenvalues, complex),
             dict(marker="o", ms=9, mfc="none", mec="black", mew=1.5, ls="none"))]
    markers = {"combined": ("x", "tab:red"), "emd": ("+", "tab:green"), "pod": ("^", "tab:purple")}
    for variant, v in rom.variants.items():
        m, c = markers.get(variant, ("d", "tab:orange"))
        sets.append((ROM_LABELS.get(variant, f"ROM ({variant})") + " Ψᴴ A Φ", np.array(v.eigenvalues, complex),
                     dict(marker=m, ms=7, color=c, mew=1.4, ls="none", mfc="none")))
    sets.append(("POD only on A_ff (Ψ_PODᴴ A_ff Φ_POD)", np.array(rom.pod_Aff_eigenvalues, complex),
                 dict(marker=".", ms=6, color="tab:blue", ls="none")))
    return [s for s in sets if s[1].size]


def plot_eigenvalues(summary: BuildSummary, report_dir: Path) -> str | None:
    """Paper Fig. 9: global view and zoom near the origin, Im λ ≥ 0; returns the file name."""
    sets = eigenvalue_sets(summary)
    if not sets:
        return None
    fig = Figure(figsize=(12, 5.6), layout="constrained")
    g, z = fig.subplots(1, 2)
    for label, ev, style in sets:
        up = ev[ev.imag >= -1e-9 * np.maximum(1.0, np.abs(ev))]   # real roots with round-off stay
        up = up.real + 1j * np.abs(up.imag)
        g.plot(up.real, up.imag, label=label, **style)
        zz = up[(np.abs(up.real) < ZOOM_RE) & (up.imag < ZOOM_IM)]
        z.plot(zz.real, zz.imag, label=label, **style)
    g.set(xlabel="Re λ [1/s]", ylabel="Im λ [rad/s]", title="global view (Im λ ≥ 0)")
    z.set(xlabel="Re λ [1/s]", ylabel="Im λ [rad/s]", title=f"zoom: |Re λ| < {ZOOM_RE:g}, 0 ≤ Im λ < {ZOOM_IM:g}",
          xlim=(-ZOOM_RE, ZOOM_RE), ylim=(-0.05 * ZOOM_IM, ZOOM_IM))
    for ax in (g, z):
        ax.axvline(0.0, color="0.6", lw=0.7)
        ax.axhline(0.0, color="0.6", lw=0.7)
        ax.grid(True, alpha=0.3)
    handles, labels = g.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("eigenvalues: identification, reduced matrices and POD on A_ff")
    fname = "eigenvalues.png"
    save_figure(fig, report_dir / fname)
    return fname


# ----------------------------------------------------------------------------------------- sections
def section_build(summary: BuildSummary) -> list[str]:
    """What was built: aircraft, preset, FOM size, flight condition and trim."""
    ac, fom = summary.aircraft, summary.fom
    trim = fom.trim
    return ["## What was built", "",
            f"- **Aircraft:** {fmt(ac.name)}, preset **{fmt(ac.preset)}**",
            f"- **Full-order model:** {fmt(fom.n_fluid)} fluid states (wake circulations) + {fmt(fom.n_rigid)} "
            f"rigid-body states; {fmt(fom.n_panels)} panels, {fmt(fom.n_strips)} strips",
            f"- **Flight condition:** U∞ = {fmt(fom.speed_m_s, '.4g')} m/s, ρ = {fmt(fom.density_kg_m3, '.4g')} kg/m³",
            f"- **Trim:** α = {fmt(trim.alpha_deg, '.4g')} deg, tail incidence = {fmt(trim.tail_incidence_deg, '.4g')} "
            f"deg, C_L = {fmt(trim.CL, '.4g')}, thrust = {fmt(1e-3 * trim.thrust_N, '.4g')} kN"]


def _collapse_pairs(modes: list[ModeRow]) -> list[tuple[ModeRow, bool]]:
    """Modes with each conjugate pair shown once (the row with Im λ > 0); (row, is_pair)."""
    kept: list[tuple[ModeRow, bool]] = []
    for m in modes:
        partner = m.eigenvalue_im != 0 and any(
            o is not m and o.name == m.name
            and math.isclose(o.eigenvalue_re, m.eigenvalue_re, rel_tol=1e-6, abs_tol=1e-12)
            and math.isclose(o.eigenvalue_im, -m.eigenvalue_im, rel_tol=1e-6, abs_tol=1e-12) for o in modes)
        if partner and m.eigenvalue_im < 0:
            continue
        kept.append((m, partner))
    return kept


def section_identification(summary: BuildSummary) -> list[str]:
    """Identified flight-dynamics modes."""
    idn = summary.identification
    lines = ["## Identified flight-dynamics modes", "",
             f"Operator-based identification, variant **{fmt(idn.variant)}**. Each λ is checked against the coupled "
             "FOM's eigenvalue found by shift-invert Arnoldi next to it; conjugate pairs are shown once (±).", ""]
    rows = []
    for m, pair in _collapse_pairs(idn.modes):
        if m.time_to_half_s is not None:
            t_amp = f"{fmt(m.time_to_half_s)} (half)"
        elif m.time_to_double_s is not None:
            t_amp = f"{fmt(m.time_to_double_s)} (double)"
        else:
            t_amp = fmt(None)
        rows.append([fmt(m.name), fmt_complex(m.eigenvalue_re, m.eigenvalue_im, pair=pair), fmt(m.omega_n),
                     fmt(m.zeta), fmt(m.period_s), t_amp,
                     fmt_complex(m.arnoldi_eigenvalue_re, m.arnoldi_eigenvalue_im, pair=pair),
                     fmt(m.rel_error, ".2e"), fmt(m.dominant)])
    lines += md_table(["mode", "λ [1/s]", "ω_n [rad/s]", "ζ [-]", "period [s]", "time to half / double [s]",
                       "Arnoldi λ [1/s]", "rel. error [-]", "dominant components"], rows)
    solves = idn.lfd_solves
    parts = ", ".join(f"{k} {fmt(solves[k])}" for k in ("gaf", "tracing", "eigenvectors") if k in solves)
    lines += ["", f"bi-orthonormality error max|ΨᴴΦ − I| = {fmt(idn.bi_orthonormality_error, '.2e')}; "
              f"LFD solves: {parts}; total **{fmt(solves.get('total'))}**; {fmt(idn.seconds)} s."]
    return lines


def section_pod(summary: BuildSummary, fig: str | None) -> list[str]:
    """POD modes, snapshot kind and energy."""
    pod = summary.pod
    k = np.asarray(pod.k, float)
    k_txt = f"{k.size} reduced frequencies k ∈ [{fmt(k.min())}, {fmt(k.max())}]" if k.size else "no snapshot frequencies"
    lines = ["## POD of the gust response", "",
             f"- **Modes kept:** {fmt(pod.n_modes)} ({fmt(pod.kind)} snapshots, {k_txt}, plus conjugates); "
             f"LFD solves {fmt(pod.lfd_solves)}"]
    energy = pod_energy(pod)
    if energy is None:
        return lines + ["- " + not_available("POD energy spectrum", "no singular values in summary.json")]
    _e, cum = energy
    if 0 < pod.n_modes <= cum.size:
        kept = float(cum[pod.n_modes - 1])
        lines.append(f"- **Energy captured by the {pod.n_modes} kept modes:** {fmt_pct(kept, '.6g')} % "
                     f"(unresolved 1 − E = {fmt(max(1.0 - kept, 0.0), '.2e')})")
    for level in (0.99, 0.9999):
        r = int(np.searchsorted(cum, level - 1e-12) + 1)
        if r <= cum.size:
            lines.append(f"- modes for {100 * level:g} % of the energy: {r}")
    return lines + (["", f"![POD energy spectrum]({fig})"] if fig else [])


def section_rom(summary: BuildSummary, fig: str | None) -> list[str]:
    """ROM orders and the eigenvalue figure."""
    rom = summary.rom
    rows = []
    for variant, v in rom.variants.items():
        ev = np.array(v.eigenvalues, complex)
        rows.append([ROM_LABELS.get(variant, variant), fmt(v.order),
                     fmt(float(ev.real.max())) if ev.size else fmt(None), fmt(int(np.sum(ev.real > UNSTABLE_RE)))])
    lines = ["## Reduced-order models", ""]
    lines += md_table(["variant", "order", "max Re λ [1/s]", f"eigenvalues with Re λ > {UNSTABLE_RE:g} 1/s"], rows)
    lines += ["", f"Real-valued realisation used for time stepping: {fmt(rom.n_states)} states."]
    aero = dict(rom.aero_states)
    if aero:
        groups = {k: v for k, v in aero.items() if k not in ("projected", "order")}
        lines += ["", f"GustROM (the split system's aerodynamic ROM): {fmt(aero['projected'])} states projected"
                  + (f", {fmt(aero['order'])} after its balanced truncation ("
                     + ", ".join(f"{k} {fmt(v)}" for k, v in groups.items()) + ")" if groups else "") + "."]
    if fig:
        lines += ["", "Eigenvalues (paper Fig. 9): traced flight-dynamics eigenvalues, eigenvalues of each ROM's "
                  "reduced matrix Ψᴴ A Φ, and of the POD-only projection of A_ff; negative imaginary parts omitted.",
                  "", f"![eigenvalues]({fig})"]
    return lines


def result_cell(row: ComparisonRow) -> str:
    """The result column of a report table."""
    if not row.gated:
        return f"{'pass' if row.passed else 'fail'} (reported, not gated)"
    return "pass" if row.passed else "**FAIL**"


def section_validation(summary: BuildSummary) -> list[str]:
    """Validation error table and the overall verdict."""
    val = summary.validation
    rows = []
    for c in condensed_rows(val.cases):
        case = c.case + (f" (from t = {fmt(c.from_s)} s)" if c.from_s else "")
        rows.append([case, symbol(c.quantity), ROM_LABELS.get(c.rom, fmt(c.rom)), fmt_pct(c.peak_rel_error),
                     fmt_pct(c.nrmse), fmt_pct(c.tolerance), result_cell(c)])
    lines = ["## Validation: ROM against FOM", "",
             "Peak error = |max|y_ROM| − max|y_FOM|| / max|y_FOM|; NRMSE = RMS(y_ROM − y_FOM) / max|y_FOM|. "
             "The monitoring-station loads of a case and ROM are one row: the largest errors over their components "
             "(summary.json lists each).",
             f"Gated rows: {val.gated}.", ""]
    lines += md_table(["case", "quantity", "ROM", "peak error [%]", "NRMSE [%]", "tolerance [%]", "result"], rows)
    gated = [c for c in val.cases if c.gated]
    failed = [c for c in gated if not c.passed]
    reported = [c for c in val.cases if not c.gated and not c.passed]
    note = f" {len(reported)} reported (not gated) comparison(s) are out of tolerance." if reported else ""
    lines.append("")
    if val.passed:
        lines.append(f"**Verdict: PASS** — all {len(gated)} gated comparisons within tolerance.{note}")
    else:
        which = ", ".join(f"{c.case}/{c.quantity}/{c.rom}" for c in failed[:8])
        more = f" and {len(failed) - 8} more" if len(failed) > 8 else ""
        lines.append(f"**Verdict: FAIL** — {len(failed)} of {len(gated)} gated comparisons out of tolerance"
                     + (f": {which}{more}." if which else ".") + note)
    fd = summary.fourier_vs_time_domain
    lines += ["", f"Frequency-domain (Fourier superposition) against time-stepped ROM, case {fmt(fd.case)}, "
              f"{ROM_LABELS.get(fd.rom, fmt(fd.rom))}: max. relative difference {fmt(fd.max_rel_difference, '.2e')}."]
    return lines


def psd_figure_wanted(quantity: str) -> bool:
    """Every integrated load gets a PSD figure; a station the three components its load figures show."""
    station, _, component = quantity.partition(".")
    return not component or any(component in comps for comps in STATION_PANELS.values())


def section_turbulence(summary: BuildSummary, out: Path, report_dir: Path | None) -> list[str]:
    """Continuous turbulence per direction (:mod:`.turbulence`): the Ā/N₀ table, its verdict and a PSD figure per load."""
    lines = ["## Continuous turbulence (CS-25.341(b), frequency domain)", ""]
    if summary.turbulence is None:
        return lines + [not_available("continuous turbulence", "built by an older gustrom")]
    for a in summary.turbulence:
        lines += [f"### {a.direction.capitalize()} turbulence: {ROM_LABELS.get(a.rom, a.rom)} against the FOM", "",
                  f"- **Spectrum:** von Kármán, one-sided, L = {fmt(a.scale_m)} m; U = {fmt(a.speed_m_s, '.4g')} m/s "
                  f"TAS at {fmt(a.altitude_m, '.5g')} m",
                  f"- **Intensity:** U_σ = U_σref F_g = {fmt(a.u_sigma_ref_m_s, '.4g')} × {fmt(a.fg)} = "
                  f"{fmt(a.u_sigma_m_s, '.4g')} m/s TAS",
                  f"- **Band:** {fmt(a.omega_min_rad_s)} to {fmt(a.omega_max_rad_s, '.4g')} rad/s (k ≤ {fmt(a.k_max)}), "
                  f"{fmt(a.n_frequencies)} frequencies adapted to the ROM; quadrature error {fmt(a.quadrature_error, '.1e')}",
                  f"- **FOM:** exact frequency response at the same frequencies, {fmt(a.lfd_solves)} LFD solves, "
                  f"{fmt(a.fom_seconds)} s", ""]
        rows = []
        for r in a.rows:
            pu = plot_unit(r.quantity, r.unit)
            if not r.excited:
                rows.append([f"{pu.symbol} [{pu.unit}]", *[fmt(None)] * 8, f"not gated: {r.note}"])
                continue
            rows.append([f"{pu.symbol} [{pu.unit}]", fmt(pu.scale * r.A_bar_rom, ".5g"),
                         fmt(None if r.A_bar_fom is None else pu.scale * r.A_bar_fom, ".5g"), fmt_pct(r.A_bar_rel_error),
                         fmt(r.N0_rom_hz, ".4g"), fmt(r.N0_fom_hz, ".4g"), fmt_pct(r.N0_rel_error),
                         fmt(pu.scale * r.design_increment, ".4g"),
                         f"{fmt_pct(r.band_doubled_A_bar, '.2g')} / {fmt_pct(r.band_doubled_N0, '.2g')}",
                         ("pass" if r.passed else "**FAIL**") if r.gated else f"not gated: {r.note}"])
        lines += md_table(["load [unit]", "Ā ROM [unit/(m/s)]", "Ā FOM", "Ā error [%]", "N₀ ROM [Hz]", "N₀ FOM [Hz]",
                           "N₀ error [%]", "Ā U_σ [unit]", "band top ×2: ΔĀ / ΔN₀ [%]", "result"], rows)
        gated = [r for r in a.rows if r.gated]
        failed = [r.quantity for r in gated if not r.passed]
        lines += ["", f"**Verdict: {'PASS' if a.passed else 'FAIL'}** — {len(gated) - len(failed)} of {len(gated)} "
                  "gated loads within tolerance on Ā and N₀" + (f"; out: {', '.join(failed)}." if failed else "."),
                  "", "Ā is the RMS load per m/s RMS gust and N₀ the characteristic frequency, both over the band; "
                  "the design increment is Ā U_σ. The band-top column is the ROM's change when the band's top is "
                  "doubled, what lies beyond the band the ROM is built for (N₀ weights it by ω²)."]
        if a.psd_file and report_dir is not None:
            spectra = read_spectra(trace_file(out, a.psd_file), a.direction, a.speed_m_s)
            label = ROM_LABELS.get(a.rom, a.rom)
            for r in (r for r in gated if psd_figure_wanted(r.quantity)):
                fig = plot_psd(spectra, a, r.quantity, report_dir, FOM_STYLE, label, ROM_STYLES.get(a.rom, {}))
                lines += ["", f"![{a.direction} turbulence PSD of {r.quantity}]({fig})"]
        lines.append("")
    return lines


def section_cost(summary: BuildSummary) -> list[str]:
    """Cost in LFD solves and seconds, against the paper's 80/48."""
    cost = summary.cost
    paper = cost.paper
    rows = [
        ["ROM build, LFD solves", fmt(cost.lfd_solves), fmt(paper.build_lfd)],
        ["one FOM gust run, LFD-solve equivalent", fmt(cost.fom_run_lfd_equivalent), fmt(paper.fom_lfd)],
        ["build / one FOM run", fmt(cost.build_to_fom_ratio), fmt(paper.build_lfd / paper.fom_lfd)],
        ["ROM build [s]", fmt(cost.build_seconds), fmt(None)],
        ["one FOM gust run [s]", fmt(cost.fom_gust_seconds), fmt(None)],
        ["one ROM gust run [s]", fmt(cost.rom_gust_seconds), fmt(None)],
        ["speed-up of a gust run (FOM / ROM)", fmt(cost.speedup), fmt(None)],
    ]
    if "turbulence_fom" in cost.lfd_solves_detail:
        rows.append(["continuous-turbulence check, FOM LFD solves (not part of the ROM build)",
                     fmt(cost.lfd_solves_detail["turbulence_fom"]), fmt(None)])
    lines = ["## Cost", ""] + md_table(["", "this build", "paper"], rows)
    if cost.build_to_fom_ratio > 0:
        lines += ["", f"The ROM pays for itself after about {fmt(math.ceil(cost.build_to_fom_ratio))} gust run(s); "
                  "every further gust length, amplitude or direction costs only a ROM run."]
    return lines


def section_cases(summary: BuildSummary, out: Path, report_dir: Path | None) -> list[str]:
    """Case list and one figure per case (none without ``report_dir``)."""
    rows = [[c.name, c.kind, fmt(c.H_m), fmt(c.amplitude_m_s), ", ".join(ROM_LABELS.get(v, v) for v in c.roms) or fmt(None)]
            for c in summary.cases]
    lines = ["## Time histories", ""]
    lines += md_table(["case", "kind", "gust gradient H [m]", "amplitude [m/s]", "ROMs run"], rows)
    lines += ["", "Loads are body-axis perturbations about the CG (z down: an up-gust gives negative ΔF_z); "
              "ΔC_L, ΔC_m and Δn_z are increments from trim. Gust cases are shown where the gust acts: from its "
              "front to where the loads have decayed below a tenth of their peak, with a margin."]
    if report_dir is None:
        return lines
    t_from = {r.case: r.from_s for r in summary.validation.cases if r.from_s}
    for c in summary.cases:
        fig = plot_case(c, out, report_dir, t_from.get(c.name, 0.0))
        lines += ["", f"### {c.title}", "", f"![{_md_cell(c.title)}]({fig})"]
        st_fig = plot_stations(c, out, report_dir, summary.fom.stations, t_from.get(c.name, 0.0))
        if st_fig:
            lines += ["", f"![{_md_cell(c.title)}: monitoring-station loads]({st_fig})"]
    return lines


def section_fmus(validation: ValidationDocument | None, report_dir: Path) -> list[str]:
    """The FMUs co-simulated against the FOM (``OUT/validation.json`` of `gustrom validate`)."""
    lines = ["## FMUs co-simulated against the FOM (`gustrom validate`)", ""]
    if validation is None:
        return lines + [not_available("FMU validation", "run `gustrom validate OUT` (or `gustrom demo`)")]
    rows = [[r.case, fmt(r.comparison), symbol(r.quantity), fmt_pct(r.peak_rel_error), fmt_pct(r.nrmse),
             fmt(1000 * r.peak_time_shift_s, ".2f"), fmt_pct(r.tolerance), result_cell(r)] for r in validation.cases]
    failed = sum(1 for r in validation.cases if r.gated and not r.passed)
    flavour = "native C FMUs (FMI 2.0)" if validation.fmus == "native" else "pythonfmu FMUs"
    others = [m for m in validation.masters if m != "fmpy"]
    lines += [f"Split system GustGenerator → GustROM ⇄ FlightDynamics6DOF and CoupledGustROM, {flavour}, each "
              "driven by fmpy (`harness/cosim.py`, Jacobi, communication step = the reference's Δt), against the FOM "
              "reference traces and against each other"
              + (f"; also run by {' and '.join(others)}, each against the fmpy run" if others else "")
              + ". Tolerances apply to the peak error and the NRMSE; the peak-time shift is reported.", ""]
    lines += md_table(["case", "comparison", "quantity", "peak error [%]", "NRMSE [%]", "peak-time shift [ms]",
                       "tolerance [%]", "result"], rows)
    lines += ["", f"**Verdict: {'PASS' if validation.passed else 'FAIL'}** ({failed} gated comparison(s) out of "
              "tolerance)."]
    for case in dict.fromkeys(r.case for r in validation.cases if not r.comparison.startswith("SSP")):
        if (report_dir / fmu_figure_name(case)).is_file():
            lines += ["", f"![FMUs against the FOM, {case}]({fmu_figure_name(case)})"]
    if validation.convergence:
        lines += ["", f"### Communication-step convergence (case {fmt(validation.convergence_case)}, split system)", ""]
        lines += md_table(["step h [ms]", "max NRMSE against the finest run", "observed order"],
                          [[fmt(1000 * c.step_s), fmt(c.error, ".3e"), fmt(c.order, ".2f")]
                           for c in validation.convergence])
        lines += ["", "First order is expected: FlightDynamics6DOF holds its load inputs over a step."]
        if (report_dir / FMU_CONVERGENCE_FIGURE).is_file():
            lines += ["", f"![error against the communication step]({FMU_CONVERGENCE_FIGURE})"]
    for run in validation.turbulence:
        lines += ["", f"### Continuous turbulence in the time domain ({run.direction}; von Kármán GustGenerator → "
                  f"CoupledGustROM, seed {run.seed}, {fmt(run.t_end)} s at h = {fmt(1000 * run.h)} ms)", "",
                  "Each load's RMS from {0} s on against Ā·σ of the build's frequency-domain analysis; tolerance "
                  "3/(2√(B T)) + 1 % (B the load's statistical bandwidth).".format(fmt(run.settle)), ""]
        lines += md_table(["load", "unit", "RMS", "Ā·σ", "error [%]", "tolerance [%]", "result"],
                          [[symbol(r.quantity), r.unit, fmt(r.rms, ".5g"), fmt(r.a_bar_sigma, ".5g"),
                            fmt_pct(r.rel_error), fmt_pct(r.tolerance), "ok" if r.passed else "FAIL"]
                           for r in run.rows])
    t = validation.timing
    lines += ["", f"Cost ({t.case}, {fmt(t.simulated_s)} s of flight, h = {fmt(1000 * t.step_s)} ms): split "
              f"co-simulation {fmt(t.split_cosim_s)} s (real-time factor {fmt(validation.realtime_factor)}), "
              f"CoupledGustROM {fmt(t.coupled_cosim_s)} s, in-process ROM {fmt(t.in_process_rom_s)} s."]
    return lines


# ----------------------------------------------------------------------------------------- entry
def write_report(out: Path) -> Path:
    """Write ``out/report/index.md`` and its PNG figures from the build output folder ``out``.

    Reads only ``out/summary.json``, the trace CSVs it names inside ``out`` and, if present,
    ``out/validation.json``. Returns the path of ``index.md``.
    """
    out = Path(out)
    summary = BuildSummary.read(out / BuildSummary.FILE_NAME)
    validation_path = out / ValidationDocument.FILE_NAME
    validation = ValidationDocument.read(validation_path) if validation_path.is_file() else None
    report_dir = out / "report"
    report_dir.mkdir(parents=True, exist_ok=True)
    lines = [f"# gustrom build report — {summary.aircraft.name} ({summary.aircraft.preset} preset)", "",
             "Gust reduced-order model of the free-flying aircraft: flight-dynamics eigenmodes of the coupled "
             "Jacobian (operator-based identification) plus POD modes of the gust response in one projection "
             "basis, validated against full-order (FOM) time-domain runs.", ""]
    figures = summary.options.get("report_figures", True) is not False
    if not figures:
        lines += ["_Figures not drawn (build option report_figures = false); the traces are in `reference/` and "
                  "`rom/traces/`._", ""]
    fig_dir = report_dir if figures else None
    pod_fig = plot_pod(summary.pod, report_dir) if figures else None
    eig_fig = plot_eigenvalues(summary, report_dir) if figures else None
    for section in (section_build(summary), section_stations(summary.fom.stations), section_validation(summary),
                    section_turbulence(summary, out, fig_dir),
                    section_identification(summary),
                    section_pod(summary, pod_fig), section_rom(summary, eig_fig), section_cost(summary),
                    section_fmus(validation, report_dir), section_cases(summary, out, fig_dir)):
        lines += section + [""]
    return write_text_atomic(report_dir / "index.md", "\n".join(lines).rstrip() + "\n")
