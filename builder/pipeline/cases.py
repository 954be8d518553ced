"""Validation cases: the FOM reference runs and the ROM runs they are compared with (paper Figs. 6–11).

Each case drives the FOM and the ROMs with the same input — a travelling '1-cos' vertical
gust sampled at the collocation points (FOM) or at the gust stations (ROM), or an initial
pitch disturbance — and compares load outputs by

    peak_rel_error = |max|y_ROM| − max|y_FOM|| / max|y_FOM|,
    nrmse          = RMS(y_ROM − y_FOM) / max|y_FOM|,

both against the tolerance of the case (1 %) — for the integrated loads (:data:`COMPARED`) and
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
from gustrom.core.signals import Signal
from gustrom.core.trace import Trace

GUST_H = (9.0, 30.0, 58.0, 80.0, 107.0)
LINEAR_AMPLITUDE = 1e-4          # of U∞ (0.01 %)
COMPARED = ("Fz", "My", "load_factor")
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
                 time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The FOM's travelling gust sampled at the gust stations ``station_x`` (same front timing)."""
    gust = TravellingGust(one_minus_cosine(H, amplitude), station_x, fom.speed,
                          t_start=station_front_time(fom, station_x))
    vals = [gust(t) for t in time]
    return np.array([v[0] for v in vals]), np.array([v[1] for v in vals])


def station_front_time(fom: FullOrderModel, station_x: np.ndarray) -> float:
    """Time the gust front of :func:`fom_gust` (at the nose at t = 0) reaches the most forward station."""
    return float((fom.gust_points_stability()[:, 0].max() - np.max(station_x)) / fom.speed)


def fom_gust(fom: FullOrderModel, H: float, amplitude: float) -> TravellingGust:
    """The travelling '1-cos' up-gust at the FOM's collocation points, front at the nose at t = 0."""
    return TravellingGust(one_minus_cosine(H, amplitude), fom.gust_points_stability()[:, 0], fom.speed)


def gust_case(fom: FullOrderModel, roms: dict[str, ReducedModel], H: float, t_end: float, dt: float,
              amplitude_fraction: float = LINEAR_AMPLITUDE) -> CaseResult:
    """Free aircraft, vertical '1-cos' gust of gradient H, linear amplitude."""
    amp = amplitude_fraction * fom.speed
    ref = simulate_fom(fom, t_end, dt, gust=fom_gust(fom, H, amp), progress=f"FOM gust H={H:g} m")
    name = f"gust_H{H:g}"
    res = CaseResult(name, f"'1-cos' gust, H = {H:g} m (L = {2 * H:g} m), {100 * amplitude_fraction:g} % of U", "gust",
                     ref, H=H, amplitude=amp,
                     gust_front_s=station_front_time(fom, next(iter(roms.values())).station_x))
    quantities = COMPARED + station_quantities(fom.station_signals, ref)
    for variant, rom in roms.items():
        g, gd = station_gust(fom, rom.station_x, H, amp, ref.time)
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
    zero = np.zeros((ref.time.size, next(iter(roms.values())).station_x.size))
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
    g, gd = station_gust(fom, rom.station_x, H, amp, time)
    res.roms["pod"] = rom_trace(rom, time, g, gd)
    res.rows += compare(name, ref, res.roms["pod"], "pod", ("Fz", "My", "CL", "Cm") + station_quantities(fom.station_signals, ref))
    return res
