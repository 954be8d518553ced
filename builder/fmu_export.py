"""Export gustrom slave classes as FMI 2.0 co-simulation FMUs (pythonfmu + post-processing).

:func:`build_fmu` runs ``pythonfmu.builder.FmuBuilder.build_FMU`` on a staged copy of a slave
script and then rewrites the archive so that

* ``modelDescription.xml`` validates cleanly with ``fmpy.validation.validate_fmu``: SI
  ``UnitDefinitions`` (with ``BaseUnit`` exponents) and ``unit=`` on every Real, a
  description on every variable, ``variableNamingConvention="structured"``, and a
  ``ModelStructure`` with ``Outputs`` (``dependencies`` where the slave declares them) and the
  ``InitialUnknowns`` FMI 2.0 requires;
* the build is reproducible: the GUID is a hash of the slave source, helper modules,
  resources, options and the variable list; there is no ``generationDateAndTime``; zip
  entries are sorted and carry a fixed date, so equal inputs give byte-identical files;
* module names cannot collide in one Python process: the slave module is stored as
  ``<prefix>_<content hash>.py`` and each helper ``_x.py`` as ``<that name>__x.py`` (the slave
  imports its helpers through ``importlib.import_module(__name__ + "__x")`` when it is not
  part of the ``fmus`` package);
* errors come back as ``fmi2Error``: pythonfmu 0.7.0 maps every Python exception to
  ``fmi2Fatal`` and cannot return ``fmi2Error``. When a C compiler is available the FMU's
  platform binary is a small wrapper (source :data:`ERROR_WRAPPER_C`) that forwards every
  FMI call to pythonfmu's library (shipped next to it) and, after each call, reads the hidden
  String variable with value reference 0 (``_gustrom_error``, see ``fmus/_fmu_runtime.py``):
  a non-empty message is logged with status ``fmi2Error`` and the call returns
  ``fmi2Error``. ``fmi2Reset`` clears the error (pythonfmu re-creates the Python object); an
  instance that pythonfmu itself declared fatal is re-instantiated on ``fmi2Reset`` and never
  touched again otherwise.

Example::

    from builder.fmu_export import build_fmu
    path = build_fmu(Path("fmus/gust_generator.py"), out_dir, module_prefix="gustrom_gustgen",
                     options={"n_stations": 8})
"""
from __future__ import annotations

import functools
import hashlib
import io
import json
import logging
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence, Union
from xml.etree import ElementTree as ET

import pythonfmu
from pythonfmu.builder import FmuBuilder

log = logging.getLogger(__name__)

FMUS_DIR = Path(__file__).resolve().parent.parent / "fmus"
ERROR_VARIABLE = "_gustrom_error"  # must match fmus/_fmu_runtime.py
DEPENDS_ATTRIBUTE = "gustromDependsOn"  # must match fmus/_fmu_runtime.py
OPTIONS_FILE = "gustrom_options.json"  # must match fmus/_fmu_runtime.py
INNER_LIBRARY = "libpythonfmu-export.so"  # must match fmus/_fmu_runtime.py (linux64)
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
FORMAT_VERSION = "gustrom-fmu-export-1"

#: SI units known to the exporter: name -> BaseUnit exponents (kg, m, s, A, K, mol, cd, rad).
SI_UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "rad": {"rad": 1},
    "K": {"K": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg.m": {"kg": 1, "m": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "Pa": {"kg": 1, "m": -1, "s": -2},
}
_BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

ResourceValue = Union[bytes, Path, str]


class FmuExportError(RuntimeError):
    """The slave or the export arguments do not allow a valid FMU."""


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------
def build_fmu(
    slave_script: Path,
    out_dir: Path,
    *,
    module_prefix: Optional[str] = None,
    helpers: Optional[Sequence[Path]] = None,
    resources: Mapping[str, ResourceValue] = {},
    options: Mapping[str, Any] = {},
    units: Mapping[str, str] = {},
    descriptions: Mapping[str, str] = {},
    dependencies: Mapping[str, Sequence[str]] = {},
    unit_definitions: Mapping[str, Mapping[str, int]] = {},
    model_description: Optional[str] = None,
    error_wrapper: Optional[bool] = None,
) -> Path:
    """Build a reproducible, validating FMI 2.0 co-simulation FMU from a gustrom slave script.

    Args:
        slave_script: Python file defining exactly one ``class X(Fmi2Slave):`` slave.
        out_dir: destination folder; the FMU is written to ``out_dir / "<modelIdentifier>.fmu"``.
        module_prefix: prefix of the unique module name (default ``"gustrom_" + script stem``).
        helpers: helper modules (``_*.py``) to pack; default: those the script imports with
            ``from . import _name``, looked up next to the script.
        resources: extra files for ``resources/`` (plain file name -> bytes or a file path).
        options: build options, written as ``resources/gustrom_options.json`` and read by the
            slave at construction (e.g. ``n_stations``; ``start_values`` name -> value).
        units: variable name -> SI unit, overriding the slave's declaration.
        descriptions: variable name -> description, overriding the slave's.
        dependencies: output name -> names of the inputs it depends on directly.
        unit_definitions: extra units (name -> BaseUnit exponents) besides :data:`SI_UNITS`.
        model_description: ``description`` attribute of the model (default: the slave's).
        error_wrapper: put the fmi2Error wrapper in front of pythonfmu's binary (True),
            don't (False) or only if a C compiler is found (None, default).

    Returns:
        Path of the written ``.fmu``.
    """
    slave_script = Path(slave_script).resolve()
    out_dir = Path(out_dir)
    source = slave_script.read_text(encoding="utf-8")
    prefix = module_prefix or f"gustrom_{slave_script.stem}"
    if not re.fullmatch(r"[A-Za-z_]\w*", prefix):
        raise FmuExportError(f"module_prefix {prefix!r} is not a Python identifier")
    helper_paths = _find_helpers(slave_script, source) if helpers is None else [Path(h) for h in helpers]
    helper_sources = {p.stem: p.read_text(encoding="utf-8") for p in sorted(helper_paths, key=lambda p: p.stem)}
    resource_bytes = _resource_bytes(resources)
    options_json = json.dumps(dict(options), sort_keys=True, indent=1).encode("utf-8")

    content = hashlib.sha256()
    for part in (FORMAT_VERSION, pythonfmu.__version__, prefix, source):
        _update(content, part.encode("utf-8"))
    for name, text in helper_sources.items():
        _update(content, name.encode("utf-8"))
        _update(content, text.encode("utf-8"))
    for name, data in resource_bytes.items():
        _update(content, name.encode("utf-8"))
        _update(content, data)
    _update(content, options_json)
    module_name = f"{prefix}_{content.hexdigest()[:12]}"

    use_wrapper = error_wrapper
    compiler = _c_compiler()
    if use_wrapper is None:
        use_wrapper = compiler is not None and sys.platform.startswith("linux")
        if not use_wrapper:
            log.warning("no C compiler: FMU errors will be reported as fmi2Fatal (pythonfmu default)")
    elif use_wrapper and (compiler is None or not sys.platform.startswith("linux")):
        raise FmuExportError("error_wrapper=True needs a C compiler on Linux")

    with tempfile.TemporaryDirectory(prefix="gustrom_fmu_") as tmp:
        tmp_path = Path(tmp)
        stage = tmp_path / "stage"
        files = tmp_path / "files"
        stage.mkdir()
        files.mkdir()
        script = stage / f"{module_name}.py"
        script.write_text(source, encoding="utf-8")
        project_files = []
        for name, text in helper_sources.items():
            p = stage / f"{module_name}_{name}.py"  # next to the script: pythonfmu imports it there
            p.write_text(text, encoding="utf-8")
            project_files.append(p)
        for name, data in resource_bytes.items():
            p = files / name
            p.write_bytes(data)
            project_files.append(p)
        (files / OPTIONS_FILE).write_bytes(options_json)
        project_files.append(files / OPTIONS_FILE)
        raw_fmu = _run_pythonfmu(script, tmp_path / "raw", project_files, module_name)
        with zipfile.ZipFile(raw_fmu) as zf:
            entries = {info.filename: zf.read(info) for info in zf.infolist() if not info.is_dir()}

    root = ET.fromstring(entries["modelDescription.xml"])
    model_identifier = root.find("CoSimulation").get("modelIdentifier")
    root = _post_process_xml(root, content.hexdigest(), units=units, descriptions=descriptions,
                             dependencies=dependencies, unit_definitions=unit_definitions,
                             model_description=model_description, wrapper=use_wrapper)
    entries["modelDescription.xml"] = _serialise_xml(root)
    if use_wrapper:
        lib = f"binaries/linux64/{model_identifier}.so"
        if lib not in entries:
            raise FmuExportError(f"pythonfmu produced no {lib}")
        entries[f"binaries/linux64/{INNER_LIBRARY}"] = entries[lib]
        entries[lib] = _compile_error_wrapper(compiler)

    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{model_identifier}.fmu"
    data = _deterministic_zip(entries)
    tmp_target = target.with_suffix(".fmu.tmp")
    tmp_target.write_bytes(data)
    tmp_target.replace(target)
    return target


# ---------------------------------------------------------------------------------------------
# staging and pythonfmu
# ---------------------------------------------------------------------------------------------
def _update(h: "hashlib._Hash", data: bytes) -> None:
    h.update(len(data).to_bytes(8, "little"))
    h.update(data)


def _find_helpers(script: Path, source: str) -> list[Path]:
    names = sorted(set(re.findall(r"^\s*from \. import (_\w+)", source, flags=re.M)))
    paths = [script.parent / f"{n}.py" for n in names]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise FmuExportError(f"helper modules not found: {missing}")
    return paths


def _resource_bytes(resources: Mapping[str, ResourceValue]) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    for name in sorted(resources):
        if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name) or name.endswith(".py") or name == OPTIONS_FILE:
            raise FmuExportError(f"resource name {name!r} must be a plain, non-Python file name")
        value = resources[name]
        out[name] = bytes(value) if isinstance(value, (bytes, bytearray)) else Path(value).read_bytes()
    return out


def _run_pythonfmu(script: Path, dest: Path, project_files: list[Path], module_name: str) -> Path:
    """Run pythonfmu's builder and undo its side effects on ``sys.path`` / ``sys.modules``."""
    saved_path = list(sys.path)
    try:
        return Path(FmuBuilder.build_FMU(script, dest=dest, project_files=project_files))
    finally:
        sys.path[:] = saved_path
        for name in [m for m in sys.modules if m == module_name or m.startswith(module_name + "_")]:
            del sys.modules[name]


# ---------------------------------------------------------------------------------------------
# modelDescription.xml
# ---------------------------------------------------------------------------------------------
def _post_process_xml(root: ET.Element, content_hash: str, *, units: Mapping[str, str],
                      descriptions: Mapping[str, str], dependencies: Mapping[str, Sequence[str]],
                      unit_definitions: Mapping[str, Mapping[str, int]],
                      model_description: Optional[str], wrapper: bool) -> ET.Element:
    known_units = {**SI_UNITS, **{k: dict(v) for k, v in unit_definitions.items()}}
    variables_node = root.find("ModelVariables")
    variables = list(variables_node)
    # the hidden error variable is internal (read by value reference by the wrapper)
    hidden = [v for v in variables if v.get("name") == ERROR_VARIABLE]
    if len(hidden) != 1 or hidden[0].get("valueReference") != "0":
        raise FmuExportError(f"slave must register {ERROR_VARIABLE!r} first (value reference 0); "
                             "derive it from fmus/_fmu_runtime.GustromSlave")
    variables_node.remove(hidden[0])
    variables = list(variables_node)
    names = [v.get("name") for v in variables]
    unknown = set(units) | set(descriptions) | set(dependencies)
    unknown -= set(names)
    if unknown:
        raise FmuExportError(f"units/descriptions/dependencies for unknown variables: {sorted(unknown)}")

    index = {name: i + 1 for i, name in enumerate(names)}
    declared_deps: dict[str, Optional[list[str]]] = {}
    used_units: set[str] = set()
    problems: list[str] = []
    for var in variables:
        name = var.get("name")
        deps_attr = var.attrib.pop(DEPENDS_ATTRIBUTE, None)
        declared_deps[name] = None if deps_attr is None else deps_attr.split()
        if name in descriptions:
            var.set("description", descriptions[name])
        if not var.get("description"):
            problems.append(f"variable {name!r} has no description")
        real = var.find("Real")
        if real is not None:
            unit = units.get(name, real.get("unit"))
            if unit is None:
                problems.append(f"Real variable {name!r} has no unit")
            elif unit not in known_units:
                problems.append(f"variable {name!r}: unit {unit!r} is not a known SI unit")
            else:
                real.set("unit", unit)
                used_units.add(unit)
    if problems:
        raise FmuExportError("; ".join(problems))

    # header: reproducible identity
    guid_hash = hashlib.sha256(content_hash.encode("ascii"))
    for var in variables:
        _update(guid_hash, ET.tostring(var, encoding="utf-8"))
    root.set("guid", "{" + str(uuid.UUID(bytes=guid_hash.digest()[:16], version=5)) + "}")
    root.attrib.pop("generationDateAndTime", None)
    root.set("generationTool", f"PythonFMU {pythonfmu.__version__} + gustrom builder.fmu_export"
             + (" (fmi2Error wrapper)" if wrapper else ""))
    root.set("variableNamingConvention", "structured")
    if model_description is not None:
        root.set("description", model_description)

    # UnitDefinitions go right after CoSimulation (FMI 2.0 schema order)
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if used_units:
        unit_defs = ET.Element("UnitDefinitions")
        for unit in sorted(used_units):
            u = ET.SubElement(unit_defs, "Unit", name=unit)
            exps = known_units[unit]
            ET.SubElement(u, "BaseUnit", {k: str(exps[k]) for k in _BASE_ORDER if exps.get(k)})
        children = list(root)
        pos = children.index(root.find("CoSimulation")) + 1
        root.insert(pos, unit_defs)

    # ModelStructure: Outputs (with dependencies where known) and InitialUnknowns
    for old in root.findall("ModelStructure"):
        root.remove(old)
    structure = ET.SubElement(root, "ModelStructure")
    inputs = {v.get("name") for v in variables if v.get("causality") == "input"}
    outputs = [v for v in variables if v.get("causality") == "output"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for var in outputs:
            name = var.get("name")
            deps = list(dependencies[name]) if name in dependencies else declared_deps[name]
            attrs = {"index": str(index[name])}
            if deps is not None:
                bad = [d for d in deps if d not in inputs]
                if bad:
                    raise FmuExportError(f"output {name!r} depends on non-inputs {bad}")
                attrs["dependencies"] = " ".join(str(index[d]) for d in sorted(deps, key=index.get))
            ET.SubElement(node, "Unknown", attrs)
    initial_unknowns = [v for v in variables
                        if (v.get("causality") == "output" and v.get("initial", "calculated") in ("approx", "calculated"))
                        or v.get("causality") == "calculatedParameter"]
    if initial_unknowns:
        node = ET.SubElement(structure, "InitialUnknowns")
        for var in initial_unknowns:
            ET.SubElement(node, "Unknown", {"index": str(index[var.get("name")])})
    return root


def _serialise_xml(root: ET.Element) -> bytes:
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def _deterministic_zip(entries: Mapping[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            zf.writestr(info, entries[name], compresslevel=9)
    return buffer.getvalue()


# ---------------------------------------------------------------------------------------------
# fmi2Error wrapper library
# ---------------------------------------------------------------------------------------------
def _c_compiler() -> Optional[str]:
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


@functools.lru_cache(maxsize=4)
def _compile_error_wrapper(compiler: str) -> bytes:
    """Compile :data:`ERROR_WRAPPER_C` into a shared library (deterministic flags, no debug info)."""
    with tempfile.TemporaryDirectory(prefix="gustrom_wrap_") as tmp:
        src = Path(tmp) / "gustrom_fmi2_wrapper.c"
        lib = Path(tmp) / "wrapper.so"
        src.write_text(ERROR_WRAPPER_C, encoding="utf-8")
        cmd = [compiler, "-shared", "-fPIC", "-O2", "-g0", "-s", "-Wall", "-Wl,--build-id=none",
               "-o", str(lib), str(src), "-ldl"]
        result = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        if result.returncode != 0:
            raise FmuExportError(f"compiling the fmi2Error wrapper failed:\n{result.stderr}")
        return lib.read_bytes()


ERROR_WRAPPER_C = r"""
/* gustrom fmi2Error wrapper: forwards the FMI 2.0 co-simulation API to pythonfmu's library
 * (libpythonfmu-export.so in the same folder) and turns gustrom's error protocol into
 * fmi2Error: after every call that may change the slave, the hidden String variable with
 * value reference 0 holds '' or an error message; a message is logged (status fmi2Error,
 * category logStatusError) and the call returns fmi2Error. fmi2Reset clears the error.
 * If pythonfmu reports fmi2Fatal (an escaped Python exception), pythonfmu has released its
 * Python object, so the wrapper never calls that instance again: it answers fmi2Error,
 * re-instantiates on fmi2Reset and leaks (does not free) the dead instance. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef void* fmi2Component;
typedef void* fmi2ComponentEnvironment;
typedef void* fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char* fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void* (*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void*);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

typedef struct {
    void* handle;
    fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions*, fmi2Boolean, fmi2Boolean);
    void (*FreeInstance)(fmi2Component);
    fmi2Status (*SetDebugLogging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
    fmi2Status (*EnterInitializationMode)(fmi2Component);
    fmi2Status (*ExitInitializationMode)(fmi2Component);
    fmi2Status (*Terminate)(fmi2Component);
    fmi2Status (*Reset)(fmi2Component);
    fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*GetInteger)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
    fmi2Status (*GetBoolean)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
    fmi2Status (*GetString)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
    fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
    fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
    fmi2Status (*SetBoolean)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Boolean[]);
    fmi2Status (*SetString)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
    fmi2Status (*GetFMUstate)(fmi2Component, fmi2FMUstate*);
    fmi2Status (*SetFMUstate)(fmi2Component, fmi2FMUstate);
    fmi2Status (*FreeFMUstate)(fmi2Component, fmi2FMUstate*);
    fmi2Status (*SerializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t*);
    fmi2Status (*SerializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
    fmi2Status (*DeSerializeFMUstate)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate*);
    fmi2Status (*GetDirectionalDerivative)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[]);
    fmi2Status (*SetRealInputDerivatives)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[], const fmi2Real[]);
    fmi2Status (*GetRealOutputDerivatives)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[], fmi2Real[]);
    fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*CancelStep)(fmi2Component);
    fmi2Status (*GetStatus)(fmi2Component, const fmi2StatusKind, fmi2Status*);
    fmi2Status (*GetRealStatus)(fmi2Component, const fmi2StatusKind, fmi2Real*);
    fmi2Status (*GetIntegerStatus)(fmi2Component, const fmi2StatusKind, fmi2Integer*);
    fmi2Status (*GetBooleanStatus)(fmi2Component, const fmi2StatusKind, fmi2Boolean*);
    fmi2Status (*GetStringStatus)(fmi2Component, const fmi2StatusKind, fmi2String*);
} Inner;

static Inner inner;
static int inner_loaded = 0;
static pthread_mutex_t inner_lock = PTHREAD_MUTEX_INITIALIZER;

typedef struct {
    fmi2Component c;                 /* pythonfmu's instance */
    int failed;                      /* gustrom error state (message logged) */
    int dead;                        /* pythonfmu reported fatal: never call c again */
    char* name; char* guid; char* resources;
    fmi2Type type; fmi2Boolean visible; fmi2Boolean logging;
    const fmi2CallbackFunctions* cb;
} W;

static char* dup_str(const char* s) { if (!s) s = ""; char* d = malloc(strlen(s) + 1); if (d) strcpy(d, s); return d; }

#define SYM(field, name) if (!(inner.field = dlsym(h, name))) ok = 0;
static int load_inner(void) {
    pthread_mutex_lock(&inner_lock);
    if (!inner_loaded) {
        Dl_info info;
        if (dladdr((void*)&load_inner, &info) && info.dli_fname) {
            const char* slash = strrchr(info.dli_fname, '/');
            size_t dir = slash ? (size_t)(slash - info.dli_fname + 1) : 0;
            const char* file = "libpythonfmu-export.so";
            char* path = malloc(dir + strlen(file) + 1);
            if (path) {
                memcpy(path, info.dli_fname, dir);
                strcpy(path + dir, file);
                void* h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
                free(path);
                if (h) {
                    int ok = 1;
                    inner.handle = h;
                    SYM(Instantiate, "fmi2Instantiate") SYM(FreeInstance, "fmi2FreeInstance")
                    SYM(SetDebugLogging, "fmi2SetDebugLogging") SYM(SetupExperiment, "fmi2SetupExperiment")
                    SYM(EnterInitializationMode, "fmi2EnterInitializationMode")
                    SYM(ExitInitializationMode, "fmi2ExitInitializationMode")
                    SYM(Terminate, "fmi2Terminate") SYM(Reset, "fmi2Reset")
                    SYM(GetReal, "fmi2GetReal") SYM(GetInteger, "fmi2GetInteger")
                    SYM(GetBoolean, "fmi2GetBoolean") SYM(GetString, "fmi2GetString")
                    SYM(SetReal, "fmi2SetReal") SYM(SetInteger, "fmi2SetInteger")
                    SYM(SetBoolean, "fmi2SetBoolean") SYM(SetString, "fmi2SetString")
                    SYM(GetFMUstate, "fmi2GetFMUstate") SYM(SetFMUstate, "fmi2SetFMUstate")
                    SYM(FreeFMUstate, "fmi2FreeFMUstate") SYM(SerializedFMUstateSize, "fmi2SerializedFMUstateSize")
                    SYM(SerializeFMUstate, "fmi2SerializeFMUstate") SYM(DeSerializeFMUstate, "fmi2DeSerializeFMUstate")
                    SYM(GetDirectionalDerivative, "fmi2GetDirectionalDerivative")
                    SYM(SetRealInputDerivatives, "fmi2SetRealInputDerivatives")
                    SYM(GetRealOutputDerivatives, "fmi2GetRealOutputDerivatives")
                    SYM(DoStep, "fmi2DoStep") SYM(CancelStep, "fmi2CancelStep")
                    SYM(GetStatus, "fmi2GetStatus") SYM(GetRealStatus, "fmi2GetRealStatus")
                    SYM(GetIntegerStatus, "fmi2GetIntegerStatus") SYM(GetBooleanStatus, "fmi2GetBooleanStatus")
                    SYM(GetStringStatus, "fmi2GetStringStatus")
                    inner_loaded = ok;   /* the library stays loaded for the life of the process */
                }
            }
        }
    }
    int r = inner_loaded;
    pthread_mutex_unlock(&inner_lock);
    return r;
}

static void say(W* w, fmi2Status s, const char* msg) {
    if (w && w->cb && w->cb->logger)
        w->cb->logger(w->cb->componentEnvironment, w->name, s, s >= fmi2Error ? "logStatusError" : "logAll", "%s", msg);
}

/* after a call to pythonfmu: detect fatal, then read gustrom's error message (VR 0) */
static fmi2Status check(W* w, fmi2Status s) {
    if (s == fmi2Fatal) {
        w->dead = 1; w->failed = 1;
        say(w, fmi2Error, "gustrom: the Python slave raised an exception (see the previous message); call fmi2Reset");
        return fmi2Error;
    }
    const fmi2ValueReference vr = 0;
    fmi2String msg = NULL;
    fmi2Status g = inner.GetString(w->c, &vr, 1, &msg);
    if (g == fmi2Fatal) { w->dead = 1; w->failed = 1; return fmi2Error; }
    if (g <= fmi2Warning && msg && msg[0]) {
        if (!w->failed) say(w, fmi2Error, msg);
        w->failed = 1;
        return fmi2Error;
    }
    return s;
}

#define W_OF(c) W* w = (W*)(c); if (!w) return fmi2Error;
#define GUARD_DEAD if (w->dead) { say(w, fmi2Error, "gustrom: instance unusable after an error; call fmi2Reset"); return fmi2Error; }
#define GUARD_FAILED GUARD_DEAD if (w->failed) { say(w, fmi2Error, "gustrom: instance is in the error state; call fmi2Reset"); return fmi2Error; }

EXPORT const char* fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char* fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions* cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (!load_inner()) {
        if (cb && cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Fatal, "logStatusFatal", "%s",
                                         "gustrom: cannot load libpythonfmu-export.so next to the FMU binary");
        return NULL;
    }
    fmi2Component c = inner.Instantiate(name, type, guid, resources, cb, visible, logging);
    if (!c) return NULL;
    W* w = calloc(1, sizeof(W));
    if (!w) { inner.FreeInstance(c); return NULL; }
    w->c = c; w->name = dup_str(name); w->guid = dup_str(guid); w->resources = dup_str(resources);
    w->type = type; w->visible = visible; w->logging = logging; w->cb = cb;
    return w;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    W* w = (W*)c;
    if (!w) return;
    if (!w->dead) inner.FreeInstance(w->c);
    free(w->name); free(w->guid); free(w->resources); free(w);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    W_OF(c) if (w->dead) return fmi2OK; w->logging = on; return inner.SetDebugLogging(w->c, on, n, cats);
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1) {
    W_OF(c) GUARD_FAILED return check(w, inner.SetupExperiment(w->c, td, tol, t0, sd, t1));
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { W_OF(c) GUARD_FAILED return check(w, inner.EnterInitializationMode(w->c)); }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { W_OF(c) GUARD_FAILED return check(w, inner.ExitInitializationMode(w->c)); }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { W_OF(c) GUARD_DEAD fmi2Status s = inner.Terminate(w->c); return s == fmi2Fatal ? check(w, s) : s; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    W_OF(c)
    if (w->dead) {
        fmi2Component fresh = inner.Instantiate(w->name, w->type, w->guid, w->resources, w->cb, w->visible, w->logging);
        if (!fresh) return fmi2Error;
        w->c = fresh; w->dead = 0; w->failed = 0;   /* the dead instance is deliberately leaked */
        return fmi2OK;
    }
    fmi2Status s = inner.Reset(w->c);
    if (s == fmi2Fatal) return check(w, s);
    w->failed = 0;
    return s;
}

#define GET(fn, T) EXPORT fmi2Status fmi2##fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) { \
    W_OF(c) GUARD_DEAD fmi2Status s = inner.fn(w->c, vr, n, v); return s == fmi2Fatal ? check(w, s) : s; }
GET(GetReal, fmi2Real) GET(GetInteger, fmi2Integer) GET(GetBoolean, fmi2Boolean) GET(GetString, fmi2String)
#define SET(fn, T) EXPORT fmi2Status fmi2##fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) { \
    W_OF(c) GUARD_FAILED return check(w, inner.fn(w->c, vr, n, v)); }
SET(SetReal, fmi2Real) SET(SetInteger, fmi2Integer) SET(SetBoolean, fmi2Boolean) SET(SetString, fmi2String)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s) { W_OF(c) GUARD_DEAD return check(w, inner.GetFMUstate(w->c, s)); }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { W_OF(c) GUARD_DEAD return check(w, inner.SetFMUstate(w->c, s)); }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s) { W_OF(c) GUARD_DEAD return inner.FreeFMUstate(w->c, s); }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* n) { W_OF(c) GUARD_DEAD return inner.SerializedFMUstateSize(w->c, s, n); }
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { W_OF(c) GUARD_DEAD return inner.SerializeFMUstate(w->c, s, b, n); }
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s) { W_OF(c) GUARD_DEAD return inner.DeSerializeFMUstate(w->c, b, n, s); }
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    W_OF(c) GUARD_DEAD return inner.GetDirectionalDerivative(w->c, u, nu, z, nz, dv, dz);
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    W_OF(c) GUARD_DEAD return inner.SetRealInputDerivatives(w->c, vr, n, o, v);
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    W_OF(c) GUARD_DEAD return inner.GetRealOutputDerivatives(w->c, vr, n, o, v);
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    W_OF(c) GUARD_FAILED return check(w, inner.DoStep(w->c, t, h, no_set_prior));
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { W_OF(c) GUARD_DEAD return inner.CancelStep(w->c); }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status* v) { W_OF(c) GUARD_DEAD return inner.GetStatus(w->c, k, v); }
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real* v) { W_OF(c) GUARD_DEAD return inner.GetRealStatus(w->c, k, v); }
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer* v) { W_OF(c) GUARD_DEAD return inner.GetIntegerStatus(w->c, k, v); }
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean* v) { W_OF(c) GUARD_DEAD return inner.GetBooleanStatus(w->c, k, v); }
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String* v) { W_OF(c) GUARD_DEAD return inner.GetStringStatus(w->c, k, v); }
"""


def build_gust_generator(out_dir: Path, *, n_stations: int = 8, start_values: Mapping[str, Any] = {},
                         **kwargs: Any) -> Path:
    """Build ``GustGenerator.fmu`` with ``n_stations`` gust stations (and optional start values)."""
    options = {"n_stations": int(n_stations)}
    if start_values:
        options["start_values"] = dict(start_values)
    return build_fmu(FMUS_DIR / "gust_generator.py", out_dir, module_prefix="gustrom_gustgen",
                     options=options, **kwargs)


def build_flight_dynamics(out_dir: Path, *, start_values: Mapping[str, Any] = {}, **kwargs: Any) -> Path:
    """Build ``FlightDynamics6DOF.fmu`` (optional start values, e.g. the aircraft's mass and trim)."""
    options = {"start_values": dict(start_values)} if start_values else {}
    return build_fmu(FMUS_DIR / "flight_dynamics.py", out_dir, module_prefix="gustrom_flightdyn",
                     options=options, **kwargs)


__all__ = ["build_fmu", "build_gust_generator", "build_flight_dynamics", "FmuExportError", "SI_UNITS",
           "ERROR_WRAPPER_C"]


# ---------------------------------------------------------------------------------------------
# CoupledGustROM
# ---------------------------------------------------------------------------------------------
def build_coupled_rom(out_dir: Path, rom_npz: Path, **kwargs: Any) -> Path:
    """Build ``CoupledGustROM.fmu`` (``fmus/coupled_rom.py``) from a ROM npz of ``builder.build``.

    The npz (keys of ``builder.build._save_rom``: A, B, B_rate, C, D, D_rate, Z0, station_x,
    output_names, labels, direction, variant) is read with ``allow_pickle=False`` and checked
    (``fmus/_rom_resource.check_rom``); a bad file raises :class:`FmuExportError`. The FMU gets

    * the number of gust stations n_g of the ROM as a structural build option (inputs
      ``gust.w[1..n_g]``, ``gust.w_dot[1..n_g]``, or ``gust.v``/``gust.v_dot`` for a lateral ROM;
      calculated parameters ``station.x[1..n_g]``);
    * the matrices as a canonical, byte-reproducible ``resources/coupled_rom.npz`` whose SHA-256
      is written into the build options and checked at instantiation;
    * output dependencies from the nonzero entries of D and D' (direct feedthrough);
    * the unit ``N/kg^0.5`` of the generalised forces, which has no integer SI exponents, as a
      Unit without ``BaseUnit`` (allowed by FMI 2.0).

    ``kwargs`` go to :func:`build_fmu` (e.g. ``error_wrapper``, ``model_description``,
    ``module_prefix``; default prefix ``gustrom_coupledrom``).
    """
    from fmus import _rom_resource as rr

    try:
        rom = rr.check_rom(rr.load_npz(str(rom_npz)))
    except rr.RomResourceError as exc:
        raise FmuExportError(f"{rom_npz}: {exc}") from None
    kwargs.setdefault("module_prefix", "gustrom_coupledrom")
    return _build_rom_fmu(FMUS_DIR / "coupled_rom.py", out_dir, rom, rr.RESOURCE_NAME, rr.canonical_npz(rom),
                          rr.direct_dependencies(rom), {"variant": rom["variant"]}, **kwargs)


def _build_rom_fmu(script: Path, out_dir: Path, rom: Mapping[str, Any], resource_name: str, resource: bytes,
                   dependencies: Mapping[str, Sequence[str]], extra_options: Mapping[str, Any],
                   **kwargs: Any) -> Path:
    """Build a ROM FMU (``fmus/_linear_rom_slave``) around a checked ROM and its canonical resource bytes.

    Options: n_g, station positions, direction, order, resource name and SHA-256 (checked at
    instantiation), plus ``extra_options``; the GAF unit ``N/kg^0.5`` is declared without
    ``BaseUnit`` (no integer SI exponents; allowed by FMI 2.0).
    """
    from fmus import _rom_resource as rr

    options = {
        "n_stations": int(rom["station_x"].size),
        "station_x": [float(x) for x in rom["station_x"]],
        "direction": rom["direction"],
        **extra_options,
        "rom_order": int(rom["A"].shape[0]),
        "rom_resource": resource_name,
        "rom_sha256": hashlib.sha256(resource).hexdigest(),
    }
    unit_definitions = {rr.GAF_UNIT: {}, **dict(kwargs.pop("unit_definitions", {}))}
    path = build_fmu(script, out_dir, resources={resource_name: resource}, options=options,
                     dependencies=dependencies, unit_definitions=unit_definitions, **kwargs)
    _drop_base_unit(path, rr.GAF_UNIT)
    return path


def _drop_base_unit(fmu: Path, unit: str) -> None:
    """Remove the ``BaseUnit`` of ``unit`` (no SI exponents) from an FMU's modelDescription.xml."""
    with zipfile.ZipFile(fmu) as zf:
        entries = {info.filename: zf.read(info) for info in zf.infolist() if not info.is_dir()}
    root = ET.fromstring(entries["modelDescription.xml"])
    for node in root.iterfind("UnitDefinitions/Unit"):
        if node.get("name") == unit:
            for base in node.findall("BaseUnit"):
                node.remove(base)
            node.text = None
    entries["modelDescription.xml"] = _serialise_xml(root)
    tmp = fmu.with_suffix(".fmu.tmp")
    tmp.write_bytes(_deterministic_zip(entries))
    tmp.replace(fmu)


__all__ += ["build_coupled_rom"]


# ---------------------------------------------------------------------------------------------
# GustROM (aerodynamic ROM of the split system)
# ---------------------------------------------------------------------------------------------
def build_gust_rom(out_dir: Path, npz: Path, **kwargs: Any) -> Path:
    """Build ``GustROM.fmu`` (``fmus/gust_rom.py``) from an aerodynamic-ROM npz.

    The npz (fields of :class:`builder.aero_rom.AeroReducedModel` written with ``np.savez``:
    A, B_motion, B, C, D_motion, D, D_rate, added_mass, station_x, direction, output_names) is read with
    ``allow_pickle=False`` and checked (``fmus/_aero_rom_resource.check_aero_rom``); a bad file
    raises :class:`FmuExportError`. The FMU gets

    * n_g as a structural build option (inputs ``motion.dV[1..3]``, ``motion.omega[1..3]``,
      ``gust.w[1..n_g]``, ``gust.w_dot[1..n_g]`` (``gust.v``/``gust.v_dot`` for a lateral ROM);
      outputs ``aero.F[1..3]``, ``aero.M[1..3]``, ``CL``, ``Cm``, ``gaf[1..6]``; calculated parameters ``station.x[1..n_g]``
      and ``added_mass[i,j]``);
    * the matrices as a canonical, byte-reproducible ``resources/gust_rom.npz`` whose SHA-256
      is written into the build options and checked at instantiation;
    * output dependencies from the nonzero entries of D_motion, D and D_rate.

    ``kwargs`` go to :func:`build_fmu` (default ``module_prefix`` ``gustrom_gustrom``).
    """
    from fmus import _aero_rom_resource as ar
    from fmus import _rom_resource as rr

    try:
        rom = ar.check_aero_rom(ar.load_npz(str(npz)))
    except rr.RomResourceError as exc:
        raise FmuExportError(f"{npz}: {exc}") from None
    kwargs.setdefault("module_prefix", "gustrom_gustrom")
    return _build_rom_fmu(FMUS_DIR / "gust_rom.py", out_dir, rom, ar.RESOURCE_NAME, ar.canonical_npz(rom),
                          ar.direct_dependencies(rom), {}, **kwargs)


__all__ += ["build_gust_rom"]
