"""Figures and the page of `gustrom sweep` (``OUT/sweep/``): loads against H and correlated loads.

- loads against H, ``loads_<direction>_<group>.png`` (group ``aircraft`` for the integrated loads, else a
  monitoring station): per excited load a panel with the largest and the smallest 1 g + increment of
  each run against the gust gradient, one colour per sense, the 1 g value dotted, the FOM spot checks
  as circles and the envelope's critical cases as stars;
- correlated loads, ``correlated_<direction>_<group>_<a>_<b>.png``: the time-correlated pair
  (a(t), b(t)) of every run, coloured by H, both senses, the convex hull of all of them (the
  "potato" a structure is designed to) and the four critical cases — a largest, a smallest,
  b largest, b smallest — marked and named with H and sense;
- ``index.md``: conditions, timing, the envelope and spot-check tables and the figures.

Values are plotted in the units of :func:`.turbulence_figures.plot_unit` (kN, kN m).
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from scipy.spatial import ConvexHull

from .figures import save_figure
from .report import fmt, fmt_pct, md_table, safe_name
from .sweep import SENSES, Sweep, run_values
from .turbulence import excited, is_station_load
from .turbulence_figures import PlotUnit, plot_unit

#: the correlated pairs per station axes (docs/design.md §2.5), and of the integrated loads
PAIRS = {"local": (("bending", "torque"), ("shear", "bending")), "body": (("F_z", "M_x"), ("M_x", "M_y")),
         "aircraft": (("load_factor", "My"), ("Fy", "Mz"))}
SENSE_COLOURS = ("tab:red", "tab:blue")
Plan = list[tuple[str, Callable[[Path], None]]]


def group_of(quantity: str) -> str:
    """The figure group of a load: its station, or ``aircraft`` for an integrated load."""
    return quantity.split(".", 1)[0] if is_station_load(quantity) else "aircraft"


def component_of(quantity: str) -> str:
    return quantity.split(".", 1)[1] if is_station_load(quantity) else quantity


def total_unit(quantity: str, si_unit: str) -> PlotUnit:
    """The plotted unit of a load's total value (1 g + increment): :func:`plot_unit` without the Δ."""
    pu = plot_unit(quantity, si_unit)
    return PlotUnit(pu.scale, pu.symbol.removeprefix("Δ"), pu.unit)


def unit_of(result: Sweep, quantity: str) -> PlotUnit:
    """:func:`total_unit` of one of the sweep's loads."""
    return total_unit(quantity, result.units[result.loads.index(quantity)])


def live_loads(result: Sweep, direction: str) -> set[str]:
    """The loads a gust of ``direction`` excites (increment ≥ NOT_EXCITED of the largest of its unit)."""
    ext = result.extremes[direction]
    peaks = np.maximum(np.abs(ext.high), np.abs(ext.low)).max(axis=1)
    return {q for q, on in zip(result.loads, excited(peaks, result.units, result.loads)) if on}


def plans(result: Sweep) -> Plan:
    """(file name, writer) of every figure, in page order."""
    out: Plan = []
    groups = list(dict.fromkeys(group_of(q) for q in result.loads))
    for d in result.extremes:
        live = live_loads(result, d)
        for g in groups:
            shown = [q for q in result.loads if group_of(q) == g and q in live]
            if shown:
                out.append((f"loads_{d}_{safe_name(g)}.png",
                            lambda folder, d=d, g=g, shown=shown: plot_against_h(result, d, g, shown, folder)))
            components = {component_of(q) for q in result.loads if group_of(q) == g}
            kind = "aircraft" if g == "aircraft" else ("local" if "bending" in components else "body")
            for a, b in PAIRS[kind]:
                qa, qb = (c if g == "aircraft" else f"{g}.{c}" for c in (a, b))
                if qa in live and qb in live:
                    out.append((f"correlated_{d}_{safe_name(g)}_{a}_{b}.png",
                                lambda folder, d=d, qa=qa, qb=qb: plot_correlated(result, d, qa, qb, folder)))
    return out


def figure_names(result: Sweep) -> list[str]:
    return [name for name, _ in plans(result)]


def write_figures(result: Sweep, folder: Path) -> None:
    from tqdm import tqdm
    for name, write in tqdm(plans(result), desc="sweep figures", unit="figure", leave=False):
        write(Path(folder) / name)


def plot_against_h(result: Sweep, direction: str, group: str, shown: list[str], path: Path) -> None:
    """The loads of one group against H (module docstring)."""
    doc = result.document
    grads = np.asarray(doc.gradients_m)
    ncol = 3
    nrow = -(-len(shown) // ncol)
    fig = Figure(figsize=(4.2 * ncol, 3.3 * nrow + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    env = {r.quantity: r for r in doc.envelope}
    for ax, q in zip(axes, shown):
        i = result.loads.index(q)
        pu = unit_of(result, q)
        for (sense, sign), colour in zip(SENSES[direction], SENSE_COLOURS):
            high, low = run_values(result.one_g, result.extremes[direction], sign)
            ax.plot(grads, pu.scale * high[i], color=colour, ls="-", marker=".", ms=3, lw=1.0, label=f"{sense}: max")
            ax.plot(grads, pu.scale * low[i], color=colour, ls="--", marker=".", ms=3, lw=1.0, label=f"{sense}: min")
        ax.axhline(pu.scale * result.one_g[i], color="tab:gray", ls=":", lw=1.0, label="1 g")
        spots = [c for c in doc.spot_checks if c.direction == direction and c.quantity == q]
        for c in spots:               # the FOM's run of the first sense, and its negation (the second)
            mirrored = (2 * result.one_g[i] - c.fom_min, 2 * result.one_g[i] - c.fom_max)
            for v in (c.fom_max, c.fom_min, *mirrored):
                ax.plot(c.H_m, pu.scale * v, "o", mfc="none", mec="black", ms=6)
        if spots:
            ax.plot([], [], "o", mfc="none", mec="black", label="FOM spot check")
        r = env[q]
        for value, h, d in ((r.maximum, r.max_H_m, r.max_direction), (r.minimum, r.min_H_m, r.min_direction)):
            if d == direction:
                ax.plot(h, pu.scale * value, "*", color="gold", mec="black", ms=12, zorder=5)
        ax.plot([], [], "*", color="gold", mec="black", label="envelope (critical H)")
        ax.set(xlabel="gust gradient H [m]", ylabel=f"{pu.symbol} [{pu.unit}]", title=component_of(q))
        ax.grid(True, alpha=0.3)
    for ax in axes[len(shown):]:
        ax.set_visible(False)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=7, fontsize=8)
    where = "integrated loads (body axes, about the CG)" if group == "aircraft" else f"monitoring station {group}"
    fig.suptitle(f"CS-25 discrete gust, {direction}: 1 g + increment, largest and smallest of each run — {where}")
    save_figure(fig, path)


def plot_correlated(result: Sweep, direction: str, qa: str, qb: str, path: Path) -> None:
    """The correlated-load plot of ``qa`` against ``qb`` (module docstring)."""
    grads = np.asarray(result.document.gradients_m)
    inc = result.increments[direction]
    ia, ib = result.loads.index(qa), result.loads.index(qb)
    ua, ub = unit_of(result, qa), unit_of(result, qb)
    cmap, norm = matplotlib.colormaps["viridis"], Normalize(grads.min(), grads.max())
    fig = Figure(figsize=(8.0, 6.5), layout="constrained")
    ax = fig.subplots()
    points = []
    for j, h in enumerate(grads):
        for _sense, sign in SENSES[direction]:
            xa = ua.scale * (result.one_g[ia] + sign * inc[:, ia, j])
            xb = ub.scale * (result.one_g[ib] + sign * inc[:, ib, j])
            ax.plot(xa, xb, color=cmap(norm(h)), lw=0.6, alpha=0.7)
            points.append(np.column_stack([xa, xb]))
    cloud = np.vstack(points)
    hull = ConvexHull(cloud)
    ring = np.append(hull.vertices, hull.vertices[0])
    ax.plot(cloud[ring, 0], cloud[ring, 1], color="black", lw=1.5, label="envelope (convex hull)")
    ax.plot(ua.scale * result.one_g[ia], ub.scale * result.one_g[ib], "k+", ms=12, mew=2, label="1 g")
    marks: dict[tuple[int, float, int], list[str]] = {}
    for i, q, largest in ((ia, qa, True), (ia, qa, False), (ib, qb, True), (ib, qb, False)):
        marks.setdefault(critical_case(result, direction, i, largest), []).append(
            f"{component_of(q)} {'max' if largest else 'min'}")
    for (j, sign, k), names in marks.items():
        xa = ua.scale * (result.one_g[ia] + sign * inc[k, ia, j])
        xb = ub.scale * (result.one_g[ib] + sign * inc[k, ib, j])
        sense = next(s for s, v in SENSES[direction] if v == sign)
        ax.plot(xa, xb, "o", color="gold", mec="black", ms=8, zorder=5)
        ax.annotate(f"{', '.join(names)}: H = {grads[j]:.3g} m {sense}", (xa, xb), textcoords="offset points",
                    xytext=(6, 6), fontsize=8)
    fig.colorbar(ScalarMappable(norm, cmap), ax=ax, label="gust gradient H [m]")
    ax.set(xlabel=f"{ua.symbol} [{ua.unit}]", ylabel=f"{ub.symbol} [{ub.unit}]",
           title=f"correlated loads, 1 g + increment: CS-25 discrete gust, {direction},\n"
                 f"both senses, {grads.size} gradients H = {grads.min():g}-{grads.max():g} m; "
                 f"critical cases marked")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    save_figure(fig, path)


def critical_case(result: Sweep, direction: str, i: int, largest: bool) -> tuple[int, float, int]:
    """(gradient index, sense sign, sample index) where load ``i`` is largest (or smallest) in ``direction``."""
    ext = result.extremes[direction]
    best = None
    for _sense, sign in SENSES[direction]:
        high, low = run_values(result.one_g, ext, sign)
        values = high[i] if largest else low[i]
        j = int(np.argmax(values) if largest else np.argmin(values))
        if best is None or (values[j] > best[0] if largest else values[j] < best[0]):
            k = (ext.k_high if (sign > 0) == largest else ext.k_low)[i, j]
            best = (values[j], j, sign, int(k))
    return best[1], best[2], best[3]


def write_page(result: Sweep, figures: list[str]) -> str:
    """``OUT/sweep/index.md`` (module docstring)."""
    doc, tm = result.document, result.document.timing
    u = doc.design_velocities_m_s
    lines = [f"# CS-25 discrete-gust sweep — {doc.aircraft.name}, preset {doc.aircraft.preset}", "",
             f"Combined ROM of the build `{doc.build}`; CS-25.341(a) '1-cos' gusts at {len(doc.gradients_m)} "
             f"gradients H = {doc.gradients_m[0]:g}–{doc.gradients_m[-1]:g} m (equally spaced), each at its design "
             f"velocity U_ds = U_ref F_g (H/107 m)^(1/6) = {u[0]:.4g}–{u[-1]:.4g} m/s TAS (altitude "
             f"{doc.altitude_m:g} m, F_g = {doc.fg:g}, U = {doc.speed_m_s:.2f} m/s); directions: "
             f"{', '.join(doc.directions)}, both senses; {doc.t_end_s:g} s runs at Δt = {1e3 * doc.dt_s:g} ms.", "",
             f"**Cost:** {tm.rom_runs} ROM runs in {tm.rom_sweep_s:.3g} s; one FOM gust run {tm.fom_gust_run_s:.3g} s "
             f"in the same process: ratio **{tm.ratio:.3g}**.", "",
             "## Envelope: 1 g + increment", "",
             "Largest and smallest value over every run, with the critical gust (direction, sense, H) and time.", ""]
    live = [r for r in doc.envelope if r.excited]
    rows = []
    for r in live:
        pu = unit_of(result, r.quantity)
        rows.append([r.quantity, pu.unit, fmt(pu.scale * r.one_g, ".5g"), fmt(pu.scale * r.maximum, ".5g"),
                     f"{r.max_direction} {r.max_sense}, H = {r.max_H_m:.4g} m, t = {r.max_time_s:.3f} s",
                     fmt(pu.scale * r.minimum, ".5g"),
                     f"{r.min_direction} {r.min_sense}, H = {r.min_H_m:.4g} m, t = {r.min_time_s:.3f} s"])
    lines += md_table(["load", "unit", "1 g", "max", "critical", "min", "critical"], rows)
    quiet = [r.quantity for r in doc.envelope if not r.excited]
    if quiet:
        lines += ["", f"Not excited by these gusts (increment below 1e-6 of the largest of its unit; 1 g value only): "
                      f"{', '.join(quiet)}."]
    lines += ["", "## FOM spot checks", "",
              f"The linear FOM at H = {', '.join(f'{h:.4g}' for h in doc.spot_H_m)} m (not among the build's cases), "
              "first sense; per excited load the build's peak error and NRMSE of the increment, and the error of the "
              "run's max and min of 1 g + increment relative to the FOM's peak increment; gated: peak and envelope "
              f"error ≤ {fmt_pct(doc.spot_checks[0].tolerance if doc.spot_checks else 0.01)} %.", ""]
    if doc.spot_checks:
        worst = max(doc.spot_checks, key=lambda c: max(c.peak_rel_error, c.envelope_error))
        lines += [f"{sum(c.passed for c in doc.spot_checks)} of {len(doc.spot_checks)} within tolerance; largest "
                  f"error {fmt_pct(max(worst.peak_rel_error, worst.envelope_error))} % ({worst.quantity}, "
                  f"H = {worst.H_m:.4g} m, {worst.direction}).", ""]
    rows = []
    for c in doc.spot_checks:
        pu = unit_of(result, c.quantity)
        rows.append([fmt(c.H_m, ".4g"), c.direction, c.quantity, pu.unit, fmt(pu.scale * c.rom_max, ".5g"),
                     fmt(pu.scale * c.fom_max, ".5g"), fmt(pu.scale * c.rom_min, ".5g"), fmt(pu.scale * c.fom_min, ".5g"),
                     fmt_pct(c.peak_rel_error), fmt_pct(c.nrmse), fmt_pct(c.envelope_error), "ok" if c.passed else "FAIL"])
    lines += md_table(["H [m]", "direction", "load", "unit", "ROM max", "FOM max", "ROM min", "FOM min",
                       "peak err [%]", "NRMSE [%]", "envelope err [%]", "result"], rows)
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{name}]({name})" for name in figures]
    return "\n".join(lines) + "\n"
