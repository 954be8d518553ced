"""`gustrom validate OUT [--fmus native|python]`: the FMUs of a build, co-simulated, against the FOM reference.

For every free-aircraft case of the build (:func:`gustrom.harness.system.read_cases`) the split system
(GustGenerator → GustROM ⇄ FlightDynamics6DOF) and CoupledGustROM of one FMU set (native FMI 2.0 by
default, or pythonfmu) run under fmpy at the default communication step (the reference's Δt) and are
compared with ``OUT/reference/<case>.csv``
(and with each other) by the metrics of :func:`gustrom.builder.pipeline.cases.error_metrics` — NRMSE and peak
error (gated), peak-time shift (reported) — for the quantities :data:`gustrom.harness.system.QUANTITIES`
(pitch rate, load factor, F_z, M_y). The tolerances, all in :data:`TOLERANCES`, apply to both
NRMSE and peak error; the initial-disturbance case is compared after its ``from_s`` (1 s) as
in the build, and the CS-25 design gust (against the nonlinear FOM) is reported, not gated. The native
set also runs under the compiled C master (:mod:`.compiled_master`, no Python in its process) and
libcosim (:mod:`.libcosim_master`), each compared with the fmpy run of the same case (gated at 0.1 %).

Also:

* a communication-step convergence study (:data:`CONVERGENCE_STEPS`, split system, case
  :data:`CONVERGENCE_CASE`): the error of each run against a run at
  :data:`CONVERGENCE_REFERENCE_STEP`, on the grid of the largest step, and the observed
  order log2(e(2h)/e(h)) — first order is expected (inputs held over a step); gated on a
  decreasing error with observed order ≥ :data:`MIN_ORDER`;
* the build's SSP file ``OUT/system.ssp`` run through fmpy's ``simulate_ssp`` and through libcosim,
  each against the harness's own run of the same system in their calling order (Jacobi without
  refreshing feedthrough outputs), at the default step;
* the von Kármán turbulence of every direction the build analysed (:mod:`.turbulence_cosim`: the GustGenerator's
  random gust through CoupledGustROM, :data:`TURBULENCE_T_END` s): each excited load's RMS against Ā·σ of the
  build's frequency-domain analysis, gated on its statistical tolerance;
* the real-time factor of the split co-simulation at the default step and the time of the
  in-process ROM on the same case (:func:`gustrom.harness.benchmark_cosim.measure`, one run each).

Writes ``OUT/validation.json`` (:class:`~gustrom.builder.pipeline.documents.ValidationDocument`, the
JSON of ``--json``) and figures into ``OUT/report/``, then rewrites the report index
(:func:`gustrom.builder.pipeline.report.write_report`, which adds the validation section); every
file is listed in the build's manifest first and then written atomically
(:mod:`gustrom.builder.pipeline.output`). `gustrom validate` exits 1 when a gated check fails.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from tqdm import tqdm

from gustrom.builder.pipeline.build import STAGE_BAR_FORMAT
from gustrom.builder.pipeline.cases import compare as compare_traces, error_metrics, station_quantities
from gustrom.builder.pipeline.documents import ComparisonRow, ConvergencePoint, ValidationDocument, condensed_rows
from gustrom.builder.pipeline.output import add_to_manifest, write_text_atomic
from gustrom.builder.pipeline.report import FMU_CONVERGENCE_FIGURE, fmu_figure_name, write_report
from gustrom.core.trace import Trace

from .system import DEFAULT_SCHEME, MASTERS, QUANTITIES, SYSTEMS, BuildOutputError, Case, GustSystem
from .turbulence_cosim import format_run, run_time_domain

#: Gated tolerances on NRMSE and peak error (fractions), at 0.01 % gust amplitude.
TOLERANCES = {"split vs FOM": 0.02, "coupled vs FOM": 0.01, "split vs coupled": 0.01,
              "SSP (fmpy) vs harness": 0.001, "SSP (libcosim) vs harness": 0.001,
              **{f"{system}: {master} vs fmpy": 0.001 for system in SYSTEMS for master in MASTERS[1:]}}
TOLERANCES.update({f"{system} vs FOM ({master})": TOLERANCES[f"{system} vs FOM"] for system in SYSTEMS
                   for master in MASTERS[1:]})
#: Each master's step against the FOM: the default step / this. libcosim's algorithm lags every feedthrough
#: output by one step (``jacobi-no-refresh``, :mod:`.cosim`), which at the default step costs up to 6.7 % on the
#: H = 9 m gust (default aircraft; 1.01 % at an eighth of the step); the fastest station load, the tailplane
#: root torque in the lateral H = 9 m gust, still lost 1.165 % at a sixteenth and 0.819 % at a thirty-second.
FOM_STEP_DIVISOR = {"compiled": 1, "libcosim": 32}
CONVERGENCE_CASE = "gust_H30"
CONVERGENCE_STEPS = (0.008, 0.004, 0.002, 0.001)
CONVERGENCE_REFERENCE_STEP = 0.00025
CONVERGENCE_T_END = 2.0          #: s of the convergence runs (the gust has passed, the response peaked)
MIN_ORDER = 0.8
SSP_CASE = "gust_H58"
TIMING_CASE = "gust_H58"
SSP_T_END = 3.0                  #: s of flight in the SSP check (the H = 58 m gust has passed, the loads peaked)
#: The von Kármán co-simulation of each turbulence direction of the build (:mod:`.turbulence_cosim`): seed, length
#: and step of the run (its RMS from TURBULENCE_SETTLE on), as tests/test_turbulence_cosim.py gates them.
TURBULENCE_SEED, TURBULENCE_T_END, TURBULENCE_STEP, TURBULENCE_SETTLE = 7, 600.0, 0.005, 60.0


@dataclass
class Run:
    """One co-simulation of a case: its trace and the wall time."""

    trace: Trace
    wall_s: float


def compare(gs: GustSystem, case: Case, comparison: str, ref: Trace, val: Trace, gated: bool) -> list[ComparisonRow]:
    """The rows of ``val`` against ``ref`` (the build's comparison, :func:`gustrom.builder.pipeline.cases.compare`,
    with this comparison's tolerance): the case's quantities, then the monitoring-station loads that are not
    symmetry zeros in ``ref`` (:func:`~gustrom.builder.pipeline.cases.station_quantities`)."""
    quantities = QUANTITIES[case.direction] + station_quantities(gs.station_signals, ref, case.t_from)
    rows = compare_traces(case.name, ref, val, comparison, quantities, case.t_from, TOLERANCES[comparison])
    return [ComparisonRow(**{k: v for k, v in r.items() if k not in ("rom", "from_s")}, comparison=comparison,
                          gated=gated) for r in rows]


def validate_cases(gs: GustSystem, progress: tqdm | None = None,
                   masters: Sequence[str] = ()) -> tuple[list[ComparisonRow], dict[str, dict[str, Run]]]:
    """Both systems on every case at the default step under fmpy, and under each of ``masters`` against the
    fmpy run; the comparison rows and the fmpy runs."""
    rows, runs = [], {}
    for case in gs.cases:
        ref = case.reference_trace()
        runs[case.name] = {}
        for system in ("split", "coupled"):
            trace, result = gs.run(system, case)
            runs[case.name][system] = Run(trace, result.wall_s)
            if progress:
                progress.update(1)
            rows += other_masters_rows(gs, system, case, ref, trace, masters, progress)
        rows += compare(gs, case, "split vs FOM", ref, runs[case.name]["split"].trace, case.gated)
        rows += compare(gs, case, "coupled vs FOM", ref, runs[case.name]["coupled"].trace, case.gated)
        rows += compare(gs, case, "split vs coupled", runs[case.name]["coupled"].trace, runs[case.name]["split"].trace,
                        case.gated)
    return rows, runs


def other_masters_rows(gs: GustSystem, system: str, case: Case, ref: Trace, fmpy_trace: Trace,
                       masters: Sequence[str], progress: tqdm | None = None) -> list[ComparisonRow]:
    """``system`` on ``case`` under each of ``masters``: against fmpy running the master's calling order
    (:data:`~gustrom.harness.system.DEFAULT_SCHEME`) at the default step, gated at 0.1 %, and against the FOM
    with the fmpy run's tolerance at the default step / :data:`FOM_STEP_DIVISOR`."""
    rows = []
    for master in masters:
        scheme = DEFAULT_SCHEME[master]
        twin = fmpy_trace if scheme == DEFAULT_SCHEME["fmpy"] else gs.run(system, case, scheme=scheme)[0]
        trace, _ = gs.run(system, case, master=master)
        rows += compare(gs, case, f"{system}: {master} vs fmpy", twin, trace, True)
        k = FOM_STEP_DIVISOR[master]
        if k > 1:
            fine, _ = gs.run(system, case, h=case.dt / k, master=master)
            trace = Trace(fine.time[::k], {q: v[::k] for q, v in fine.columns.items()}, fine.units)
        rows += compare(gs, case, f"{system} vs FOM ({master})", ref, trace, case.gated)
        if progress:
            progress.update(1)
    return rows


def convergence_study(gs: GustSystem, steps: Sequence[float] = CONVERGENCE_STEPS,
                      reference_step: float = CONVERGENCE_REFERENCE_STEP, t_end: float = CONVERGENCE_T_END,
                      scheme: str = "jacobi", progress: tqdm | None = None) -> list[ConvergencePoint]:
    """Max over the quantities of NRMSE against the finest run, and the observed order (module doc)."""
    case = gs.case(CONVERGENCE_CASE)
    ref, _ = gs.run("split", case, reference_step, scheme, t_end)
    if progress:
        progress.update(1)
    coarse = max(steps)
    grid = np.arange(0.0, t_end + 1e-9, coarse)
    out = []
    for h in steps:
        trace, _ = gs.run("split", case, h, scheme, t_end)
        if progress:
            progress.update(1)
        err = 0.0
        for q in QUANTITIES[case.direction]:
            r = np.interp(grid, ref.time, ref.columns[q])
            v = np.interp(grid, trace.time, trace.columns[q])
            err = max(err, float(np.sqrt(np.mean((v - r) ** 2)) / np.max(np.abs(r))))
        out.append(ConvergencePoint(step_s=h, error=err))
    for a, b in zip(out, out[1:]):
        b.order = float(np.log(a.error / b.error) / np.log(a.step_s / b.step_s))
    return out


def convergence_passed(conv: list[ConvergencePoint]) -> bool:
    """Errors decrease with the step and every observed order is at least MIN_ORDER."""
    errors = [c.error for c in conv]
    return all(b < a for a, b in zip(errors, errors[1:])) and all(c.order >= MIN_ORDER for c in conv[1:])


def ssp_check(gs: GustSystem, ssp: Path) -> list[ComparisonRow]:
    """OUT/system.ssp through fmpy's ``simulate_ssp`` and libcosim against the harness's run of the same case with
    their calling order (``jacobi-no-refresh``), at the default step."""
    from .libcosim_master import SCHEME, run_ssp
    from .ssp import simulate_ssp_file

    if not ssp.is_file():
        raise BuildOutputError(f"{ssp} not found (rebuild with `gustrom build`)")
    case = gs.case(SSP_CASE)
    paths = {"Fz": ("FlightDynamics6DOF", "loads.F[3]"), "My": ("FlightDynamics6DOF", "loads.M[2]"),
             **{s.name: ("FlightDynamics6DOF", s.name) for s in gs.station_signals[3:4]}}  # the first bending
    fmpy_run = simulate_ssp_file(ssp, stop_time=min(case.t_end, SSP_T_END), step_size=case.dt)
    t_end = float(fmpy_run["time"][-1])
    mine, _ = gs.run("split", case, scheme=SCHEME, t_end=t_end)
    libcosim_run = run_ssp(ssp, t_end, case.dt, list(paths.values()))
    runs = {"SSP (fmpy) vs harness": (fmpy_run["time"], {q: fmpy_run[".".join(p)] for q, p in paths.items()}),
            "SSP (libcosim) vs harness": (libcosim_run.time, {q: libcosim_run[p] for q, p in paths.items()})}
    rows = []
    for comparison, (time, values) in runs.items():
        for q, v in values.items():
            m = error_metrics(time, np.interp(time, mine.time, mine.columns[q]), v)
            tol = TOLERANCES[comparison]
            rows.append(ComparisonRow(case=case.name, comparison=comparison, quantity=q, **m, tolerance=tol,
                                      gated=True, passed=bool(m["nrmse"] <= tol and m["peak_rel_error"] <= tol)))
    return rows


def run_validation(out: Path, *, convergence: bool = True, plots: bool = True, fmus: str = "native",
                   masters: Sequence[str] | None = None) -> ValidationDocument:
    """Everything of the module docstring for the FMU set ``fmus``, with the ``masters`` beside fmpy (default: the
    compiled master and libcosim for the native set, none for pythonfmu); returns the document (also written to
    OUT/validation.json)."""
    from .benchmark_cosim import measure
    from .validation_plots import plot_cases, plot_convergence

    out = Path(out)
    gs = GustSystem(out, fmus)
    masters = other_masters(fmus) if masters is None else tuple(masters)
    unknown = sorted(set(masters) - set(MASTERS[1:]))
    if unknown:
        raise BuildOutputError(f"masters beside fmpy must be among {MASTERS[1:]}, got {unknown}")
    report_dir = out / "report"
    files = [out / ValidationDocument.FILE_NAME]
    if plots:
        files += [report_dir / "index.md", *(report_dir / fmu_figure_name(c.name) for c in gs.cases)]
        files += [report_dir / FMU_CONVERGENCE_FIGURE] if convergence else []
    add_to_manifest(out, files)
    directions = [a.direction for a in gs.summary.turbulence or []]
    n_runs = (2 * len(gs.cases) * (1 + len(masters)) + 1 + len(directions)
              + (1 + len(CONVERGENCE_STEPS) if convergence else 0) + 1)
    with tqdm(total=n_runs, desc="gustrom validate: cases", unit="run", bar_format=STAGE_BAR_FORMAT) as bar:
        rows, runs = validate_cases(gs, bar, masters)
        bar.set_description_str("gustrom validate: SSP")
        rows += ssp_check(gs, out / "system.ssp")
        bar.update(1)
        turbulence = []
        for direction in directions:
            bar.set_description_str(f"gustrom validate: turbulence ({direction})")
            turbulence.append(run_time_domain(out, direction, seed=TURBULENCE_SEED, t_end=TURBULENCE_T_END,
                                              h=TURBULENCE_STEP, settle=TURBULENCE_SETTLE, fmus=fmus))
            bar.update(1)
        bar.set_description_str("gustrom validate: convergence")
        conv = convergence_study(gs, progress=bar) if convergence else []
        bar.set_description_str("gustrom validate: timing")
        timing = measure(gs, TIMING_CASE, repeat=1)
        bar.update(1)
    doc = ValidationDocument(fmus=fmus, masters=["fmpy", *masters], cases=rows, convergence=conv, convergence_case=CONVERGENCE_CASE if convergence else None,
                             convergence_passed=convergence_passed(conv) if conv else None,
                             realtime_factor=timing.realtime_factor, timing=timing, tolerances=dict(TOLERANCES),
                             passed=passed(rows, conv) and all(t.passed for t in turbulence), turbulence=turbulence)
    write_text_atomic(out / ValidationDocument.FILE_NAME, doc.to_json())
    if plots:
        plot_cases(gs, runs, report_dir)
        if conv:
            plot_convergence(conv, report_dir)
        write_report(out)
    return doc


def other_masters(fmus: str) -> tuple[str, ...]:
    """The masters beside fmpy that run the set ``fmus``: the compiled master and libcosim load native FMUs (the
    pythonfmu ones need a Python in the host's process, and several in turn corrupt the heap)."""
    return MASTERS[1:] if fmus == "native" else ()


def passed(rows: list[ComparisonRow], conv: list[ConvergencePoint]) -> bool:
    """Every gated row passed, and the convergence study (if run) too."""
    ok = all(r.passed for r in rows if r.gated)
    return bool(ok and (not conv or convergence_passed(conv)))


def format_table(doc: ValidationDocument) -> str:
    """Plain-text table of every comparison (a case's monitoring-station rows as one, the worst, as in the
    build's table: :func:`~gustrom.builder.pipeline.documents.condensed_rows`) and the convergence study."""
    rows = condensed_rows(doc.cases)
    width = max([12] + [len(r.quantity) for r in rows])
    lines = [f"{'case':16s} {'comparison':17s} {'quantity':{width}s} {'peak err':>9s} {'NRMSE':>9s} "
             f"{'t shift':>9s} {'tol':>6s}  result"]
    for r in rows:
        lines.append(f"{r.case:16s} {r.comparison:17s} {r.quantity:{width}s} {100 * r.peak_rel_error:8.3f}% "
                     f"{100 * r.nrmse:8.3f}% {1000 * r.peak_time_shift_s:7.2f}ms {100 * r.tolerance:5.1f}%  "
                     f"{r.verdict}")
    if doc.convergence:
        lines.append(f"convergence ({doc.convergence_case}, split, error against h = "
                     f"{1000 * CONVERGENCE_REFERENCE_STEP:g} ms):")
        for c in doc.convergence:
            order = f"  order {c.order:.2f}" if c.order is not None else ""
            lines.append(f"  h = {1000 * c.step_s:6.3f} ms  error {c.error:.3e}{order}")
        lines.append("  " + ("ok" if doc.convergence_passed else f"FAIL (order < {MIN_ORDER} or not decreasing)"))
    for run in doc.turbulence:
        lines += format_run(run)
    t = doc.timing
    lines.append(f"real-time factor (split, {t.case}, h = {1000 * t.step_s:g} ms): {doc.realtime_factor:.1f} "
                 f"({t.simulated_s:g} s in {t.split_cosim_s:.2f} s); CoupledGustROM alone "
                 f"{t.coupled_realtime_factor:.1f}; in-process ROM {t.in_process_rom_s:.3f} s "
                 f"(co-simulation {t.cosim_over_in_process:.0f}x slower)")
    lines.append("all tolerances met" if doc.passed else "TOLERANCES MISSED")
    return "\n".join(lines)
