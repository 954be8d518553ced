"""The `gustrom` command line.

    gustrom fom      [--aircraft FILE|default] [--preset coarse|default|fine] [--json]
    gustrom derivatives [--aircraft …] [--preset …] [--json]
    gustrom verify   [--json] [--plots DIR] [--preset-fom default]
    gustrom identify [--aircraft …] [--preset …] [--variant interpolated|pk|exact] [--json] [--plots DIR]
    gustrom build    [--aircraft …] [--preset …] --out OUT [--variant …] [--pod-snapshots coupled|fixed]
    gustrom simulate [--aircraft …] [--preset …] [--gust-H M] [--amplitude M/S] [--direction vertical|lateral]
                     [--pitch-deg DEG] [--t-end S] [--dt S] --out FILE.csv
    gustrom validate OUT [--fmus native|python] [--json] [--no-convergence]
    gustrom turbulence OUT [--direction vertical|lateral] [--fg F_G] [--json] [--plots DIR]
                     [--time-domain [--seed N] [--duration S] [--step S] [--components N]]
    gustrom sweep    OUT [--H-count N] [--fg F_G] [--json] [--no-figures]
    gustrom demo     [--out OUT] [--aircraft …] [--preset …]      (build + validate)
    gustrom --version

Exit codes: 0 done (every tolerance met), 1 a tolerance was missed, 2 bad input (an option, a
file, the aircraft, an --out folder gustrom may not write; :class:`~gustrom.core.errors.InputError`),
3 a computation failed (any other :class:`~gustrom.core.errors.GustromError`, or an internal
error), 130 interrupted (Ctrl-C). Errors are one line on stderr, ``gustrom <command>: error: …``;
every option is checked before any work starts.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import numpy as np

from gustrom import __version__
from gustrom.builder.aircraft.definition import Aircraft, available_presets, load_aircraft
from gustrom.builder.reduction.identification import VARIANTS
from gustrom.builder.pipeline.sweep import DEFAULT_H_COUNT, MAX_H_COUNT, MIN_H_COUNT
from gustrom.builder.reduction.pod import SNAPSHOT_KINDS
from gustrom.core.errors import GustromError, InputError, require_positive
from gustrom.harness.system import FMU_SETS

if TYPE_CHECKING:
    from gustrom.builder.pipeline.documents import BuildSummary, TurbulenceAnalysis, TurbulenceDocument
    from gustrom.builder.pipeline.campaign_document import CampaignDocument
    from gustrom.builder.pipeline.sweep import SweepDocument

EXIT_OK, EXIT_TOLERANCE, EXIT_INPUT, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
TIME_DOMAIN_SETTLE = 60.0   #: s left out of the time-domain RMS (fade-in, still-air start): at most half the run


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``gustrom <command>: error: …``, exit code 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _aircraft_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--aircraft", default="default", help="aircraft TOML file, or 'default' (built-in)")
    p.add_argument("--preset", default="default",
                   help="discretisation preset of the aircraft; the built-in aircraft defines "
                        f"{', '.join(available_presets('default'))} (an unknown one is refused with the file's list)")


def _aircraft(args: argparse.Namespace) -> Aircraft:
    """The aircraft of ``--aircraft``/``--preset``, loaded and validated (InputError before any work)."""
    return load_aircraft(args.aircraft, args.preset)


def _plots_dir(value: str | None) -> Path | None:
    """The folder of a --plots option; InputError if it exists as something else."""
    if value is None:
        return None
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise InputError(f"--plots {path} exists and is not a folder")
    return path


def _fom_summary(fom, solve_seconds: float, modes) -> dict:
    tr = fom.trim
    return {
        "aircraft": fom.aircraft.name, "preset": fom.aircraft.preset,
        "n_fluid": fom.n_fluid, "n_rigid": 12, "n_panels": fom.lattice.n_panels, "n_strips": fom.lattice.n_strips,
        "alpha_deg": float(np.degrees(tr.steady.alpha)), "tail_incidence_deg": float(np.degrees(tr.steady.tail_incidence)),
        "CL": tr.CL, "thrust_N": tr.thrust, "speed_m_s": fom.speed, "density_kg_m3": fom.rho,
        "assembly_seconds": fom.timings["assembly_seconds"], "solve_seconds": solve_seconds,
        "eigenvalues": [{"re": m.eigenvalue.real, "im": m.eigenvalue.imag, "mode": m.name,
                         "omega_n": m.omega_n, "zeta": m.zeta} for m in modes],
    }


def cmd_fom(args: argparse.Namespace) -> int:
    from gustrom.builder.fom.flight_modes import flight_modes
    from gustrom.builder.fom.coupled import assemble
    from gustrom.builder.fom.solve_timing import shifted_solve_seconds
    fom = assemble(_aircraft(args))
    summary = _fom_summary(fom, shifted_solve_seconds(fom), flight_modes(fom))
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"{summary['aircraft']} — preset {summary['preset']}")
    print(f"  sizes: n_fluid {summary['n_fluid']}, n_rigid 12, n_panels {summary['n_panels']}, strips {summary['n_strips']}")
    print(f"  trim: alpha {summary['alpha_deg']:.4f} deg, tail incidence {summary['tail_incidence_deg']:.4f} deg, "
          f"CL {summary['CL']:.4f}, thrust {summary['thrust_N']:.1f} N (U = {summary['speed_m_s']:.2f} m/s)")
    print(f"  assembly {summary['assembly_seconds']:.2f} s, one complex shifted solve {1e3 * summary['solve_seconds']:.2f} ms")
    print("  eigenvalues of rigid-body origin (four exact zeros; shift-invert Arnoldi on the coupled A, origin deflated):")
    for e in summary["eigenvalues"]:
        print(f"    {e['mode']:20s} {e['re']:+.6f} {e['im']:+.6f}j   omega_n {e['omega_n']:.4f} rad/s  zeta {e['zeta']:+.3f}")
    return 0


def _derivatives_summary(fom, d) -> dict:
    from gustrom.builder.fom.derivatives import COEFFICIENTS, VARIABLES
    return {
        "aircraft": fom.aircraft.name, "preset": fom.aircraft.preset,
        "alpha_deg": float(np.degrees(fom.trim.steady.alpha)),
        "tail_incidence_deg": float(np.degrees(fom.trim.steady.tail_incidence)),
        "trim": d.trim, "derivatives": d.named(),
        "matrix": {c: {v: float(d.matrix[i, j]) for j, v in enumerate(VARIABLES)} for i, c in enumerate(COEFFICIENTS)},
        "neutral_point_x_m": d.x_np, "static_margin": d.static_margin,
        "conventions": "AVL: stability axes (turned by the trim alpha), moments about the moment reference "
                       "point, per rad of alpha and beta, per unit pb/2U, qc/2U, rb/2U (rates about the "
                       "moment reference point); neutral point in geometry x (aft), static margin in c_ref",
    }


def cmd_derivatives(args: argparse.Namespace) -> int:
    from gustrom.builder.fom.coupled import assemble
    from gustrom.builder.fom.derivatives import NAMED, stability_derivatives
    fom = assemble(_aircraft(args))
    summary = _derivatives_summary(fom, stability_derivatives(fom))
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    t = summary["trim"]
    print(f"{summary['aircraft']} — preset {summary['preset']}: stability derivatives at trim")
    print(f"  trim: alpha {summary['alpha_deg']:.4f} deg, tail incidence {summary['tail_incidence_deg']:.4f} deg")
    print(f"  CL {t['CL']:.5f}   CD {t['CD']:.5f}   CDi {t['CDi']:.5f}   Cm {t['Cm']:+.5f} (about the moment reference point)")
    print("  stability axes, moments about the moment reference point; per rad, per unit pb/2U, qc/2U, rb/2U (AVL)")
    names = list(NAMED)
    for row in (names[:7], names[7:]):
        print("  " + "".join(f"{n:>11s}" for n in row))
        print("  " + "".join(f"{summary['derivatives'][n]:+11.5f}" for n in row))
    print(f"  neutral point x = {summary['neutral_point_x_m']:.4f} m (geometry axes), "
          f"static margin {100 * summary['static_margin']:.2f} % of c_ref")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from gustrom.builder.verification.checks import run_all
    plots = _plots_dir(args.plots)
    load_aircraft("default", args.preset_fom)
    say = (lambda m: None) if args.json else (lambda m: print(f"[verify] {m} ...", file=sys.stderr, flush=True))
    checks = run_all(plots, args.preset_fom, say)
    ok = all(c.passed for c in checks)
    if args.json:
        print(json.dumps([c.as_dict() for c in checks], indent=2))
    else:
        width = max(len(c.name) for c in checks)
        for c in checks:
            print(f"{'PASS' if c.passed else 'FAIL'}  {c.name:{width}s}  {c.value:12.5g}  {c.tolerance:14s} {c.detail}")
        print(f"{sum(c.passed for c in checks)} passed, {sum(not c.passed for c in checks)} failed")
    return 0 if ok else 1


def _simulate_options(args: argparse.Namespace) -> tuple[float, float, Path]:
    """(dt, t_end, CSV path) of `gustrom simulate`, every option checked (InputError naming it)."""
    dt, t_end = require_positive("--dt", args.dt, "s"), require_positive("--t-end", args.t_end, "s")
    if t_end < 2 * dt:
        raise InputError(f"--t-end {t_end:g} s must hold at least two steps of --dt {dt:g} s")
    if args.gust_H is not None:
        require_positive("--gust-H", args.gust_H, "m")
    for name, value in (("--amplitude", args.amplitude), ("--t-start", args.t_start), ("--pitch-deg", args.pitch_deg)):
        if value is not None and not np.isfinite(value):
            raise InputError(f"{name} must be a finite number, got {value!r}")
    if args.t_start < 0:
        raise InputError(f"--t-start must be >= 0 s, got {args.t_start!r}")
    out = Path(args.out)
    if out.is_dir():
        raise InputError(f"--out {out} is a folder; give a CSV file")
    if not out.parent.is_dir():
        raise InputError(f"--out {out}: the folder {out.parent} does not exist")
    return dt, t_end, out


def cmd_simulate(args: argparse.Namespace) -> int:
    from gustrom.builder.fom.coupled import assemble
    from gustrom.builder.fom.gust_field import TravellingGust, one_minus_cosine
    from gustrom.builder.fom.time_domain import simulate_fom
    from gustrom.builder.pipeline.output import write_atomic
    dt, t_end, out = _simulate_options(args)
    fom = assemble(_aircraft(args))
    gust = None
    if args.gust_H is not None:
        amplitude = args.amplitude if args.amplitude is not None else 1e-4 * fom.speed
        gust = TravellingGust(one_minus_cosine(args.gust_H, amplitude, upward=args.direction == "vertical"),
                              fom.gust_points_stability()[:, 0],
                              fom.speed, args.t_start)
    w0 = None
    if args.pitch_deg:
        w0 = np.zeros(fom.n)
        chi = np.zeros(6)
        chi[4] = np.radians(args.pitch_deg)
        w0[fom.n_fluid:fom.n_fluid + 6] = np.linalg.solve(fom.rigid.T, chi)
    t = time.perf_counter()
    trace = simulate_fom(fom, t_end, dt, gust=gust, direction=args.direction, w0=w0, progress="FOM")
    seconds = time.perf_counter() - t
    write_atomic(out, trace.write_csv)
    print(json.dumps({"out": str(args.out), "steps": int(trace.time.size - 1), "seconds": seconds,
                      "n_fluid": fom.n_fluid}))
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    from gustrom.builder.fom.coupled import assemble
    from gustrom.builder.reduction.identification import identify, plot_gaf, plot_paths, summary
    plots = _plots_dir(args.plots)
    fom = assemble(_aircraft(args))
    say = (lambda m: None) if args.json else (lambda m: print(f"[identify] {m} ...", file=sys.stderr, flush=True))
    idn = identify(fom, args.variant, progress=say)
    if plots:
        plots.mkdir(parents=True, exist_ok=True)
        plot_gaf(fom, idn, plots)
        plot_paths(idn, plots)
    data = summary(idn)
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"{fom.aircraft.name} — preset {fom.aircraft.preset}, variant {idn.variant}")
    print(f"{'mode':20s} {'eigenvalue':>26s} {'Arnoldi rel. error':>18s} {'omega_n':>8s} {'zeta':>7s} "
          f"{'period/t_half':>13s}  dominant")
    for r in data["modes"]:
        t = r["period_s"] or r["time_to_half_s"] or r["time_to_double_s"]
        err = "" if r["rel_error"] is None else f"{r['rel_error']:.2e}"
        print(f"{r['name']:20s} {r['eigenvalue_re']:+12.6f} {r['eigenvalue_im']:+12.6f}j {err:>18s} "
              f"{r['omega_n']:8.4f} {r['zeta']:7.3f} {'' if t is None else f'{t:13.2f}'}  {r['dominant']}")
    print(f"bi-orthonormality |PsiH Phi - I|: {data['bi_orthonormality_error']:.2e} "
          f"(eigenvectors as computed: {data['bi_orthonormality_error_raw']:.2e})")
    s = data["lfd_solves"]
    print(f"cost: {s['total']} LFD solves (GAF {s['gaf']}, tracing {s['tracing']}, eigenvectors {s['eigenvectors']}), "
          f"{data['seconds']:.2f} s; Arnoldi check {s['arnoldi_check']} more")
    return 0


def cmd_build(args: argparse.Namespace) -> int:
    from gustrom.builder.pipeline.build import BuildOptions, build
    from gustrom.builder.pipeline.documents import condensed_rows
    opts = BuildOptions(aircraft=args.aircraft, preset=args.preset, variant=args.variant, pod_kind=args.pod_snapshots,
                        dt=require_positive("--dt", args.dt, "s"), nonlinear=not args.no_nonlinear,
                        fmus=not args.no_fmus, report_figures=not args.no_report_figures)
    if args.aero_balanced_tolerance is not None:
        opts.aero_balanced_tolerance = args.aero_balanced_tolerance
    s = build(opts, args.out)
    v = s.validation
    rows = condensed_rows(v.cases)
    width, q_width = max(len(r.case) for r in rows), max(12, *(len(r.quantity) for r in rows))
    print(f"{'case':{width}s} {'quantity':{q_width}s} {'ROM':11s} {'peak err':>9s} {'NRMSE':>9s} {'tol':>6s}  result")
    for r in rows:
        print(f"{r.case:{width}s} {r.quantity:{q_width}s} {r.rom:11s} {100 * r.peak_rel_error:8.3f}% "
              f"{100 * r.nrmse:8.3f}% {100 * r.tolerance:5.1f}%  {r.verdict}")
    c = s.cost
    print(f"cost: {c.lfd_solves} LFD solves, build {c.build_seconds:.1f} s; FOM gust run {c.fom_gust_seconds:.2f} s "
          f"(= {c.fom_run_lfd_equivalent:.0f} LFD solves), ROM gust run {c.rom_gust_seconds:.3f} s, "
          f"speed-up {c.speedup:.0f}x, build/FOM {c.build_to_fom_ratio:.2f} (paper 80/48 = 1.67)")
    for t in s.turbulence or []:
        print(turbulence_line(t))
    print(fmu_sets_line(s, args.out))
    passed = v.passed and all(t.passed for t in s.turbulence or [])
    print(f"{'all tolerances met' if passed else 'TOLERANCE MISSED'}; output in {args.out}")
    return EXIT_OK if passed else EXIT_TOLERANCE


def turbulence_line(t: "TurbulenceAnalysis") -> str:
    """One line on a direction's continuous-turbulence check of a build."""
    gated = [r for r in t.rows if r.gated]
    worst = max(gated, key=lambda r: max(r.A_bar_rel_error, r.N0_rel_error), default=None)
    err = "" if worst is None else (f", largest error {100 * max(worst.A_bar_rel_error, worst.N0_rel_error):.3f}% "
                                    f"({worst.quantity})")
    return (f"{t.direction} continuous turbulence (CS-25.341(b)): A_bar and N0 of {len(gated)} loads, ROM against FOM "
            f"at {t.n_frequencies} frequencies{err}: {'ok' if t.passed else 'FAIL'}")


def fmu_sets_line(s: "BuildSummary", out: str) -> str:
    """Where the build put its FMU sets, with the platforms of the native ones (or why they are missing)."""
    sets = s.fmu_sets
    if not sets.written:
        return "FMUs: none (built with --no-fmus)"
    python = f"pythonfmu in {Path(out) / 'fmus-python'}"
    if sets.native_skipped:
        return f"FMUs: {python}; native FMUs skipped ({sets.native_skipped})"
    return (f"FMUs: native FMI 2.0 in {Path(out) / 'fmus'} ({', '.join(sets.platforms['native'])}), FMI 3.0 in "
            f"{Path(out) / 'fmus' / 'fmi3'} ({', '.join(sets.platforms['fmi3'])}); {python}")


def cmd_validate(args: argparse.Namespace) -> int:
    from gustrom.harness.validate import format_table, run_validation
    doc = run_validation(Path(args.out), convergence=not args.no_convergence, fmus=args.fmus)
    if args.json:
        sys.stdout.write(doc.to_json())
    else:
        print(format_table(doc))
        print(f"report: {Path(args.out) / 'report' / 'index.md'}")
    return EXIT_OK if doc.passed else EXIT_TOLERANCE


def cmd_turbulence(args: argparse.Namespace) -> int:
    from gustrom.builder.pipeline.build import CS25_FG
    from gustrom.builder.pipeline.report import FOM_STYLE, ROM_LABELS, ROM_STYLES, psd_figure_wanted
    from gustrom.builder.pipeline.turbulence import from_build
    from gustrom.builder.pipeline.turbulence_figures import plot_psd
    plots = _plots_dir(args.plots)
    if plots is not None and Path(args.out).resolve() in (plots.resolve(), *plots.resolve().parents):
        raise InputError(f"--plots {plots} lies inside the build folder; `gustrom turbulence` never writes into a build")
    fg = None if args.fg is None else require_positive("--fg", args.fg)
    for name in ("duration", "step"):
        require_positive(f"--{name}", getattr(args, name))
    if not -2**31 <= args.seed < 2**31:
        raise InputError(f"--seed must be an Int32, got {args.seed}")
    doc, spectra = from_build(Path(args.out), args.direction, fg, CS25_FG)
    a = doc.analysis
    run = None
    if args.time_domain:
        from gustrom.harness.turbulence_cosim import format_run, run_time_domain
        run = run_time_domain(Path(args.out), args.direction, seed=args.seed, t_end=args.duration, h=args.step,
                              settle=min(TIME_DOMAIN_SETTLE, args.duration / 2), n_components=args.components,
                              fg=fg, progress=True)
    if plots:
        plots.mkdir(parents=True, exist_ok=True)
        label = ROM_LABELS.get(a.rom, a.rom)
        for r in a.rows:
            if r.excited and psd_figure_wanted(r.quantity):
                plot_psd(spectra, a, r.quantity, plots, FOM_STYLE, label, ROM_STYLES.get(a.rom, {}))
    if args.json and run is not None:
        sys.stdout.write(json.dumps({"frequency_domain": json.loads(doc.to_json()),
                                     "time_domain": {**asdict(run), "passed": run.passed,
                                                     "rows": [{**asdict(r), "passed": r.passed} for r in run.rows]}},
                                    indent=1) + "\n")
    elif args.json:
        sys.stdout.write(doc.to_json())
    else:
        print("\n".join(turbulence_table(doc) + ([] if run is None else format_run(run))))
    return EXIT_OK if a.passed and (run is None or run.passed) else EXIT_TOLERANCE


def _components(text: str) -> int:
    """--components: an integer in 2 .. MAX_COMPONENTS."""
    from gustrom.core.turbulence_signal import MAX_COMPONENTS
    n = int(text)
    if not 2 <= n <= MAX_COMPONENTS:
        raise argparse.ArgumentTypeError(f"must be in 2..{MAX_COMPONENTS}, got {n}")
    return n


def turbulence_table(doc: "TurbulenceDocument") -> list[str]:
    """The text of `gustrom turbulence`: the conditions, then one row per load."""
    a = doc.analysis
    lines = [f"{doc.aircraft.name}, preset {doc.aircraft.preset}: {a.direction} continuous turbulence "
             f"(CS-25.341(b)), ROM {a.rom}" + ("" if doc.fom_stored else " (the build stored no FOM numbers: ROM only)"),
             f"  von Kármán spectrum, L = {a.scale_m:g} m; U = {a.speed_m_s:.2f} m/s TAS at {a.altitude_m:g} m; "
             f"U_sigma = U_sigma_ref F_g = {a.u_sigma_ref_m_s:.4g} x {a.fg:g} = {a.u_sigma_m_s:.4g} m/s TAS",
             f"  band {a.omega_min_rad_s:.3g} to {a.omega_max_rad_s:.4g} rad/s (k <= {a.k_max:g}), {a.n_frequencies} "
             f"frequencies, quadrature error {a.quadrature_error:.1e}"
             + (f"; FOM: {a.lfd_solves} LFD solves in the build" if doc.fom_stored else ""),
             f"{'load':22s} {'unit':10s} {'A_bar ROM':>12s} {'N0 ROM':>8s} {'A_bar*U_sigma':>13s} "
             f"{'A_bar err':>9s} {'N0 err':>8s}  result",
             f"{'':22s} {'':10s} {'[unit/(m/s)]':>12s} {'[Hz]':>8s} {'[unit]':>13s}"]
    for r in a.rows:
        if not r.excited:
            lines.append(f"{r.quantity:22s} {r.unit:10s} {'-':>12s} {'-':>8s} {'-':>13s} {'-':>9s} {'-':>8s}  "
                         f"(not gated) {r.note}")
            continue
        errors = (f"{100 * r.A_bar_rel_error:8.3f}% {100 * r.N0_rel_error:7.3f}%" if r.A_bar_rel_error is not None
                  else f"{'-':>9s} {'-':>8s}")
        lines.append(f"{r.quantity:22s} {r.unit:10s} {r.A_bar_rom:12.5g} {r.N0_rom_hz:8.4g} {r.design_increment:13.5g} "
                     f"{errors}  {r.verdict if r.gated else '(ROM only)'}")
    gated = [r for r in a.rows if r.gated]
    if gated:
        lines.append(f"{'all' if a.passed else 'NOT all'} {len(gated)} excited loads within "
                     f"{100 * gated[0].tolerance:g}% of the FOM on A_bar and N0")
    return lines


def cmd_sweep(args: argparse.Namespace) -> int:
    from gustrom.builder.pipeline.sweep_folder import run_sweep
    fg = None if args.fg is None else require_positive("--fg", args.fg)
    doc = run_sweep(Path(args.out), args.h_count, fg, figures=not args.no_figures)
    if args.json:
        sys.stdout.write(doc.to_json())
    else:
        print("\n".join(sweep_table(doc)))
        print(f"report: {Path(args.out) / 'sweep' / 'index.md'}")
    return EXIT_OK if doc.passed else EXIT_TOLERANCE


def sweep_table(doc: "SweepDocument") -> list[str]:
    """The text of `gustrom sweep`: the conditions, the envelope of every excited load, the spot checks, the cost."""
    g, u, tm = doc.gradients_m, doc.design_velocities_m_s, doc.timing
    lines = [f"{doc.aircraft.name}, preset {doc.aircraft.preset}: CS-25.341(a) discrete gust through the {doc.rom} ROM, "
             f"{len(g)} gradients H = {g[0]:g}-{g[-1]:g} m, U_ds = {u[0]:.4g}-{u[-1]:.4g} m/s TAS (F_g {doc.fg:g}, "
             f"{doc.altitude_m:g} m), {', '.join(doc.directions)}, both senses",
             f"{'load':22s} {'unit':5s} {'1 g':>12s} {'max':>12s} {'critical':24s} {'min':>12s} {'critical':24s}"]
    for r in doc.envelope:
        if r.excited:
            lines.append(f"{r.quantity:22s} {r.unit:5s} {r.one_g:12.5g} {r.maximum:12.5g} "
                         f"{f'{r.max_sense} H={r.max_H_m:.4g} m t={r.max_time_s:.3f} s':24s} {r.minimum:12.5g} "
                         f"{r.min_sense} H={r.min_H_m:.4g} m t={r.min_time_s:.3f} s")
    quiet = [r.quantity for r in doc.envelope if not r.excited]
    if quiet:
        lines.append(f"not excited (1 g only): {', '.join(quiet)}")
    checks = doc.spot_checks
    worst = max(checks, key=lambda c: max(c.peak_rel_error, c.envelope_error), default=None)
    if worst is not None:
        lines.append(f"FOM spot checks at H = {', '.join(f'{h:.4g}' for h in doc.spot_H_m)} m: "
                     f"{sum(c.passed for c in checks)} of {len(checks)} load rows within {100 * worst.tolerance:g}% "
                     f"(peak and envelope error); largest {100 * max(worst.peak_rel_error, worst.envelope_error):.3f}% "
                     f"({worst.quantity}, H = {worst.H_m:.4g} m, {worst.direction}): {'ok' if doc.passed else 'FAIL'}")
    lines.append(f"cost: {tm.rom_runs} ROM runs in {tm.rom_sweep_s:.3f} s, one FOM gust run {tm.fom_gust_run_s:.3f} s: "
                 f"sweep/FOM run = {tm.ratio:.3f}")
    return lines


def cmd_campaign(args: argparse.Namespace) -> int:
    from gustrom.builder.pipeline.campaign import run_campaign
    from gustrom.builder.pipeline.campaign_document import DONE
    doc = run_campaign(Path(args.campaign), Path(args.out), scheduler=args.scheduler, workers=args.workers)
    if args.json:
        sys.stdout.write(doc.to_json())
    else:
        print("\n".join(campaign_table(doc)))
        print(f"report: {Path(args.out) / 'index.md'}")
    failed = [p for p in doc.points if p.status != DONE]
    if failed:
        return EXIT_INPUT if all(p.input_error for p in failed) else EXIT_FAILED
    return EXIT_OK if doc.passed else EXIT_TOLERANCE


def campaign_table(doc: "CampaignDocument") -> list[str]:
    """The text of `gustrom campaign`: the envelope of every excited load with its critical point, the timing."""
    t = doc.timing
    lines = [f"{'load':22s} {'unit':5s} {'max':>12s} {'critical':44s} {'min':>12s} critical"] if doc.envelope else \
        ["no point finished: no envelope"]
    for r in doc.envelope:
        if r.excited:
            lines.append(f"{r.quantity:22s} {r.unit:5s} {r.maximum:12.5g} "
                         f"{f'{r.max_point} {r.max_direction} {r.max_sense} H={r.max_H_m:.4g} m':44s} "
                         f"{r.minimum:12.5g} {r.min_point} {r.min_direction} {r.min_sense} H={r.min_H_m:.4g} m")
    states = [p.status + (" (kept)" if p.cached else "") for p in doc.points]
    lines.append(f"{len(doc.points)} points: " + ", ".join(f"{states.count(s)} {s}" for s in dict.fromkeys(states))
                 + f"; {t.computed} computed" + (f" on {doc.scheduler}" if t.computed else "") + f", {t.wall_s:.0f} s")
    return lines


def cmd_demo(args: argparse.Namespace) -> int:
    """`gustrom build` on the aircraft, then `gustrom validate` on the result."""
    args.variant, args.pod_snapshots, args.dt, args.no_nonlinear, args.no_fmus = "interpolated", "coupled", 0.002, False, False
    args.no_report_figures, args.aero_balanced_tolerance = False, None
    built = cmd_build(args)
    args.json, args.no_convergence, args.fmus = False, False, "native"
    validated = cmd_validate(args)
    return max(built, validated)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="gustrom", description="Gust-load reduced-order models of free-flying aircraft",
                    epilog="exit codes: 0 done, 1 a tolerance missed, 2 bad input, 3 a computation failed, "
                           "130 interrupted")
    parser.add_argument("--version", action="version", version=f"gustrom {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("fom", help="assemble and trim the full-order model, print sizes, trim, timings, flight modes")
    _aircraft_args(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_fom)
    p = sub.add_parser("derivatives", help="stability derivatives at trim (AVL's axes, normalisation and names)")
    _aircraft_args(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_derivatives)
    p = sub.add_parser("verify", help="independent checks of the full-order model against theory")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plots", help="write comparison plots (PNG) into this folder")
    p.add_argument("--preset-fom", default="default", help="preset of the aircraft for the flight-dynamics check")
    p.set_defaults(func=cmd_verify)
    p = sub.add_parser("identify", help="operator-based identification of the flight-dynamics eigenmodes")
    _aircraft_args(p)
    p.add_argument("--variant", default="interpolated", choices=VARIANTS,
                   help="GAF interpolation continued to complex λ (default), the paper's p-k, or exact Schur complement")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plots", help="write the GAF (Fig. 4) and eigenvalue-path (Fig. 5) plots into this folder")
    p.set_defaults(func=cmd_identify)
    p = sub.add_parser("build", help="identification, POD, ROMs, FOM reference runs and comparison into OUT")
    _aircraft_args(p)
    p.add_argument("--out", required=True, help="output folder: a new path or a previous build (replaced "
                   "whole; a folder holding other files is refused). Written as OUT.partial, then moved")
    p.add_argument("--variant", default="interpolated", choices=VARIANTS)
    p.add_argument("--pod-snapshots", default="coupled", choices=SNAPSHOT_KINDS,
                   help="gust snapshots of the free aircraft (default) or of the fixed aircraft (the paper's)")
    p.add_argument("--dt", type=float, default=0.002, help="time step of the FOM and ROM runs, s")
    p.add_argument("--no-nonlinear", action="store_true", help="skip the CS-25 design gust with the nonlinear FOM")
    p.add_argument("--no-fmus", action="store_true", help="write no FMUs (nor system.ssp): the ROMs, the FOM checks "
                   "and the report only")
    p.add_argument("--no-report-figures", action="store_true", help="the report's tables without its figures")
    p.add_argument("--aero-balanced-tolerance", type=float,
                   help="GustROM's balanced truncation: twice the sum of the dropped singular values over the largest "
                        "(default 1e-3); 0 keeps the projected aerodynamic ROM")
    p.set_defaults(func=cmd_build)
    p = sub.add_parser("simulate", help="time-domain FOM run (1-cos gust and/or pitch disturbance) to CSV")
    _aircraft_args(p)
    p.add_argument("--gust-H", type=float, help="1-cos gust gradient distance H, m (gust length 2H)")
    p.add_argument("--amplitude", type=float, help="gust design velocity, m/s TAS, upward (vertical) or toward +y (lateral) "
                   "(default 0.01 %% of U)")
    p.add_argument("--direction", default="vertical", choices=["vertical", "lateral"])
    p.add_argument("--t-start", type=float, default=0.0, help="time the gust front reaches the aircraft nose, s")
    p.add_argument("--pitch-deg", type=float, default=0.0, help="initial pitch disturbance, deg")
    p.add_argument("--t-end", type=float, default=20.0)
    p.add_argument("--dt", type=float, default=0.002)
    p.add_argument("--out", required=True, help="CSV file for the traces")
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser("validate", help="co-simulate the FMUs of a build (fmpy, compiled C master, libcosim) "
                                        "against the FOM reference traces")
    p.add_argument("out", help="output folder of `gustrom build`")
    p.add_argument("--fmus", choices=FMU_SETS, default="native",
                   help="the FMU set: native C FMUs, FMI 2.0 (default; also run by the compiled master and libcosim) "
                        "or the pythonfmu FMUs")
    p.add_argument("--json", action="store_true", help="print the validation document as JSON")
    p.add_argument("--no-convergence", action="store_true", help="skip the communication-step convergence study")
    p.set_defaults(func=cmd_validate)
    p = sub.add_parser("turbulence", help="continuous turbulence (CS-25.341(b)) of a build: Ā, N₀, U_σ and design "
                                          "increments per load, ROM against the FOM numbers the build stored")
    p.add_argument("out", help="output folder of `gustrom build` (read only)")
    p.add_argument("--direction", default="vertical", choices=["vertical", "lateral"], help="gust direction")
    p.add_argument("--fg", type=float, help="flight-profile alleviation factor F_g for U_σ (default: the build's)")
    p.add_argument("--json", action="store_true", help="print the analysis as a JSON document")
    p.add_argument("--plots", help="write a PSD figure per load (PNG) into this folder (not inside OUT)")
    p.add_argument("--time-domain", action="store_true",
                   help="also co-simulate the GustGenerator's von Karman turbulence through the CoupledGustROM "
                        "(native FMUs, fmpy) and compare each load's RMS with A_bar U_sigma")
    p.add_argument("--seed", type=int, default=1, help="seed of the turbulence realisation (Int32; default 1)")
    p.add_argument("--duration", type=float, default=1200.0, help="co-simulated time, s (default 1200)")
    p.add_argument("--step", type=float, default=0.005, help="communication step, s (default 0.005)")
    p.add_argument("--components", type=_components, default=256, metavar="N",
                   help="cosines of the turbulence, 2..4096 (default 256)")
    p.set_defaults(func=cmd_turbulence)
    p = sub.add_parser("sweep", help="CS-25 discrete-gust sweep of a build through its ROM: loads envelopes with the "
                                     "critical H, FOM spot checks, figures (written to OUT/sweep/)")
    p.add_argument("out", help="output folder of `gustrom build` (gets OUT/sweep/)")
    p.add_argument("--H-count", dest="h_count", type=int, default=DEFAULT_H_COUNT, metavar="N",
                   help=f"gust gradients, equally spaced over 9-107 m, both ends included ({MIN_H_COUNT} to "
                        f"{MAX_H_COUNT}; default {DEFAULT_H_COUNT})")
    p.add_argument("--fg", type=float, help="flight-profile alleviation factor F_g for U_ds (default: the build's)")
    p.add_argument("--json", action="store_true", help="print the sweep document (OUT/sweep/sweep.json) as JSON")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.set_defaults(func=cmd_sweep)
    p = sub.add_parser("campaign", help="loads campaign: every flight point and mass case of CAMPAIGN.toml built and "
                                        "swept on dask.distributed, merged envelope (DIR/index.md)")
    p.add_argument("campaign", help="campaign file (TOML; README 'Loads campaign')")
    p.add_argument("--out", required=True, help="campaign folder: a new path or a previous campaign (its finished "
                   "points are kept if their inputs are the same)")
    p.add_argument("--scheduler", help="address of a running dask scheduler, e.g. tcp://HOST:8786 (default: a "
                   "LocalCluster on this machine)")
    p.add_argument("--workers", type=int, help="worker processes of the LocalCluster (default: one per core)")
    p.add_argument("--json", action="store_true", help="print the campaign document (DIR/campaign.json) as JSON")
    p.set_defaults(func=cmd_campaign)
    p = sub.add_parser("demo", help="build the (default) aircraft and validate its FMUs: the main job")
    _aircraft_args(p)
    p.add_argument("--out", default="out", help="output folder (default: ./out)")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; the exit code (module docstring)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:                              # --help, --version, a usage error
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    where = f"gustrom {args.command}"
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"{where}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except InputError as exc:
        print(f"{where}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:
        print(f"{where}: error: {exc.filename or ''}{': ' if exc.filename else ''}{exc.strerror or exc}",
              file=sys.stderr)
        return EXIT_INPUT
    except GustromError as exc:
        print(f"{where}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    except Exception as exc:                               # noqa: BLE001 - a bug: traceback, then one line
        traceback.print_exc()
        print(f"{where}: internal error: {type(exc).__name__}: {_one_line(exc)} (please report it)", file=sys.stderr)
        return EXIT_FAILED


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
