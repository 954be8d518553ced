"""Benchmark of `gustrom campaign`: the same campaign on one worker and on several, wall time and per-point cost.

    python -m gustrom.harness.benchmark_campaign SCRATCH [--points 4] [--workers 1 2] [--preset coarse] [--json]

SCRATCH is a new folder (refused if it exists). The campaign is ``--points`` flight points of the
default aircraft (Mach 0.80–0.85 at 9–11 km, :func:`campaign_text`), each a build without FMUs and
a 20-gradient sweep; it runs once per ``--workers`` count into its own folder, one after the other,
so that the runs see the same machine. Prints per run: wall seconds, the mean task seconds per
point, the speed-up against the first run and the parallel efficiency. README "Loads campaign"
says what N points cost on W workers from these numbers.
"""
from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

from gustrom.builder.pipeline.campaign import run_campaign
from gustrom.builder.pipeline.campaign_document import DONE
from gustrom.core.errors import InputError


def campaign_text(points: int, preset: str) -> str:
    """A campaign of ``points`` flight points (Mach and altitude spread over 0.80–0.85 and 9–11 km)."""
    lines = [f'preset = "{preset}"', "[build]", "nonlinear = false", "[sweep]", "h_count = 20"]
    for k, (m, h) in enumerate(zip(np.linspace(0.80, 0.85, points), np.linspace(9000.0, 11000.0, points))):
        lines += ["[[flight_point]]", f'name = "p{k + 1}"', f"mach = {m:.4f}", f"altitude = {h:.1f}"]
    return "\n".join(lines) + "\n"


def measure(scratch: Path, points: int = 4, workers: tuple[int, ...] = (1, 2), preset: str = "coarse") -> dict:
    """Wall and per-point seconds of the campaign for each worker count."""
    scratch = Path(scratch)
    if scratch.exists():
        raise InputError(f"{scratch} exists: give a new folder for the benchmark's campaigns")
    scratch.mkdir()
    path = scratch / "campaign.toml"
    path.write_text(campaign_text(points, preset))
    runs = []
    for w in workers:
        doc = run_campaign(path, scratch / f"workers_{w}", workers=w)
        failed = [p.name for p in doc.points if p.status != DONE]
        if failed:
            raise RuntimeError(f"benchmark points failed: {failed}")
        runs.append({"workers": w, "wall_s": doc.timing.wall_s, "point_s": doc.timing.point_seconds,
                     "mean_point_s": statistics.mean(doc.timing.point_seconds)})
    for r in runs:
        r["speedup"] = runs[0]["wall_s"] / r["wall_s"]
        r["efficiency"] = r["speedup"] * runs[0]["workers"] / r["workers"]
    return {"points": points, "preset": preset, "runs": runs}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scratch", type=Path)
    p.add_argument("--points", type=int, default=4)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--preset", default="coarse")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    r = measure(args.scratch, args.points, tuple(args.workers), args.preset)
    if args.json:
        print(json.dumps(r, indent=2))
        return
    print(f"{r['points']} points, preset {r['preset']} (build without FMUs + 20-gradient sweep each)")
    print(f"{'workers':>7s} {'wall [s]':>9s} {'task per point [s]':>19s} {'speed-up':>9s} {'efficiency':>11s}")
    for run in r["runs"]:
        print(f"{run['workers']:7d} {run['wall_s']:9.1f} {run['mean_point_s']:19.1f} {run['speedup']:9.2f} "
              f"{run['efficiency']:11.2f}")


if __name__ == "__main__":
    main()
