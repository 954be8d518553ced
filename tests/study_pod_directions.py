"""Study (not a test; `python tests/study_pod_directions.py`, about 3 min): the POD basis of a ROM taking the
vertical and the lateral gust, one SVD of both directions' snapshots ("combined") against one SVD per direction
("per-direction"), truncated at the same relative singular-value tolerance (each direction's relative to its own
largest value), on the coarse aircraft: ROM order and the worst peak error / NRMSE over the vertical and the
lateral '1-cos' gusts H = 9, 58, 107 m (4 s, the gated loads and the station loads of the build's cases).
Prints one JSON line per (tolerance, basis); README "Lateral gusts" quotes the table."""
from __future__ import annotations

import json

import numpy as np
import scipy.linalg as la

from gustrom.builder.fom.coupled import assemble
from gustrom.builder.pipeline.cases import COMPARED_BY_DIRECTION, compare, gust_case, rom_gust_inputs, rom_trace, \
    station_quantities
from gustrom.builder.reduction.gust_stations import gust_stations
from gustrom.builder.reduction.identification import identify
from gustrom.builder.reduction.pod import PODBasis, gust_snapshots, snapshot_frequencies
from gustrom.builder.reduction.rom import build_rom

BOTH = ("vertical", "lateral")
CASES = [(d, H) for d in BOTH for H in (9.0, 58.0, 107.0)]
TOLERANCES = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6, 1e-8, 1e-13)
T_END, DT = 4.0, 0.002


def main() -> None:
    fom = assemble("default", "coarse")
    idn = identify(fom)
    k = snapshot_frequencies()
    real = {}
    for d in BOTH:
        s = gust_snapshots(fom, k, "coupled", d)
        real[d] = np.hstack([s.real, s.imag])
    per = {d: la.svd(r, full_matrices=False)[:2] for d, r in real.items()}
    joint = la.svd(np.hstack([real[d] for d in BOTH]), full_matrices=False)[:2]
    st, N = gust_stations(fom)
    refs = {}
    for tol in TOLERANCES:
        u, s = joint
        bases = {"combined": u[:, s > tol * s[0]],
                 "per-direction": la.qr(np.hstack([per[d][0][:, per[d][1] > tol * per[d][1][0]] for d in BOTH]),
                                        mode="economic")[0]}
        for name, V in bases.items():
            rom = build_rom(fom, "combined", idn, PODBasis(V, np.ones(V.shape[1]), k, 0), N, st, BOTH)
            worst = dict.fromkeys(BOTH, 0.0)
            for d, H in CASES:
                if (d, H) not in refs:
                    refs[d, H] = gust_case(fom, {"combined": rom}, H, T_END, DT, direction=d).reference
                ref = refs[d, H]
                g, gd = rom_gust_inputs(fom, rom, H, d, 1e-4 * fom.speed, ref.time)
                rows = compare(f"{d} H={H:g}", ref, rom_trace(rom, ref.time, g, gd), name,
                               COMPARED_BY_DIRECTION[d] + station_quantities(fom.station_signals, ref))
                worst[d] = max(worst[d], max(max(r["peak_rel_error"], r["nrmse"]) for r in rows))
            print(json.dumps({"tolerance": tol, "basis": name, "pod_modes": V.shape[1], "order": rom.order,
                              **{f"worst_{d}": worst[d] for d in BOTH}}), flush=True)


if __name__ == "__main__":
    main()
