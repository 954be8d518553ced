"""The native FMI 2.0 FMUs of all four blocks in a C host without Python (tests/native_host.c, loading the binary
as Dymola or libcosim do): several instances of each FMU in one process, in interleaved order, give the outputs of
the fmpy run bit for bit; 100 instantiate/step/FMU-state/reset/free cycles of each FMU under valgrind without a
leak or an error."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from fmu_driver import max_rel_error
from native_support import NativeFmus, NativeRom, NativeValueBlock, compile_host

H, N = 0.01, 40


@pytest.fixture(scope="module")
def roms(native_roms, tmp_path_factory):
    """The native FMUs of the four blocks (ROMs of random models; a GustGenerator whose gust reaches its
    stations within the run; FlightDynamics6DOF with its default aircraft and two massless monitoring stations)."""
    made: dict[str, NativeFmus] = dict(native_roms)
    made["gust_generator"] = NativeValueBlock("gust_generator", tmp_path_factory.mktemp("host_gust"),
                                              {"t_start": 0.05}, 3, python=False)
    made["flight_dynamics"] = NativeValueBlock("flight_dynamics", tmp_path_factory.mktemp("host_flight"), python=False,
                                               load_stations=(("wing_root", "local"), ("fin", "body")))
    yield made
    for r in (made["gust_generator"], made["flight_dynamics"]):
        r.close_all()


def _inputs(rom: NativeFmus, seed: int) -> np.ndarray:
    """Random inputs of the run (loads of a realistic size for FlightDynamics6DOF)."""
    scale = 1e5 if rom.kind == "flight_dynamics" else 1.0
    return scale * rom.random_inputs(N, seed)


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return compile_host(tmp_path_factory.mktemp("host"))


def _library(rom: NativeRom) -> str:
    return str(next((rom.fmi[2].unz / "binaries" / "linux64").glob("*.so")))


def _vrs(rom: NativeRom, names: list[str]) -> str:
    vr = {v.name: v.valueReference for v in rom.fmi[2].md.modelVariables}
    return f"{len(names)} " + " ".join(str(vr[n]) for n in names)


def _instance(rom: NativeRom, k: int, key: str) -> str:
    return f"inst {k} {key} {key}{k} {rom.fmi[2].md.guid} {(rom.fmi[2].unz / 'resources').as_uri()}"


def test_instances_of_all_four_fmus_in_a_c_host_equal_the_fmpy_run(roms, host) -> None:
    plan = [("coupled", 1), ("aero", 2), ("gust_generator", 0), ("flight_dynamics", 3), ("coupled", 4),
            ("flight_dynamics", 5), ("aero", 6), ("gust_generator", 0)]      # id -> (block, input seed)
    inputs = [_inputs(roms[kind], seed) for kind, seed in plan]
    lines = [f"lib {kind} {_library(rom)}" for kind, rom in roms.items()]
    lines += [_instance(roms[kind], k, kind) + f"\ninit {k} 0" for k, (kind, _) in enumerate(plan)]
    t = 0.0
    for n in range(N):
        for k, (kind, _) in enumerate(plan):
            rom = roms[kind]
            lines.append(f"set {k} {_vrs(rom, rom.inputs)} " + " ".join(repr(float(x)) for x in inputs[k][n]))
            lines.append(f"get {k} {_vrs(rom, rom.outputs)}")
            lines.append(f"step {k} {t!r} {H!r}")
        t += H
    lines += ["maps"] + [f"free {k}" for k in range(len(plan))]
    result = subprocess.run([str(host)], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    out = result.stdout.splitlines()
    assert [x for x in out if x.split()[0] in ("status", "log")] == []
    assert "maps 0" in out                                              # no libpython in the host's process
    assert [x for x in out if x.startswith("inst")] == [f"inst {k} ok" for k in range(len(plan))]
    for k, (kind, _) in enumerate(plan):
        rom = roms[kind]
        y_host = np.array([[float(x) for x in line.split()[2:]] for line in out if line.startswith(f"y {k} ")])
        drv = rom.started(2)
        np.testing.assert_array_equal(y_host, drv.run(rom.inputs, rom.outputs, inputs[k], H))
        if isinstance(rom, NativeRom):
            assert max_rel_error(y_host, rom.reference(inputs[k], H)) < 1e-9
    gust = np.array([[float(x) for x in line.split()[2:]] for line in out if line.startswith("y 2 ")])
    assert np.max(np.abs(gust)) > 1.0                                  # the gust arrived


def _under_valgrind(host, lines: list[str]) -> list[str]:
    """The host's output lines for the commands ``lines`` under valgrind, which found no error and no leak."""
    result = subprocess.run(["valgrind", "--error-exitcode=1", "--leak-check=full", str(host)],
                            input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr
    assert "definitely lost" not in result.stderr or "definitely lost: 0 bytes" in result.stderr
    return result.stdout.splitlines()


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_100_instantiate_free_cycles_of_each_of_the_four_fmus_under_valgrind(roms, host) -> None:
    lines = [f"lib {kind} {_library(rom)}" for kind, rom in roms.items()]
    for kind, rom in roms.items():
        lines.append(f"cycles {kind} 100 {rom.fmi[2].md.guid} {(rom.fmi[2].unz / 'resources').as_uri()} "
                     f"{_vrs(rom, rom.inputs)} {_vrs(rom, rom.outputs)}")
    out = _under_valgrind(host, lines)
    assert out.count("cycles 100 done") == 4
    assert [x for x in out if x.startswith(("cycle ", "status"))] == []
    assert len([x for x in out if x.startswith("log wrong 3")]) == 400   # the wrong GUID, refused each time


def test_a_failed_instantiation_in_the_host_is_null_not_a_crash(roms, host, tmp_path) -> None:
    rom = roms["coupled"]
    broken = rom.copy(2, tmp_path / "broken")
    (broken / "resources" / "gustrom.bin").write_bytes(b"GUSTROM\x1a" + b"\0" * 64)
    lines = [f"lib c {_library(rom)}",
             f"inst 0 c a {rom.fmi[2].md.guid} {(broken / 'resources').as_uri()}",
             f"inst 1 c b {rom.fmi[2].md.guid} file:///nonexistent",
             f"inst 2 c c {rom.fmi[2].md.guid} {(rom.fmi[2].unz / 'resources').as_uri()}", "init 2 0", "free 2"]
    result = subprocess.run([str(host)], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert ["inst 0 null", "inst 1 null", "inst 2 ok"] == [x for x in result.stdout.splitlines() if x.startswith("inst")]
    assert "container version 0" in result.stdout and "no such file or directory" in result.stdout


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_turbulence_gust_generator_cycles_under_valgrind(host, tmp_path) -> None:
    """The GustGenerator in turbulence mode owns a table of the frozen field (malloc'd when it is prepared): 20
    instantiate/step/FMU-state/reset/free cycles without a memory error or leak, reset equal bit for bit."""
    block = NativeValueBlock("gust_generator", tmp_path, {"shape": 2, "t_start": 0.0, "components": 300}, 5,
                             python=False)
    lines = [f"lib turbulence {_library(block)}",
             f"cycles turbulence 20 {block.fmi[2].md.guid} {(block.fmi[2].unz / 'resources').as_uri()} "
             f"{_vrs(block, block.inputs)} {_vrs(block, block.outputs)}"]
    out = _under_valgrind(host, lines)
    assert out.count("cycles 20 done") == 1 and [x for x in out if x.startswith(("cycle ", "status"))] == []
    block.close_all()
