"""CS-25.341(a) discrete-gust sweep of a build through its ROM: loads envelopes (`gustrom sweep`).

For one build folder OUT (docs/design.md §9.5):

1. gradients H: ``count`` (at least :data:`MIN_H_COUNT`) equally spaced over 9–107 m, both ends
   included, each with its design velocity U_ds = U_ref(h) F_g (H / 107 m)^(1/6), TAS
   (:func:`gustrom.core.gust.design_gust_velocity_tas`; the build's altitude, F_g of the build);
2. every gust direction the combined ROM takes (inputs ``gust.w[i]``, ``gust.v[i]``:
   :func:`.turbulence.directions_of`) in both senses (vertical: up and down; lateral: air moving
   toward +y and toward −y). All H of one direction advance together, one state column per H, by
   the rate hold of the ROM FMUs (:class:`gustrom.core.linear_model.RateHold`), the '1-cos' gust
   (:func:`gustrom.core.gust.one_minus_cosine`) at the gust stations on the FOM's front timing
   (:func:`.cases.station_front_time`). The ROM is linear: the opposite sense is the negated response;
3. for every load — the integrated F, M, ΔC_L, ΔC_m, n_z (:data:`INTEGRATED`) and every
   monitoring-station component — the maximum and minimum of 1 g + increment over each run, and
   the envelope: the largest maximum and the smallest minimum over all runs, with the critical
   direction, sense, H and time. The 1 g values are the trimmed aerodynamic loads, their
   coefficients, n_z = 1 and the stations' 1 g trim loads of ``summary.json``;
4. FOM spot checks at three H of the grid that are not among the build's cases
   (:func:`spot_gradients`): the linear FOM in the same gust; per excited load the build's metrics
   (:func:`.cases.error_metrics`) of the increment, and the error of the run's maximum and minimum
   of 1 g + increment relative to the FOM's peak increment, both gated at 1 %;
5. the wall time of the whole ROM sweep against that of one FOM gust run in the same process, both on one
   BLAS thread (README, sweep cost).

:func:`sweep` computes; :func:`.sweep_folder.run_sweep` writes ``OUT/sweep/``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import ClassVar

import numpy as np
import scipy.linalg as sl
from scipy import sparse
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from gustrom.builder.aircraft.definition import load_aircraft
from gustrom.builder.reduction.modal_blocks import block_diagonal
from gustrom.builder.fom.coupled import FullOrderModel, assemble
from gustrom.builder.fom.time_domain import simulate_fom
from gustrom.core.errors import InputError, require_positive
from gustrom.core.gust import GRADIENT_MAX, GRADIENT_MIN, UP_GUST_SIGN, design_gust_velocity_tas, \
    one_minus_cosine, penetration
from gustrom.core.gust_transfer import direction_inputs
from gustrom.core.linear_model import LinearModel, RateHold

from .build import CS25_FG
from .cases import GUST_H, TOLERANCE, error_metrics, fom_gust, station_front_time
from .documents import AircraftInfo, BuildSummary, Document
from .output import read_manifest
from .turbulence import directions_of, excited, is_station_load

MIN_H_COUNT = 20            #: gradients at least (issue 14)
MAX_H_COUNT = 100           #: gradients at most: the runs' load histories are kept for the correlated-load plots
DEFAULT_H_COUNT = 25
BLOCK = 256                 #: time samples whose gust inputs are evaluated at once
SPOT_FRACTIONS = (0.25, 0.5, 0.75)   #: of the H range: the FOM spot checks take the nearest grid H not a build case
INTEGRATED = ("Fx", "Fy", "Fz", "Mx", "My", "Mz", "CL", "Cm", "load_factor")   #: integrated loads of the sweep
#: direction -> its two senses, each with its sign relative to the first (the ROM is linear)
SENSES = {"vertical": (("up", 1.0), ("down", -1.0)), "lateral": (("+y", 1.0), ("-y", -1.0))}
#: direction -> sign of the gust component of the first sense per unit U_ds: an up-gust has w < 0, "+y" has v > 0
FIRST_SENSE_SIGN = {"vertical": UP_GUST_SIGN, "lateral": 1.0}
TRIM_CHECK = 1e-9           #: the reassembled FOM's station trim loads against summary.json, of the largest


# ----------------------------------------------------------------------------- the document
@dataclass(kw_only=True)
class EnvelopeRow:
    """One load's envelope over the sweep: 1 g + increment, largest and smallest, and where (SI units)."""

    quantity: str
    unit: str
    one_g: float
    excited: bool                     # its largest increment is at least NOT_EXCITED of the largest of its unit
    maximum: float
    max_direction: str
    max_sense: str
    max_H_m: float
    max_time_s: float
    minimum: float
    min_direction: str
    min_sense: str
    min_H_m: float
    min_time_s: float


@dataclass(kw_only=True)
class SpotCheckRow:
    """One load at one spot-check H: the ROM against the linear FOM (fractions; values SI)."""

    H_m: float
    direction: str
    quantity: str
    rom_max: float                    # 1 g + increment, largest over the run of the first sense
    rom_min: float
    fom_max: float
    fom_min: float
    peak_rel_error: float             # of the increment (cases.error_metrics)
    nrmse: float
    peak_time_shift_s: float
    envelope_error: float             # max(|Δmax|, |Δmin|) / max|increment of the FOM|
    tolerance: float
    passed: bool


@dataclass(kw_only=True)
class SweepTiming:
    """Wall seconds of the ROM sweep and of one FOM gust run, in the same process."""

    rom_runs: int                     # directions x senses x gradients
    rom_sweep_s: float                # every ROM run, envelope extraction included
    fom_gust_run_s: float             # the first FOM spot-check run
    ratio: float                      # rom_sweep_s / fom_gust_run_s


@dataclass(kw_only=True)
class SweepDocument(Document):
    """``OUT/sweep/sweep.json``, also what `gustrom sweep OUT --json` prints."""

    FILE_NAME: ClassVar[str] = "sweep.json"
    build: str
    aircraft: AircraftInfo
    rom: str = "combined"
    altitude_m: float
    speed_m_s: float
    fg: float
    dt_s: float
    t_end_s: float
    directions: list[str]
    gradients_m: list[float]
    design_velocities_m_s: list[float]   # U_ds, TAS, one per gradient
    envelope: list[EnvelopeRow]
    spot_H_m: list[float]
    spot_checks: list[SpotCheckRow]
    timing: SweepTiming
    files: list[str] = field(default_factory=list)   # relative to OUT
    passed: bool


# ----------------------------------------------------------------------------- the method
def gradients(count: int) -> np.ndarray:
    """``count`` gust gradients H (m) equally spaced over 9–107 m, both ends included; InputError outside
    :data:`MIN_H_COUNT`..:data:`MAX_H_COUNT`."""
    if isinstance(count, bool) or not isinstance(count, int) or not MIN_H_COUNT <= count <= MAX_H_COUNT:
        raise InputError(f"--H-count must be a whole number from {MIN_H_COUNT} to {MAX_H_COUNT}, got {count!r}")
    return np.linspace(GRADIENT_MIN, GRADIENT_MAX, count)


def design_velocities(grads: np.ndarray, fg: float, altitude: float) -> np.ndarray:
    """U_ds (m/s TAS) of each gradient (CS-25.341(a)(5)); InputError for an altitude outside CS-25's range."""
    try:
        return np.array([design_gust_velocity_tas(float(h), fg, altitude) for h in grads])
    except ValueError as exc:
        raise InputError(str(exc)) from None


def spot_gradients(grads: np.ndarray, avoid: tuple[float, ...] = GUST_H) -> list[float]:
    """Three H of ``grads`` for the FOM spot checks: nearest to :data:`SPOT_FRACTIONS` of the range, none in ``avoid``."""
    free = [float(h) for h in grads if not np.any(np.isclose(h, avoid, rtol=0.0, atol=1e-9))]
    chosen: list[float] = []
    for f in SPOT_FRACTIONS:
        target = grads[0] + f * (grads[-1] - grads[0])
        chosen.append(min((h for h in free if h not in chosen), key=lambda h: abs(h - target)))
    return sorted(chosen)


def direction_model(model: LinearModel, direction: str, loads: list[str]) -> LinearModel:
    """``model`` with only the gust inputs of ``direction`` (those of the other direction are zero in its runs)
    and only ``loads`` as outputs: the same responses, with fewer operations per step."""
    inputs, _ = direction_inputs(model, direction)
    m = model.select_outputs(loads)
    return replace(m, B=m.B[:, inputs], B_rate=m.B_rate[:, inputs], D=m.D[:, inputs], D_rate=m.D_rate[:, inputs],
                   inputs=tuple(m.inputs[k] for k in inputs), rates=tuple(m.rates[k] for k in inputs))


def rom_increments(model: LinearModel, direction: str, loads: list[str], grads: np.ndarray,
                   velocities: np.ndarray, speed: float, t_start: float, time_s: np.ndarray,
                   progress: str | None = None) -> np.ndarray:
    """Increments (n_t, n_loads, n_H) of ``loads`` in the first sense of :data:`SENSES` (module docstring, step 2).

    The front reaches the most forward gust station at ``t_start``; ``time_s`` is uniform, from 0. The
    steps are those of :class:`~gustrom.core.linear_model.RateHold` (its matrices), ξ_{n+1} = Φ ξ_n + G v_n
    with v = (u, u̇) and G = [Γ₀, Δt Γ₁], y = C ξ + [D + C B′, D′] v, taken in the modal coordinates
    z = T⁻¹ ξ of :func:`gustrom.builder.reduction.modal_blocks.block_diagonal`, where T⁻¹ Φ T is block
    diagonal (a sparse product per step), and a block of :data:`BLOCK` samples at a time: the input
    and output products of a block are one matrix product each (none while the gust is away from
    every station); only the block-diagonal step runs sample by sample.
    """
    model = direction_model(model, direction, loads)
    inputs, stations = direction_inputs(model, direction)
    x_all = model.extras["station_x"]
    x = x_all[stations][:, None, None]
    amplitude = FIRST_SENSE_SIGN[direction] * np.asarray(velocities, float)[None, None, :]
    dt = float(time_s[1] - time_s[0])
    m, k = len(model.inputs), grads.size

    def gust_block(t: np.ndarray) -> np.ndarray | None:
        """v = (u, u̇) as (2m, n_b, n_H) at the times ``t``; None while the gust is at no station."""
        s = penetration(t[None, :, None], x, float(x_all.max()), speed, t_start)
        if s.max() < 0.0 or s.min() > 2.0 * grads.max():
            return None
        v = np.zeros((2 * m, t.size, k))
        v[inputs], slope = one_minus_cosine(s, grads[None, None, :], amplitude)
        v[m + inputs] = speed * slope
        return v

    def times(mat: np.ndarray, blocks: np.ndarray) -> np.ndarray:
        """``mat`` @ each sample of ``blocks`` (c, n_b, k) as one matrix product: (n_b, rows, k)."""
        return (mat @ blocks.reshape(blocks.shape[0], -1)).reshape(-1, blocks.shape[1], k).transpose(1, 0, 2)

    hold = RateHold(model)
    phi, gam0, gam1 = hold.cache.get(dt)
    t_mat, _, sizes = block_diagonal(model.A)
    t_inv = np.linalg.inv(t_mat)
    in_blocks = sl.block_diag(*(np.ones((b, b)) for b in sizes)) != 0.0
    step = sparse.csr_array(np.where(in_blocks, t_inv @ phi @ t_mat, 0.0))
    gain, c_z = t_inv @ np.hstack([gam0, dt * gam1]), model.C @ t_mat
    feed = np.hstack([hold.D_xi, model.D_rate])
    y = np.empty((time_s.size, len(loads), k))
    z = None
    with tqdm(total=time_s.size, desc=progress, unit="step", leave=False,
              **({} if progress else {"disable": True})) as bar:   # TQDM_DISABLE applies unless off here
        for start in range(0, time_s.size, BLOCK):
            t = time_s[start:start + BLOCK]
            v = gust_block(t)
            if z is None:
                z = t_inv @ hold.start(np.zeros((model.order, k)), np.zeros((m, k)) if v is None else v[:m, 0])
            forcing = None if v is None else times(gain, v)
            states = np.empty((model.order, t.size, k))
            for n in range(t.size):
                states[:, n] = z
                z = step @ z if forcing is None else step @ z + forcing[n]
            y[start:start + t.size] = times(c_z, states) + (0.0 if v is None else times(feed, v))
            bar.update(t.size)
    return y


@dataclass(frozen=True)
class RunExtremes:
    """Per load and gradient, the extremes of the increment of the first sense and their sample indices."""

    high: np.ndarray       # (n_loads, n_H) max over t of the increment
    low: np.ndarray        # (n_loads, n_H) min over t
    k_high: np.ndarray     # (n_loads, n_H) sample index of high
    k_low: np.ndarray


def extremes(increments: np.ndarray) -> RunExtremes:
    """:class:`RunExtremes` of increments (n_t, n_loads, n_H)."""
    return RunExtremes(increments.max(axis=0), increments.min(axis=0), increments.argmax(axis=0),
                       increments.argmin(axis=0))


def run_values(one_g: np.ndarray, ext: RunExtremes, sign: float) -> tuple[np.ndarray, np.ndarray]:
    """(max, min) over each run of 1 g + increment, (n_loads, n_H), for the sense of ``sign`` (±1 of the first)."""
    if sign > 0:
        return one_g[:, None] + ext.high, one_g[:, None] + ext.low
    return one_g[:, None] - ext.low, one_g[:, None] - ext.high


def envelope(loads: list[str], units: list[str], one_g: np.ndarray, by_direction: dict[str, RunExtremes],
             grads: np.ndarray, time_s: np.ndarray) -> list[EnvelopeRow]:
    """The envelope of every load over directions, senses and gradients (module docstring, step 3)."""
    peaks = np.max([np.maximum(np.abs(e.high), np.abs(e.low)).max(axis=1) for e in by_direction.values()], axis=0)
    live = excited(peaks, units, loads)
    rows = []
    for i, q in enumerate(loads):
        best_max, best_min = None, None
        for direction, ext in by_direction.items():
            for sense, sign in SENSES[direction]:
                high, low = run_values(one_g, ext, sign)
                j, k = int(np.argmax(high[i])), int(np.argmin(low[i]))
                t_max = time_s[(ext.k_high if sign > 0 else ext.k_low)[i, j]]
                t_min = time_s[(ext.k_low if sign > 0 else ext.k_high)[i, k]]
                if best_max is None or high[i, j] > best_max[0]:
                    best_max = (float(high[i, j]), direction, sense, float(grads[j]), float(t_max))
                if best_min is None or low[i, k] < best_min[0]:
                    best_min = (float(low[i, k]), direction, sense, float(grads[k]), float(t_min))
        rows.append(EnvelopeRow(
            quantity=q, unit=units[i], one_g=float(one_g[i]), excited=bool(live[i]),
            maximum=best_max[0], max_direction=best_max[1], max_sense=best_max[2], max_H_m=best_max[3],
            max_time_s=best_max[4], minimum=best_min[0], min_direction=best_min[1], min_sense=best_min[2],
            min_H_m=best_min[3], min_time_s=best_min[4]))
    return rows


def spot_check(fom: FullOrderModel, direction: str, H: float, U: float, loads: list[str], units: list[str],
               one_g: np.ndarray, rom: np.ndarray, time_s: np.ndarray) -> tuple[list[SpotCheckRow], float]:
    """The linear FOM against the ROM increments ``rom`` (n_t, n_loads) at one H (module docstring, step 4).

    Returns the rows of the excited loads (FOM peak at least NOT_EXCITED of the largest of its unit) and the
    FOM run's wall seconds.
    """
    sign = FIRST_SENSE_SIGN[direction]
    t = time.perf_counter()
    ref = simulate_fom(fom, float(time_s[-1]), float(time_s[1] - time_s[0]),
                       gust=fom_gust(fom, H, sign * U / UP_GUST_SIGN), direction=direction,
                       progress=f"FOM spot check, {direction} H = {H:.4g} m")
    seconds = time.perf_counter() - t
    fom_inc = np.column_stack([ref.columns[q] for q in loads])
    live = excited(np.abs(fom_inc).max(axis=0), units, loads)
    rows = []
    for i in np.flatnonzero(live):
        m = error_metrics(time_s, fom_inc[:, i], rom[:, i])
        peak = float(np.abs(fom_inc[:, i]).max())
        env = max(abs(rom[:, i].max() - fom_inc[:, i].max()), abs(rom[:, i].min() - fom_inc[:, i].min())) / peak
        rows.append(SpotCheckRow(
            H_m=H, direction=direction, quantity=loads[i], rom_max=float(one_g[i] + rom[:, i].max()),
            rom_min=float(one_g[i] + rom[:, i].min()), fom_max=float(one_g[i] + fom_inc[:, i].max()),
            fom_min=float(one_g[i] + fom_inc[:, i].min()), envelope_error=float(env), tolerance=TOLERANCE,
            passed=bool(m["peak_rel_error"] <= TOLERANCE and env <= TOLERANCE), **m))
    return rows, seconds


# ----------------------------------------------------------------------------- the build folder
@dataclass(frozen=True)
class Sweep:
    """Everything :func:`run_sweep` computed: the document and the runs the figures draw."""

    document: SweepDocument
    loads: list[str]
    units: list[str]
    one_g: np.ndarray                         # (n_loads,)
    time_s: np.ndarray
    increments: dict[str, np.ndarray]         # direction -> (n_t, n_loads, n_H), first sense
    extremes: dict[str, RunExtremes]


def sweep_loads(model: LinearModel) -> tuple[list[str], list[str]]:
    """The loads the sweep follows, as the model names them, and their units: :data:`INTEGRATED`, then the stations."""
    sig = [s for s in model.outputs if s.name in INTEGRATED or is_station_load(s.name)]
    return [s.name for s in sig], [s.unit for s in sig]


def one_g_values(fom: FullOrderModel, summary: BuildSummary, loads: list[str]) -> np.ndarray:
    """1 g value of each load: trimmed aerodynamic loads and coefficients, n_z = 1, the stations' trim loads of
    summary.json — InputError if the reassembled FOM's station trim loads differ from them."""
    f = np.asarray(fom.trim.steady.loads[:6], float)
    values = dict(zip(INTEGRATED, [*f, *(fom.coefficient_rows() @ f), 1.0]))
    stored = np.array([v for st in summary.fom.stations for v in st.trim])
    if stored.size:
        again = fom.station_trim_loads.ravel()
        if again.shape != stored.shape or np.max(np.abs(again - stored)) > TRIM_CHECK * np.max(np.abs(stored)):
            raise InputError("summary.json: the aircraft.toml of the build no longer gives its 1 g station loads "
                             "(rebuild with this gustrom)")
    for st in summary.fom.stations:
        values.update({f"{st.name}.{c}": float(v) for c, v in zip(st.components, st.trim)})
    missing = [q for q in loads if q not in values]
    if missing:
        raise InputError(f"summary.json: no 1 g value of {', '.join(missing)} (the ROM's outputs and the build's "
                         "stations differ)")
    return np.array([values[q] for q in loads])


@dataclass(frozen=True)
class SweepInputs:
    """What the sweep of one build needs, read and checked (:func:`prepare`)."""

    out: Path
    summary: BuildSummary
    model: LinearModel
    fom: FullOrderModel
    directions: list[str]
    loads: list[str]
    units: list[str]
    one_g: np.ndarray             # (n_loads,)
    grads: np.ndarray             # H, m
    velocities: np.ndarray        # U_ds, m/s TAS
    fg: float
    time_s: np.ndarray
    t_start: float                # s, the front at the most forward gust station


def prepare(out: Path, count: int = DEFAULT_H_COUNT, fg: float | None = None) -> SweepInputs:
    """The build folder ``out`` read and checked, its FOM reassembled (InputError if ``out`` is no usable build).

    ``fg`` defaults to the build's F_g (:data:`~.build.CS25_FG`).
    """
    out = Path(out)
    grads = gradients(count)
    fg = CS25_FG if fg is None else require_positive("F_g", fg)
    if not out.is_dir():
        raise InputError(f"{out} is not a folder: give the output folder of `gustrom build`")
    read_manifest(out)
    summary = BuildSummary.read(out / BuildSummary.FILE_NAME)
    rom_file = out / "rom" / "rom_combined.npz"
    model = LinearModel.load(rom_file)
    directions = directions_of(model)
    if not directions:
        raise InputError(f"{rom_file}: the ROM takes no gust inputs (gust.w[i] or gust.v[i])")
    aircraft = load_aircraft(str(out / "aircraft.toml"), summary.aircraft.preset)
    velocities = design_velocities(grads, fg, aircraft.flight.altitude)
    fom = assemble(aircraft)
    loads, units = sweep_loads(model)
    dt, t_end = float(summary.options.get("dt", 0.002)), float(summary.options.get("t_gust", 8.0))
    return SweepInputs(out=out, summary=summary, model=model, fom=fom, directions=directions, loads=loads,
                       units=units, one_g=one_g_values(fom, summary, loads), grads=grads, velocities=velocities,
                       fg=fg, time_s=dt * np.arange(int(round(t_end / dt)) + 1),
                       t_start=station_front_time(fom, model.extras["station_x"]))


def rom_sweep(s: SweepInputs) -> tuple[dict[str, np.ndarray], dict[str, RunExtremes], list[EnvelopeRow]]:
    """Every ROM run (module docstring, steps 2–3): increments and extremes by direction, and the envelope.

    The products run on one BLAS thread: they are many small ones (a block of 256 samples at a time), for
    which BLAS threads cost more in start-up and contention than they gain (README, sweep cost)."""
    with threadpool_limits(limits=1, user_api="blas"):
        increments = {d: rom_increments(s.model, d, s.loads, s.grads, s.velocities, s.fom.speed, s.t_start,
                                        s.time_s, progress=f"ROM sweep, {d}") for d in s.directions}
    ext = {d: extremes(y) for d, y in increments.items()}
    return increments, ext, envelope(s.loads, s.units, s.one_g, ext, s.grads, s.time_s)


def sweep(out: Path, count: int = DEFAULT_H_COUNT, fg: float | None = None) -> Sweep:
    """The sweep of the build folder ``out`` (module docstring, steps 1–5); reads ``out`` only (:func:`prepare`)."""
    s = prepare(out, count, fg)
    t = time.perf_counter()
    increments, ext, rows = rom_sweep(s)
    rom_seconds = time.perf_counter() - t
    spots = spot_gradients(s.grads)
    checks, fom_seconds = [], []
    with threadpool_limits(limits=1, user_api="blas"):     # as the ROM sweep: the ratio compares one core each
        for d in s.directions:
            for h in spots:
                j = int(np.argmin(np.abs(s.grads - h)))
                r, sec = spot_check(s.fom, d, h, float(s.velocities[j]), s.loads, s.units, s.one_g,
                                    increments[d][:, :, j], s.time_s)
                checks += r
                fom_seconds.append(sec)
    doc = SweepDocument(
        build=str(s.out), aircraft=s.summary.aircraft, altitude_m=s.fom.aircraft.flight.altitude,
        speed_m_s=s.fom.speed, fg=s.fg, dt_s=float(s.time_s[1] - s.time_s[0]), t_end_s=float(s.time_s[-1]),
        directions=s.directions, gradients_m=s.grads.tolist(), design_velocities_m_s=s.velocities.tolist(),
        envelope=rows, spot_H_m=spots, spot_checks=checks,
        timing=SweepTiming(rom_runs=2 * len(s.directions) * s.grads.size, rom_sweep_s=rom_seconds,
                           fom_gust_run_s=fom_seconds[0], ratio=rom_seconds / fom_seconds[0]),
        passed=all(c.passed for c in checks))
    return Sweep(doc, s.loads, s.units, s.one_g, s.time_s, increments, ext)
