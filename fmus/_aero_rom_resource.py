"""The aerodynamic-ROM resource of the GustROM FMU: layout, checks, canonical bytes, dependencies.

Packed inside the FMU under a unique module name (``<slave module>__aero_rom_resource``) by
:func:`builder.fmu_export.build_fmu` and imported by :mod:`builder.fmu_export` at build time,
so it imports only the standard library and numpy (no scipy, no ``builder``). The matrix
exponential and the zero-order-hold discretisation are those of :mod:`fmus._rom_resource`.

The model (:class:`builder.aero_rom.AeroReducedModel`)::

    dz/dt = A z + B_motion a + B g,     f = C z + D_motion a + D g + D_rate g_dot,

a = (motion.dV[1..3], motion.omega[1..3]) (m/s, rad/s), g / g_dot the gust velocity and rate at
the n_g stations, f = (aero.F[1..3], aero.M[1..3]) (N, N.m). The resource is an ``.npz`` with
the float arrays of :data:`MATRIX_KEYS` and the string ``direction``; it is always read with
``np.load(..., allow_pickle=False)`` and checked by :func:`check_aero_rom`.
"""
from __future__ import annotations

import io
import zipfile
from typing import Any, Mapping, Optional, Sequence

import numpy as np

#: Float arrays of the resource (``builder.aero_rom.AeroReducedModel`` fields).
MATRIX_KEYS = ("A", "B_motion", "B", "C", "D_motion", "D", "D_rate", "added_mass", "station_x")
#: String arrays of the resource.
STRING_KEYS = ("direction",)
#: Resource file name inside ``resources/``.
RESOURCE_NAME = "gust_rom.npz"
#: Fixed zip date of the canonical resource (reproducible bytes).
ZIP_DATE = (1980, 1, 1, 0, 0, 0)

#: Motion inputs (FlightDynamics6DOF outputs): (name, unit, description).
MOTION_INPUTS: tuple[tuple[str, str, str], ...] = (
    *((f"motion.dV[{i}]", "m/s", f"perturbation of the body-axis relative air velocity, body axis {i} "
       "(FlightDynamics6DOF output)") for i in (1, 2, 3)),
    *((f"motion.omega[{i}]", "rad/s", f"body rate {c} (FlightDynamics6DOF output)")
      for i, c in ((1, "p"), (2, "q"), (3, "r"))),
)
#: Load outputs (FlightDynamics6DOF inputs): (name, unit, description).
OUTPUTS: tuple[tuple[str, str, str], ...] = (
    *((f"aero.F[{i}]", "N", f"perturbation aerodynamic force along body axis {i}, about the CG "
       "(without the apparent-mass term)") for i in (1, 2, 3)),
    *((f"aero.M[{i}]", "N.m", f"perturbation aerodynamic moment about body axis {i} through the CG "
       "(without the apparent-mass term)") for i in (1, 2, 3)),
)
MOTION_NAMES = tuple(m[0] for m in MOTION_INPUTS)
OUTPUT_NAMES = tuple(o[0] for o in OUTPUTS)

#: gust direction -> (velocity input base name, rate input base name, axis text)
INPUT_BASES = {"vertical": ("gust.w", "gust.w_dot", "body z, down: an up-gust is negative"),
               "lateral": ("gust.v", "gust.v_dot", "body y, right")}


class AeroRomResourceError(ValueError):
    """The aerodynamic-ROM resource is missing, damaged or inconsistent; the message says why."""


def added_mass_unit(i: int, j: int) -> str:
    """SI unit of entry (i, j) (0-based) of the 6x6 added-mass matrix."""
    return ("kg" if j < 3 else "kg.m") if i < 3 else ("kg.m" if j < 3 else "kg.m2")


def gust_input_names(direction: str, n_g: int) -> tuple[list[str], list[str]]:
    """(velocity names, rate names) of the gust inputs, e.g. ``gust.w[1..n_g]``, ``gust.w_dot[...]``."""
    if direction not in INPUT_BASES:
        raise AeroRomResourceError(f"direction must be one of {sorted(INPUT_BASES)}, got {direction!r}")
    base, rate, _ = INPUT_BASES[direction]
    return ([f"{base}[{i}]" for i in range(1, n_g + 1)], [f"{rate}[{i}]" for i in range(1, n_g + 1)])


def load_npz(source: Any) -> dict[str, Any]:
    """Read an aero-ROM npz (path or file object) with ``allow_pickle=False``; raise AeroRomResourceError."""
    try:
        with np.load(source, allow_pickle=False) as data:
            missing = [k for k in MATRIX_KEYS + STRING_KEYS if k not in data.files]
            if missing:
                raise AeroRomResourceError(f"aero ROM resource lacks the arrays {missing}")
            out: dict[str, Any] = {}
            for k in MATRIX_KEYS:
                arr = data[k]
                if arr.dtype.kind not in "fiu":
                    raise AeroRomResourceError(f"aero ROM array '{k}' has dtype {arr.dtype}, expected real numbers")
                out[k] = np.array(arr, dtype=np.float64, order="C")
            for k in STRING_KEYS:
                arr = data[k]
                if arr.dtype.kind != "U":
                    raise AeroRomResourceError(f"aero ROM array '{k}' has dtype {arr.dtype}, expected a string")
                out[k] = arr
    except AeroRomResourceError:
        raise
    except Exception as exc:  # BadZipFile, ValueError (pickled objects), OSError, CRC errors ...
        raise AeroRomResourceError(f"cannot read the aero ROM resource: {type(exc).__name__}: {exc}") from None
    return out


def check_aero_rom(rom: Mapping[str, Any], n_stations: Optional[int] = None,
                   station_x: Optional[Sequence[float]] = None, direction: Optional[str] = None,
                   order: Optional[int] = None) -> dict[str, Any]:
    """Check the arrays of an aero ROM; return them normalised (float64 arrays, direction as str).

    Checks: A square r x r (r >= 1), B_motion r x 6, B r x n_g, C 6 x r, D_motion 6 x 6,
    D and D_rate 6 x n_g, added_mass 6 x 6, station_x (n_g,), every number finite, direction
    known, and (when given) n_g == ``n_stations``, station_x, direction and r equal to those
    registered in the FMU.
    """
    a = np.asarray(rom["A"])
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] < 1:
        raise AeroRomResourceError(f"aero ROM matrix 'A' must be square r x r, got shape {a.shape}")
    r = a.shape[0]
    sx = np.asarray(rom["station_x"])
    if sx.ndim != 1 or sx.size < 1:
        raise AeroRomResourceError(f"aero ROM station_x must be a vector (n_g,), got shape {sx.shape}")
    n_g = sx.size
    expected = {"A": (r, r), "B_motion": (r, 6), "B": (r, n_g), "C": (6, r), "D_motion": (6, 6),
                "D": (6, n_g), "D_rate": (6, n_g), "added_mass": (6, 6), "station_x": (n_g,)}
    for key, shape in expected.items():
        got = np.shape(rom[key])
        if got != shape:
            raise AeroRomResourceError(f"aero ROM array '{key}' has shape {got}, expected {shape} "
                                       f"(r = {r}, n_g = {n_g})")
    for key in MATRIX_KEYS:
        arr = np.asarray(rom[key], dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise AeroRomResourceError(f"aero ROM array '{key}' has a non-finite entry at "
                                       f"{tuple(int(i) for i in bad)}")
    rom_direction = str(np.asarray(rom["direction"]).reshape(-1)[0]) if np.size(rom["direction"]) else ""
    if rom_direction not in INPUT_BASES:
        raise AeroRomResourceError(f"aero ROM direction must be one of {sorted(INPUT_BASES)}, got {rom_direction!r}")
    if direction is not None and rom_direction != direction:
        raise AeroRomResourceError(f"aero ROM direction {rom_direction!r} differs from the FMU's {direction!r}")
    if n_stations is not None and n_g != int(n_stations):
        raise AeroRomResourceError(f"aero ROM has {n_g} gust stations, the FMU registers {int(n_stations)}")
    if order is not None and r != int(order):
        raise AeroRomResourceError(f"aero ROM has order {r}, the build recorded {int(order)}")
    if station_x is not None:
        ref = np.asarray(station_x, dtype=np.float64)
        if ref.shape != sx.shape or not np.array_equal(ref, sx.astype(np.float64)):
            raise AeroRomResourceError("aero ROM station_x differ from the station positions registered in the FMU")
    return {**{k: np.array(rom[k], dtype=np.float64, order="C") for k in MATRIX_KEYS},
            "direction": rom_direction}


def canonical_npz(rom: Mapping[str, Any]) -> bytes:
    """Bytes of a canonical npz of a checked aero ROM: fixed key order, float64, fixed zip dates."""
    arrays = {k: np.ascontiguousarray(rom[k], dtype=np.float64) for k in MATRIX_KEYS}
    arrays["direction"] = np.array(str(rom["direction"]))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        for key in MATRIX_KEYS + STRING_KEYS:
            item = io.BytesIO()
            np.lib.format.write_array(item, arrays[key], allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = 0o644 << 16
            zf.writestr(info, item.getvalue(), compresslevel=9)
    return buffer.getvalue()


def direct_dependencies(rom: Mapping[str, Any]) -> dict[str, list[str]]:
    """FMU output name -> inputs it depends on directly (nonzero entries of D_motion, D and D_rate)."""
    d_m, d, d_rate = (np.asarray(rom[k]) for k in ("D_motion", "D", "D_rate"))
    w, w_dot = gust_input_names(str(rom["direction"]), d.shape[1])
    deps = {}
    for k, name in enumerate(OUTPUT_NAMES):
        deps[name] = ([MOTION_NAMES[j] for j in np.flatnonzero(d_m[k] != 0.0)]
                      + [w[j] for j in np.flatnonzero(d[k] != 0.0)]
                      + [w_dot[j] for j in np.flatnonzero(d_rate[k] != 0.0)])
    return deps


__all__ = ["MATRIX_KEYS", "STRING_KEYS", "RESOURCE_NAME", "MOTION_INPUTS", "OUTPUTS", "MOTION_NAMES",
           "OUTPUT_NAMES", "INPUT_BASES", "AeroRomResourceError", "added_mass_unit", "gust_input_names",
           "load_npz", "check_aero_rom", "canonical_npz", "direct_dependencies"]
