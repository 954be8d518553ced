"""Continuous turbulence (CS-25.341(b)) of a build: ROM against FOM in the frequency domain.

For one gust direction and the combined ROM (docs/design.md; the method is in
:mod:`gustrom.core.load_spectra`, the spectrum and U_σ in :mod:`gustrom.core.turbulence`):

1. the band 0 < ω ≤ ω_max = 2 U k_max / c (the build's k_max) and a grid adapted to the ROM's load
   PSDs (:func:`~gustrom.core.load_spectra.adapted_grid`, seeded with the ROM's lightly damped
   poles) on which Ā and N₀ are accurate to 1e-4;
2. the ROM's transfer functions on it (Eq. 14, :mod:`gustrom.core.gust_transfer`) and, in the
   build, the FOM's exact ones (LFD solves at the same frequencies, :mod:`gustrom.builder.fom.gust_transfer`);
3. per load (forces, moments, ΔC_L, ΔC_m, Δn_z, generalised forces; the kinematic outputs are no
   loads and are left out) Ā and N₀ of both, their relative errors, gated at 1 %, and the design
   increment Ā U_σ. A load whose Ā is below 1e-6 of the largest of its unit (a lateral load in
   a vertical gust of the symmetric aircraft) is not excited: reported, not gated. The ROM's Ā
   and N₀ with the band's top doubled show how much lies beyond the band (N₀ above all).

The transfer-function magnitudes go to ``OUT/turbulence/psd_<direction>.csv`` (ω first, then
|H| of each load for the ROM and the FOM, SI units in the header), from which the report draws
the PSDs. :func:`from_build` is `gustrom turbulence`: it reads a build folder, never writes
into it, and takes the build's stored numbers (a build without them, or without the direction,
gets the ROM's alone, computed from ``rom/rom_combined.npz``).
"""
from __future__ import annotations

import csv
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gustrom.builder.aircraft.definition import load_aircraft
from gustrom.builder.fom.coupled import FullOrderModel
from gustrom.builder.fom.gust_transfer import fom_gust_transfer
from gustrom.builder.reduction.pod import K_MAX
from gustrom.core.errors import InputError
from gustrom.core.gust_transfer import direction_inputs, rom_gust_transfer
from gustrom.core.linear_model import LinearModel
from gustrom.core.load_spectra import adapted_grid, frequency_band, load_statistics
from gustrom.core.signals import TRACE_NAMES
from gustrom.core.turbulence import TURBULENCE_SCALE, reference_turbulence_intensity, turbulence_intensity

from .documents import BuildSummary, TurbulenceAnalysis, TurbulenceDocument, TurbulenceRow
from .output import read_manifest, trace_file

TOLERANCE = 0.01            #: on the relative errors of Ā and N₀
NOT_EXCITED = 1e-6          #: Ā below this fraction of the largest Ā of the same unit: not excited
#: dimensionless loads and the load each scales (ΔC_L and Δn_z of F_z, ΔC_m of M_y): excited with it
SCALED_LOADS = {"CL": "Fz", "load_factor": "Fz", "Cm": "My"}
SEED_DAMPING = 0.1          #: ROM poles below this damping ratio put grid points at ω = Im λ and Im λ ± |Re λ|
LOADS: tuple[str, ...] = TRACE_NAMES[TRACE_NAMES.index("Fx"):]   #: loads: F, M, ΔC_L, ΔC_m, Δn_z, the GAFs
DIRECTIONS = ("vertical", "lateral")
_HEADER = re.compile(r"(.*?)\s*\[(.*)\]")


@dataclass(frozen=True)
class Spectra:
    """One direction's transfer-function magnitudes on the grid, per unit gust velocity."""

    direction: str
    speed: float                        # m/s, for the gust spectrum
    omega: np.ndarray                   # (n,) rad/s
    rom: dict[str, np.ndarray]          # load -> |H_ROM| (n,), unit/(m/s)
    fom: dict[str, np.ndarray]          # load -> |H_FOM| (n,), empty if the FOM was not run
    units: dict[str, str]               # load -> unit


def is_station_load(name: str) -> bool:
    """A monitoring-station load column ``<station>.<component>`` (the integrated signals have no dot)."""
    return "." in name


def psd_file(direction: str) -> str:
    """``turbulence/psd_<direction>.csv``, relative to OUT."""
    return f"turbulence/psd_{direction}.csv"


def directions_of(model: LinearModel) -> list[str]:
    """The gust directions whose inputs ``model`` has."""
    found = []
    for d in DIRECTIONS:
        try:
            direction_inputs(model, d)
        except InputError:
            continue
        found.append(d)
    return found


def resonance_seeds(model: LinearModel) -> list[float]:
    """Grid points at the ROM's lightly damped poles (damping ratio < :data:`SEED_DAMPING`): ω = Im λ, Im λ ± |Re λ|."""
    lam = model.eigenvalues()
    light = lam[(lam.imag > 0) & (-lam.real < SEED_DAMPING * np.abs(lam))]
    return sorted(float(w) for e in light for w in (e.imag - abs(e.real), e.imag, e.imag + abs(e.real)))


def excited(a_bar: np.ndarray, units: list[str], loads: Sequence[str] = ()) -> np.ndarray:
    """Mask of the loads whose Ā is at least :data:`NOT_EXCITED` of the largest Ā of their unit; a dimensionless
    load of :data:`SCALED_LOADS` among ``loads`` (the names, in order) is excited when the load it scales is (all
    of unit 1 sit at round-off together in a lateral gust, so their own largest is no reference)."""
    a_bar = np.asarray(a_bar)
    top = {u: max(a for a, v in zip(a_bar, units) if v == u) for u in set(units)}
    mask = np.array([a > NOT_EXCITED * top[u] for a, u in zip(a_bar, units)])
    index = {q: i for i, q in enumerate(loads)}
    for q, base in SCALED_LOADS.items():
        if q in index and base in index:
            mask[index[q]] = mask[index[base]]
    return mask


def analyse(model: LinearModel, direction: str, speed: float, chord: float, k_max: float, altitude: float,
            fg: float, fom: FullOrderModel | None = None, variant: str = "combined",
            progress: str | None = None) -> tuple[TurbulenceAnalysis, Spectra]:
    """Ā, N₀ and design increments of every load of ``model`` (and of ``fom``, if given) in ``direction`` (module docstring).

    InputError if the model has no gust inputs of ``direction`` or the altitude lies outside CS-25's range.
    """
    direction_inputs(model, direction)
    signals = [s for s in model.outputs if s.name in LOADS or is_station_load(s.name)]
    loads = [s.name for s in signals]
    cols = [model.output_names.index(q) for q in loads]
    units = [s.unit for s in signals]
    try:
        u_ref, u_sigma = reference_turbulence_intensity(altitude), turbulence_intensity(altitude, fg)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    low, high = frequency_band(speed, chord, k_max)

    def transfer(omega: np.ndarray) -> np.ndarray:
        return rom_gust_transfer(model, direction, omega, speed)[:, cols]

    start = np.geomspace(low, high, 41)
    live = excited(load_statistics(start, transfer(start), speed)[0], units, loads)
    steer = list(np.flatnonzero(live))
    seeds = resonance_seeds(model)
    grid = adapted_grid(transfer, low, high, speed, columns=steer, seeds=seeds)
    a_rom, n_rom = load_statistics(grid.omega, grid.h, speed)
    wide = adapted_grid(transfer, low, 2.0 * high, speed, columns=steer, seeds=seeds)
    a_wide, n_wide = load_statistics(wide.omega, wide.h, speed)
    h_fom, solves, seconds = None, 0, None
    if fom is not None:
        t = time.perf_counter()
        full, solves = fom_gust_transfer(fom, direction, grid.omega, progress)
        seconds = time.perf_counter() - t
        fom_names = [sig.name for sig in fom.signals]
        h_fom = full[:, [fom_names.index(q) for q in loads]]
        a_fom, n_fom = load_statistics(grid.omega, h_fom, speed)
    rows = []
    for i, q in enumerate(loads):
        row = TurbulenceRow(quantity=q, unit=units[i], A_bar_rom=float(a_rom[i]), N0_rom_hz=float(n_rom[i]),
                            design_increment=float(a_rom[i] * u_sigma),
                            band_doubled_A_bar=_rel(a_wide[i], a_rom[i]), band_doubled_N0=_rel(n_wide[i], n_rom[i]),
                            excited=bool(live[i]), tolerance=TOLERANCE, passed=True,
                            gated=bool(live[i]) and fom is not None)
        if fom is not None:
            row.A_bar_fom, row.N0_fom_hz = float(a_fom[i]), float(n_fom[i])
            row.A_bar_rel_error, row.N0_rel_error = _rel(a_rom[i], a_fom[i]), _rel(n_rom[i], n_fom[i])
        if not live[i]:
            row.note = f"not excited by a {direction} gust (Ā < {NOT_EXCITED:g} of the largest {units[i]} load)"
        elif row.gated:
            row.passed = row.A_bar_rel_error <= TOLERANCE and row.N0_rel_error <= TOLERANCE
        rows.append(row)
    analysis = TurbulenceAnalysis(
        direction=direction, rom=variant, scale_m=TURBULENCE_SCALE, speed_m_s=speed, altitude_m=altitude,
        u_sigma_ref_m_s=u_ref, fg=fg, u_sigma_m_s=u_sigma, k_max=k_max, omega_min_rad_s=low, omega_max_rad_s=high,
        n_frequencies=int(grid.omega.size), quadrature_error=grid.quadrature_error, lfd_solves=solves,
        fom_seconds=seconds, psd_file=psd_file(direction) if fom is not None else None, rows=rows,
        passed=all(r.passed for r in rows if r.gated))
    spectra = Spectra(direction, speed, grid.omega, {q: np.abs(grid.h[:, i]) for i, q in enumerate(loads)},
                      {} if h_fom is None else {q: np.abs(h_fom[:, i]) for i, q in enumerate(loads)},
                      dict(zip(loads, units)))
    return analysis, spectra


def with_intensity(analysis: TurbulenceAnalysis, fg: float) -> TurbulenceAnalysis:
    """``analysis`` with U_σ and the design increments for the alleviation factor ``fg``."""
    try:
        u_sigma = turbulence_intensity(analysis.altitude_m, fg)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    rows = [replace(r, design_increment=r.A_bar_rom * u_sigma) for r in analysis.rows]
    return replace(analysis, fg=fg, u_sigma_m_s=u_sigma, rows=rows)


def from_build(out: Path, direction: str, fg: float | None, default_fg: float) -> tuple[TurbulenceDocument, Spectra]:
    """The analysis of ``direction`` in the build folder ``out`` and its spectra (module docstring).

    ``fg`` replaces the build's F_g (``default_fg`` for a build that stored none). InputError if
    ``out`` is no build folder or its ROM has no gust inputs of ``direction``.
    """
    out = Path(out)
    if not out.is_dir():
        raise InputError(f"{out} is not a folder: give the output folder of `gustrom build`")
    read_manifest(out)
    summary = BuildSummary.read(out / BuildSummary.FILE_NAME)
    stored = next((a for a in summary.turbulence or [] if a.direction == direction), None)
    if stored is not None:
        spectra = read_spectra(trace_file(out, stored.psd_file), direction, stored.speed_m_s)
        analysis = stored if fg is None else with_intensity(stored, fg)
    else:
        rom_file = out / "rom" / "rom_combined.npz"
        model = LinearModel.load(rom_file)
        try:
            direction_inputs(model, direction)
        except InputError as exc:
            raise InputError(f"{rom_file}: {exc}") from None
        aircraft = load_aircraft(str(out / "aircraft.toml"), summary.aircraft.preset)
        analysis, spectra = analyse(model, direction, summary.fom.speed_m_s, aircraft.reference.c_ref,
                                    float(summary.options.get("k_max", K_MAX)), aircraft.flight.altitude,
                                    default_fg if fg is None else fg)
    return TurbulenceDocument(build=str(out), aircraft=summary.aircraft, fom_stored=stored is not None,
                              analysis=analysis), spectra


def _rel(value: float, reference: float) -> float:
    """|value − reference| / |reference| (0 when both are 0)."""
    return float(abs(value - reference) / abs(reference)) if reference else float(value != 0.0)


def write_spectra(path: Path, spectra: Spectra) -> Path:
    """The CSV of :class:`Spectra` (module docstring): ``omega [rad/s]``, then ``H_rom.<load>``, ``H_fom.<load>``."""
    names = ["omega"] + [f"H_{k}.{q}" for q in spectra.rom for k in ("rom", "fom") if k == "rom" or spectra.fom]
    units = {"omega": "rad/s", **{n: f"{spectra.units[n.split('.', 1)[1]]}/(m/s)" for n in names[1:]}}
    data = [spectra.omega] + [(spectra.rom if n.startswith("H_rom") else spectra.fom)[n.split(".", 1)[1]]
                              for n in names[1:]]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow([f"{n} [{units[n]}]" for n in names])
        writer.writerows(np.char.mod("%.12e", np.column_stack(data)).tolist())
    return path


def read_spectra(path: Path, direction: str, speed: float) -> Spectra:
    """The :class:`Spectra` of a CSV of :func:`write_spectra`; InputError naming the file if it is malformed."""
    try:
        with Path(path).open() as fh:
            header = next(csv.reader(fh))
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, StopIteration, ValueError) as exc:
        raise InputError(f"{path}: not a readable turbulence spectrum file ({exc})") from None
    fields = [_HEADER.fullmatch(h.strip()) for h in header]
    if None in fields or fields[0].group(1) != "omega" or data.shape[1] != len(fields):
        raise InputError(f"{path}: the header {header} is not 'omega [rad/s]', then 'H_rom.<load> [unit]' columns")
    rom, fom, units = {}, {}, {}
    for k, m in enumerate(fields[1:], 1):
        kind, _, load = m.group(1).partition(".")
        (rom if kind == "H_rom" else fom)[load] = data[:, k]
        units[load] = m.group(2).removesuffix("/(m/s)")
    return Spectra(direction, speed, data[:, 0], rom, fom, units)
