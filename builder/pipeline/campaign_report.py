"""The files of `gustrom campaign` at the top of DIR (:mod:`.campaign` computes them; :mod:`.campaign_document`):

    campaign.json        the :class:`~.campaign.CampaignDocument` (points, merged envelope, timing)
    envelope.csv         one row per load: largest and smallest value over the campaign and where (SI)
    points.csv           one row per point: status, conditions, trim, ROM order, cost, checks, reason
    index.md             the page: points, envelope, figures
    criticality.png      per load and point, the point's largest |1 g + increment| in % of the campaign's
    envelope_points.png  key loads (n_z, each station's bending and torque, or M_x and M_y): each point's range

Each file is added to DIR's manifest before it is written, and written atomically.
"""
from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .campaign_document import DONE, CampaignDocument, CampaignEnvelopeRow, PointOutcome
from .campaign_envelope import envelope_csv
from .figures import save_figure
from .output import add_to_manifest, write_text_atomic
from .report import fmt, md_table
from .sweep_figures import component_of, group_of, total_unit
from .sweep_folder import rows_csv

FIGURES = ("criticality.png", "envelope_points.png")
#: the components of a station the range figure shows, by the station's axes (docs/design.md §2.5)
KEY_COMPONENTS = (("bending", "torque"), ("M_x", "M_y"))
POINT_FIELDS = tuple(f.name for f in fields(PointOutcome) if f.name != "envelope")


def points_csv(points: list[PointOutcome]) -> str:
    """``points.csv``: the fields of :class:`~.campaign.PointOutcome` but the envelope (SI units)."""
    return rows_csv(points, POINT_FIELDS)


def done_points(doc: CampaignDocument) -> list[PointOutcome]:
    return [p for p in doc.points if p.status == DONE]


def key_loads(rows: list[CampaignEnvelopeRow]) -> list[str]:
    """The loads of the range figure: n_z, then per station its bending and torque (local axes) or M_x, M_y."""
    names = [r.quantity for r in rows if r.excited]
    chosen = [q for q in names if q == "load_factor"]
    for group in dict.fromkeys(group_of(q) for q in names if group_of(q) != "aircraft"):
        components = {component_of(q) for q in names if group_of(q) == group}
        for pair in KEY_COMPONENTS:
            if set(pair) <= components:
                chosen += [f"{group}.{c}" for c in pair]
                break
    return chosen


def magnitude(point: PointOutcome, quantity: str) -> float:
    """max(|largest|, |smallest|) of 1 g + increment of a load at one point."""
    row = next(r for r in point.envelope if r.quantity == quantity)
    return max(abs(row.maximum), abs(row.minimum))


def plot_criticality(doc: CampaignDocument, path: Path) -> None:
    """Per excited load (row) and finished point (column): the point's magnitude in % of the campaign's; the
    points holding the campaign's largest (▲) and smallest (▼) value marked."""
    points, rows = done_points(doc), [r for r in doc.envelope if r.excited]
    share = np.array([[100.0 * magnitude(p, r.quantity) / max(abs(r.maximum), abs(r.minimum), np.finfo(float).tiny)
                       for p in points] for r in rows])
    fig = Figure(figsize=(max(7.0, 3.0 + 0.9 * len(points)), 1.8 + 0.24 * len(rows)), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(share, aspect="auto", cmap="viridis", vmin=min(90.0, float(share.min())), vmax=100.0)
    for i, r in enumerate(rows):
        for j, p in enumerate(points):
            if p.name == r.max_point:
                ax.plot(j - 0.15, i, "^", color="white", mec="black", ms=6)
            if p.name == r.min_point:
                ax.plot(j + 0.15, i, "v", color="white", mec="black", ms=6)
    ax.set_xticks(range(len(points)), [p.name for p in points], rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(rows)), [r.quantity for r in rows], fontsize=7)
    ax.set(xlabel="point (flight point / mass case)", ylabel="load")
    fig.colorbar(im, ax=ax, label="max |1 g + increment| at the point [% of the campaign's]")
    fig.suptitle("Which point is critical for which load\n(▲ holds the campaign's largest value, ▼ its smallest)")
    save_figure(fig, path)


def plot_ranges(doc: CampaignDocument, path: Path) -> None:
    """Per key load a panel: each point's smallest to largest 1 g + increment, its 1 g value, the critical ones."""
    points, env = done_points(doc), {r.quantity: r for r in doc.envelope}
    shown = key_loads(doc.envelope)
    ncol = min(3, max(1, len(shown)))
    nrow = -(-len(shown) // ncol)
    fig = Figure(figsize=(4.4 * ncol, 3.2 * nrow + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    x = np.arange(len(points))
    for ax, q in zip(axes, shown):
        r = env[q]
        pu = total_unit(q, r.unit)
        rows = [next(e for e in p.envelope if e.quantity == q) for p in points]
        lo, hi = (np.array([getattr(e, k) for e in rows]) * pu.scale for k in ("minimum", "maximum"))
        ax.vlines(x, lo, hi, color="tab:blue", lw=3, label="range over the gusts")
        ax.plot(x, [pu.scale * e.one_g for e in rows], "_", color="black", ms=14, mew=2, label="1 g")
        for name, value, marker in ((r.max_point, r.maximum, "^"), (r.min_point, r.minimum, "v")):
            j = [p.name for p in points].index(name)
            ax.plot(j, pu.scale * value, marker, color="gold", mec="black", ms=10, zorder=5)
        ax.plot([], [], "^", color="gold", mec="black", label="campaign envelope")
        ax.set_xticks(x, [p.name for p in points], rotation=30, ha="right", fontsize=7)
        ax.set_xlim(-0.6, len(points) - 0.4)
        ax.set(ylabel=f"{pu.symbol} [{pu.unit}]", title=q)
        ax.grid(True, axis="y", alpha=0.3)
    for ax in axes[len(shown):]:
        ax.set_visible(False)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle("CS-25 discrete gusts at every point: 1 g + increment, smallest to largest")
    save_figure(fig, path)


def critical_cell(r: CampaignEnvelopeRow, side: str) -> str:
    p = side[:3]
    return (f"{getattr(r, f'{p}_point')}: {getattr(r, f'{p}_direction')} {getattr(r, f'{p}_sense')}, "
            f"H = {getattr(r, f'{p}_H_m'):.4g} m")


def write_page(doc: CampaignDocument, figures: list[str]) -> str:
    """``index.md``: conditions, points, the merged envelope, the figures."""
    t = doc.timing
    lines = [f"# Loads campaign — {Path(doc.campaign).name}", "",
             f"Aircraft `{doc.aircraft}`, preset {doc.preset}; {len(doc.points)} points (flight point / mass case), "
             f"each a build and a CS-25 discrete-gust sweep. Scheduler: {doc.scheduler}. Wall time "
             f"{t.wall_s:.0f} s; {t.computed} points computed, {t.cached} kept from a previous run.", "",
             "## Points", ""]
    rows = [[p.name, p.status + (" (kept)" if p.cached else ""), fmt(p.mach, ".3g"), fmt(p.altitude_m, ".6g"),
             fmt(p.speed_m_s, ".5g"), fmt(p.mass_kg, ".6g"), fmt(p.cg_x_m, ".4g"), fmt(p.alpha_deg, ".4g"),
             fmt(p.rom_order), fmt(p.seconds, ".0f"), fmt(p.checks_passed), p.reason or ""] for p in doc.points]
    lines += md_table(["point", "status", "Mach", "altitude [m]", "TAS [m/s]", "mass [kg]", "CG x [m]",
                       "α trim [deg]", "ROM order", "task [s]", "checks met", "reason"], rows)
    lines += ["", "Each finished point's build report and sweep are in its folder: "
              + ", ".join(f"[{p.name}]({p.folder}/sweep/index.md)" for p in done_points(doc)) + ".", "",
              "## Envelope over the campaign: 1 g + increment", ""]
    rows = []
    for r in (r for r in doc.envelope if r.excited):
        pu = total_unit(r.quantity, r.unit)
        rows.append([r.quantity, pu.unit, fmt(pu.scale * r.maximum, ".5g"), critical_cell(r, "maximum"),
                     fmt(pu.scale * r.minimum, ".5g"), critical_cell(r, "minimum")])
    lines += md_table(["load", "unit", "max", "critical", "min", "critical"], rows)
    if figures:
        lines += ["", "## Figures", ""] + [f"![{name}]({name})" for name in figures]
    return "\n".join(lines) + "\n"


def write_outputs(out: Path, doc: CampaignDocument) -> None:
    """The files of the module docstring into DIR (the figures only with at least one finished point)."""
    figures = list(FIGURES) if done_points(doc) and any(r.excited for r in doc.envelope) else []
    names = [CampaignDocument.FILE_NAME, "envelope.csv", "points.csv", "index.md", *figures]
    doc.files = names
    add_to_manifest(out, [out / n for n in names])
    if figures:
        plot_criticality(doc, out / FIGURES[0])
        plot_ranges(doc, out / FIGURES[1])
    write_text_atomic(out / "envelope.csv", envelope_csv(doc.envelope))
    write_text_atomic(out / "points.csv", points_csv(doc.points))
    write_text_atomic(out / "index.md", write_page(doc, figures))
    write_text_atomic(out / CampaignDocument.FILE_NAME, doc.to_json())
