"""The FMU systems of a ``gustrom build`` output and its validation cases, run with :mod:`gustrom.harness.cosim`.

Two systems (docs/design.md §7, §9.3):

``split``
    GustGenerator → GustROM ⇄ FlightDynamics6DOF, connected by equal names; Gauss–Seidel
    order :data:`SPLIT_ORDER` (or Jacobi). The GustGenerator is left out of the
    initial-disturbance case (still air; GustROM's gust inputs stay 0).
``coupled``
    GustGenerator → CoupledGustROM (CoupledGustROM alone for the initial disturbance).

The cases are those of ``OUT/summary.json`` with a free aircraft: the '1-cos' gusts (0.01 % of
U∞), the initial pitch disturbance and, not gated, the CS-25 design gust (against the
nonlinear FOM). Each FMU run is recorded as a :class:`gustrom.builder.fom.time_domain.Trace` with the FOM
reference's column names and units (``OUT/reference/<case>.csv``):

* coupled: every column, from CoupledGustROM's outputs (:data:`gustrom.core.signals.COUPLED_ROM_VARIABLES`);
* split, from FlightDynamics6DOF (trimmed level flight: stability axes = Earth axes at t = 0):
  x = x_E − U₀t, y = y_E, z = z_E + h₀; (φ, θ, ψ) the rotation vector from the trim attitude in
  Earth axes (:func:`attitude_perturbation`); ẋ, ẏ, ż = R_eb ν − (U₀, 0, 0); (φ̇, θ̇, ψ̇) = R_eb (p, q, r),
  the angular velocity in Earth axes (the FOM's small rotations about the stability axes: the Euler
  heading rate would differ by φ̇ sin α₀); F, M = ``loads.F``/``loads.M`` (complete perturbation loads, with
  the apparent mass); load_factor = −ΔF_z/(m g) (the FOM's aerodynamic increment). CL, Cm and the
  generalised forces are not reconstructed for the split system (GustROM's own CL, Cm, gaf
  exclude the apparent mass and the turning of the trim loads); the monitoring-station loads
  ``<station>.<component>`` from FlightDynamics6DOF's outputs of those names (GustROM's aerodynamic
  part plus the apparent-mass and inertial parts, docs/design.md §7.2).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from gustrom.builder.pipeline.documents import BuildSummary
from gustrom.builder.pipeline.output import read_manifest
from gustrom.core import gust
from gustrom.core.errors import InputError
from gustrom.core.kinematics import earth_from_body, quaternion_from_euler, quaternion_multiply
from gustrom.core.linear_model import LinearModel
from gustrom.core.gust import DIRECTION_CODES
from gustrom.core.signals import SIGNALS, Signal, coupled_rom_variables, gust_directions, station_signals
from gustrom.core.trace import Trace, read_csv

from gustrom.builder.export.fmu_sets import BLOCK_NAMES, FOLDERS
from gustrom.builder.export.system_structure import (COUPLED_ORDER, SPLIT_ORDER, Connection, connect_by_name,
                                                    fmu_ports)

from .compiled_master import CompiledMaster
from .cosim import Master, Result, Slave, start_values
from .libcosim_master import SCHEME as LIBCOSIM_SCHEME, LibcosimMaster

SYSTEMS = ("split", "coupled")
#: The FMU sets a system can be made of: the native FMI 2.0 FMUs (OUT/fmus) or the pythonfmu ones (OUT/fmus-python).
FMU_SETS = ("native", "python")
#: The co-simulation masters: fmpy in process, the compiled C master, libcosim.
MASTERS = ("fmpy", "compiled", "libcosim")
#: The calling order each master runs unless told (libcosim has only its own, :mod:`.libcosim_master`).
DEFAULT_SCHEME = {"fmpy": "jacobi", "compiled": "jacobi", "libcosim": LIBCOSIM_SCHEME}
#: Compared quantities (FOM column names) by gust direction: pitch rate, load factor, F_z, M_y (vertical); roll
#: and yaw rates, F_y, M_x, M_z (lateral); both sets for the gust from 45° (oblique).
QUANTITIES = {"vertical": ("theta_dot", "load_factor", "Fz", "My"),
              "lateral": ("phi_dot", "psi_dot", "Fy", "Mx", "Mz")}
QUANTITIES["oblique"] = QUANTITIES["vertical"] + QUANTITIES["lateral"]
SPLIT_COLUMNS = ("x", "y", "z", "phi", "theta", "psi", "x_dot", "y_dot", "z_dot", "phi_dot", "theta_dot",
                 "psi_dot", "Fx", "Fy", "Fz", "Mx", "My", "Mz", "load_factor")


class BuildOutputError(InputError):
    """The folder is no (complete) build: the message names what is missing (exit code 2)."""


@dataclass(frozen=True)
class Case:
    """One validation case of a build (from ``summary.json``)."""

    name: str
    title: str
    kind: str                   # "gust", "initial" or "nonlinear"
    reference: Path
    t_end: float
    dt: float
    H: float | None = None
    amplitude: float | None = None
    gust_front_s: float | None = None
    initial: Mapping[str, float] = field(default_factory=dict)
    t_from: float = 0.0
    gated: bool = True
    direction: str = "vertical"

    def reference_trace(self) -> Trace:
        return read_csv(self.reference)


class GustSystem:
    """The FMUs of one set (:data:`FMU_SETS`: "native" FMI 2.0 or "python") and the cases of a build output folder."""

    def __init__(self, out: Path, fmus: str = "native") -> None:
        self.out = Path(out)
        if fmus not in FMU_SETS:
            raise InputError(f"the FMU set must be one of {FMU_SETS}, got {fmus!r}")
        summary = self.out / BuildSummary.FILE_NAME
        if not summary.is_file():
            raise BuildOutputError(f"{summary} not found: is {self.out} the output folder of `gustrom build`?")
        read_manifest(self.out)
        self.summary = BuildSummary.read(summary)
        self.flavour = fmus
        if not self.summary.fmu_sets.written:
            raise BuildOutputError(f"{self.out} was built without FMUs (build option fmus = false); rebuild it "
                                   "with FMUs to co-simulate them")
        skipped = self.summary.fmu_sets.native_skipped
        if fmus == "native" and skipped:
            raise BuildOutputError(f"{self.out} has no native FMUs (the build skipped them: {skipped}); "
                                   "install a C compiler and rebuild, or use the pythonfmu set (--fmus python)")
        self.fmus = {name: self.out / FOLDERS[fmus] / f"{name}.fmu" for name in BLOCK_NAMES}
        missing = [str(p) for p in self.fmus.values() if not p.is_file()]
        if missing:
            raise BuildOutputError(f"missing FMUs {missing} (rebuild with `gustrom build`)")
        self.cases = read_cases(self.out, self.summary)
        fd = start_values(self.fmus["FlightDynamics6DOF"])
        self.trim = {k: fd[k] for k in ("U0", "alpha0", "altitude0", "mass", "g")}
        #: The monitoring stations (name, axes kind) whose loads both systems output and the cases compare.
        self.stations = tuple((s.name, s.axes) for s in self.summary.fom.stations)
        self.station_signals: tuple[Signal, ...] = station_signals(self.stations)

    def case(self, name: str) -> Case:
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(f"no case {name!r} in {self.out} (cases: {[c.name for c in self.cases]})")

    # -- assembling a run -------------------------------------------------------------------
    def members(self, system: str, case: Case) -> tuple[str, ...]:
        """FMUs of ``system`` for ``case`` in calling order."""
        if system not in SYSTEMS:
            raise ValueError(f"system must be one of {SYSTEMS}, got {system!r}")
        order = SPLIT_ORDER if system == "split" else COUPLED_ORDER
        return tuple(n for n in order if case.kind != "initial" or n != "GustGenerator")

    def start_values(self, system: str, case: Case) -> dict[str, dict[str, float]]:
        """Parameters of each FMU for ``case`` (the rest keep the build's start values)."""
        values: dict[str, dict[str, float]] = {}
        if case.kind != "initial":
            values["GustGenerator"] = {"H": case.H, "amplitude": case.amplitude, "t_start": case.gust_front_s,
                                       "direction": DIRECTION_CODES[case.direction]}
        if case.initial:
            if system == "split":
                index = {"phi": 1, "theta": 2, "psi": 3}
                unknown = sorted(set(case.initial) - set(index))
                if unknown:
                    raise BuildOutputError(f"case {case.name}: the split system takes attitude disturbances only, "
                                           f"not {unknown}")
                values["FlightDynamics6DOF"] = {f"delta_euler0[{index[k]}]": v for k, v in case.initial.items()}
            else:
                values["CoupledGustROM"] = {f"initial.{k}": v for k, v in case.initial.items()}
        return values

    def open(self, system: str, case: Case, scheme: str | None = None, master: str = "fmpy",
             preload_libpython: bool = False):
        """A master (one of :data:`MASTERS`) over fresh instances of the system's FMUs, connected by name, with the
        calling order ``scheme`` (default :data:`DEFAULT_SCHEME`). ``preload_libpython``: the compiled master runs
        with this interpreter's libpython preloaded (:mod:`.compiled_master`), which the pythonfmu set needs."""
        if master not in MASTERS:
            raise ValueError(f"master must be one of {MASTERS}, got {master!r}")
        scheme = DEFAULT_SCHEME[master] if scheme is None else scheme
        if preload_libpython and master != "compiled":
            raise InputError(f"preload_libpython is an option of the compiled master, not of {master!r}")
        if master == "compiled" and self.flavour == "python" and not preload_libpython:
            raise InputError("the compiled master loads native FMUs only (no Python in its process): "
                             "use the native set, another master or preload_libpython=True")
        names = self.members(system, case)
        fmus, connections = {n: self.fmus[n] for n in names}, self.connections(system, case)
        if master == "compiled":
            return CompiledMaster(fmus, connections, names, scheme, preload_libpython)
        if master == "libcosim":
            return LibcosimMaster(fmus, connections, names, scheme)
        slaves: dict[str, Slave] = {}
        try:
            for n in names:
                slaves[n] = Slave(n, self.fmus[n])
            return Master(slaves, connect_by_name(slaves), names, scheme)
        except Exception:
            for s in slaves.values():
                s.close()
            raise

    def connections(self, system: str, case: Case) -> list[Connection]:
        """The name-matched connections of ``system`` (from the model descriptions)."""
        return connect_by_name({n: fmu_ports(self.fmus[n]) for n in self.members(system, case)})

    # -- running ------------------------------------------------------------------------------
    def run(self, system: str, case: Case, h: float | None = None, scheme: str | None = None,
            t_end: float | None = None, master: str = "fmpy", preload_libpython: bool = False
            ) -> tuple[Trace, Result]:
        """Co-simulate ``case`` with communication step h (default: the reference's dt) under ``master`` with the
        calling order ``scheme`` (default :data:`DEFAULT_SCHEME`); ``preload_libpython`` as in :meth:`open`."""
        h = case.dt if h is None else h
        t_end = case.t_end if t_end is None else t_end
        record = split_record(self.stations) if system == "split" else coupled_record(self.stations)
        with self.open(system, case, scheme, master, preload_libpython) as engine:
            result = engine.run(self.start_values(system, case), t_end, h, record)
        trace = self.split_trace(result) if system == "split" else coupled_trace(result, self.stations)
        return trace, result

    def split_trace(self, r: Result) -> Trace:
        """FOM-column trace of a split run (module docstring)."""
        fd = "FlightDynamics6DOF"
        tr = self.trim
        t = r.time
        pos = np.column_stack([r[fd, f"position[{i}]"] for i in (1, 2, 3)])
        quat = np.column_stack([r[fd, f"quaternion[{i}]"] for i in (1, 2, 3, 4)])
        nu = np.column_stack([r[fd, f"velocity[{i}]"] for i in (1, 2, 3)])
        pqr = np.column_stack([r[fd, f"rates[{i}]"] for i in (1, 2, 3)])
        v_e = earth_from_body(quat, nu)
        cols = {"x": pos[:, 0] - tr["U0"] * t, "y": pos[:, 1], "z": pos[:, 2] + tr["altitude0"],
                "x_dot": v_e[:, 0] - tr["U0"], "y_dot": v_e[:, 1], "z_dot": v_e[:, 2]}
        cols.update(zip(("phi", "theta", "psi"), attitude_perturbation(quat, tr["alpha0"]).T))
        cols.update(zip(("phi_dot", "theta_dot", "psi_dot"), earth_from_body(quat, pqr).T))
        for i, ax in enumerate("xyz", start=1):
            cols[f"F{ax}"] = r[fd, f"loads.F[{i}]"]
            cols[f"M{ax}"] = r[fd, f"loads.M[{i}]"]
        cols["load_factor"] = -cols["Fz"] / (tr["mass"] * tr["g"])
        cols.update({s.name: r[fd, s.name] for s in self.station_signals})
        return Trace(t, cols, units_of(cols, self.stations))


def read_cases(out: Path, summary: BuildSummary) -> list[Case]:
    """The free-aircraft cases of a build (the fixed-aircraft case has no FMU counterpart)."""
    t_from = {r.case: r.from_s or 0.0 for r in summary.validation.cases}
    cases = []
    for c in summary.cases:
        if c.kind not in ("gust", "initial", "nonlinear"):
            continue
        ref = Path(out) / c.reference
        if not ref.is_file():
            raise BuildOutputError(f"reference trace {ref} of case {c.name} not found")
        if c.kind != "initial" and None in (c.H_m, c.amplitude_m_s, c.gust_front_s):
            raise BuildOutputError(f"{out / BuildSummary.FILE_NAME}: gust case {c.name} lacks H_m, amplitude_m_s "
                                   "or gust_front_s")
        time = np.loadtxt(ref, delimiter=",", skiprows=1, usecols=0)
        cases.append(Case(c.name, c.title, c.kind, ref, float(time[-1]), float(time[1] - time[0]),
                          c.H_m, c.amplitude_m_s, c.gust_front_s, dict(c.initial),
                          t_from.get(c.name, 0.0), gated=c.kind != "nonlinear", direction=c.direction))
    return cases


def in_process_rom_trace(gs: GustSystem, case: Case) -> Trace:
    """The build's combined ROM in process with the CoupledGustROM FMU's scheme (``hold="rate"``), for the
    case's gust at its stations."""
    model = LinearModel.load(gs.out / "rom" / "rom_combined.npz")
    t = np.arange(0.0, case.t_end + 1e-9, case.dt)
    g, g_dot = station_gust(gs, case, model.extras["station_x"], t, gust_directions(model.info["direction"]))
    return model.simulate(g, g_dot, case.dt, hold="rate")


def station_gust(gs: GustSystem, case: Case, station_x: np.ndarray, time: np.ndarray,
                 directions: Sequence[str] = ("vertical",)) -> tuple[np.ndarray, np.ndarray]:
    """The case's '1-cos' gust at the stations (:mod:`gustrom.core.gust`, the build's timing: the front reaches the
    most forward station at ``case.gust_front_s``) as the inputs of a ROM taking ``directions``: w and ẇ
    (n_t, n_stations), then v and v̇, as the GustGenerator makes them (:data:`gustrom.core.gust.DIRECTION_COMPONENTS`)."""
    speed = gs.trim["U0"]
    s = gust.penetration(np.asarray(time, float)[:, None], station_x, np.max(station_x), speed, case.gust_front_s)
    u, du_ds = gust.one_minus_cosine(s, case.H, case.amplitude)
    factor = dict(zip(("vertical", "lateral"), gust.DIRECTION_COMPONENTS[case.direction]))
    return (np.hstack([factor[d] * u for d in directions]),
            np.hstack([factor[d] * speed * du_ds for d in directions]))


def attitude_perturbation(quat: np.ndarray, alpha0: float) -> np.ndarray:
    """(n, 3) rotation vectors, in Earth axes (= the trimmed stability axes of level flight), from the trim
    attitude (pitch α₀) to the body → Earth quaternions ``quat`` (n, 4): the FOM's (φ, θ, ψ) to first order.

    q_rel = q ⊗ q₀⁻¹ is the rotation in Earth axes; its vector is 2 atan2(|v|, w) v/|v| for q_rel = (w, v).
    """
    q0 = quaternion_from_euler((0.0, alpha0, 0.0))
    rel = quaternion_multiply(np.asarray(quat, float), np.array([q0[0], -q0[1], -q0[2], -q0[3]]))
    rel = rel * np.where(rel[:, :1] < 0.0, -1.0, 1.0)           # the shorter way round
    v = rel[:, 1:]
    norm = np.linalg.norm(v, axis=1)
    scale = np.where(norm > 0.0, 2.0 * np.arctan2(norm, rel[:, 0]) / np.where(norm > 0.0, norm, 1.0), 2.0)
    return v * scale[:, None]


def split_record(stations: tuple[tuple[str, str], ...] = ()) -> list[tuple[str, str]]:
    """The FlightDynamics6DOF outputs a split run records (with the loads of the monitoring ``stations``)."""
    fd = "FlightDynamics6DOF"
    names = [f"position[{i}]" for i in (1, 2, 3)]
    names += [f"quaternion[{i}]" for i in (1, 2, 3, 4)] + [f"velocity[{i}]" for i in (1, 2, 3)]
    names += [f"rates[{i}]" for i in (1, 2, 3)] + [f"loads.F[{i}]" for i in (1, 2, 3)]
    names += [f"loads.M[{i}]" for i in (1, 2, 3)] + [s.name for s in station_signals(stations)]
    return [(fd, n) for n in names]


def coupled_record(stations: tuple[tuple[str, str], ...] = ()) -> list[tuple[str, str]]:
    """The CoupledGustROM outputs a coupled run records (with the loads of the monitoring ``stations``)."""
    return [("CoupledGustROM", fmu_name) for fmu_name in coupled_rom_variables(stations).values()]


def coupled_trace(r: Result, stations: tuple[tuple[str, str], ...] = ()) -> Trace:
    """FOM-column trace of a CoupledGustROM run (its outputs map one to one)."""
    cols = {name: r["CoupledGustROM", fmu_name] for name, fmu_name in coupled_rom_variables(stations).items()}
    return Trace(r.time, cols, units_of(cols, stations))


def units_of(columns: Mapping[str, np.ndarray], stations: tuple[tuple[str, str], ...]) -> dict[str, str]:
    """The SI unit of each trace column (the trace signals and the loads of ``stations``)."""
    known = {**SIGNALS, **{s.name: s for s in station_signals(stations)}}
    return {k: known[k].unit for k in columns}


__all__ = ["GustSystem", "Case", "BuildOutputError", "read_cases", "SPLIT_ORDER", "COUPLED_ORDER",
           "SYSTEMS", "QUANTITIES", "FMU_SETS", "MASTERS"]
