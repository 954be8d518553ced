"""The documents of `gustrom campaign` (:mod:`.campaign`): a point's outcome and record, the campaign's document.

``DIR/campaign.json`` is a :class:`CampaignDocument`; every finished point's build folder holds a
:class:`PointRecord` (``campaign_point.json``) with its content key (:mod:`.campaign_file`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from .documents import Document
from .sweep import EnvelopeRow

DONE, FAILED, REFUSED = "done", "failed", "refused"
RECORD = "campaign_point.json"


@dataclass(kw_only=True)
class CampaignEnvelopeRow:
    """One load over the campaign: its largest and smallest value and where each is (SI units)."""

    quantity: str
    unit: str
    excited: bool
    maximum: float
    max_point: str
    max_flight_point: str
    max_mass_case: str
    max_direction: str
    max_sense: str
    max_H_m: float
    max_time_s: float
    minimum: float
    min_point: str
    min_flight_point: str
    min_mass_case: str
    min_direction: str
    min_sense: str
    min_H_m: float
    min_time_s: float



@dataclass(kw_only=True)
class PointOutcome:
    """What became of one point: status, reason, timings (s), conditions and the sweep's envelope."""

    name: str
    flight_point: str
    mass_case: str
    key: str
    status: str                       # DONE, FAILED (the task raised) or REFUSED (the definition refused it)
    reason: str | None = None
    input_error: bool = False         # the failure is the input's (not retried while the key is the same)
    cached: bool = False              # taken from a previous run
    folder: str | None = None         # relative to DIR
    worker: str | None = None
    seconds: float = 0.0
    build_seconds: float = 0.0
    sweep_seconds: float = 0.0
    mach: float | None = None
    altitude_m: float | None = None
    speed_m_s: float | None = None
    mass_kg: float | None = None
    cg_x_m: float | None = None       # geometry axes, as the aircraft file
    alpha_deg: float | None = None
    rom_order: int | None = None
    lfd_solves: int | None = None
    checks_passed: bool | None = None  # the build's FOM checks, its turbulence checks and the sweep's spot checks
    envelope: list[EnvelopeRow] = field(default_factory=list)


@dataclass(kw_only=True)
class PointRecord(Document):
    """``DIR/points/<flight>/<mass>/campaign_point.json``: a finished point, keyed by its inputs."""

    FILE_NAME: ClassVar[str] = RECORD
    outcome: PointOutcome


@dataclass(kw_only=True)
class CampaignTiming:
    """Wall seconds of the run and what it computed."""

    wall_s: float
    workers: int
    computed: int                     # tasks run (done or failed)
    cached: int
    point_seconds: list[float]        # per computed point, in the task


@dataclass(kw_only=True)
class CampaignDocument(Document):
    """``DIR/campaign.json``: the points, the merged envelope and the timing."""

    FILE_NAME: ClassVar[str] = "campaign.json"
    campaign: str
    aircraft: str
    preset: str
    scheduler: str
    points: list[PointOutcome]
    envelope: list[CampaignEnvelopeRow]
    timing: CampaignTiming
    files: list[str] = field(default_factory=list)
    passed: bool                      # every point done and every check of every point met
