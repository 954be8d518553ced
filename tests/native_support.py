"""Native FMUs for the tests: the native FMI 2.0 and FMI 3.0 FMUs of a block (a ROM of a LinearModel, a
GustGenerator or FlightDynamics6DOF of start values) with the pythonfmu FMU of the same arguments, per-output
errors, and the helpers of the strict tests (a failing call, raw instantiation)."""
from __future__ import annotations

import copy
import hashlib
import shutil
import struct
import subprocess
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback
from fmu_driver import _KEEP_ALIVE, NativeDriver, fails, fmi2_callbacks, random_model, rate_hold_reference  # noqa: F401 (fails: re-exported)

from gustrom.builder.export import fmu_export, native_fmu
from gustrom.core.linear_model import LinearModel
from gustrom.core.signals import (AERO_ROM_SIGNALS, MOTION_INPUTS, MOTION_RATES, TRACE_SIGNALS, gust_inputs,
                                  station_signals)

NG = 3
STATIONS = np.array([8.0, -1.5, -12.0])
#: Two monitoring stations, one of each kind of axes, whose loads the ROMs of :func:`small_model` output.
LOAD_STATIONS = (("wing_root", "local"), ("fin", "body"))
W, WD = gust_inputs("vertical", NG)
NATIVE_DIR = Path(__file__).resolve().parents[1] / "fmus" / "native"
HOST_SOURCE = Path(__file__).with_name("native_host.c")


def small_model(kind: str, seed: int = 3, direction: str = "vertical") -> LinearModel:
    """A random stable model of a ROM block taking the gust ``direction`` (e.g. "vertical+lateral") at the
    stations, with the loads of :data:`LOAD_STATIONS` (CoupledGustROM: non-zero initial map; GustROM: B' = 0 and
    an output without feedthrough, as in test_fmu_rom_common)."""
    rng = np.random.default_rng(seed + 100)
    w, wd = gust_inputs(direction, NG)
    if kind == "coupled":
        return random_model(w, wd, TRACE_SIGNALS + station_signals(LOAD_STATIONS), 6, seed, {"station_x": STATIONS,
                            "initial_map": rng.standard_normal((6, 6))}, {"direction": direction})
    quiet = [k for k, s in enumerate(AERO_ROM_SIGNALS) if s.name == "Mz"]
    outputs = AERO_ROM_SIGNALS + station_signals(LOAD_STATIONS, aerodynamic_only=True)
    return random_model(MOTION_INPUTS + w, MOTION_RATES + wd, outputs, 5, seed,
                        {"station_x": STATIONS, "added_mass": rng.standard_normal((6, 6))}, {"direction": direction},
                        quiet, b_rate_scale=0.0)


@dataclass
class Extracted:
    """A built FMU, its extracted folder and model description."""

    fmu: Path
    unz: Path
    md: object


def extract(fmu: Path, dest: Path) -> Extracted:
    fmpy.extract(str(fmu), str(dest))
    return Extracted(fmu, dest, fmpy.read_model_description(str(fmu)))


class NativeFmus:
    """The native FMUs (``fmi[2]``, ``fmi[3]``) of one block and, if built, its pythonfmu FMU (``python``)."""

    def __init__(self, kind: str, root: Path, build_native, build_python=None) -> None:
        """``build_native(out_dir, fmi_version)`` and ``build_python(out_dir)`` write the FMUs."""
        self.kind = kind
        self.fmi = {v: extract(build_native(root / f"fmi{v}", v), root / f"unz{v}") for v in (2, 3)}
        if build_python is not None:
            self.python = extract(build_python(root / "python"), root / "unz_python")
        md = self.fmi[2].md
        self.inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.units = [v.unit for v in md.modelVariables if v.causality == "output"]
        self.open: list[NativeDriver] = []

    def driver(self, version: int, unz: Path | None = None, md=None) -> NativeDriver:
        """A new instance of the native FMU (or of a copy at ``unz``), freed by :meth:`close_all`."""
        drv = NativeDriver(unz or self.fmi[version].unz, md or self.fmi[version].md)
        self.open.append(drv)
        return drv

    def started(self, version: int, start: dict | None = None) -> NativeDriver:
        drv = self.driver(version)
        drv.init(start)
        return drv

    def close_all(self) -> None:
        while self.open:
            self.open.pop().fmu.freeInstance()

    def random_inputs(self, n: int, seed: int) -> np.ndarray:
        return np.random.default_rng(seed).standard_normal((n, len(self.inputs)))

    def copy(self, version: int, dest: Path) -> Path:
        """A copy of the extracted native FMU to tamper with."""
        shutil.copytree(self.fmi[version].unz, dest)
        return dest


class NativeRom(NativeFmus):
    """The native FMUs and the pythonfmu FMU of a ROM block ("coupled" or "aero") of one model."""

    def __init__(self, kind: str, root: Path, model: LinearModel | None = None, python: bool = True) -> None:
        self.model = model if model is not None else small_model(kind)
        self.file = self.model.save(root / f"{kind}.npz")
        build = fmu_export.build_coupled_rom if kind == "coupled" else fmu_export.build_gust_rom
        super().__init__(kind, root, lambda out, v: native_fmu.build_native_fmu(kind, out, self.file, v),
                         (lambda out: build(out, self.file)) if python else None)

    def reference(self, v: np.ndarray, h: float) -> np.ndarray:
        """The rate-hold outputs of the model as the FMUs publish it (a build's ROM also outputs station loads)."""
        model = native_fmu.load_block_model(self.kind, self.file)
        m = len(model.inputs)
        return rate_hold_reference(model, v[:, :m], v[:, m:], h)


class NativeValueBlock(NativeFmus):
    """The native FMUs and the pythonfmu FMU of a GustGenerator ("gust_generator", ``n_stations``) or a
    FlightDynamics6DOF ("flight_dynamics", with the monitoring ``load_stations``) built with ``start_values``."""

    def __init__(self, kind: str, root: Path, start_values: dict | None = None, n_stations: int = 3,
                 python: bool = True, load_stations: tuple[tuple[str, str], ...] = ()) -> None:
        gust = kind == "gust_generator"

        def native(out: Path, version: int) -> Path:
            if gust:
                return native_fmu.build_native_gust_generator(out, n_stations, start_values, version)
            return native_fmu.build_native_flight_dynamics(out, start_values, version, load_stations)

        def py(out: Path) -> Path:
            if gust:
                return fmu_export.build_gust_generator(out, n_stations=n_stations, start_values=start_values)
            return fmu_export.build_flight_dynamics(out, start_values=start_values, stations=load_stations)

        super().__init__(kind, root, native, py if python else None)
        self.start_values = dict(start_values or {})


def per_output_errors(y: np.ndarray, ref: np.ndarray, units: list[str]) -> np.ndarray:
    """max |y - ref| of every output over max |ref| of that output, or, for an output the case leaves at
    round-off level (below 1e-9 of the largest output of its unit: the lateral outputs of a symmetric gust),
    over max |ref| of the largest output of its unit; 0 where y equals ref."""
    scale = np.max(np.abs(ref), axis=0)
    unit_scale = np.array([max(scale[j] for j, u in enumerate(units) if u == units[k]) for k in range(len(units))])
    diff = np.max(np.abs(y - ref), axis=0)
    denominator = np.where(scale > 1e-9 * unit_scale, scale, unit_scale)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(diff == 0.0, 0.0, diff / denominator)


# ---------------------------------------------------------------------------------------------
# strict FMI behaviour
# ---------------------------------------------------------------------------------------------
def rewrite_payload(resource: bytes, change) -> bytes:
    """The resource with its payload changed by ``change`` (bytearray -> bytearray) and a consistent header and
    SHA-256."""
    body = bytearray(resource[:-32])
    payload = change(bytearray(body[24:]))
    body = body[:16] + struct.pack("<Q", len(payload)) + payload
    return bytes(body) + hashlib.sha256(body).digest()


def refused_resource(fmus: NativeFmus, version: int, dest: Path, data: bytes | None, consistent: bool,
                     text: str) -> None:
    """A copy of the FMU at ``dest`` with its resource replaced by ``data`` (None: deleted) does not instantiate and
    logs one message containing ``text``; ``consistent``: the host uses the token of ``data``, as if the whole FMU
    had been rewritten with it."""
    copy_dir = fmus.copy(version, dest)
    target = copy_dir / "resources" / native_fmu.RESOURCE_FILE
    target.unlink() if data is None else target.write_bytes(data)
    md = copy.copy(fmus.fmi[version].md)
    if consistent:
        md.guid = native_fmu.instantiation_token(data, version)
    messages: list = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        NativeDriver(copy_dir, md, messages)
    assert len(messages) == 1 and text in messages[0][1], (text, messages)


def enter(drv: NativeDriver) -> None:
    """setupExperiment (FMI 2) and enterInitializationMode at t = 0."""
    if drv.version == 2:
        drv.fmu.setupExperiment(startTime=0.0)
        drv.fmu.enterInitializationMode()
    else:
        drv.fmu.enterInitializationMode(startTime=0.0)


def set_real(drv: NativeDriver, vrs: list[int], values: list[float]) -> None:
    (drv.fmu.setReal if drv.version == 2 else drv.fmu.setFloat64)(vrs, values)


def get_real(drv: NativeDriver, vrs: list[int]) -> list[float]:
    return (drv.fmu.getReal if drv.version == 2 else drv.fmu.getFloat64)(vrs)


class Raw:
    """The FMU's library loaded by fmpy without an instance, to call instantiate with any arguments."""

    def __init__(self, fmus: NativeFmus, version: int) -> None:
        fmu = fmus.fmi[version]
        self.version, self.guid, self.messages = version, fmu.md.guid.encode(), []
        args = dict(guid=fmu.md.guid, unzipDirectory=str(fmu.unz), modelIdentifier=fmu.md.coSimulation.modelIdentifier)
        if version == 2:
            self.fmu = FMU2Slave(**args)
            self.callbacks = fmi2_callbacks(self.messages, "raw", "")
        else:
            self.fmu = FMU3Slave(**args)
            self.callback = fmi3LogMessageCallback(lambda env, status, cat, msg: self.messages.append((status,
                                                                                                       msg.decode())))
            _KEEP_ALIVE.append(self.callback)

    def instantiate(self, location, guid: bytes | None | str = "own", name: bytes = b"raw", kind: int = 1):
        guid = self.guid if guid == "own" else guid
        if self.version == 2:
            return self.fmu.fmi2Instantiate(name, kind, guid, location, byref(self.callbacks), 0, 0)
        if kind == 0:
            return self.fmu.fmi3InstantiateModelExchange(name, guid, location, False, False, None, self.callback)
        return self.fmu.fmi3InstantiateCoSimulation(name, guid, location, False, False, False, False, None, 0, None,
                                                    self.callback, fmi3IntermediateUpdateCallback())

    def refused(self, text: str, location, **kwargs) -> None:
        before = len(self.messages)
        assert self.instantiate(location, **kwargs) is None
        assert len(self.messages) == before + 1 and text in self.messages[-1][1], self.messages[before:]

    def free(self, component) -> None:
        (self.fmu.fmi2FreeInstance if self.version == 2 else self.fmu.fmi3FreeInstance)(component)


def compile_host(dest: Path) -> Path:
    """The C host of tests/native_host.c (no Python in its process), warnings as errors."""
    exe = dest / "native_host"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(NATIVE_DIR / "third_party"),
                    "-o", str(exe), str(HOST_SOURCE), "-ldl"], check=True, capture_output=True, text=True)
    return exe
