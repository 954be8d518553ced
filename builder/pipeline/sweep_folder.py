"""``OUT/sweep/``, the files of `gustrom sweep` (:mod:`.sweep` computes them):

    sweep.json     the :class:`~.sweep.SweepDocument` (conditions, envelope, spot checks, timing)
    envelope.csv   one row per load: 1 g, largest and smallest 1 g + increment, the critical gust of each
    runs.csv       one row per direction, sense and H: U_ds and the max and min of 1 g + increment of every load
    index.md       the page, with the figures of :mod:`.sweep_figures`

SI units throughout, ``%.12e``. The files are added to the build's manifest before they are written,
each written atomically; a second sweep replaces them.
"""
from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from dataclasses import fields
from pathlib import Path

import numpy as np

from .output import add_to_manifest, write_text_atomic
from .sweep import DEFAULT_H_COUNT, SENSES, EnvelopeRow, Sweep, SweepDocument, run_values, sweep
from .sweep_figures import figure_names, write_figures, write_page

SWEEP_DIR = "sweep"


def runs_csv(result: Sweep) -> str:
    """``runs.csv``: per direction, sense and H, the max and min of 1 g + increment of every load (SI)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["direction", "sense", "H [m]", "U_ds [m/s]"]
                    + [f"{q}.{k} [{u}]" for q, u in zip(result.loads, result.units) for k in ("max", "min")])
    doc = result.document
    for d, ext in result.extremes.items():
        for sense, sign in SENSES[d]:
            high, low = run_values(result.one_g, ext, sign)
            for j, h in enumerate(doc.gradients_m):
                values = np.column_stack([high[:, j], low[:, j]]).ravel()
                writer.writerow([d, sense, f"{h:.12e}", f"{doc.design_velocities_m_s[j]:.12e}"]
                                + [f"{v:.12e}" for v in values])
    return buf.getvalue()


def rows_csv(rows: Iterable[object], names: Sequence[str]) -> str:
    """CSV of dataclass rows: a header of the field ``names``, then their values (floats as ``%.12e``)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(names)
    for r in rows:
        writer.writerow([f"{v:.12e}" if isinstance(v, float) else v for v in (getattr(r, f) for f in names)])
    return buf.getvalue()


def envelope_csv(rows: list[EnvelopeRow]) -> str:
    """``envelope.csv``: one row per load, the fields of :class:`EnvelopeRow` (SI units)."""
    return rows_csv(rows, [f.name for f in fields(EnvelopeRow)])


def run_sweep(out: Path, count: int = DEFAULT_H_COUNT, fg: float | None = None, figures: bool = True) -> SweepDocument:
    """`gustrom sweep OUT`: :func:`sweep`, then ``OUT/sweep/`` written and added to the build's manifest."""
    result = sweep(out, count, fg)
    folder = Path(out) / SWEEP_DIR
    names = figure_names(result) if figures else []
    files = [folder / n for n in ("sweep.json", "envelope.csv", "runs.csv", "index.md", *names)]
    result.document.files = [f.relative_to(out).as_posix() for f in files]
    add_to_manifest(out, files)
    folder.mkdir(exist_ok=True)
    if figures:
        write_figures(result, folder)
    write_text_atomic(folder / "envelope.csv", envelope_csv(result.document.envelope))
    write_text_atomic(folder / "runs.csv", runs_csv(result))
    write_text_atomic(folder / "index.md", write_page(result, names))
    write_text_atomic(folder / SweepDocument.FILE_NAME, result.document.to_json())
    return result.document

