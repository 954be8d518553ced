"""`gustrom build`: FOM → identification → POD → ROMs → reference runs → comparison → output.

Every option, the aircraft and the ``--out`` target (:func:`gustrom.builder.pipeline.output.check_out`:
never a folder of the user's) are checked before anything is written. The output folder is
written as ``OUT.partial`` and moved to ``OUT`` only when every stage has finished, so a failed
build never leaves output that looks complete; it leaves ``OUT.partial`` with
``BUILD_FAILED.txt`` naming the stage and the reason. Ctrl-C removes ``OUT.partial``. Layout
(docs/design.md §10):

    OUT/.gustrom-build.json      the marker: gustrom's version and every file it wrote in OUT

    OUT/aircraft.toml            the resolved aircraft definition
    OUT/rom/rom_<variant>.npz    ROM matrices (combined, emd, pod, aero) ; OUT/rom/modes.json
    OUT/rom/traces/*.csv         ROM traces of every case
    OUT/fmus/*.fmu               native FMI 2.0 FMUs: CoupledGustROM, GustROM, GustGenerator (at the ROM's
                                 stations), FlightDynamics6DOF; OUT/fmus/fmi3/*.fmu the same, FMI 3.0;
                                 OUT/fmus-python/*.fmu the same as pythonfmu FMUs (:mod:`~gustrom.builder.export.fmu_sets`;
                                 without a C compiler only these; with ``fmus = False`` none, nor system.ssp)
    OUT/reference/<case>.csv     FOM traces (time first, SI units in the header)
    OUT/turbulence/psd_<direction>.csv  |H| of every load, ROM and FOM, on the continuous-turbulence grid
                                 (:mod:`.turbulence`)
    OUT/system.ssp               the split FMU system (native FMI 2.0 set), SSP 1.0 (:mod:`gustrom.builder.export.system_structure`)
    OUT/report/index.md + PNG    the report (:mod:`gustrom.builder.pipeline.report`)
    OUT/summary.json             sizes, costs, timings, modes, validation errors (:class:`.documents.BuildSummary`)
"""
from __future__ import annotations

import json
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np
from tqdm import tqdm

from gustrom.builder.reduction.aero_rom import balance_aero_rom, build_aero_rom
from gustrom.builder.aircraft.definition import Aircraft, load_aircraft
from gustrom.builder.aircraft.toml_writer import to_toml
from gustrom.builder.export.fmu_sets import FOLDERS
from .cases import COMPARED, GUST_H, LATERAL_GUST_H, LINEAR_AMPLITUDE, OBLIQUE_GUST_H, CaseResult, compare, \
    fixed_aircraft_case, fom_gust, gust_case, initial_pitch_case, rom_gust_inputs, rom_trace, station_front_time, \
    station_quantities
from gustrom.builder.fom.coupled import FullOrderModel, assemble
from gustrom.builder.fom.solve_timing import lfd_solve_seconds
from gustrom.builder.reduction.gust_stations import gust_stations
from gustrom.builder.reduction.identification import VARIANTS, Identification, identify, \
    summary as identification_summary
from gustrom.builder.reduction.pod import SNAPSHOT_KINDS, PODBasis, pod
from gustrom.builder.reduction.rom import ReducedModel, build_rom, fourier_superposition
from gustrom.builder.fom.time_domain import simulate_fom
from gustrom.core.errors import GustromError, InputError, require_choice, require_positive
from gustrom.core.load_spectra import frequency_band
from gustrom.builder.fom.station_loads import LOAD_NAMES
from .documents import AircraftInfo, BuildSummary, CaseEntry, ComparisonRow, CostInfo, FomInfo, FourierCheck, \
    FmuSetInfo, GustRun, IdentificationInfo, PodInfo, RomInfo, RomVariant, StationInfo, TrimInfo, TurbulenceAnalysis, \
    ValidationInfo, decode
from .output import check_out, finish, partial_path, remove_folder, start_partial, write_text_atomic
from .report import write_report
from .turbulence import analyse as analyse_turbulence, directions_of, write_spectra

CS25_FG = 0.95          # flight-profile alleviation factor of the paper's case (docs/design.md §9.2)
INITIAL_T_FROM = 1.0    # s: the initial-disturbance case is compared from here on (cases.initial_pitch_case)
MIN_STEPS = 10          # time steps a run must hold at least
#: the gust directions every ROM of a build takes (inputs gust.w[i], then gust.v[i]; docs/design.md §6.1)
ROM_DIRECTIONS = ("vertical", "lateral")
#: tqdm format of the stage bars: the current stage in the description, no ETA (stages differ by 100×)
STAGE_BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}]"
T = TypeVar("T")


class BuildError(GustromError):
    """A build stage failed; the message names the stage (exit code 3)."""


class BuildInputError(BuildError, InputError):
    """A build stage found the input unusable (e.g. no trim in range); exit code 2."""


@dataclass
class BuildOptions:
    """Settings of one build (defaults reproduce the paper's choices where it states them)."""

    aircraft: str = "default"
    preset: str = "default"
    variant: str = "interpolated"
    pod_kind: str = "coupled"
    n_snapshots: int = 40
    k_max: float = 2.0
    dt: float = 0.002
    t_gust: float = 8.0
    t_initial: float = 20.0
    station_spacing: float = 0.5
    nonlinear: bool = True
    fmus: bool = True               # False: no FMU sets and no system.ssp (e.g. the points of a campaign)
    report_figures: bool = True     # False: the report's tables without its figures (half a coarse build's time)
    aero_balanced_tolerance: float = 1e-3   # GustROM's balanced truncation (docs/design.md §7.1a); 0: none

    def check(self) -> Aircraft:
        """Check every option and load the aircraft with the preset (InputError naming the first bad one)."""
        self.check_settings()
        return load_aircraft(self.aircraft, self.preset)

    def check_settings(self) -> None:
        """Check every option but the aircraft (InputError naming the first bad one)."""
        for name in ("dt", "t_gust", "t_initial", "k_max", "station_spacing"):
            require_positive(name, getattr(self, name))
        tol = self.aero_balanced_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (0.0 <= tol < 1.0):
            raise InputError(f"aero_balanced_tolerance must be a number in [0, 1) (0: no balanced truncation), "
                             f"got {tol!r}")
        require_choice("variant", self.variant, VARIANTS)
        require_choice("pod_kind", self.pod_kind, SNAPSHOT_KINDS)
        if isinstance(self.n_snapshots, bool) or not isinstance(self.n_snapshots, int) or self.n_snapshots < 2:
            raise InputError(f"n_snapshots must be a whole number >= 2, got {self.n_snapshots!r}")
        if self.t_initial <= INITIAL_T_FROM:
            raise InputError(f"t_initial must exceed {INITIAL_T_FROM:g} s (the initial-disturbance case is compared "
                             f"from then on), got {self.t_initial!r}")
        for name in ("t_gust", "t_initial"):
            if getattr(self, name) < MIN_STEPS * self.dt:
                raise InputError(f"{name} = {getattr(self, name):g} s holds fewer than {MIN_STEPS} steps of "
                                 f"dt = {self.dt:g} s")
        for name in ("fmus", "nonlinear", "report_figures"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} must be true or false, got {getattr(self, name)!r}")


def station_info(fom: FullOrderModel) -> list[StationInfo]:
    """The monitoring stations of the FOM with their 1 g trim loads (summary.json)."""
    trim = fom.station_trim_loads
    return [StationInfo(name=st.name, surface=st.surface, axes=st.axes, components=list(LOAD_NAMES[st.axes]),
                        mass_outboard_kg=float(st.mass.mass), trim=trim[k].tolist())
            for k, st in enumerate(fom.stations)]


def flight_dynamics_start_values(fom: FullOrderModel) -> dict[str, float]:
    """FlightDynamics6DOF parameters of the aircraft: mass, inertia, trim state, trim loads, added mass.

    The FOM's loads contain D_ȧ ȧ with ȧ = (dΔV/dt, ω̇) and ΔV = −(ν_t − ν_t0), i.e. D_ȧ S ν̇
    with S = diag(−1, −1, −1, 1, 1, 1); the 6-DOF block writes that term as −M_add ν̇, so
    M_add = −D_ȧ S.
    """
    from gustrom.core.frames import added_mass
    ac = fom.aircraft
    J = np.asarray(ac.mass.inertia)
    tr = fom.trim
    values = {"mass": ac.mass.mass, "Ixx": J[0, 0], "Iyy": J[1, 1], "Izz": J[2, 2], "Ixz": -J[0, 2],
              "U0": fom.speed, "alpha0": tr.steady.alpha, "altitude0": ac.flight.altitude, "thrust": tr.thrust}
    for i in range(3):
        values[f"trim.F[{i + 1}]"] = tr.steady.loads[i]
        values[f"trim.M[{i + 1}]"] = tr.steady.loads[3 + i]
    m_add = added_mass(fom.aero.D_adot)
    for i in range(6):
        for j in range(6):
            values[f"added_mass[{i + 1},{j + 1}]"] = m_add[i, j]
    values.update(station_start_values(fom))
    return {k: float(v) for k, v in values.items()}


def station_start_values(fom: FullOrderModel) -> dict[str, float]:
    """FlightDynamics6DOF's parameters of the monitoring stations (:data:`gustrom.core.block_variables.STATION_PARAMETERS`):
    the outboard masses and the cut (:func:`~gustrom.builder.fom.station_loads.station_inertia`) and the
    apparent mass M_s = −D_ȧ,s S of the station's aerodynamic rows (as M_add of the whole aircraft)."""
    from gustrom.builder.fom.aerodynamics import STATION_ROWS
    from gustrom.builder.fom.station_loads import station_inertia
    from gustrom.core.frames import added_mass
    m_s = added_mass(fom.aero.load_rows.D_adot[STATION_ROWS]).reshape(-1, 6, 6)
    values: dict[str, float] = {}
    for st, m in zip(fom.stations, m_s):
        si = station_inertia(st)
        arrays = {"first_moment": si.first, "inertia": si.inertia, "point": si.point, "axes": si.rotation,
                  "added_mass": m}
        values[f"{st.name}.mass"] = float(si.mass)
        for suffix, a in arrays.items():
            n = a.shape[0]
            for k, x in enumerate(np.asarray(a, float).ravel()):
                index = f"{k + 1}" if a.ndim == 1 else f"{k // n + 1},{k % n + 1}"
                values[f"{st.name}.{suffix}[{index}]"] = float(x)
    return values


class Builder:
    """Runs the stages in order and keeps what they produce."""

    STAGES = ("assemble", "identify", "pod", "rom", "cases", "turbulence", "cost", "fmus", "write")

    def __init__(self, options: BuildOptions, out: Path, aircraft: Aircraft | None = None,
                 on_stage: Callable[[str], None] | None = None) -> None:
        self.o = options
        self.aircraft = aircraft
        self.on_stage = on_stage
        self.out = Path(out).absolute()
        self.tmp = partial_path(self.out)
        self.cases: list[CaseResult] = []
        self.timings: dict[str, float] = {}
        self.cost_info: CostInfo | None = None
        self.fourier: FourierCheck | None = None
        self.turbulence: list[TurbulenceAnalysis] = []
        self.fmus: list[str] = []
        self.fmu_sets = FmuSetInfo()
        self.aero_orders: dict[str, int] = {}
        self.bar: tqdm | None = None

    def stage(self, name: str, fn: Callable[[], T]) -> T:
        """Run one stage, named on the progress bar; its failure is a BuildError naming it."""
        self.describe(name)
        t = time.perf_counter()
        try:
            result = fn()
        except InputError as exc:
            raise BuildInputError(f"stage '{name}' failed: {exc}") from exc
        except Exception as exc:                       # noqa: BLE001 - re-raised with the stage named
            raise BuildError(f"stage '{name}' failed: {type(exc).__name__}: {exc}") from exc
        self.timings[name] = time.perf_counter() - t
        if self.bar is not None and name in self.STAGES:
            self.bar.update()
        return result

    # ----- stages ---------------------------------------------------------------------------
    def run(self) -> BuildSummary:
        """Check the options and OUT, run the stages into OUT.partial, move it to OUT (module docstring)."""
        if self.aircraft is None:
            aircraft = self.o.check()
        else:
            self.o.check_settings()
            aircraft = self.aircraft
        check_out(self.out)
        start_partial(self.out)
        self.bar = tqdm(total=len(self.STAGES) - (not self.o.fmus), desc="gustrom build", unit="stage", bar_format=STAGE_BAR_FORMAT)
        try:
            (self.tmp / "rom" / "traces").mkdir(parents=True)
            (self.tmp / "reference").mkdir()
            fom = self.stage("assemble", lambda: assemble(aircraft))
            idn = self.stage("identify", lambda: identify(fom, self.o.variant))
            pod_basis = self.stage("pod", lambda: pod(fom, self.o.n_snapshots, self.o.k_max, kind=self.o.pod_kind,
                                                      direction=ROM_DIRECTIONS))
            fixed_pod = pod_basis if self.o.pod_kind == "fixed" else \
                self.stage("pod_fixed", lambda: pod(fom, self.o.n_snapshots, self.o.k_max, kind="fixed",
                                                    direction=ROM_DIRECTIONS))
            roms = self.stage("rom", lambda: self.make_roms(fom, idn, pod_basis, fixed_pod))
            self.stage("cases", lambda: self.run_cases(fom, roms))
            self.stage("turbulence", lambda: self.run_turbulence(fom, roms["combined"]))
            self.stage("cost", lambda: self.cost(fom, idn, pod_basis, roms))
            self.stage("aero_rom", lambda: self.save_aero_rom(fom, idn, pod_basis, roms))
            if self.o.fmus:
                self.stage("fmus", lambda: self.export_fmus(fom, roms))
            else:
                self.fmu_sets = FmuSetInfo(written=False)
            summary = self.stage("write", lambda: self.write(fom, idn, pod_basis, roms))
        except BuildError as exc:
            report = self.tmp / "BUILD_FAILED.txt"
            report.write_text(f"{exc}\n\n{traceback.format_exc()}")
            raise type(exc)(f"{exc} (details: {report})") from exc.__cause__
        except KeyboardInterrupt:
            remove_folder(self.tmp)
            raise
        finally:
            self.bar.close()
        finish(self.tmp, self.out)
        return summary

    def make_roms(self, fom: FullOrderModel, idn: Identification, pod_basis: PODBasis,
                  fixed_pod: PODBasis) -> dict[str, ReducedModel]:
        st, N = gust_stations(fom, self.o.station_spacing)
        return {"combined": build_rom(fom, "combined", idn, pod_basis, N, st, ROM_DIRECTIONS),
                "emd": build_rom(fom, "emd", idn, None, N, st, ROM_DIRECTIONS),
                "pod": build_rom(fom, "pod", None, fixed_pod, N, st, ROM_DIRECTIONS)}

    def run_cases(self, fom: FullOrderModel, roms: dict[str, ReducedModel]) -> None:
        free = {k: roms[k] for k in ("combined", "emd")}
        o = self.o
        self.cases.append(initial_pitch_case(fom, free, 0.01, o.t_initial, o.dt))
        for H in GUST_H:
            self.cases.append(gust_case(fom, free, H, o.t_gust, o.dt))
        for H in LATERAL_GUST_H:
            self.cases.append(gust_case(fom, free, H, o.t_gust, o.dt, direction="lateral"))
        self.cases.append(gust_case(fom, free, OBLIQUE_GUST_H, o.t_gust, o.dt, direction="oblique"))
        self.cases.append(fixed_aircraft_case(fom, roms["pod"], 58.0, o.t_gust, o.dt))
        if o.nonlinear:
            self.cases.append(self.design_gust_case(fom, roms["combined"]))

    def design_gust_case(self, fom: FullOrderModel, rom: ReducedModel) -> CaseResult:
        """CS-25 design amplitude for H = 58 m: nonlinear FOM against linear FOM and ROM (not gated)."""
        from gustrom.core.gust import design_gust_velocity_tas
        from gustrom.builder.fom.nonlinear_flight import simulate_nonlinear
        H = 58.0
        amp = design_gust_velocity_tas(H, CS25_FG, fom.aircraft.flight.altitude)
        nl = simulate_nonlinear(fom, self.o.t_gust, self.o.dt, gust=fom_gust(fom, H, amp), progress="FOM nonlinear design gust")
        lin = simulate_fom(fom, self.o.t_gust, self.o.dt, gust=fom_gust(fom, H, amp), progress="FOM linear design gust")
        g, gd = rom_gust_inputs(fom, rom, H, "vertical", amp, nl.time)
        res = CaseResult("design_gust_H58", f"CS-25 design gust H = 58 m, U_ds = {amp:.2f} m/s TAS "
                         f"({100 * amp / fom.speed:.2f} % of U)", "nonlinear", nl, H=H, amplitude=amp,
                         gust_front_s=station_front_time(fom, rom.station_x))
        res.roms["combined"] = rom_trace(rom, nl.time, g, gd)
        res.extra["linear"] = lin
        quantities = COMPARED + station_quantities(fom.station_signals, nl)
        res.rows = [dict(r, gated=False) for r in compare(res.name, nl, res.roms["combined"], "combined", quantities)]
        res.rows += [dict(r, rom="linear FOM", gated=False)
                     for r in compare(res.name, nl, lin, "linear FOM", quantities)]
        return res

    def run_turbulence(self, fom: FullOrderModel, rom: ReducedModel) -> None:
        """Continuous turbulence in every gust direction the ROM takes: ROM against FOM (:mod:`.turbulence`)."""
        ref = fom.aircraft
        for direction in directions_of(rom.model):
            self.describe(f"turbulence ({direction}, FOM LFD solves)")
            analysis, spectra = analyse_turbulence(rom.model, direction, fom.speed, ref.reference.c_ref, self.o.k_max,
                                                   ref.flight.altitude, CS25_FG, fom, rom.variant,
                                                   progress=f"FOM turbulence ({direction})")
            write_spectra(self.tmp / analysis.psd_file, spectra)
            self.turbulence.append(analysis)

    def cost(self, fom: FullOrderModel, idn: Identification, pod_basis: PODBasis,
             roms: dict[str, ReducedModel]) -> None:
        gust = next(c for c in self.cases if c.name == "gust_H58")
        t = time.perf_counter()
        simulate_fom(fom, self.o.t_gust, self.o.dt, gust=fom_gust(fom, 58.0, LINEAR_AMPLITUDE * fom.speed))
        fom_s = time.perf_counter() - t
        rom = roms["combined"]
        g, gd = rom_gust_inputs(fom, rom, 58.0, "vertical", LINEAR_AMPLITUDE * fom.speed, gust.reference.time)
        t = time.perf_counter()
        rom.simulate(g, gd, self.o.dt)
        rom_s = time.perf_counter() - t
        compared = ("Fz", "My", "load_factor")
        y_fd = fourier_superposition(rom.model, g, self.o.dt)[:, [rom.model.output_names.index(q) for q in compared]]
        y_td = rom.simulate(g, gd, self.o.dt).array(compared)
        fd_err = float(np.max(np.abs(y_fd - y_td)) / np.max(np.abs(y_td)))
        per_solve = lfd_solve_seconds(fom)
        lfd = idn.lfd_solves["total"] + pod_basis.lfd_solves
        build_s = self.timings["identify"] + self.timings["pod"] + self.timings["rom"]
        self.cost_info = CostInfo(
            lfd_solves=lfd, lfd_solves_detail={**idn.lfd_solves, "pod": pod_basis.lfd_solves,
                                               "turbulence_fom": sum(a.lfd_solves for a in self.turbulence)},
            build_seconds=build_s, fom_assembly_seconds=fom.timings["assembly_seconds"],
            fom_gust_seconds=fom_s, rom_gust_seconds=rom_s, speedup=fom_s / rom_s,
            lfd_solve_seconds=per_solve, fom_run_lfd_equivalent=fom_s / per_solve,
            build_to_fom_ratio=lfd / (fom_s / per_solve), build_to_fom_seconds_ratio=build_s / fom_s,
            gust_run=GustRun(H_m=58.0, t_end_s=self.o.t_gust, dt_s=self.o.dt))
        self.fourier = FourierCheck(case="gust_H58", rom="combined", max_rel_difference=fd_err)

    def export_fmus(self, fom: FullOrderModel, roms: dict[str, ReducedModel]) -> None:
        """OUT/fmus, OUT/fmus/fmi3, OUT/fmus-python: the native and pythonfmu sets (:mod:`~gustrom.builder.export.fmu_sets`)."""
        from gustrom.builder.export.fmu_sets import BlockData, write_fmu_sets
        st = roms["combined"].station_x
        gust_values = {"airspeed": fom.speed, "altitude": fom.aircraft.flight.altitude, "direction": 1,
                       "omega_max": frequency_band(fom.speed, fom.aircraft.reference.c_ref, self.o.k_max)[1]}
        gust_values.update({f"station.x[{i + 1}]": float(x) for i, x in enumerate(st)})
        data = BlockData(coupled_model=roms["combined"].model.save(self.tmp / "rom" / "rom_combined.npz"),
                         aero_model=self.tmp / "rom" / "rom_aero.npz", n_stations=len(st),
                         gust_generator=gust_values, flight_dynamics=flight_dynamics_start_values(fom),
                         stations=tuple((st.name, st.axes) for st in fom.stations))
        sets = write_fmu_sets(self.tmp, data, lambda name: self.describe(f"fmus ({name})"))
        if sets.native_skipped:
            self.say(f"native FMUs skipped: {sets.native_skipped}; only the pythonfmu set was written (fmus-python/)")
        for flavour, folders in sets.skipped_platforms.items():
            if folders:
                self.say(f"{flavour} FMUs hold no binaries for {', '.join(folders)} "
                         '(pip install "gustrom[cross]" adds them)')
        self.fmus = sorted(sets.files)
        self.fmu_sets = FmuSetInfo(native_skipped=sets.native_skipped, platforms=sets.platforms,
                                   skipped_platforms=sets.skipped_platforms)

    def describe(self, what: str) -> None:
        """Name the current stage (or a part of it) on the progress bar and to ``on_stage``."""
        if self.on_stage is not None:
            self.on_stage(what)
        if self.bar is not None:
            self.bar.set_description_str(f"gustrom build: {what}")

    def say(self, message: str) -> None:
        """A line for the user beside the progress bar (stderr)."""
        tqdm.write(f"gustrom build: {message}", file=sys.stderr)

    def save_aero_rom(self, fom: FullOrderModel, idn: Identification, pod_basis: PODBasis,
                      roms: dict[str, ReducedModel]) -> None:
        """OUT/rom/rom_aero.npz: the split system's aerodynamic ROM (:mod:`gustrom.builder.reduction.aero_rom`)."""
        st = roms["combined"].station_x
        x = fom.gust_points_stability()[:, 0]
        from gustrom.builder.reduction.gust_stations import interpolation_matrix
        model = build_aero_rom(fom, idn, pod_basis, interpolation_matrix(x, st), st, ROM_DIRECTIONS)
        self.aero_orders = {"projected": model.order}
        if self.o.aero_balanced_tolerance > 0.0:
            ref = fom.aircraft.reference
            bal = balance_aero_rom(model, fom.speed, ref.c_ref, ref.b_ref, self.o.k_max, self.o.aero_balanced_tolerance)
            model = bal.model
            self.aero_orders.update(bal.orders)
        self.aero_orders["order"] = model.order
        model.save(self.tmp / "rom" / "rom_aero.npz")

    def write_ssp(self, tmp: Path, case_name: str = "gust_H58") -> None:
        """OUT/system.ssp: the split system parameterised for ``case_name`` (its gust, duration and step)."""
        from gustrom.builder.export.system_structure import write_split_system_ssp
        case = next(c for c in self.cases if c.name == case_name)
        t = case.reference.time
        folder = tmp / FOLDERS["python" if self.fmu_sets.native_skipped else "native"]
        fmus = {p.stem: p for p in folder.glob("*.fmu")}
        write_split_system_ssp(tmp / "system.ssp", fmus, {"H": case.H, "amplitude": case.amplitude,
                               "t_start": case.gust_front_s}, float(t[-1]), float(t[1] - t[0]))

    def write(self, fom: FullOrderModel, idn: Identification, pod_basis: PODBasis,
              roms: dict[str, ReducedModel]) -> BuildSummary:
        """Traces, ROM files, summary.json, system.ssp and the report into OUT.partial."""
        tmp = self.tmp
        (tmp / "aircraft.toml").write_text(to_toml(fom.aircraft))
        for name, rom in roms.items():
            rom.model.save(tmp / "rom" / f"rom_{name}.npz")
        (tmp / "rom" / "modes.json").write_text(json.dumps(identification_summary(idn), indent=2, default=float))
        case_entries, rows = [], []
        for c in self.cases:
            c.reference.write_csv(tmp / "reference" / f"{c.name}.csv")
            entry = CaseEntry(name=c.name, title=c.title, kind=c.kind, reference=f"reference/{c.name}.csv",
                              H_m=c.H, amplitude_m_s=c.amplitude, gust_front_s=c.gust_front_s, initial=c.initial,
                              direction=c.direction)
            for v, tr in c.roms.items():
                tr.write_csv(tmp / "rom" / "traces" / f"{c.name}_{v}.csv")
                entry.roms[v] = f"rom/traces/{c.name}_{v}.csv"
            for v, tr in c.extra.items():
                tr.write_csv(tmp / "reference" / f"{c.name}_{v}.csv")
                entry.extra[v] = f"reference/{c.name}_{v}.csv"
            case_entries.append(entry)
            rows += [ComparisonRow(**r) for r in c.rows]
        for r in rows:
            r.gated = r.gated and (r.rom in ("combined", "pod") or r.case == "initial_pitch")
        tr = fom.trim
        traced = [m.eigenvalue for m in idn.modes]
        pod_modes = pod_basis.modes
        aff = pod_modes.T @ fom.aero.apply_ff(pod_modes)
        summary = BuildSummary(
            aircraft=AircraftInfo(name=fom.aircraft.name, preset=fom.aircraft.preset),
            fom=FomInfo(n_fluid=fom.n_fluid, n_rigid=12, n_panels=fom.lattice.n_panels,
                        n_strips=fom.lattice.n_strips, speed_m_s=fom.speed, density_kg_m3=fom.rho,
                        trim=TrimInfo(alpha_deg=float(np.degrees(tr.steady.alpha)),
                                      tail_incidence_deg=float(np.degrees(tr.steady.tail_incidence)),
                                      CL=tr.CL, thrust_N=tr.thrust),
                        stations=station_info(fom)),
            identification=decode(IdentificationInfo, identification_summary(idn), "identification"),
            pod=PodInfo(n_modes=pod_basis.n_modes, kind=pod_basis.kind, k=pod_basis.k.tolist(),
                        singular_values=pod_basis.singular_values.tolist(),
                        energy_fraction=pod_basis.energy_fraction.tolist(), lfd_solves=pod_basis.lfd_solves),
            rom=RomInfo(n_states=roms["combined"].order, gust_stations=len(roms["combined"].station_x),
                        aero_states=dict(self.aero_orders),
                        variants={k: RomVariant(order=r.order, eigenvalues=list(r.eigenvalues())) for k, r in roms.items()},
                        pod_Aff_eigenvalues=list(np.linalg.eigvals(aff)), traced_eigenvalues=traced),
            cost=self.cost_info, fourier_vs_time_domain=self.fourier, fmus=self.fmus,
            fmu_sets=self.fmu_sets,
            validation=ValidationInfo(
                cases=rows, passed=all(r.passed for r in rows if r.gated),
                gated="combined and POD-only ROM rows, and every ROM on the initial disturbance; "
                      "eigenmodes-only gust rows and the nonlinear design gust are reported, not gated"),
            cases=case_entries, options=asdict(self.o), timings=dict(self.timings), turbulence=self.turbulence)
        write_text_atomic(tmp / BuildSummary.FILE_NAME, summary.to_json())
        if self.o.fmus:
            self.write_ssp(tmp)
        write_report(tmp)
        return summary


def build(options: BuildOptions, out: str | Path, aircraft: Aircraft | None = None,
          on_stage: Callable[[str], None] | None = None) -> BuildSummary:
    """Run a build (module docstring); returns the summary. ``aircraft``, if given, is built instead of
    ``options.aircraft`` (which then only names it), e.g. an aircraft a campaign point changed;
    ``on_stage`` hears the name of every stage as it starts."""
    return Builder(options, Path(out), aircraft, on_stage).run()
