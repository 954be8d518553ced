"""Native ROM FMUs (FMI 2.0 and 3.0, fmus/native): model descriptions like the pythonfmu FMUs', outputs equal to
the pythonfmu FMU's and to an independent SciPy reference to 1e-9 (random models and the real coarse-aircraft ROMs,
constant and variable steps, initial parameters), FMI 3.0 equal to FMI 2.0 bit for bit, sources that rebuild the
shipped binary, a binary with only FMI exports and no writable globals, reproducible and checked exports.
The strict FMI behaviour is in test_native_fmu_strict, the C host and valgrind in test_native_fmu_host."""
from __future__ import annotations

import shlex
import subprocess
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu
from fmu_driver import Pool, max_rel_error, van_loan
from native_support import NativeRom, per_output_errors, small_model

from gustrom.builder.export import native_fmu
from gustrom.builder.export.fmi_common import FmuExportError
from gustrom.builder.pipeline.cases import station_gust
from gustrom.builder.reduction.aero_rom import build_aero_rom
from gustrom.builder.reduction.gust_stations import gust_stations
from gustrom.builder.reduction.identification import identify
from gustrom.builder.reduction.pod import pod
from gustrom.builder.reduction.rom import build_rom

POOL = Pool()
TOOLCHAIN_DATA = {"__dso_handle", "__TMC_END__", "completed.0"}   # crtstuff's, not ours


@pytest.fixture(autouse=True)
def _free_python_instances():
    yield
    POOL.free_all()


@pytest.fixture(scope="module", params=["coupled", "aero"])
def rom(request, tmp_path_factory):
    r = NativeRom(request.param, tmp_path_factory.mktemp(f"native_{request.param}"))
    yield r
    r.close_all()


def python_run(rom: NativeRom, v: np.ndarray, steps, start: dict | None = None) -> np.ndarray:
    """The pythonfmu FMU of the same model: set v[n] at t_n, read the outputs, step by steps[n]."""
    drv = POOL.open_fmu(rom.python.unz, rom.python.md)
    drv.init(start)
    steps = np.broadcast_to(steps, (len(v),))
    vr_in, vr_out = [drv.vr[n] for n in rom.inputs], [drv.vr[n] for n in rom.outputs]
    y, t = np.empty((len(v), len(rom.outputs))), 0.0
    for n in range(len(v)):
        drv.fmu.setReal(vr_in, list(v[n]))
        y[n] = drv.fmu.getReal(vr_out)
        drv.fmu.doStep(t, float(steps[n]))
        t += float(steps[n])
    POOL.close(drv)
    return y


def native_run(rom: NativeRom, version: int, v: np.ndarray, steps, start: dict | None = None) -> np.ndarray:
    drv = rom.started(version, start)
    y = drv.run(rom.inputs, rom.outputs, v, steps)
    assert drv.errors() == []
    return y


# ---------------------------------------------------------------------------------------------
# model description
# ---------------------------------------------------------------------------------------------
def _variables(md) -> list[tuple]:
    return [(v.name, v.valueReference, v.causality, v.variability, v.unit, v.description,
             None if v.start is None else float(v.start)) for v in md.modelVariables if v.causality != "independent"]


def _structure(md) -> tuple:
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    units = {u.name: None if u.baseUnit is None else tuple(getattr(u.baseUnit, k) for k in
                                                           ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor"))
             for u in md.unitDefinitions}
    return deps, sorted(u.variable.name for u in md.initialUnknowns), units


@pytest.mark.parametrize("version", [2, 3])
def test_model_description_validates_and_matches_the_pythonfmu_fmu(rom, version) -> None:
    fmu = rom.fmi[version]
    assert validate_fmu(str(fmu.fmu)) == []
    assert _variables(fmu.md) == _variables(rom.python.md)
    deps, initial, units = _structure(fmu.md)
    py_deps, py_initial, py_units = _structure(rom.python.md)
    assert deps == py_deps and initial == py_initial
    assert {k: v for k, v in units.items() if k != "s"} == py_units and units["N/kg^0.5"] is None
    resource = (fmu.unz / "resources" / native_fmu.RESOURCE_FILE).read_bytes()
    assert fmu.md.guid == native_fmu.instantiation_token(resource, version)
    cs = fmu.md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    if version == 3:
        time = fmu.md.modelVariables[0]
        assert (time.name, time.valueReference, time.causality) == ("time", 0, "independent")
    if rom.kind == "aero":                      # D = D' = 0: no feedthrough
        assert deps["aero.M[3]"] == []


# ---------------------------------------------------------------------------------------------
# numbers
# ---------------------------------------------------------------------------------------------
def assert_flavours_agree(rom: NativeRom, seed: int, h: float = 0.02, n: int = 200) -> None:
    """Random inputs: native FMI 2.0 within 1e-9 of the pythonfmu FMU and of the SciPy reference, FMI 3.0 equal to
    FMI 2.0 bit for bit."""
    v = rom.random_inputs(n, seed)
    y2, y3 = native_run(rom, 2, v, h), native_run(rom, 3, v, h)
    assert max_rel_error(y2, python_run(rom, v, h)) < 1e-9
    assert max_rel_error(y2, rom.reference(v, h)) < 1e-9
    np.testing.assert_array_equal(y3, y2)


def test_outputs_match_pythonfmu_and_the_reference_and_fmi3_equals_fmi2(rom) -> None:
    assert_flavours_agree(rom, 7)


def test_variable_step_sizes_beyond_the_cache(rom) -> None:
    """20 distinct step sizes (more than the 16 cached) in a shuffled order, against van_loan step by step."""
    steps = np.random.default_rng(5).permutation(np.tile(0.004 + 0.0013 * np.arange(20), 3))
    v = rom.random_inputs(len(steps), 11)
    y2, y3 = native_run(rom, 2, v, steps), native_run(rom, 3, v, steps)
    m, model = len(rom.model.inputs), rom.model
    xi, ref = np.zeros(model.order), np.empty_like(y2)
    for k, (h, vk) in enumerate(zip(steps, v)):
        ref[k] = model.C @ xi + (model.D + model.C @ model.B_rate) @ vk[:m] + model.D_rate @ vk[m:]
        phi, gam0, gam1 = van_loan(model, h)
        xi = phi @ xi + gam0 @ vk[:m] + gam1 @ (h * vk[m:])
    assert max_rel_error(y2, ref) < 1e-9
    assert max_rel_error(y2, python_run(rom, v, steps)) < 1e-9
    np.testing.assert_array_equal(y3, y2)


def test_step_sizes_of_a_masters_time_differences_share_one_discretisation(rom) -> None:
    """libcosim passes h = t_{n+1} - t_n of its double time points (n h_ns / 1e9), which takes several values in
    the last bits: each is the step 2 ms within 4 eps (|t| + h), so the run equals the constant-step one."""
    n = 1500
    steps = np.diff(np.arange(n + 1) * 2_000_000 / 1e9)
    assert len(set(steps.tolist())) > 4                 # distinct in the last bits
    v = rom.random_inputs(n, 13)
    np.testing.assert_array_equal(native_run(rom, 2, v, steps), native_run(rom, 2, v, 0.002))


def test_initial_and_calculated_parameters(rom) -> None:
    model, drv = rom.model, rom.started(2)
    stations = drv.get([f"station.x[{i}]" for i in range(1, 4)])
    np.testing.assert_array_equal(stations, model.extras["station_x"])
    if rom.kind == "aero":
        am = drv.get([f"added_mass[{i},{j}]" for i in range(1, 7) for j in range(1, 7)]).reshape(6, 6)
        np.testing.assert_array_equal(am, model.extras["added_mass"])
        return
    chi0 = np.array([0.0, 0.1, -0.2, 1e-3, 2e-3, -3e-3])
    start = dict(zip(["initial.x", "initial.y", "initial.z", "initial.phi", "initial.theta", "initial.psi"], chi0))
    h, n = 0.01, 80
    v = 0.1 * rom.random_inputs(n, 3)
    y2 = native_run(rom, 2, v, h, start)
    m = len(model.inputs)
    xi = model.extras["initial_map"] @ chi0     # xi0 = Z0 chi0 - B' u0, u0 = 0 at initialisation
    phi, gam0, gam1 = van_loan(model, h)
    ref = np.empty_like(y2)
    for k in range(n):
        ref[k] = model.C @ xi + (model.D + model.C @ model.B_rate) @ v[k, :m] + model.D_rate @ v[k, m:]
        xi = phi @ xi + gam0 @ v[k, :m] + gam1 @ (h * v[k, m:])
    assert max_rel_error(y2, ref) < 1e-9
    assert max_rel_error(y2, python_run(rom, v, h, start)) < 1e-9
    np.testing.assert_array_equal(native_run(rom, 3, v, h, start), y2)


# ---------------------------------------------------------------------------------------------
# sources and binary
# ---------------------------------------------------------------------------------------------
def _rebuild(fmu_dir: Path, version: int, out: Path) -> Path:
    """Compile the FMU's sources/ following only its SourceFiles (FMI 2) or buildDescription.xml (FMI 3)."""
    sources = fmu_dir / "sources"
    if version == 2:
        md = ET.parse(fmu_dir / "modelDescription.xml").getroot()
        files, options, libs = [f.get("name") for f in md.iterfind("CoSimulation/SourceFiles/File")], ["-fPIC"], []
    else:
        config = ET.parse(sources / "buildDescription.xml").getroot().find("BuildConfiguration")
        fileset = config.find("SourceFileSet")
        files = [f.get("name") for f in fileset.iterfind("SourceFile")]
        options, libs = shlex.split(fileset.get("compilerOptions")), [f"-l{x.get('name')}" for x in config.iter("Library")]
    subprocess.run(["gcc", *options, "-shared", "-Wl,--build-id=none", "-o", str(out), *files, *libs], cwd=sources,
                   check=True, capture_output=True, text=True)
    return out


@pytest.mark.parametrize("version", [2, 3])
def test_the_sources_in_the_fmu_rebuild_the_shipped_binary(rom, version, tmp_path) -> None:
    fmu = rom.fmi[version]
    shipped = next((fmu.unz / "binaries").glob("*/*.so"))
    copy = rom.copy(version, tmp_path / "fmu")
    rebuilt = _rebuild(copy, version, tmp_path / "rebuilt.so")
    if version == 3:                            # the same flags: the same bytes
        assert rebuilt.read_bytes() == shipped.read_bytes()
    (copy / shipped.relative_to(fmu.unz)).write_bytes(rebuilt.read_bytes())
    v = rom.random_inputs(60, 2)
    y_shipped = native_run(rom, version, v, 0.01)
    drv = rom.driver(version, copy, fmu.md)
    drv.init()
    np.testing.assert_array_equal(drv.run(rom.inputs, rom.outputs, v, 0.01), y_shipped)
    for c in sorted((copy / "sources").glob("*.c")):   # C99, warnings-clean
        subprocess.run(["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", c.name],
                       cwd=copy / "sources", check=True, capture_output=True, text=True)


def _section_symbols(lib: Path) -> dict[str, set[str]]:
    """Section name -> names of the symbols defined in it (readelf)."""
    sections = {}
    for line in subprocess.run(["readelf", "-SW", str(lib)], capture_output=True, text=True, check=True).stdout.splitlines():
        if line.strip().startswith("[") and "]" in line and not line.strip().startswith("[Nr]"):
            index, rest = line.strip()[1:].split("]", 1)
            sections[index.strip()] = rest.split()[0]
    found: dict[str, set[str]] = {}
    for line in subprocess.run(["readelf", "-sW", str(lib)], capture_output=True, text=True, check=True).stdout.splitlines():
        cols = line.split()
        if len(cols) == 8 and cols[6].isdigit():
            found.setdefault(sections[cols[6]], set()).add(cols[7])
    return found


@pytest.mark.parametrize("version", [2, 3])
def test_the_binary_needs_only_libc_exports_only_fmi_and_has_no_writable_globals(rom, version) -> None:
    lib = next((rom.fmi[version].unz / "binaries").glob("*/*.so"))
    dynamic = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True, check=True).stdout
    needed = {line.split("[")[1].rstrip("]") for line in dynamic.splitlines() if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"}, needed
    exported = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True,
                              check=True).stdout.split("\n")
    rows = [line.split() for line in exported if line.strip()]
    assert rows and all(kind == "T" and name.startswith(f"fmi{version}") for _, kind, name in rows), rows
    required = {2: {"fmi2Instantiate", "fmi2DoStep", "fmi2GetFMUstate", "fmi2DeSerializeFMUstate"},
                3: {"fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3GetFMUState", "fmi3SetClock", "fmi3SetTime"}}
    assert required[version] <= {r[2] for r in rows}
    symbols = _section_symbols(lib)
    writable = (symbols.get(".data", set()) | symbols.get(".bss", set())) - TOOLCHAIN_DATA
    assert writable == set(), writable
    notes = subprocess.run(["readelf", "-n", str(lib)], capture_output=True, text=True, check=True).stdout
    assert "Build ID" not in notes


# ---------------------------------------------------------------------------------------------
# export
# ---------------------------------------------------------------------------------------------
def test_exports_are_reproducible_and_the_token_follows_the_model(rom, tmp_path) -> None:
    native_fmu._compile.cache_clear()
    again = native_fmu.build_native_fmu(rom.kind, tmp_path / "a", rom.model.save(tmp_path / "other_name.npz"), 2)
    assert again.read_bytes() == rom.fmi[2].fmu.read_bytes()
    changed = replace(rom.model, A=rom.model.A * (1 + 1e-15))
    other = native_fmu.build_native_fmu(rom.kind, tmp_path / "b", changed.save(tmp_path / "changed.npz"), 2)
    assert fmpy.read_model_description(str(other)).guid != rom.fmi[2].md.guid
    assert rom.fmi[2].md.guid != rom.fmi[3].md.guid


def test_the_exporter_rejects_models_that_do_not_fit_and_says_when_there_is_no_compiler(rom, tmp_path,
                                                                                         monkeypatch) -> None:
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(FmuExportError, match="junk.npz: not a valid gustrom model"):
        native_fmu.build_native_fmu(rom.kind, tmp_path, tmp_path / "junk.npz")
    bare = replace(rom.model, extras={}, info={}).save(tmp_path / "bare.npz")
    with pytest.raises(FmuExportError, match="no gust stations"):
        native_fmu.build_native_fmu(rom.kind, tmp_path, bare)
    other_kind = small_model("aero" if rom.kind == "coupled" else "coupled").save(tmp_path / "other.npz")
    with pytest.raises(FmuExportError, match="inputs|outputs"):
        native_fmu.build_native_fmu(rom.kind, tmp_path, other_kind)
    with pytest.raises(FmuExportError, match="block must be one of"):
        native_fmu.build_native_fmu("gust", tmp_path, rom.file)
    monkeypatch.setattr(native_fmu, "c_compiler", lambda: None)
    with pytest.raises(native_fmu.NoCompilerError, match="no C compiler"):
        native_fmu.build_native_coupled_rom(tmp_path, rom.file) if rom.kind == "coupled" else \
            native_fmu.build_native_gust_rom(tmp_path, rom.file)


# ---------------------------------------------------------------------------------------------
# the real coarse-aircraft ROMs
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def real(coarse_fom, tmp_path_factory):
    """Native and pythonfmu FMUs of the coarse default aircraft's combined and aero ROMs."""
    idn, (st, n) = identify(coarse_fom, check=False), gust_stations(coarse_fom)
    basis = pod(coarse_fom, 10, 2.0)
    models = {"coupled": build_rom(coarse_fom, "combined", idn, basis, n, st).model,
              "aero": build_aero_rom(coarse_fom, idn, basis, n, st)}
    roms = {k: NativeRom(k, tmp_path_factory.mktemp(f"real_{k}"), m) for k, m in models.items()}
    yield roms, coarse_fom
    for r in roms.values():
        r.close_all()


def _real_inputs(rom: NativeRom, fom, h: float, n: int) -> np.ndarray:
    """A 1-cos gust (H = 30 m) at the stations and, for GustROM, a smooth motion with lateral parts."""
    t = h * np.arange(n)
    g, gd = station_gust(fom, rom.model.extras["station_x"], 30.0, 0.03 * fom.speed, t)
    if rom.kind == "coupled":
        return np.hstack([g, gd])
    a = 0.01 * np.column_stack([np.sin((1.0 + 0.3 * k) * t + k) for k in range(6)])
    a[:, 3:] *= 0.01                             # body rates, rad/s
    return np.hstack([a, g, np.gradient(a, h, axis=0), gd])


def test_real_roms_match_pythonfmu_and_the_reference_on_every_output(real) -> None:
    roms, fom = real
    h, n = 0.004, 150
    for kind, rom in roms.items():
        v = _real_inputs(rom, fom, h, n)
        y2 = native_run(rom, 2, v, h)
        y_py, ref = python_run(rom, v, h), rom.reference(v, h)
        units = [next(x.unit for x in rom.fmi[2].md.modelVariables if x.name == name) for name in rom.outputs]
        for other in (y_py, ref):
            errors = per_output_errors(y2, other, units)
            assert np.all(errors < 1e-9), (kind, dict(zip(rom.outputs, errors)))
        np.testing.assert_array_equal(native_run(rom, 3, v, h), y2)
        assert np.max(np.abs(y2[:, rom.outputs.index("CL")])) > 1e-4        # a real response
