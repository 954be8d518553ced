"""Validation cases: the FOM reference runs and the ROM runs they are compared with (paper Figs. 6–11).

Each case drives the FOM and the ROMs with the same input — a travelling '1-cos' gust
(vertical, lateral, or from 45° with both components at once) sampled at the collocation points
(FOM) or at the gust stations (ROM), or an initial pitch disturbance — and compares load outputs by

    peak_rel_error = |max|y_ROM| − max|y_FOM|| / max|y_FOM|,
    nrmse          = RMS(y_ROM − y_FOM) / max|y_FOM|,

both against the tolerance of the case (1 %) — for the integrated loads and rates of the gust's
directions (:data:`COMPARED_BY_DIRECTION`: F_z, M_y, Δn_z vertical; φ̇, ψ̇, F_y, M_x, M_z lateral) and
for every monitoring-station load component (:func:`station_quantities`; the components that
vanish by symmetry, such as the fin's side force, bending and torque in a vertical gust, sit
at round-off and are left out) — and the peak-time shift
t(max|y_ROM|) − t(max|y_FOM|) (sub-sample: parabola through the three samples around each
peak; reported, not gated). The initial-disturbance case is
compared after the first second (the paper's Fig. 6: the ROM cannot rebuild the FOM's
initial fluid state from 12 modes).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gustrom.builder.fom.aerodynamics import ALL_ROWS
from gustrom.builder.fom.coupled import FullOrderModel
from gustrom.builder.fom.gust_field import TravellingGust, one_minus_cosine
from gustrom.builder.reduction.rom import ReducedModel
from gustrom.builder.fom.time_domain import simulate_aero, simulate_fom, trace_of
from gustrom.core.atmosphere import G0
from gustrom.core.gust import DIRECTION_COMPONENTS, UP_GUST_SIGN
from gustrom.core.signals import Signal, gust_directions
from gustrom.core.trace import Trace

GUST_H = (9.0, 30.0, 58.0, 80.0, 107.0)
LATERAL_GUST_H = (9.0, 30.0, 58.0, 107.0)   #: the lateral gusts (issue 13)
OBLIQUE_GUST_H = 58.0                       #: the gust from 45° (vertical and lateral at once)
LINEAR_AMPLITUDE = 1e-4          # of U∞ (0.01 %)
COMPARED = ("Fz", "My", "load_factor")
#: the integrated loads and rates compared for a gust component of each direction
COMPARED_BY_DIRECTION = {"vertical": COMPARED, "lateral": ("phi_dot", "psi_dot", "Fy", "Mx", "Mz")}
#: case name prefix and title prefix of a gust direction
CASE_PREFIX = {"vertical": "", "lateral": "lateral_", "oblique": "oblique_"}
DIRECTION_TITLE = {"vertical": "", "lateral": "lateral ", "oblique": "45° (vertical and lateral) "}
TOLERANCE = 0.01
STATION_ROUND_OFF = 1e-6   #: of the largest station peak of the same unit: below it a component is a symmetry zero


@dataclass
class CaseResult:
    """Traces of one case and the comparison rows."""

    name: str
    title: str
    kind: str
    reference: Trace
    roms: dict[str, Trace] = field(default_factory=dict)
    extra: dict[str, Trace] = field(default_factory=dict)
    rows: list[dict] = field(default_factory=list)
    H: float | None = None
    amplitude: float | None = None
    gust_front_s: float | None = None      # time the gust front reaches the most forward gust station
    initial: dict[str, float] = field(default_factory=dict)   # initial displacement χ₀ by name (m, rad)
    direction: str = "vertical"            # gust direction (gustrom.core.gust.DIRECTION_COMPONENTS)


def error_metrics(time: np.ndarray, ref: np.ndarray, val: np.ndarray) -> dict[str, float]:
    """peak_rel_error, nrmse and peak_time_shift_s of ``val`` against ``ref`` (module docstring)."""
    peak = float(np.max(np.abs(ref)))
    if peak == 0.0:
        raise ValueError("the reference is identically zero; nothing to compare")
    return {"peak_rel_error": abs(float(np.max(np.abs(val))) - peak) / peak,
            "nrmse": float(np.sqrt(np.mean((val - ref) ** 2)) / peak),
            "peak_time_shift_s": peak_time(time, val) - peak_time(time, ref)}


def peak_time(time: np.ndarray, y: np.ndarray) -> float:
    """Time of max |y|, refined by the parabola through the neighbouring samples (uniform grid)."""
    a = np.abs(y)
    k = int(np.argmax(a))
    if 0 < k < a.size - 1:
        den = a[k - 1] - 2.0 * a[k] + a[k + 1]
        if den < 0.0:
            return float(time[k] + 0.5 * (a[k - 1] - a[k + 1]) / den * (time[k + 1] - time[k]))
    return float(time[k])


def compare(case: str, fom_trace: Trace, rom_trace: Trace, rom: str, quantities=COMPARED,
            t_from: float = 0.0, tolerance: float = TOLERANCE) -> list[dict]:
    """Peak and normalised RMS errors and the peak-time shift of ROM against FOM (module docstring)."""
    rows = []
    mask = fom_trace.time >= t_from - 1e-12
    for q in quantities:
        ref, val = fom_trace.columns[q][mask], rom_trace.columns[q][mask]
        try:
            m = error_metrics(fom_trace.time[mask], ref, val)
        except ValueError:
            raise ValueError(f"case {case}: FOM {q} is identically zero; nothing to compare") from None
        rows.append({"case": case, "quantity": q, "rom": rom, **m, "tolerance": tolerance,
                     "passed": bool(m["peak_rel_error"] <= tolerance and m["nrmse"] <= tolerance),
                     "from_s": t_from})
    return rows


def station_quantities(signals: Sequence[Signal], reference: Trace, t_from: float = 0.0) -> tuple[str, ...]:
    """The station-load columns (of ``signals``) a case compares: those whose FOM peak (from ``t_from``)
    exceeds :data:`STATION_ROUND_OFF` of the largest station peak of the same unit (N or N.m)."""
    mask = reference.time >= t_from - 1e-12
    peaks = {s.name: float(np.max(np.abs(reference.columns[s.name][mask]))) for s in signals}
    largest = {u: max((peaks[s.name] for s in signals if s.unit == u), default=0.0) for u in ("N", "N.m")}
    return tuple(s.name for s in signals if peaks[s.name] > STATION_ROUND_OFF * largest[s.unit])


def rom_trace(rom: ReducedModel, time: np.ndarray, g: np.ndarray, g_dot: np.ndarray,
              z0: np.ndarray | None = None) -> Trace:
    """ROM outputs on the FOM's time grid as a Trace with the FOM's columns."""
    trace = rom.simulate(g, g_dot, float(time[1] - time[0]), z0)
    trace.time = time
    return trace


def station_gust(fom: FullOrderModel, station_x: np.ndarray, H: float, amplitude: float,
                 time: np.ndarray, upward: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The FOM's travelling gust sampled at the gust stations ``station_x`` (same front timing); ``upward``
    as in :func:`~gustrom.builder.fom.gust_field.one_minus_cosine` (w = −U), else the component is +U."""
    gust = TravellingGust(one_minus_cosine(H, amplitude, upward), station_x, fom.speed,
                          t_start=station_front_time(fom, station_x))
    vals = [gust(t) for t in time]
    return np.array([v[0] for v in vals]), np.array([v[1] for v in vals])


def station_front_time(fom: FullOrderModel, station_x: np.ndarray) -> float:
    """Time the gust front of :func:`fom_gust` (at the nose at t = 0) reaches the most forward station."""
    return float((fom.gust_points_stability()[:, 0].max() - np.max(station_x)) / fom.speed)


def fom_gust(fom: FullOrderModel, H: float, amplitude: float, upward: bool = True) -> TravellingGust:
    """The travelling '1-cos' gust (an up-gust, or +U with ``upward`` False) at the FOM's collocation points,
    front at the nose at t = 0."""
    return TravellingGust(one_minus_cosine(H, amplitude, upward), fom.gust_points_stability()[:, 0], fom.speed)


def gust_components(direction: str, amplitude: float) -> dict[str, float]:
    """The FOM/ROM gust directions of a case's gust and the velocity of each, U_ds split by
    :data:`gustrom.core.gust.DIRECTION_COMPONENTS` (vertical: as an up-gust; lateral: toward +y)."""
    if direction not in DIRECTION_COMPONENTS:
        raise ValueError(f"gust direction must be one of {sorted(DIRECTION_COMPONENTS)} (got {direction!r})")
    w, v = DIRECTION_COMPONENTS[direction]
    parts = {"vertical": w / UP_GUST_SIGN * amplitude, "lateral": v * amplitude}
    return {d: a for d, a in parts.items() if a != 0.0}


def fom_gusts(fom: FullOrderModel, H: float, direction: str, amplitude: float) -> dict[str, TravellingGust]:
    """The FOM's gusts of each component of a '1-cos' gust of ``direction`` (:func:`gust_components`)."""
    return {d: fom_gust(fom, H, a, upward=d == "vertical") for d, a in gust_components(direction, amplitude).items()}


def rom_gust_inputs(fom: FullOrderModel, rom: ReducedModel, H: float, direction: str, amplitude: float,
                    time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ROM's gust inputs (n_t, m) and rates for a '1-cos' gust of ``direction``: each component at the
    stations (:func:`station_gust`), zero for the ROM's other gust directions; ValueError if the ROM lacks one."""
    parts = gust_components(direction, amplitude)
    have = gust_directions(rom.model.info["direction"])
    missing = sorted(set(parts) - set(have))
    if missing:
        raise ValueError(f"the {rom.variant} ROM takes {'+'.join(have)} gusts, not {'+'.join(missing)}")
    zero = np.zeros((time.size, rom.station_x.size))
    pairs = [station_gust(fom, rom.station_x, H, parts[d], time, d == "vertical")
             if d in parts else (zero, zero) for d in have]
    return np.hstack([p[0] for p in pairs]), np.hstack([p[1] for p in pairs])


def gust_case(fom: FullOrderModel, roms: dict[str, ReducedModel], H: float, t_end: float, dt: float,
              amplitude_fraction: float = LINEAR_AMPLITUDE, direction: str = "vertical") -> CaseResult:
    """Free aircraft, '1-cos' gust of gradient H from ``direction`` (vertical, lateral or oblique, 45° between
    them: :data:`gustrom.core.gust.DIRECTION_COMPONENTS`), linear amplitude; one FOM run with every
    component at once, compared on the loads of each component's direction (:data:`COMPARED_BY_DIRECTION`)."""
    amp = amplitude_fraction * fom.speed
    gusts = fom_gusts(fom, H, direction, amp)
    ref = simulate_fom(fom, t_end, dt, gusts=gusts, progress=f"FOM {direction} gust H={H:g} m")
    name = CASE_PREFIX[direction] + f"gust_H{H:g}"
    res = CaseResult(name, f"{DIRECTION_TITLE[direction]}'1-cos' gust, H = {H:g} m (L = {2 * H:g} m), "
                     f"{100 * amplitude_fraction:g} % of U", "gust", ref, H=H, amplitude=amp,
                     gust_front_s=station_front_time(fom, next(iter(roms.values())).station_x), direction=direction)
    compared = tuple(q for d in gusts for q in COMPARED_BY_DIRECTION[d])
    quantities = compared + station_quantities(fom.station_signals, ref)
    for variant, rom in roms.items():
        g, gd = rom_gust_inputs(fom, rom, H, direction, amp, ref.time)
        res.roms[variant] = rom_trace(rom, ref.time, g, gd)
        res.rows += compare(name, ref, res.roms[variant], variant, quantities)
    return res


def initial_pitch_case(fom: FullOrderModel, roms: dict[str, ReducedModel], theta_deg: float, t_end: float,
                       dt: float, t_from: float = 1.0) -> CaseResult:
    """Free aircraft released from a pitch disturbance (fluid at rest), compared after ``t_from``."""
    chi = np.zeros(6)
    chi[4] = np.radians(theta_deg)
    w0 = fom.rigid_displacement_state(chi)
    ref = simulate_fom(fom, t_end, dt, w0=w0, progress="FOM pitch disturbance")
    res = CaseResult("initial_pitch", f"initial pitch disturbance {theta_deg:g} deg", "initial", ref,
                     initial={"theta": float(chi[4])})
    zero = np.zeros((ref.time.size, len(next(iter(roms.values())).model.inputs)))
    quantities = ("theta", "theta_dot") + COMPARED + station_quantities(fom.station_signals, ref, t_from)
    for variant, rom in roms.items():
        res.roms[variant] = rom_trace(rom, ref.time, zero, zero, rom.initial_state(w0))
        res.rows += compare(res.name, ref, res.roms[variant], variant, quantities, t_from)
    return res


def fixed_aircraft_case(fom: FullOrderModel, rom: ReducedModel, H: float, t_end: float, dt: float,
                        amplitude_fraction: float = LINEAR_AMPLITUDE) -> CaseResult:
    """Fixed aircraft (no rigid-body motion): FOM fluid alone against the POD-only ROM (Fig. 8)."""
    amp = amplitude_fraction * fom.speed
    zeros6 = np.zeros(6)
    time, loads = simulate_aero(fom.aero, t_end, dt, lambda _t: (zeros6, zeros6), fom_gust(fom, H, amp),
                                rows=ALL_ROWS)
    names = [s.name for s in fom.signals]
    data = np.zeros((time.size, len(names)))
    data[:, names.index("Fx"):names.index("Mz") + 1] = loads[:, :6]
    data[:, [names.index("CL"), names.index("Cm")]] = loads[:, :6] @ fom.coefficient_rows().T
    data[:, names.index("load_factor")] = -loads[:, 2] / (fom.rigid.mass * G0)
    data[:, len(names) - (loads.shape[1] - 6):] = loads[:, 6:]     # station loads: no motion, no inertial part
    ref = trace_of(time, data, fom.signals)
    name = f"fixed_gust_H{H:g}"
    res = CaseResult(name, f"fixed aircraft, '1-cos' gust H = {H:g} m", "fixed", ref, H=H, amplitude=amp)
    g, gd = rom_gust_inputs(fom, rom, H, "vertical", amp, time)
    res.roms["pod"] = rom_trace(rom, time, g, gd)
    res.rows += compare(name, ref, res.roms["pod"], "pod", ("Fz", "My", "CL", "Cm") + station_quantities(fom.station_signals, ref))
    return res
