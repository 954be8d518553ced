"""`gustrom campaign CAMPAIGN.toml --out DIR`: every point of a campaign built and swept, on dask.distributed.

Each point of the campaign file (:mod:`.campaign_file`) is one task: `gustrom build` of the point's
aircraft into ``DIR/points/<flight point>/<mass case>`` (trim, identification, POD, ROMs, the build's
FOM checks; FMUs if the campaign asks), then `gustrom sweep` of it (:mod:`.sweep`). Tasks run on
dask.distributed: a LocalCluster of ``workers`` single-threaded worker processes (default one per
core), or the running scheduler at ``scheduler`` (``tcp://HOST:8786``), whose workers must have
this gustrom installed and see DIR at the same path (a shared file system).

- A finished point leaves ``campaign_point.json`` (:class:`PointRecord`) in its folder with its
  content key; a re-run whose point has the same key takes the record and computes nothing. A
  point that failed on its input (an :class:`~gustrom.core.errors.InputError`, e.g. no trim in
  range) is not retried until its inputs change; any other failure is retried.
- A failing point is reported with its reason; the other points finish.
- The merged envelope (:mod:`.campaign_envelope`) names, for every load, the point, mass case,
  gust direction, sense and H of its largest and smallest value over all finished points.

DIR may be a new path or a previous campaign folder; its own files are listed in its marker
(``.gustrom-build.json``, as a build's), the points' folders carry their own. Anything else in DIR
makes the run refuse it untouched (:func:`check_campaign_out`).
"""
from __future__ import annotations

import logging
import os
import time
import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from tqdm import tqdm

from gustrom.builder.aircraft.definition import aircraft_from_dict
from gustrom.core.errors import GustromError, InputError

from .build import BuildOptions, build
from .campaign_document import DONE, FAILED, RECORD, REFUSED, CampaignDocument, CampaignTiming, PointOutcome, \
    PointRecord
from .campaign_envelope import merge_envelopes
from .campaign_file import Campaign, PointSpec, read_campaign
from .campaign_report import write_outputs
from .output import MARKER, add_to_manifest, files_in, read_manifest, write_manifest, write_text_atomic
from .sweep_folder import run_sweep

POINTS_DIR = "points"
EVENTS = "gustrom-campaign"        #: the dask event topic on which workers report a point's stage


# ----------------------------------------------------------------------------- the folder
def point_folder(out: Path, spec: PointSpec) -> Path:
    return out / POINTS_DIR / spec.flight_point / spec.mass_case


def _owned_by_a_point(out: Path, rel: str) -> bool:
    """Whether ``rel`` lies in a marked folder points/<flight>/<folder>/ (a point's build or its work folder)."""
    parts = Path(rel).parts
    return len(parts) >= 4 and parts[0] == POINTS_DIR and (out / parts[0] / parts[1] / parts[2] / MARKER).is_file()


def check_campaign_out(out: Path) -> None:
    """InputError unless ``out`` is a new path in an existing folder or a previous campaign folder holding only
    what gustrom wrote; touches nothing."""
    out = Path(out)
    if out.is_symlink():
        raise InputError(f"--out {out} is a symbolic link; give the folder itself")
    if not out.exists():
        if not out.parent.is_dir():
            raise InputError(f"--out {out}: the folder {out.parent} does not exist")
        return
    if not out.is_dir():
        raise InputError(f"--out {out} exists and is a file, not a campaign folder")
    manifest = read_manifest(out)
    if CampaignDocument.FILE_NAME not in manifest.files:
        raise InputError(f"--out {out} is a gustrom build folder, not a campaign folder; choose another --out")
    listed = set(manifest.files)
    foreign = [f for f in files_in(out) if f not in listed and not _owned_by_a_point(out, f)]
    if foreign:
        raise InputError(f"--out {out} holds files gustrom did not write ({', '.join(foreign[:8])}"
                         f"{' ...' if len(foreign) > 8 else ''}); it stays as it is: move them away or choose "
                         "another --out")


def start_folder(out: Path, campaign: Campaign) -> None:
    """DIR marked as a campaign folder (before anything else is written) and the points' parent folders."""
    if not out.exists():
        out.mkdir()
        write_manifest(out, [CampaignDocument.FILE_NAME])
    for spec in campaign.points:
        point_folder(out, spec).parent.mkdir(parents=True, exist_ok=True)


def previous_outcomes(out: Path, campaign: Campaign) -> dict[str, PointOutcome]:
    """Outcomes a re-run may keep: finished points whose record has the same key, and input failures of the
    previous campaign.json with the same key."""
    kept: dict[str, PointOutcome] = {}
    doc_path = out / CampaignDocument.FILE_NAME
    failed = {}
    if doc_path.is_file():
        try:
            failed = {p.name: p for p in CampaignDocument.read(doc_path).points if p.status == FAILED and p.input_error}
        except InputError:
            failed = {}                     # an older or damaged document: recompute what it held
    for spec in campaign.points:
        record = point_folder(out, spec) / RECORD
        if record.is_file():
            try:
                outcome = PointRecord.read(record).outcome
            except InputError:
                continue
            if outcome.key == spec.key and outcome.status == DONE:
                kept[spec.name] = outcome
                continue
        old = failed.get(spec.name)
        if old is not None and old.key == spec.key:
            kept[spec.name] = old
    return {name: _as_cached(o) for name, o in kept.items()}


def _as_cached(o: PointOutcome) -> PointOutcome:
    o.cached = True
    return o


# ----------------------------------------------------------------------------- the task
def report_stage(point: str) -> Callable[[str], None]:
    """A callback that reports the point's current stage to the client (a dask event), or nothing outside dask."""
    try:
        from distributed import get_worker
        worker = get_worker()
    except (ImportError, ValueError):
        return lambda what: None
    return lambda what: worker.log_event(EVENTS, {"point": point, "stage": what})


def run_point(spec: PointSpec, folder: str) -> PointOutcome:
    """The task of one point: build into ``folder`` and sweep it; never raises (a failure is the outcome)."""
    t0 = time.perf_counter()
    base = dict(name=spec.name, flight_point=spec.flight_point, mass_case=spec.mass_case, key=spec.key,
                worker=_worker_name(), **_conditions(spec))
    stage = report_stage(spec.name)
    try:
        aircraft = aircraft_from_dict(tomllib.loads(spec.aircraft_toml), spec.preset)
        summary = build(BuildOptions(**spec.options), folder, aircraft, on_stage=stage)
        t1 = time.perf_counter()
        stage("sweep")
        doc = run_sweep(Path(folder), spec.h_count, spec.fg, figures=True)
        t2 = time.perf_counter()
    except InputError as exc:
        return PointOutcome(status=FAILED, reason=str(exc), input_error=True, seconds=time.perf_counter() - t0, **base)
    except Exception as exc:                       # noqa: BLE001 - the point fails, the campaign goes on
        reason = str(exc) if isinstance(exc, GustromError) else f"{type(exc).__name__}: {exc}"
        return PointOutcome(status=FAILED, reason=reason, seconds=time.perf_counter() - t0, **base)
    passed = summary.validation.passed and all(t.passed for t in summary.turbulence) and doc.passed
    outcome = PointOutcome(
        status=DONE, seconds=t2 - t0, build_seconds=t1 - t0, sweep_seconds=t2 - t1,
        mass_kg=aircraft.mass.mass, cg_x_m=float(aircraft.mass.cg[0]), alpha_deg=summary.fom.trim.alpha_deg,
        rom_order=summary.rom.n_states, lfd_solves=summary.cost.lfd_solves, checks_passed=passed,
        envelope=doc.envelope, **{**base, "speed_m_s": summary.fom.speed_m_s})
    write_record(Path(folder), outcome)
    return outcome


def _conditions(spec: PointSpec) -> dict[str, Any]:
    f = spec.flight
    return {"mach": f["mach"], "altitude_m": f["altitude"], "speed_m_s": f.get("speed")}


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return str(get_worker().name)
    except (ImportError, ValueError):
        return "local"


def write_record(folder: Path, outcome: PointOutcome) -> None:
    """The point's record, listed in its build's manifest first (the folder stays the build's own)."""
    path = folder / RECORD
    add_to_manifest(folder, [path])
    write_text_atomic(path, PointRecord(outcome=outcome).to_json())


def refused_outcome(spec: PointSpec) -> PointOutcome:
    return PointOutcome(name=spec.name, flight_point=spec.flight_point, mass_case=spec.mass_case, key=spec.key,
                        status=REFUSED, reason=spec.refused, input_error=True, **_conditions(spec))


# ----------------------------------------------------------------------------- the scheduler
def connect(scheduler: str | None, workers: int | None) -> tuple[Any, str, int]:
    """A dask client: of the scheduler at ``scheduler``, or of a new LocalCluster of ``workers`` single-threaded
    processes (default: one per core). Returns (client, description, number of workers)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError("gustrom campaign needs dask.distributed: pip install \"gustrom[campaign]\"") from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        return client, scheduler, len(client.scheduler_info()["workers"])
    n = check_workers(workers)
    with quiet_worker_bars():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    return Client(cluster), f"LocalCluster of {n} worker process{'es' if n > 1 else ''}", n


def check_workers(workers: int | None) -> int:
    """The LocalCluster's worker count: ``workers``, or one per core; InputError unless a whole number >= 1."""
    n = workers if workers is not None else len(os.sched_getaffinity(0))
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(f"--workers must be a whole number >= 1, got {workers!r}")
    return n


@contextmanager
def quiet_worker_bars() -> Iterator[None]:
    """Worker processes spawned inside the block start with TQDM_DISABLE=1: the points' builds draw no bars over
    the campaign's (tqdm reads it at import, so it must be in the environment the process starts with)."""
    import dask
    before = os.environ.get("TQDM_DISABLE")
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ.TQDM_DISABLE": "1"}):
            yield
    finally:
        if before is None:
            os.environ.pop("TQDM_DISABLE", None)
        else:
            os.environ["TQDM_DISABLE"] = before


def close(client: Any) -> None:
    cluster = client.cluster
    client.close()
    if cluster is not None:
        cluster.close()


def run_tasks(client: Any, out: Path, specs: list[PointSpec], bar: tqdm) -> list[PointOutcome]:
    """Every spec as a task; the bar counts finished points and names the stage each running point is in."""
    from distributed import as_completed
    stages: dict[str, str] = {}

    def on_event(event: tuple[float, dict]) -> None:
        msg = event[1]
        stages[msg["point"]] = msg["stage"]
        bar.set_postfix_str("; ".join(f"{p}: {s}" for p, s in stages.items()), refresh=True)

    client.subscribe_topic(EVENTS, on_event)
    futures = {client.submit(run_point, s, str(point_folder(out, s)), pure=False, key=f"point-{s.key[:16]}"): s
               for s in specs}
    outcomes = []
    try:
        for fut in as_completed(futures):
            spec = futures[fut]
            try:
                outcome = fut.result()
            except Exception as exc:                # noqa: BLE001 - e.g. the worker died: the point fails alone
                outcome = PointOutcome(name=spec.name, flight_point=spec.flight_point, mass_case=spec.mass_case,
                                       key=spec.key, status=FAILED, reason=f"{type(exc).__name__}: {exc}",
                                       **_conditions(spec))
            stages.pop(spec.name, None)
            bar.set_postfix_str("; ".join(f"{p}: {s}" for p, s in stages.items()), refresh=False)
            outcomes.append(outcome)
            bar.update()
            tqdm.write(f"gustrom campaign: {point_line(outcome)}")
    finally:
        client.unsubscribe_topic(EVENTS)
    return outcomes


def point_line(o: PointOutcome) -> str:
    """One line on a point's outcome."""
    if o.status == DONE:
        checks = "all checks met" if o.checks_passed else "A CHECK MISSED"
        how = "kept from the previous run" if o.cached else f"done in {o.seconds:.0f} s on {o.worker}"
        return f"{o.name}: {how} (ROM order {o.rom_order}, alpha {o.alpha_deg:.3f} deg, {checks})"
    return f"{o.name}: {o.status.upper()}{' (as in the previous run)' if o.cached else ''}: {o.reason}"


# ----------------------------------------------------------------------------- the campaign
def run_campaign(path: str | Path, out: str | Path, scheduler: str | None = None,
                 workers: int | None = None) -> CampaignDocument:
    """The campaign of the file ``path`` into ``out`` (module docstring); returns what ``DIR/campaign.json`` holds.

    Everything is checked, and the scheduler reached, before DIR is created or changed."""
    t0 = time.perf_counter()
    campaign = read_campaign(path)
    out = Path(out).absolute()
    check_campaign_out(out)
    if scheduler is None:
        check_workers(workers)
    kept = previous_outcomes(out, campaign)
    refused = {s.name: refused_outcome(s) for s in campaign.points if s.refused is not None and s.name not in kept}
    todo = [s for s in campaign.points if s.name not in kept and s.name not in refused]
    client, where, n_workers = connect(scheduler, workers) if todo else (None, "none (nothing to compute)", 0)
    try:
        start_folder(out, campaign)
        with tqdm(total=len(campaign.points), desc="gustrom campaign: points", unit="point") as bar:
            for o in [*kept.values(), *refused.values()]:
                bar.update()
                tqdm.write(f"gustrom campaign: {point_line(o)}")
            computed = run_tasks(client, out, todo, bar) if todo else []
    finally:
        if client is not None:
            close(client)
    by_name = {o.name: o for o in [*kept.values(), *refused.values(), *computed]}
    outcomes = [by_name[s.name] for s in campaign.points]
    for spec, o in zip(campaign.points, outcomes):
        if o.status == DONE:
            o.folder = point_folder(out, spec).relative_to(out).as_posix()
    doc = CampaignDocument(
        campaign=str(Path(path).absolute()), aircraft=campaign.aircraft, preset=campaign.preset, scheduler=where,
        points=outcomes, envelope=merge_envelopes(outcomes),
        timing=CampaignTiming(wall_s=time.perf_counter() - t0, workers=n_workers, computed=len(computed),
                              cached=len(kept), point_seconds=[o.seconds for o in computed]),
        passed=all(o.status == DONE and o.checks_passed for o in outcomes))
    write_outputs(out, doc)
    return doc
