"""Native C FMUs of the four blocks, FMI 2.0 and FMI 3.0 co-simulation (docs/design.md §8.10).

:func:`build_native_coupled_rom` and :func:`build_native_gust_rom` write ``CoupledGustROM.fmu`` /
``GustROM.fmu`` from a checked :class:`LinearModel` file, :func:`build_native_gust_generator` and
:func:`build_native_flight_dynamics` write ``GustGenerator.fmu`` / ``FlightDynamics6DOF.fmu``
from a build's start values, for FMI 2.0 (``binaries/linux64``; with the cross-compiler also
``win64`` and ``darwin64``) or FMI 3.0 (``binaries/x86_64-linux``; also ``x86_64-windows``,
``x86_64-darwin`` and ``aarch64-darwin``). The FMU holds

* ``modelDescription.xml`` with the variable names, value references, types, units, causalities,
  variabilities, start values and output dependencies of the pythonfmu FMUs (:mod:`.fmu_export`;
  the ROMs' dependencies are the model's feedthrough); FMI 3.0 adds the independent variable
  ``time`` (value reference 0) and keeps the scalar structured names (``gust.w[3]``), so both
  versions connect alike;
* ``resources/gustrom.bin``: the block's data in the container of ``fmus/native/gustrom_runtime.h``
  (magic, version, block id, payload, SHA-256) — for a ROM the model (dimensions, little-endian
  float64 arrays, :func:`resource_bytes`), for the GustGenerator and FlightDynamics6DOF the start
  values of their parameters and inputs (``fmus/native/gustrom_values.h``,
  :func:`values_resource_bytes`), the same numbers as the model description's start values; the
  GUID / instantiationToken is derived from its SHA-256 (:func:`instantiation_token`), so the C
  code refuses a damaged or replaced resource;
* ``sources/``: the C99 sources of ``gustrom.fmus/native`` the binary is compiled from (FMI 2.0
  ``<SourceFiles>``, FMI 3.0 ``sources/buildDescription.xml`` with the compiler options);
* the Linux binary, compiled here with the machine's C compiler (:data:`COMPILE_FLAGS`: no debug
  information, no build id), and, with the ``cross`` extra (the ``ziglang`` package), the Windows
  and macOS binaries of :data:`CROSS_TARGETS` compiled with ``zig cc``; equal inputs (and the same
  compilers) give byte-identical FMUs.

Without a C compiler the builders raise :class:`NoCompilerError` (a caller may skip the native set);
without ``ziglang`` the FMU holds the Linux binary only and :func:`skipped_platforms` names the rest.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.resources
import platform
import struct
import subprocess
import sys
import tempfile
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence
from xml.etree import ElementTree as ET

import numpy as np

from gustrom.core.block_variables import (GUST_GENERATOR_STATIONS, BlockVariable, flight_dynamics_variables,
                                          gust_generator_variables, with_start_values)
from gustrom.core.linear_model import LinearModel, ModelFileError
from gustrom.core.signals import (AERO_ROM_SIGNALS, GAF_UNIT, INITIAL_PARAMETERS, MOTION_INPUTS, MOTION_RATES,
                                  SIGNALS, Signal, added_mass_parameter, aero_rom_variables, coupled_rom_variables,
                                  gust_directions, gust_inputs, station_parameter, station_signals, stations_of)

from .fmi_common import (SI_UNITS, FmuExportError, UnitExponents, c_compiler, deterministic_zip, serialise_xml,
                         unit_definitions, zig_cc)
from .modal_form import modal_form

RESOURCE_FILE = "gustrom.bin"          # GR_RESOURCE_FILE
CONTAINER_VERSION = 1                  # GR_CONTAINER_VERSION
_MAGIC = b"GUSTROM\x1a"
#: bit of each gust direction in the payload's direction field (1 gust.w, 2 gust.v, 3 both: w first)
_DIRECTION_BITS = {"vertical": 1, "lateral": 2}
LOG_CATEGORY = "logStatusError"        # GR_LOG_CATEGORY
FMI_VERSIONS = (2, 3)
PLATFORM_FOLDER = {2: "linux64", 3: "x86_64-linux"}
#: Compiler flags of the shipped binary (also written to FMI 3.0's buildDescription.xml).
COMPILE_FLAGS = ("-std=c99", "-O3", "-fPIC", "-fvisibility=hidden", "-g0", "-Wall", "-Wextra")
LINK_FLAGS = ("-shared", "-Wl,--build-id=none")
#: Flags of the cross-compiled binaries: those of COMPILE_FLAGS without fused multiply-adds (which aarch64
#: has), so that every platform rounds as x86-64 does; -s: no symbol table, no PDB. Zig's PE files carry a
#: content hash, not a time, as their time stamp.
CROSS_COMPILE_FLAGS = (*COMPILE_FLAGS, "-ffp-contract=off")
CROSS_LINK_FLAGS = ("-shared", "-s")
_CORE_SOURCES = ("gustrom_runtime.c", "gustrom_blocks.c", "gustrom_linear_rom.c", "gustrom_values.c",
                 "gustrom_gust_generator.c", "gustrom_turbulence.c", "gustrom_flight_dynamics.c", "gustrom_stations.c",
                 "gustrom_linalg.c", "gustrom_sha256.c")
_CORE_HEADERS = ("gustrom_block.h", "gustrom_runtime.h", "gustrom_values.h", "gustrom_turbulence.h", "gustrom_stations.h",
                 "gustrom_linalg.h", "gustrom_sha256.h")
#: Monitoring-station table entries (gustrom_stations.h): uint32 axes kind, then the NUL-padded name.
STATION_ENTRY, STATION_NAME = 32, 28
_STATION_AXES = {"body": 0, "local": 1}
MAX_STATIONS = 250                     # gustrom_values.c / gustrom_gust_generator.c
_API = {2: ("gustrom_fmi2.c", ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")),
        3: ("gustrom_fmi3.c", ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"))}


@dataclass(frozen=True)
class CrossTarget:
    """A platform cross-compiled with ``zig cc``: its folder in ``binaries/``, zig target and file suffix."""

    folder: str
    zig_target: str
    suffix: str


#: The platforms beside Linux, by FMI version (FMI 2.0 names darwin64 for x86_64 only); macOS 11 or newer.
CROSS_TARGETS: dict[int, tuple[CrossTarget, ...]] = {
    2: (CrossTarget("win64", "x86_64-windows-gnu", ".dll"), CrossTarget("darwin64", "x86_64-macos.11.0", ".dylib")),
    3: (CrossTarget("x86_64-windows", "x86_64-windows-gnu", ".dll"),
        CrossTarget("x86_64-darwin", "x86_64-macos.11.0", ".dylib"),
        CrossTarget("aarch64-darwin", "aarch64-macos.11.0", ".dylib")),
}


class NativeBuildError(FmuExportError):
    """The native FMU cannot be built here (compiler failure, unsupported platform)."""


class NoCompilerError(NativeBuildError):
    """No C compiler (cc, gcc or clang) on PATH."""


@dataclass(frozen=True)
class Block:
    """One block: its id in the resource container, FMU name, description and, for a ROM, its extra matrix."""

    block_id: int
    model_identifier: str
    description: str
    extra: Optional[str] = None   # ROMs: "initial_map" (r x 6) or "added_mass" (6 x 6)


BLOCKS: dict[str, Block] = {
    "coupled": Block(1, "CoupledGustROM", "Native C build of the monolithic gust ROM (paper Eq. 13, rate hold): gust "
                     "velocities and rates at the ROM stations in; motion, body loads, CL, Cm, load factor, GAFs out",
                     "initial_map"),
    "aero": Block(2, "GustROM", "Native C build of the split system's aerodynamic gust ROM (rate hold): motion and "
                  "gust at the ROM stations in; aero.F, aero.M, CL, Cm and GAFs out, without apparent mass",
                  "added_mass"),
    "gust_generator": Block(3, "GustGenerator", "Native C build of the CS-25.341(a) '1-cos' discrete gust or the "
                            "CS-25.341(b) von Karman turbulence at the ROM gust stations (body axes, SI)"),
    "flight_dynamics": Block(4, "FlightDynamics6DOF", "Native C build of the nonlinear 6-DOF rigid-body flight "
                             "dynamics with thrust, gravity, trim loads and apparent mass"),
}
ROM_BLOCKS = ("coupled", "aero")


@dataclass(frozen=True)
class Variable:
    """One scalar FMU variable; its value reference is its 1-based position (FMI 3.0: after time)."""

    vr: int
    signal: Signal
    causality: str
    variability: str
    start: Optional[float]
    type: str = "Real"        # "Real", "Integer" or "Boolean"


# ---------------------------------------------------------------------------------------------
# model, resource and token
# ---------------------------------------------------------------------------------------------
def direction_bits(direction: str) -> int:
    """The payload's direction field of a ROM taking the gust directions ``direction`` (model info)."""
    return sum(_DIRECTION_BITS[d] for d in gust_directions(direction))


def block_signals(block: str, direction: str, n_stations: int, stations: Sequence[tuple[str, str]] = ()
                  ) -> tuple[tuple[Signal, ...], tuple[Signal, ...], list[tuple[str, Signal]]]:
    """(inputs u, rate inputs, [(FMU output name, model output signal)]) of a ROM block with the loads of the
    monitoring ``stations`` (name, axes kind)."""
    values, rates = gust_inputs(direction, n_stations)
    if block == "coupled":
        signals = {**SIGNALS, **{s.name: s for s in station_signals(stations)}}
        return values, rates, [(fmu, signals[name]) for name, fmu in coupled_rom_variables(stations).items()]
    names = aero_rom_variables(stations)
    outputs = AERO_ROM_SIGNALS + station_signals(stations, aerodynamic_only=True)
    return MOTION_INPUTS + values, MOTION_RATES + rates, [(names[s.name], s) for s in outputs]


def station_table(stations: Sequence[tuple[str, str]]) -> bytes:
    """The station table of a payload (gustrom_stations.h) for ``stations`` (name, axes kind)."""
    out = b""
    for name, axes in stations:
        raw = name.encode("ascii")
        if len(raw) > STATION_NAME - 4:
            raise FmuExportError(f"monitoring station {name!r}: names of at most {STATION_NAME - 4} characters")
        out += struct.pack("<I", _STATION_AXES[axes]) + raw.ljust(STATION_NAME, b"\0")
    return out


def model_stations(model: LinearModel) -> tuple[tuple[str, str], ...]:
    """The monitoring stations whose loads a model outputs (:func:`gustrom.core.signals.stations_of`)."""
    return stations_of(model.output_names)


def load_block_model(block: str, model_file: Path) -> LinearModel:
    """The checked model of ``block`` in ``model_file`` with the block's outputs, its monitoring-station loads
    included, in the FMU's order; FmuExportError saying why it does not fit."""
    try:
        model = LinearModel.load(model_file)
        if "station_x" not in model.extras or "direction" not in model.info:
            raise ModelFileError(f"{Path(model_file).name}: the model has no gust stations (extra 'station_x', "
                                 "info 'direction')")
        ns, extra = model.extras["station_x"].size, BLOCKS[block].extra
        inputs, rates, outputs = block_signals(block, model.info["direction"], ns, model_stations(model))
        model = model.select_outputs([s.name for _, s in outputs])
        model.require([s.name for s in inputs], [s.name for s in rates], [s.name for _, s in outputs],
                      extras={"station_x": (ns,), extra: (model.order, 6) if block == "coupled" else (6, 6)})
    except (ModelFileError, ValueError) as exc:
        raise FmuExportError(str(exc)) from None
    return model


def _container(block: str, payload: bytes) -> bytes:
    """The resource container of ``fmus/native/gustrom_runtime.h`` around a block's payload."""
    data = _MAGIC + struct.pack("<IIQ", CONTAINER_VERSION, BLOCKS[block].block_id, len(payload)) + payload
    return data + hashlib.sha256(data).digest()


def resource_bytes(block: str, model: LinearModel) -> bytes:
    """The container of ``fmus/native/gustrom_runtime.h`` with the payload of ``gustrom_linear_rom.c``: the
    model's modal form (:func:`.modal_form.modal_form`)."""
    ns = model.extras["station_x"].size
    mf = modal_form(model)
    nb = len(mf.block_sizes)
    stations = model_stations(model)
    head = struct.pack("<8I", model.order, len(model.inputs), len(model.outputs), ns,
                       direction_bits(model.info["direction"]), nb, mf.rank, len(stations))
    sizes = struct.pack(f"<{nb + nb % 2}I", *mf.block_sizes, *([0] * (nb % 2)))
    extra = model.extras[BLOCKS[block].extra]
    arrays = (*mf.blocks(), mf.q, mf.r, mf.c, mf.d_xi, mf.d_rate, mf.b_rate, model.extras["station_x"],
              mf.t_inv @ extra if block == "coupled" else extra)
    payload = head + sizes + b"".join(np.ascontiguousarray(a, dtype="<f8").tobytes() for a in arrays)
    return _container(block, payload + station_table(stations))


def values_resource_bytes(block: str, variables: Sequence[Variable], n_stations: int,
                          stations: Sequence[tuple[str, str]] = ()) -> bytes:
    """The container with the payload of ``fmus/native/gustrom_values.h``: the start values of the parameters
    and inputs of a GustGenerator (``n_stations``) or FlightDynamics6DOF (0 gust stations, the monitoring
    ``stations``)."""
    starts = [float(v.start) for v in variables if v.causality in ("parameter", "input")]
    payload = struct.pack(f"<4I{len(starts)}d", n_stations, len(variables), len(starts), len(stations), *starts)
    return _container(block, payload + station_table(stations))


def instantiation_token(resource: bytes, fmi_version: int) -> str:
    """GUID / instantiationToken of an FMU with this resource (the derivation of gustrom_runtime.h)."""
    text = f"gustrom-native-fmu-{CONTAINER_VERSION} fmi{fmi_version} {hashlib.sha256(resource[:-32]).hexdigest()}"
    return "{" + str(uuid.UUID(bytes=hashlib.sha256(text.encode("ascii")).digest()[:16], version=5)) + "}"


def block_variables(block: str, model: LinearModel) -> list[Variable]:
    """The FMU variables of ROM ``block`` for ``model`` in value-reference order (gustrom_linear_rom.c)."""
    station_x = model.extras["station_x"]
    inputs, rates, outputs = block_signals(block, model.info["direction"], station_x.size, model_stations(model))
    rows: list[tuple[Signal, str, str, Optional[float]]] = [
        (station_parameter(i, float(x)), "calculatedParameter", "fixed", None) for i, x in enumerate(station_x)]
    if block == "coupled":
        rows += [(p, "parameter", "fixed", 0.0) for p in INITIAL_PARAMETERS]
    else:
        rows += [(added_mass_parameter(i, j), "calculatedParameter", "fixed", None) for i in range(6) for j in range(6)]
    rows += [(s, "input", "continuous", 0.0) for s in (*inputs, *rates)]
    rows += [(Signal(name, s.unit, s.description), "output", "continuous", None) for name, s in outputs]
    return [Variable(k + 1, *row) for k, row in enumerate(rows)]


def value_block_variables(rows: Sequence[BlockVariable]) -> tuple[list[Variable], dict[int, list[int]]]:
    """The FMU variables of a GustGenerator or FlightDynamics6DOF table (gustrom.core.block_variables) and the
    output dependencies (output vr -> input vrs); parameters are fixed, inputs and outputs continuous."""
    variables = [Variable(k + 1, v.signal, v.causality, "fixed" if v.causality == "parameter" else "continuous",
                          v.start, v.type) for k, v in enumerate(rows)]
    vr = {v.signal.name: v.vr for v in variables}
    deps = {vr[v.signal.name]: sorted(vr[d] for d in v.depends_on) for v in rows if v.causality == "output"}
    return variables, deps


# ---------------------------------------------------------------------------------------------
# sources and binary
# ---------------------------------------------------------------------------------------------
def native_sources(fmi_version: int) -> dict[str, bytes]:
    """File name -> bytes of the C sources and headers of an FMI ``fmi_version`` FMU, in one folder (the
    standard's headers come from ``native/third_party``)."""
    api, headers = _API[fmi_version]
    folder = importlib.resources.files("gustrom.fmus").joinpath("native")
    own = {name: folder.joinpath(name).read_bytes() for name in (api, *_CORE_SOURCES, *_CORE_HEADERS)}
    return {**own, **{name: folder.joinpath("third_party", name).read_bytes() for name in headers}}


def c_files(sources: Sequence[str]) -> list[str]:
    """The files to compile, in the order the builders list them."""
    return [name for name in sources if name.endswith(".c")]


def compile_library(sources: dict[str, bytes]) -> bytes:
    """The shared library of ``sources`` built with :data:`COMPILE_FLAGS` (NoCompilerError, NativeBuildError)."""
    compiler = c_compiler()
    if compiler is None:
        raise NoCompilerError("no C compiler (cc, gcc or clang) on PATH: the native FMUs cannot be built")
    if not (sys.platform.startswith("linux") and platform.machine() == "x86_64"):
        raise NativeBuildError(f"native FMUs are built on x86_64 Linux only, not {sys.platform} {platform.machine()}")
    return _compile((compiler, *COMPILE_FLAGS, *LINK_FLAGS), "fmu.so", tuple(sources.items()))


def cross_compile_libraries(sources: dict[str, bytes], fmi_version: int, identifier: str) -> dict[str, bytes]:
    """``binaries/<folder>/<identifier><suffix>`` -> the library of every :data:`CROSS_TARGETS` platform of
    ``fmi_version``, or {} without ``zig cc`` (NativeBuildError if a compilation fails). The file name is part of
    the binary (the PE export table's DLL name, the Mach-O install name and code signature)."""
    zig = zig_cc()
    if zig is None:
        return {}
    libraries = {}
    for target in CROSS_TARGETS[fmi_version]:
        name = identifier + target.suffix
        command = (*zig, "-target", target.zig_target, *CROSS_COMPILE_FLAGS, *CROSS_LINK_FLAGS)
        libraries[f"binaries/{target.folder}/{name}"] = _compile(command, name, tuple(sources.items()))
    return libraries


def skipped_platforms(fmi_version: int) -> list[str]:
    """The ``binaries/`` folders of :data:`CROSS_TARGETS` that the FMUs built here leave out: all of them
    without the ``ziglang`` package (``pip install "gustrom[cross]"``), else none."""
    return [] if zig_cc() is not None else [target.folder for target in CROSS_TARGETS[fmi_version]]


@functools.lru_cache(maxsize=32)
def _compile(command: tuple[str, ...], output: str, sources: tuple[tuple[str, bytes], ...]) -> bytes:
    """The file ``output`` that ``command -o output <the C files> -lm`` writes in a folder holding ``sources``."""
    with tempfile.TemporaryDirectory(prefix="gustrom_native_") as tmp:
        for name, data in sources:
            (Path(tmp) / name).write_bytes(data)
        cmd = [*command, "-o", output, *c_files([n for n, _ in sources]), "-lm"]
        result = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        if result.returncode != 0:
            raise NativeBuildError(f"compiling the native FMU failed ({' '.join(cmd)}):\n{result.stderr}")
        return (Path(tmp) / output).read_bytes()


# ---------------------------------------------------------------------------------------------
# modelDescription.xml and buildDescription.xml
# ---------------------------------------------------------------------------------------------
def _header(fmi_version: int, block: Block, token: str) -> ET.Element:
    return ET.Element("fmiModelDescription", {
        "fmiVersion": f"{fmi_version}.0", "modelName": block.model_identifier,
        ("guid" if fmi_version == 2 else "instantiationToken"): token, "description": block.description,
        "author": "gustrom", "generationTool": "gustrom.builder.export.native_fmu",
        "variableNamingConvention": "structured"})


def _units(root: ET.Element, variables: Sequence[Variable], extra: Sequence[str] = ()) -> None:
    known: dict[str, UnitExponents] = {**SI_UNITS, GAF_UNIT: None}
    root.append(unit_definitions([v.signal.unit for v in variables if v.type == "Real"] + list(extra), known))
    logs = ET.SubElement(root, "LogCategories")
    ET.SubElement(logs, "Category", name=LOG_CATEGORY,
                  description="the reason of every error status (always reported)")


def _dependencies(model: LinearModel, variables: Sequence[Variable]) -> dict[int, list[int]]:
    """Output vr -> the vr of the inputs it depends on directly (the model's feedthrough)."""
    vr = {v.signal.name: v.vr for v in variables}
    outputs = [v for v in variables if v.causality == "output"]
    return {out.vr: sorted(vr[d] for d in deps) for out, deps in zip(outputs, model.feedthrough().values())}


_TYPE_ELEMENT = {2: {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"},
                 3: {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}}


def _start_text(v: Variable) -> str:
    if v.type == "Boolean":
        return "true" if v.start else "false"
    return str(int(v.start)) if v.type == "Integer" else f"{v.start:.17g}"


def model_description(fmi_version: int, block_name: str, variables: Sequence[Variable], deps: dict[int, list[int]],
                      token: str, sources: Sequence[str]) -> bytes:
    """modelDescription.xml of the native FMU of ``block_name`` (FMI 2.0 or 3.0) with ``variables`` and the
    output dependencies ``deps`` (output vr -> input vrs)."""
    block = BLOCKS[block_name]
    root = _header(fmi_version, block, token)
    caps = {"modelIdentifier": block.model_identifier, "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true", "canBeInstantiatedOnlyOncePerProcess": "false",
            "maxOutputDerivativeOrder": "0"}
    if fmi_version == 2:
        cs = ET.SubElement(root, "CoSimulation", {**caps, "canInterpolateInputs": "false",
                                                 "canRunAsynchronuously": "false",
                                                 "canNotUseMemoryManagementFunctions": "true",
                                                 "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
                                                 "providesDirectionalDerivative": "false"})
        files = ET.SubElement(cs, "SourceFiles")
        for name in c_files(sources):
            ET.SubElement(files, "File", name=name)
        _units(root, variables)
    else:
        ET.SubElement(root, "CoSimulation", {**caps, "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
                                             "hasEventMode": "false", "providesIntermediateUpdate": "false"})
        _units(root, variables, ["s"])
    node = ET.SubElement(root, "ModelVariables")
    if fmi_version == 3:
        ET.SubElement(node, "Float64", name="time", valueReference="0", causality="independent",
                      variability="continuous", unit="s", description="simulation time")
    for v in variables:
        attrs = {"name": v.signal.name, "valueReference": str(v.vr), "description": v.signal.description,
                 "causality": v.causality, "variability": v.variability}
        typed = {**({"unit": v.signal.unit} if v.type == "Real" else {}),
                 **({} if v.start is None else {"start": _start_text(v)})}
        element = _TYPE_ELEMENT[fmi_version][v.type]
        if fmi_version == 2:
            ET.SubElement(ET.SubElement(node, "ScalarVariable", attrs), element, typed)
        else:
            ET.SubElement(node, element, {**attrs, **typed})
    structure = ET.SubElement(root, "ModelStructure")
    initial = [v.vr for v in variables if v.causality in ("output", "calculatedParameter")]
    if fmi_version == 2:   # indices into ModelVariables, equal to the value references
        outputs = ET.SubElement(structure, "Outputs")
        for vr, d in deps.items():
            ET.SubElement(outputs, "Unknown", index=str(vr), dependencies=" ".join(map(str, d)))
        unknowns = ET.SubElement(structure, "InitialUnknowns")
        for vr in initial:
            ET.SubElement(unknowns, "Unknown", index=str(vr))
    else:
        for vr, d in deps.items():
            ET.SubElement(structure, "Output", valueReference=str(vr), dependencies=" ".join(map(str, d)))
        for vr in initial:
            ET.SubElement(structure, "InitialUnknown", valueReference=str(vr))
    return serialise_xml(root)


def build_description(block_name: str, sources: Sequence[str]) -> bytes:
    """FMI 3.0 sources/buildDescription.xml: the C files and the compiler options of the shipped binary."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=BLOCKS[block_name].model_identifier,
                           description="shared library: compile the C files together with -shared and link libm")
    files = ET.SubElement(config, "SourceFileSet", language="C99", compilerOptions=" ".join(COMPILE_FLAGS))
    for name in c_files(sources):
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(config, "Library", name="m", description="the C math library")
    return serialise_xml(root)


# ---------------------------------------------------------------------------------------------
# the FMUs
# ---------------------------------------------------------------------------------------------
def _check_version(fmi_version: int) -> None:
    if fmi_version not in FMI_VERSIONS:
        raise FmuExportError(f"fmi_version must be 2 or 3, got {fmi_version!r}")


def build_native_fmu(block: str, out_dir: Path, model_file: Path, fmi_version: int = 2) -> Path:
    """``<modelIdentifier>.fmu`` of ROM ``block`` ("coupled" or "aero") for FMI ``fmi_version`` in ``out_dir``."""
    if block not in ROM_BLOCKS or fmi_version not in FMI_VERSIONS:
        raise FmuExportError(f"block must be one of {sorted(ROM_BLOCKS)} and fmi_version 2 or 3, got {block!r}, "
                             f"{fmi_version!r}")
    model = load_block_model(block, model_file)
    variables = block_variables(block, model)
    return _write_fmu(block, out_dir, fmi_version, resource_bytes(block, model), variables,
                      _dependencies(model, variables))


def _write_fmu(block: str, out_dir: Path, fmi_version: int, resource: bytes, variables: Sequence[Variable],
               deps: dict[int, list[int]]) -> Path:
    """Write ``<modelIdentifier>.fmu`` of ``block`` with this resource, variables and dependencies."""
    token = instantiation_token(resource, fmi_version)
    sources = native_sources(fmi_version)
    identifier = BLOCKS[block].model_identifier
    entries = {f"binaries/{PLATFORM_FOLDER[fmi_version]}/{identifier}.so": compile_library(sources),
               **cross_compile_libraries(sources, fmi_version, identifier),
               "modelDescription.xml": model_description(fmi_version, block, variables, deps, token, list(sources)),
               f"resources/{RESOURCE_FILE}": resource,
               **{f"sources/{name}": data for name, data in sources.items()}}
    if fmi_version == 3:
        entries["sources/buildDescription.xml"] = build_description(block, list(sources))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{identifier}.fmu"
    tmp = target.with_suffix(".fmu.tmp")
    tmp.write_bytes(deterministic_zip(entries))
    tmp.replace(target)
    return target


def build_native_coupled_rom(out_dir: Path, model_file: Path, fmi_version: int = 2) -> Path:
    """Native ``CoupledGustROM.fmu`` from the build's combined-ROM model file (``OUT/rom/rom_combined.npz``)."""
    return build_native_fmu("coupled", out_dir, model_file, fmi_version)


def build_native_gust_rom(out_dir: Path, model_file: Path, fmi_version: int = 2) -> Path:
    """Native ``GustROM.fmu`` from the build's aerodynamic-ROM model file (``OUT/rom/rom_aero.npz``)."""
    return build_native_fmu("aero", out_dir, model_file, fmi_version)


def _build_value_block(block: str, out_dir: Path, rows: Sequence[BlockVariable], start_values: Optional[Mapping],
                       n_stations: int, fmi_version: int, stations: Sequence[tuple[str, str]] = ()) -> Path:
    """A GustGenerator / FlightDynamics6DOF FMU of the variable table ``rows`` with the build's start values."""
    _check_version(fmi_version)
    try:
        rows = with_start_values(tuple(rows), start_values)
    except ValueError as exc:
        raise FmuExportError(f"{BLOCKS[block].model_identifier}: {exc}") from None
    variables, deps = value_block_variables(rows)
    return _write_fmu(block, out_dir, fmi_version, values_resource_bytes(block, variables, n_stations, stations),
                      variables, deps)


def build_native_gust_generator(out_dir: Path, n_stations: int = GUST_GENERATOR_STATIONS,
                                start_values: Optional[Mapping[str, Any]] = None, fmi_version: int = 2) -> Path:
    """Native ``GustGenerator.fmu`` with ``n_stations`` gust stations: the variables and start values of the
    pythonfmu FMU of :func:`.fmu_export.build_gust_generator` with the same arguments."""
    if not (isinstance(n_stations, (int, np.integer)) and 1 <= n_stations <= MAX_STATIONS):
        raise FmuExportError(f"n_stations must be an integer in 1..{MAX_STATIONS}, got {n_stations!r}")
    return _build_value_block("gust_generator", out_dir, gust_generator_variables(int(n_stations)), start_values,
                              int(n_stations), fmi_version)


def build_native_flight_dynamics(out_dir: Path, start_values: Optional[Mapping[str, Any]] = None,
                                 fmi_version: int = 2, stations: Sequence[tuple[str, str]] = ()) -> Path:
    """Native ``FlightDynamics6DOF.fmu``: the variables and start values of the pythonfmu FMU of
    :func:`.fmu_export.build_flight_dynamics` with the same start values (e.g. the aircraft's mass and trim) and
    monitoring ``stations`` (name, axes kind)."""
    stations = tuple((str(n), str(a)) for n, a in stations)
    return _build_value_block("flight_dynamics", out_dir, flight_dynamics_variables(stations), start_values, 0,
                              fmi_version, stations)


__all__ = ["BLOCKS", "CROSS_TARGETS", "NativeBuildError", "NoCompilerError", "build_native_coupled_rom",
           "build_native_fmu", "build_native_flight_dynamics", "build_native_gust_generator", "build_native_gust_rom",
           "instantiation_token", "resource_bytes", "skipped_platforms", "values_resource_bytes"]
