"""Continuous turbulence in the time domain: a build's GustGenerator (von Kármán mode) through its CoupledGustROM.

The check of docs/design.md §9.6 (`gustrom turbulence OUT --time-domain`): GustGenerator with
``shape`` = 2 (:mod:`gustrom.core.turbulence_signal`; the build's stations, airspeed and band
top ω_max = 2 U k_max / c, σ = the build's U_σ) → CoupledGustROM, fmpy master
(:mod:`.cosim`, Jacobi), step h over [0, t_end]; the first ``settle`` seconds (the fade-in and
the transient of the still-air start) are left out. Per load (those of the CoupledGustROM FMU
that the frequency-domain analysis excites) three RMS values:

* ``rms``: the co-simulated record's, over [settle, t_end];
* ``realisation``: √(Σ_k |H(ω_k)|² a_k²/2), the stationary RMS of this seed's cosines through the
  ROM's transfer function (Eq. 14, :func:`~gustrom.core.gust_transfer.rom_gust_transfer`);
* Ā σ: the build's frequency-domain value (Ā of the ROM, :mod:`gustrom.builder.pipeline.turbulence`).

Tolerance: a record of length T of a stationary Gaussian load with one-sided PSD G (per rad/s)
estimates its mean square with the relative standard error √(2π ∫G² dω / T) / ∫G dω
(Bendat & Piersol, Random Data, §8.2: 1/√(B T) with the statistical bandwidth
B = (∫G dω)² / (2π ∫G² dω) in Hz), its RMS with half that, ε = 1/(2√(B T)). ``rms`` must lie within
3ε + :data:`REPRESENTATION_TOL` of Ā σ, the second term for the representation's own scatter
(a realisation's line sum against the integral: stratified sampling, measured below 1 %).
"""
from __future__ import annotations

import math
from pathlib import Path

import fmpy
import numpy as np
from tqdm import tqdm

from gustrom.builder.export.fmu_sets import FOLDERS
from gustrom.builder.export.system_structure import connect_by_name
from gustrom.builder.pipeline.documents import TimeDomainRow, TimeDomainRun
from gustrom.builder.pipeline.turbulence import Spectra, from_build
from gustrom.core.errors import InputError
from gustrom.core.gust_transfer import rom_gust_transfer
from gustrom.core.linear_model import LinearModel
from gustrom.core.load_spectra import spectral_moments
from gustrom.core.signals import COUPLED_ROM_VARIABLES
from gustrom.core.turbulence import von_karman_psd
from gustrom.core.turbulence_signal import TurbulenceComponents, components

from .cosim import Master, Result, Slave, start_values, step_count

REPRESENTATION_TOL = 0.01      #: a realisation's line sum against Ā σ (stratified sampling), relative
SIGMAS = 3.0                   #: standard errors of the RMS estimate allowed
DIRECTION_CODE = {"vertical": 1, "lateral": 2}
GUST_OUTPUT = {"vertical": "gust.w", "lateral": "gust.v"}


def statistical_bandwidth(omega: np.ndarray, h_abs: np.ndarray, speed: float) -> float:
    """B = (∫G dω)² / (2π ∫G² dω), Hz, of G = |H|² Φ (σ = 1) on the grid ``omega`` (module docstring)."""
    g = h_abs**2 * von_karman_psd(omega, speed)
    m0, m0_square = spectral_moments(omega, g)[0], spectral_moments(omega, g**2)[0]
    return float(m0**2 / (2.0 * math.pi * m0_square))


def stationary_response(h_lines: np.ndarray, c: TurbulenceComponents, tau: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """y(t) = Re Σ_k H(ω_k) a_k e^{i(ω_k τ + φ_k)} (n_t, loads): the loads once the start's transient has decayed.

    ``h_lines`` (N, loads) the transfer functions at the cosines' frequencies (per unit gust at
    x = 0, the stations at e^{iωx_i/U}); ``tau`` the time since the field's front passed x = 0.
    """
    out = np.empty((tau.size, h_lines.shape[1]))
    weights = h_lines * c.amplitude[:, None]
    for i in range(0, tau.size, chunk):
        out[i:i + chunk] = (np.exp(1j * (np.multiply.outer(tau[i:i + chunk], c.omega) + c.phase)) @ weights).real
    return out


def rms_tolerance(bandwidth_hz: float, duration: float) -> float:
    """3 ε + :data:`REPRESENTATION_TOL`, ε = 1/(2√(B T)) the relative standard error of an RMS estimate."""
    return SIGMAS / (2.0 * math.sqrt(bandwidth_hz * duration)) + REPRESENTATION_TOL


def run_time_domain(out: Path, direction: str = "vertical", *, seed: int = 1, t_end: float = 1200.0,
                    h: float = 0.005, settle: float = 60.0, n_components: int = 256, fmus: str = "native",
                    fg: float | None = None, progress: bool = False) -> TimeDomainRun:
    """Co-simulate the build ``out`` in von Kármán turbulence and compare each load's RMS with Ā σ (module docstring).

    InputError if the build has no turbulence analysis of ``direction``, its ROM no such gust
    inputs, its GustGenerator no turbulence mode, or settle ≥ t_end. ``progress``: a tqdm bar.
    """
    from gustrom.builder.pipeline.build import CS25_FG
    out = Path(out)
    if not 0.0 <= settle < t_end:
        raise InputError(f"the settling time {settle!r} s must lie in [0, t_end = {t_end!r} s)")
    doc, spectra = from_build(out, direction, fg, CS25_FG)
    a = doc.analysis
    folder = out / FOLDERS[fmus]
    fmu = {n: folder / f"{n}.fmu" for n in ("GustGenerator", "CoupledGustROM")}
    if "omega_max" not in start_values(fmu["GustGenerator"]):
        raise InputError(f"{fmu['GustGenerator']} has no turbulence mode: rebuild with this gustrom (`gustrom build`)")
    model = LinearModel.load(out / "rom" / "rom_combined.npz")
    outputs = {q: COUPLED_ROM_VARIABLES.get(q, q) for q in spectra.rom}
    ports = _outputs(fmu["CoupledGustROM"])
    loads = [r for r in a.rows if r.excited and outputs[r.quantity] in ports]
    if not loads:
        raise InputError(f"{fmu['CoupledGustROM']} publishes none of the loads of the {direction} analysis")
    gust_start = {"shape": 2, "seed": seed, "sigma": a.u_sigma_m_s, "airspeed": a.speed_m_s,
                  "direction": DIRECTION_CODE[direction], "omega_max": a.omega_max_rad_s, "components": n_components,
                  "t_start": 0.0}
    record = [("CoupledGustROM", outputs[r.quantity]) for r in loads]
    result = co_simulate(fmu, gust_start, record, t_end, h, f"turbulence co-simulation ({direction})" if progress
                         else None)
    generator = start_values(fmu["GustGenerator"])
    cosines = components(seed, a.u_sigma_m_s, a.speed_m_s, generator["omega_min"], a.omega_max_rad_s, n_components,
                         generator["turbulence_scale"])
    columns = [model.output_names.index(r.quantity) for r in loads]
    h_lines = rom_gust_transfer(model, direction, cosines.omega, a.speed_m_s)[:, columns]
    realisation = np.sqrt(((np.abs(h_lines) * cosines.amplitude[:, None]) ** 2).sum(axis=0) / 2.0)
    keep = result.time >= settle
    stationary = stationary_response(h_lines, cosines, result.time[keep] - gust_start["t_start"]
                                     - float(model.extras["station_x"][0]) / a.speed_m_s)
    duration = float(result.time[-1] - settle)
    rows = []
    for k, r in enumerate(loads):
        rms = float(np.sqrt(np.mean(result[record[k]][keep] ** 2)))
        target = r.A_bar_rom * a.u_sigma_m_s
        b = statistical_bandwidth(spectra.omega, spectra.rom[r.quantity], a.speed_m_s)
        deviation = float(np.max(np.abs(result[record[k]][keep] - stationary[:, k])) / realisation[k])
        rows.append(TimeDomainRow(r.quantity, r.unit, rms, float(realisation[k]), target, b,
                                  abs(rms - target) / target, rms_tolerance(b, duration), deviation))
    return TimeDomainRun(direction, seed, a.u_sigma_m_s, t_end, h, settle, n_components, a.omega_max_rad_s, rows,
                         result.wall_s)


def co_simulate(fmu: dict[str, Path], gust_start: dict[str, float], record: list[tuple[str, str]], t_end: float,
                h: float, progress: str | None) -> Result:
    """GustGenerator → CoupledGustROM under the fmpy master (Jacobi) over [0, t_end]; a tqdm bar named ``progress``."""
    slaves = {n: Slave(n, p) for n, p in fmu.items()}
    with Master(slaves, connect_by_name(slaves), list(fmu), "jacobi") as master, \
            tqdm(total=step_count(0.0, t_end, h), desc=progress, unit="step", disable=progress is None,
                 leave=False) as bar:
        return master.run({"GustGenerator": gust_start}, t_end, h, record, progress=bar.update)


def _outputs(fmu: Path) -> set[str]:
    """The names of an FMU's outputs."""
    return {v.name for v in fmpy.read_model_description(str(fmu)).modelVariables if v.causality == "output"}


def format_run(run: TimeDomainRun) -> list[str]:
    """The text of `gustrom turbulence --time-domain`: the conditions, then one row per load."""
    lines = [f"time domain: {run.direction} von Karman turbulence, seed {run.seed}, sigma {run.sigma:.4g} m/s TAS, "
             f"{run.n_components} cosines to {run.omega_max:.4g} rad/s; CoupledGustROM co-simulated {run.t_end:g} s "
             f"at h = {run.h:g} s (RMS over t >= {run.settle:g} s; {run.wall_s:.1f} s wall)",
             f"{'load':<22} {'unit':<10} {'RMS':>12} {'realisation':>12} {'A_bar sigma':>12} {'B [Hz]':>7} "
             f"{'error':>7} {'tol':>7} {'pointwise':>9}"]
    for r in run.rows:
        lines.append(f"{r.quantity:<22} {r.unit:<10} {r.rms:12.5g} {r.realisation:12.5g} {r.a_bar_sigma:12.5g} "
                     f"{r.bandwidth_hz:7.3g} {100 * r.rel_error:6.2f}% {100 * r.tolerance:6.2f}% "
                     f"{100 * r.deviation:8.2f}%"
                     f"{'' if r.passed else '  FAIL'}")
    lines.append("all loads within tolerance" if run.passed else "some loads outside tolerance")
    return lines
