"""The FMU sets of a build: the four blocks as native FMI 2.0, native FMI 3.0 and pythonfmu FMUs.

:func:`write_fmu_sets` writes, below a build's output folder (docs/design.md §10):

    fmus/*.fmu          native C FMUs, FMI 2.0 co-simulation (:mod:`.native_fmu`) — the SSP file's set
    fmus/fmi3/*.fmu     native C FMUs, FMI 3.0 co-simulation
    fmus-python/*.fmu   pythonfmu FMUs (:mod:`.fmu_export`): the Python flavour and the oracle

each with GustGenerator (at the ROM's stations), GustROM, FlightDynamics6DOF and CoupledGustROM
from the same model files and start values. Without a C compiler the native sets are skipped and
:class:`FmuSets` says why; without the ``cross`` extra the native FMUs hold the Linux binary only.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from . import fmu_export, native_fmu

#: Folder of each set below OUT, by flavour name ("native" is FMI 2.0).
FOLDERS = {"native": "fmus", "fmi3": "fmus/fmi3", "python": "fmus-python"}
BLOCK_NAMES = ("CoupledGustROM", "FlightDynamics6DOF", "GustGenerator", "GustROM")


@dataclass(frozen=True)
class BlockData:
    """What the four FMUs are made of: the two ROM model files and the start values of the others."""

    coupled_model: Path                      # OUT/rom/rom_combined.npz
    aero_model: Path                         # OUT/rom/rom_aero.npz
    n_stations: int
    gust_generator: Mapping[str, float]      # airspeed, altitude, direction, station.x[i]
    flight_dynamics: Mapping[str, float]     # mass, inertia, trim, added mass, the stations' parameters
    stations: tuple[tuple[str, str], ...] = ()   # monitoring stations (name, axes kind) of FlightDynamics6DOF


@dataclass
class FmuSets:
    """What :func:`write_fmu_sets` wrote: the files (relative to OUT), the platforms of each native set."""

    files: list[str] = field(default_factory=list)
    native_skipped: str | None = None               # the reason, or None when the native sets were written
    platforms: dict[str, list[str]] = field(default_factory=dict)          # flavour -> binaries/ folders
    skipped_platforms: dict[str, list[str]] = field(default_factory=dict)  # flavour -> folders left out


def write_fmu_sets(out: Path, data: BlockData, progress: Callable[[str], None] = lambda _: None) -> FmuSets:
    """The three sets (module docstring) below ``out``; ``progress`` receives each set's name."""
    out = Path(out)
    sets = FmuSets()
    progress("pythonfmu")
    sets.files += _relative(out, write_python_set(out / FOLDERS["python"], data))
    for flavour, version in (("native", 2), ("fmi3", 3)):
        progress(f"native FMI {version}.0")
        try:
            written = write_native_set(out / FOLDERS[flavour], data, version)
        except native_fmu.NoCompilerError as exc:
            sets.native_skipped = str(exc)
            return sets
        sets.files += _relative(out, written)
        sets.skipped_platforms[flavour] = native_fmu.skipped_platforms(version)
        sets.platforms[flavour] = [native_fmu.PLATFORM_FOLDER[version]] + [
            t.folder for t in native_fmu.CROSS_TARGETS[version] if t.folder not in sets.skipped_platforms[flavour]]
    return sets


def write_python_set(folder: Path, data: BlockData) -> list[Path]:
    """The pythonfmu FMUs of the four blocks in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    return [fmu_export.build_coupled_rom(folder, data.coupled_model),
            fmu_export.build_gust_rom(folder, data.aero_model),
            fmu_export.build_gust_generator(folder, n_stations=data.n_stations, start_values=data.gust_generator),
            fmu_export.build_flight_dynamics(folder, start_values=data.flight_dynamics, stations=data.stations)]


def write_native_set(folder: Path, data: BlockData, fmi_version: int) -> list[Path]:
    """The native FMUs of the four blocks for FMI ``fmi_version`` in ``folder`` (NoCompilerError without cc)."""
    return [native_fmu.build_native_coupled_rom(folder, data.coupled_model, fmi_version),
            native_fmu.build_native_gust_rom(folder, data.aero_model, fmi_version),
            native_fmu.build_native_gust_generator(folder, data.n_stations, data.gust_generator, fmi_version),
            native_fmu.build_native_flight_dynamics(folder, data.flight_dynamics, fmi_version, data.stations)]


def _relative(out: Path, paths: list[Path]) -> list[str]:
    return [p.relative_to(out).as_posix() for p in paths]


__all__ = ["FOLDERS", "BLOCK_NAMES", "BlockData", "FmuSets", "write_fmu_sets", "write_python_set",
           "write_native_set"]
