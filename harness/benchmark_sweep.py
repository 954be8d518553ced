"""Benchmark of `gustrom sweep`: the whole ROM sweep against one FOM gust run, in one process.

    python -m gustrom.harness.benchmark_sweep OUT [--H-count N] [--repeat 3] [--json]

OUT is a `gustrom build` folder (read only). Each repeat times the ROM sweep — every gradient,
direction and sense, extremes and envelope (:func:`gustrom.builder.pipeline.sweep.rom_sweep`) —
and then one linear FOM run of the same length through the design gust at the middle spot-check
gradient; the two alternate so that both see the same machine load, and both run on one BLAS thread
(README, sweep cost: OpenBLAS threads on a busy machine slow the FOM run several times over). Prints the
median of each and their ratio (the issue's target: below 1).
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from gustrom.builder.fom.time_domain import simulate_fom
from gustrom.builder.pipeline.cases import fom_gust
from gustrom.builder.pipeline.sweep import DEFAULT_H_COUNT, FIRST_SENSE_SIGN, prepare, rom_sweep, spot_gradients
from gustrom.core.gust import UP_GUST_SIGN


def measure(out: Path, count: int = DEFAULT_H_COUNT, repeat: int = 3) -> dict:
    """Median wall seconds of the ROM sweep and of one FOM gust run, and their ratio."""
    s = prepare(out, count)
    h = spot_gradients(s.grads)[1]
    u = float(s.velocities[list(s.grads).index(h)])
    d = s.directions[0]
    gust = fom_gust(s.fom, h, FIRST_SENSE_SIGN[d] * u / UP_GUST_SIGN)
    rom, fom = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        rom_sweep(s)
        rom.append(time.perf_counter() - t)
        with threadpool_limits(limits=1, user_api="blas"):
            t = time.perf_counter()
            simulate_fom(s.fom, float(s.time_s[-1]), float(s.time_s[1] - s.time_s[0]), gust=gust, direction=d)
            fom.append(time.perf_counter() - t)
    rom_s, fom_s = statistics.median(rom), statistics.median(fom)
    return {"build": str(out), "gradients": int(s.grads.size), "directions": s.directions,
            "rom_runs": 2 * len(s.directions) * int(s.grads.size), "t_end_s": float(s.time_s[-1]),
            "repeat": repeat, "rom_sweep_s": rom_s, "fom_gust_run_s": fom_s, "ratio": rom_s / fom_s,
            "rom_sweep_all_s": rom, "fom_gust_run_all_s": fom}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--H-count", dest="h_count", type=int, default=DEFAULT_H_COUNT, metavar="N")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    r = measure(args.out, args.h_count, args.repeat)
    if args.json:
        print(json.dumps(r, indent=2))
        return
    print(f"{r['rom_runs']} ROM runs ({r['gradients']} gradients, {', '.join(r['directions'])}, both senses, "
          f"{r['t_end_s']:g} s each): median {r['rom_sweep_s']:.3f} s; one FOM gust run: median "
          f"{r['fom_gust_run_s']:.3f} s (of {r['repeat']}); sweep/FOM run = {r['ratio']:.3f}")


if __name__ == "__main__":
    main()
