"""Typed JSON documents of a build folder, each with a ``schema_version``.

- :class:`BuildSummary`: ``OUT/summary.json``, written by `gustrom build`, read by the report,
  the harness and the command line;
- :class:`ValidationDocument`: ``OUT/validation.json``, written by `gustrom validate`, read by
  the report and the command line;
- :class:`TurbulenceDocument`: what `gustrom turbulence OUT --json` prints;
- :class:`BuildManifest`: ``OUT/.gustrom-build.json``, the marker of a build folder and the list
  of the files gustrom wrote there (:mod:`gustrom.builder.pipeline.output`).

The JSON field names are the documented ones (README). ``to_json`` writes a document;
``from_json``/``read`` check the schema version, every required field and every type, and each
error is an :class:`~gustrom.core.errors.InputError` that names the file and the field. Fields
that a newer gustrom may add are ignored. Complex numbers are ``{"re": …, "im": …}``.
"""
from __future__ import annotations

import json
import numbers
import types
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, ClassVar, TypeVar, Union, get_args, get_origin, get_type_hints

import numpy as np

from gustrom.core.errors import InputError

D = TypeVar("D", bound="Document")
OMIT_NONE = {"omit_none": True}      # field metadata: left out of the JSON when None


def _encode(value: Any) -> Any:
    """JSON-ready data of a document value (dataclasses by field, complex as {re, im})."""
    if is_dataclass(value):
        return {f.name: _encode(getattr(value, f.name)) for f in fields(value)
                if not (f.metadata.get("omit_none") and getattr(value, f.name) is None)}
    if isinstance(value, (complex, np.complexfloating)):
        return {"re": float(value.real), "im": float(value.imag)}
    if isinstance(value, dict):
        return {str(k): _encode(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def decode(tp: Any, value: Any, source: str | Path, where: str = "") -> Any:
    """``value`` (parsed JSON) checked against the type ``tp``; InputError naming ``source`` and ``where``."""
    def fail(expected: str) -> InputError:
        return InputError(f"{source}: {where or 'document'}: expected {expected}, got {json.dumps(value)[:60]}")

    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in get_args(tp):
            return None
        (inner,) = [a for a in get_args(tp) if a is not type(None)]
        return decode(inner, value, source, where)
    if is_dataclass(tp):
        if not isinstance(value, dict):
            raise fail("an object")
        hints = get_type_hints(tp)
        kwargs = {}
        for f in fields(tp):
            path = f"{where}.{f.name}" if where else f.name
            if f.name in value:
                kwargs[f.name] = decode(hints[f.name], value[f.name], source, path)
            elif f.default is MISSING and f.default_factory is MISSING:
                raise InputError(f"{source}: missing field {path}")
        return tp(**kwargs)
    if origin is list:
        if not isinstance(value, list):
            raise fail("a list")
        return [decode(get_args(tp)[0], v, source, f"{where}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise fail("an object")
        return {k: decode(get_args(tp)[1], v, source, f"{where}.{k}") for k, v in value.items()}
    if tp is complex:
        if not (isinstance(value, dict) and all(_is_number(value.get(k)) for k in ("re", "im"))):
            raise fail("a complex number {re, im}")
        return complex(value["re"], value["im"])
    if tp is float:
        if not _is_number(value):
            raise fail("a number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise fail("an integer")
        return int(value)
    if tp in (bool, str):
        if not isinstance(value, tp):
            raise fail("true or false" if tp is bool else "a string")
        return value
    raise TypeError(f"documents: unsupported field type {tp!r}")


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


@dataclass(kw_only=True)
class Document:
    """A JSON document with a schema version (module docstring)."""

    SCHEMA_VERSION: ClassVar[int] = 1
    FILE_NAME: ClassVar[str]

    def to_json(self) -> str:
        return json.dumps({"schema_version": self.SCHEMA_VERSION, **_encode(self)}, indent=2) + "\n"

    @classmethod
    def from_json(cls: type[D], text: str, source: str | Path) -> D:
        """The document in ``text`` (read from ``source``, named in every error)."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{source}: not valid JSON (line {exc.lineno} column {exc.colno}: {exc.msg})") from None
        if not isinstance(data, dict):
            raise InputError(f"{source}: not a JSON object")
        version = data.get("schema_version")
        if version != cls.SCHEMA_VERSION:
            found = "no schema_version (written by an older gustrom)" if version is None else f"schema_version {version!r}"
            raise InputError(f"{source}: {found}; this gustrom reads schema_version {cls.SCHEMA_VERSION}: "
                             "rebuild with this version")
        return decode(cls, data, source)

    @classmethod
    def read(cls: type[D], path: Path) -> D:
        """The document in the file ``path``."""
        try:
            text = Path(path).read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError(f"{path} not found") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: cannot be read ({exc})") from None
        return cls.from_json(text, path)


# ----------------------------------------------------------------------------- comparison rows
@dataclass(kw_only=True)
class ComparisonRow:
    """One compared quantity of one case: errors (fractions), the tolerance and the verdict."""

    case: str
    quantity: str
    nrmse: float
    peak_rel_error: float
    peak_time_shift_s: float
    tolerance: float
    passed: bool
    gated: bool = True
    rom: str | None = field(default=None, metadata=OMIT_NONE)           # summary.json: ROM variant against the FOM
    comparison: str | None = field(default=None, metadata=OMIT_NONE)    # validation.json: the two systems compared
    from_s: float | None = field(default=None, metadata=OMIT_NONE)      # summary.json: compared from this time on

    @property
    def verdict(self) -> str:
        """'ok', 'FAIL' or '(not gated)': the result column of the printed tables."""
        return ("ok" if self.passed else "FAIL") if self.gated else "(not gated)"


def condensed_rows(rows: list[ComparisonRow]) -> list[ComparisonRow]:
    """The rows as printed: per case and ROM (or comparison) its rows, then its monitoring-station rows
    (quantity '<station>.<component>') as one: the largest peak error and NRMSE, passed if all passed."""
    groups: dict[tuple, list[ComparisonRow]] = {}
    for r in rows:
        groups.setdefault((r.case, r.rom, r.comparison), []).append(r)
    out = []
    for group in groups.values():
        stations = [r for r in group if "." in r.quantity]
        out += [r for r in group if "." not in r.quantity]
        if stations:
            worst = max(stations, key=lambda r: max(r.peak_rel_error, r.nrmse))
            out.append(ComparisonRow(
                case=worst.case, quantity=f"{len(stations)} station loads (worst {worst.quantity})",
                nrmse=max(r.nrmse for r in stations), peak_rel_error=max(r.peak_rel_error for r in stations),
                peak_time_shift_s=worst.peak_time_shift_s, tolerance=worst.tolerance,
                passed=all(r.passed for r in stations), gated=worst.gated, rom=worst.rom,
                comparison=worst.comparison, from_s=worst.from_s))
    return out


# ----------------------------------------------------------------------------- summary.json
@dataclass(kw_only=True)
class AircraftInfo:
    """The aircraft and the preset it was built with."""

    name: str
    preset: str


@dataclass(kw_only=True)
class TrimInfo:
    """The trimmed state (angles in deg, thrust in N)."""

    alpha_deg: float
    tail_incidence_deg: float
    CL: float
    thrust_N: float


@dataclass(kw_only=True)
class StationInfo:
    """A monitoring station and its 1 g trim loads (SI: N, N m; in the station's axes)."""

    name: str
    surface: str
    axes: str                       # "local" or "body"
    components: list[str]           # the six load names, forces first
    mass_outboard_kg: float
    trim: list[float]               # the six 1 g trim loads


@dataclass(kw_only=True)
class FomInfo:
    """Sizes and flight condition of the full-order model."""

    n_fluid: int
    n_rigid: int
    n_panels: int
    n_strips: int
    speed_m_s: float
    density_kg_m3: float
    trim: TrimInfo
    stations: list[StationInfo] = field(default_factory=list)


@dataclass(kw_only=True)
class ModeRow:
    """One identified flight-dynamics mode (a row of ``identification.modes``)."""

    name: str
    eigenvalue_re: float                            # 1/s
    eigenvalue_im: float                            # rad/s
    arnoldi_eigenvalue_re: float | None = None      # the FOM's eigenvalue next to it (None at the origin)
    arnoldi_eigenvalue_im: float | None = None
    rel_error: float | None = None                  # |λ − λ_Arnoldi| / |λ_Arnoldi|
    residual: float | None = None
    omega_n: float | None = None                    # rad/s
    zeta: float | None = None
    period_s: float | None = None                   # oscillatory modes only
    time_to_half_s: float | None = None             # stable modes
    time_to_double_s: float | None = None           # unstable modes
    dominant: str = ""                              # the largest rigid-body components


@dataclass(kw_only=True)
class IdentificationInfo:
    """The operator-based identification: variant, modes, errors and cost."""

    variant: str
    modes: list[ModeRow]
    bi_orthonormality_error: float
    bi_orthonormality_error_raw: float | None = None
    origin_block_invariance: float | None = None
    lfd_solves: dict[str, int]
    seconds: float


@dataclass(kw_only=True)
class PodInfo:
    """The POD basis: modes kept, snapshot kind and frequencies, singular values."""

    n_modes: int
    kind: str
    k: list[float]
    singular_values: list[float]
    energy_fraction: list[float]
    lfd_solves: int


@dataclass(kw_only=True)
class RomVariant:
    """One ROM variant: its order and the eigenvalues of its reduced matrix."""

    order: int
    eigenvalues: list[complex]


@dataclass(kw_only=True)
class RomInfo:
    """The ROMs: states of the combined ROM, gust stations, eigenvalues of every variant; GustROM's states
    ("projected", then after its balanced truncation "order" and those of each input group)."""

    n_states: int
    gust_stations: int
    variants: dict[str, RomVariant]
    pod_Aff_eigenvalues: list[complex]
    traced_eigenvalues: list[complex]
    aero_states: dict[str, int] = field(default_factory=dict)


@dataclass(kw_only=True)
class GustRun:
    """The gust run timed for the cost comparison."""

    H_m: float                           # gust gradient distance
    t_end_s: float                       # s simulated
    dt_s: float                          # time step


@dataclass(kw_only=True)
class PaperCost:
    """The paper's costs in LFD solves (build 80, one FOM run 48)."""

    build_lfd: int = 80
    fom_lfd: int = 48


@dataclass(kw_only=True)
class CostInfo:
    """Cost of the build and of one FOM and one ROM gust run, in LFD solves and seconds."""

    lfd_solves: int                      # of the build: identification and POD
    lfd_solves_detail: dict[str, int]
    build_seconds: float                 # identification, POD and ROMs
    fom_assembly_seconds: float
    fom_gust_seconds: float              # one FOM gust run (gust_run)
    rom_gust_seconds: float              # the same run with the combined ROM
    speedup: float                       # fom_gust_seconds / rom_gust_seconds
    lfd_solve_seconds: float             # one LFD solve at a new frequency, set-up included
    fom_run_lfd_equivalent: float        # fom_gust_seconds in LFD solves
    build_to_fom_ratio: float            # lfd_solves / fom_run_lfd_equivalent (paper: 80/48)
    build_to_fom_seconds_ratio: float
    gust_run: GustRun
    paper: PaperCost = field(default_factory=PaperCost)


@dataclass(kw_only=True)
class FourierCheck:
    """Fourier superposition against time stepping of the ROM on one case."""

    case: str
    rom: str                             # the ROM variant
    max_rel_difference: float            # max |y_Fourier − y_time| / max |y_time| over F_z, M_y, Δn_z


@dataclass(kw_only=True)
class ValidationInfo:
    """The build's ROM-against-FOM comparison and its verdict."""

    cases: list[ComparisonRow]
    passed: bool
    gated: str


@dataclass(kw_only=True)
class CaseEntry:
    """One case of the build: kind, gust, and the trace files (relative to OUT)."""

    name: str
    title: str
    kind: str                                     # "gust", "initial", "fixed" or "nonlinear"
    reference: str
    roms: dict[str, str] = field(default_factory=dict)
    extra: dict[str, str] = field(default_factory=dict)
    H_m: float | None = None
    amplitude_m_s: float | None = None
    gust_front_s: float | None = None
    initial: dict[str, float] = field(default_factory=dict)
    direction: str = "vertical"                   # gust direction: vertical, lateral or oblique (45°)


@dataclass(kw_only=True)
class FmuSetInfo:
    """The FMU sets of the build (:mod:`gustrom.builder.export.fmu_sets`): native ones skipped or their platforms."""

    written: bool = True                           # False: the build was asked for no FMUs (BuildOptions.fmus)
    native_skipped: str | None = None              # why the native sets were not written (no C compiler)
    platforms: dict[str, list[str]] = field(default_factory=dict)          # set -> binaries/ folders
    skipped_platforms: dict[str, list[str]] = field(default_factory=dict)  # set -> folders left out


@dataclass(kw_only=True)
class TurbulenceRow:
    """One load in continuous turbulence: Ā (load per m/s RMS gust) and N₀ of the ROM and the FOM, the verdict."""

    quantity: str
    unit: str                                     # of the load: Ā in unit/(m/s), the design increment in unit
    A_bar_rom: float
    N0_rom_hz: float
    design_increment: float                       # Ā_ROM U_σ
    band_doubled_A_bar: float                     # relative change of the ROM's Ā with the band's top doubled
    band_doubled_N0: float                        # the same for N₀
    A_bar_fom: float | None = None                # None: the FOM was not run (`gustrom turbulence` on an older build)
    N0_fom_hz: float | None = None
    A_bar_rel_error: float | None = None          # |Ā_ROM − Ā_FOM| / Ā_FOM
    N0_rel_error: float | None = None
    excited: bool                                 # False: the gust direction does not load it (Ā ≈ 0)
    tolerance: float
    passed: bool
    gated: bool                                   # excited, and the FOM was run
    note: str = ""                                # why a row is not gated

    @property
    def verdict(self) -> str:
        """'ok', 'FAIL' or '(not gated)', as :attr:`ComparisonRow.verdict`."""
        return ("ok" if self.passed else "FAIL") if self.gated else "(not gated)"


@dataclass(kw_only=True)
class TurbulenceAnalysis:
    """CS-25.341(b) continuous turbulence in one gust direction: spectrum, intensity, band, grid and the loads."""

    direction: str                                # "vertical" or "lateral"
    rom: str                                      # the ROM variant analysed
    scale_m: float                                # von Kármán L
    speed_m_s: float                              # true airspeed
    altitude_m: float                             # pressure altitude
    u_sigma_ref_m_s: float                        # TAS
    fg: float                                     # flight-profile alleviation factor
    u_sigma_m_s: float                            # U_σ = U_σref F_g, TAS
    k_max: float                                  # the band's top as a reduced frequency
    omega_min_rad_s: float
    omega_max_rad_s: float
    n_frequencies: int
    quadrature_error: float                       # estimated relative error of Ā and N₀ on the grid (ROM)
    lfd_solves: int = 0                           # of the FOM's frequency responses
    fom_seconds: float | None = None
    psd_file: str | None = None                   # |H| of ROM and FOM on the grid, relative to OUT
    rows: list[TurbulenceRow]
    passed: bool


@dataclass(kw_only=True)
class BuildSummary(Document):
    """``OUT/summary.json``: sizes, costs, timings, modes and validation errors of one build."""

    FILE_NAME: ClassVar[str] = "summary.json"
    aircraft: AircraftInfo
    fom: FomInfo
    identification: IdentificationInfo
    pod: PodInfo
    rom: RomInfo
    cost: CostInfo
    fourier_vs_time_domain: FourierCheck
    fmus: list[str]                               # the FMU files, relative to OUT
    fmu_sets: FmuSetInfo = field(default_factory=FmuSetInfo)
    validation: ValidationInfo
    cases: list[CaseEntry]
    options: dict[str, Any]
    timings: dict[str, float]
    turbulence: list[TurbulenceAnalysis] | None = field(default=None, metadata=OMIT_NONE)   # None: built before


# ----------------------------------------------------------------------------- turbulence in the time domain
@dataclass(frozen=True)
class TimeDomainRow:
    """One load: co-simulated RMS, the realisation's stationary RMS, Ā σ, the relative error and its tolerance."""

    quantity: str
    unit: str
    rms: float
    realisation: float
    a_bar_sigma: float
    bandwidth_hz: float          # statistical bandwidth B of the load's PSD
    rel_error: float             # |rms − Ā σ| / (Ā σ)
    tolerance: float             # 3 / (2 √(B T)) + REPRESENTATION_TOL
    deviation: float             # max |record − stationary response| / realisation, over the RMS window

    @property
    def passed(self) -> bool:
        return self.rel_error <= self.tolerance


@dataclass(frozen=True)
class TimeDomainRun:
    """A turbulence co-simulation of a build and its rows (`gustrom turbulence --time-domain`, `gustrom validate`)."""

    direction: str
    seed: int
    sigma: float                 # m/s TAS
    t_end: float
    h: float
    settle: float
    n_components: int
    omega_max: float             # rad/s
    rows: list[TimeDomainRow]
    wall_s: float

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.rows)



# ----------------------------------------------------------------------------- gustrom turbulence --json
@dataclass(kw_only=True)
class TurbulenceDocument(Document):
    """What `gustrom turbulence OUT --json` prints: one direction's analysis of a build."""

    build: str                                    # the build folder
    aircraft: AircraftInfo
    fom_stored: bool                              # the build stored the FOM's numbers (else ROM only)
    analysis: TurbulenceAnalysis


# ----------------------------------------------------------------------------- validation.json
@dataclass(kw_only=True)
class ConvergencePoint:
    """The error of one communication step in the convergence study."""

    step_s: float
    error: float
    order: float | None = None          # log2 of the error ratio to the next coarser step; None for the coarsest


@dataclass(kw_only=True)
class CosimTiming:
    """Wall times of one case co-simulated and in process (:func:`gustrom.harness.benchmark_cosim.measure`)."""

    case: str
    simulated_s: float                   # s of flight
    step_s: float                        # communication step
    repeat: int                          # runs; the times are their median
    split_cosim_s: float                 # wall s of the split system
    coupled_cosim_s: float               # wall s of GustGenerator → CoupledGustROM
    in_process_rom_s: float              # wall s of the combined ROM in process
    realtime_factor: float               # simulated_s / split_cosim_s
    coupled_realtime_factor: float       # simulated_s / coupled_cosim_s
    cosim_over_in_process: float         # split_cosim_s / in_process_rom_s


@dataclass(kw_only=True)
class ValidationDocument(Document):
    """``OUT/validation.json``: the FMUs co-simulated against the FOM (`gustrom validate`)."""

    FILE_NAME: ClassVar[str] = "validation.json"
    fmus: str = "native"                 # the FMU set: "native" (FMI 2.0) or "python"
    masters: list[str] = field(default_factory=lambda: ["fmpy"])
    cases: list[ComparisonRow]
    convergence: list[ConvergencePoint]
    convergence_case: str | None = None
    convergence_passed: bool | None = None
    realtime_factor: float
    timing: CosimTiming
    tolerances: dict[str, float]
    passed: bool
    turbulence: list[TimeDomainRun] = field(default_factory=list)   # von Kármán co-simulations, one per direction


# ----------------------------------------------------------------------------- .gustrom-build.json
@dataclass(kw_only=True)
class BuildManifest(Document):
    """``OUT/.gustrom-build.json``: marks a gustrom build folder and lists the files gustrom wrote there."""

    FILE_NAME: ClassVar[str] = ".gustrom-build.json"
    tool: str = "gustrom"
    version: str
    files: list[str] = field(default_factory=list)     # paths relative to the folder, '/'-separated
