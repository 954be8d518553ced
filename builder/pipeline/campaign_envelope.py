"""The merged loads envelope of a campaign: per load, the largest and smallest value over every point.

Every finished point's sweep gives, per load, the largest and smallest 1 g + increment over its gust
directions, senses and gradients (:class:`~.sweep.EnvelopeRow`). The campaign's envelope takes, per
load, the largest of those maxima and the smallest of those minima over the points, and names where
each occurs: point, flight point, mass case, direction, sense, H and time. A load is excited if it
is at any point. Points that failed do not enter; the document lists them with their reasons.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import fields

from .campaign_document import DONE, CampaignEnvelopeRow, PointOutcome
from .sweep import EnvelopeRow
from .sweep_folder import rows_csv


FIELDS = tuple(f.name for f in fields(CampaignEnvelopeRow))


def _side(point: PointOutcome, row: EnvelopeRow, side: str) -> dict:
    """The ``max_…`` or ``min_…`` fields of the campaign row from one point's envelope row."""
    p = side[:3]
    return {side: getattr(row, side), f"{p}_point": point.name, f"{p}_flight_point": point.flight_point,
            f"{p}_mass_case": point.mass_case, f"{p}_direction": getattr(row, f"{p}_direction"),
            f"{p}_sense": getattr(row, f"{p}_sense"), f"{p}_H_m": getattr(row, f"{p}_H_m"),
            f"{p}_time_s": getattr(row, f"{p}_time_s")}


def merge_envelopes(points: Iterable[PointOutcome]) -> list[CampaignEnvelopeRow]:
    """The campaign envelope over the finished points (module docstring), loads in the order of the first point."""
    done = [p for p in points if p.status == DONE]
    best: dict[str, dict] = {}
    for point in done:
        for row in point.envelope:
            b = best.get(row.quantity)
            if b is None:
                best[row.quantity] = {"quantity": row.quantity, "unit": row.unit, "excited": row.excited,
                                      **_side(point, row, "maximum"), **_side(point, row, "minimum")}
                continue
            if row.unit != b["unit"]:
                raise ValueError(f"{row.quantity}: unit {row.unit} at {point.name}, {b['unit']} elsewhere")
            b["excited"] = b["excited"] or row.excited
            if row.maximum > b["maximum"]:
                b.update(_side(point, row, "maximum"))
            if row.minimum < b["minimum"]:
                b.update(_side(point, row, "minimum"))
    return [CampaignEnvelopeRow(**b) for b in best.values()]


def envelope_csv(rows: Sequence[CampaignEnvelopeRow]) -> str:
    """``DIR/envelope.csv``: one row per load, the fields of :class:`CampaignEnvelopeRow` (SI units)."""
    return rows_csv(rows, FIELDS)
