"""Export gustrom slave classes as FMI 2.0 co-simulation FMUs (pythonfmu + post-processing).

:func:`build_fmu` packs a slave of :mod:`gustrom.fmus`, runs ``pythonfmu.builder.FmuBuilder.build_FMU``
on it and then rewrites the archive so that

* ``modelDescription.xml`` validates cleanly with ``fmpy.validation.validate_fmu``: SI
  ``UnitDefinitions`` (with ``BaseUnit`` exponents) and ``unit=`` on every Real, a
  description on every variable, ``variableNamingConvention="structured"``, and a
  ``ModelStructure`` with ``Outputs`` (``dependencies`` where the slave declares them) and the
  ``InitialUnknowns`` FMI 2.0 requires;
* the build is reproducible: the GUID is a hash of the packed sources, resources, options and
  the variable list; there is no ``generationDateAndTime``; zip entries are sorted and carry a
  fixed date, so equal inputs give byte-identical files;
* module names cannot collide in one Python process: the FMU's ``resources/`` holds a copy of
  the packages ``gustrom.core`` and ``gustrom.fmus`` under the unique name
  ``<prefix>_<content hash>_pkg`` (the slave modules import each other and the core
  relatively, so the copy needs no change) and a short slave module ``<prefix>_<content
  hash>.py`` that imports the slave class from it;
* errors come back as ``fmi2Error``: pythonfmu 0.7.0 maps every Python exception to
  ``fmi2Fatal`` and cannot return ``fmi2Error``. When a C compiler is available the FMU's
  platform binary is a small wrapper (``fmi2_error_wrapper.c``, compiled per FMU with its GUID,
  slave module, build check and variable table in ``gustrom_fmu.h``) that checks the
  instantiation arguments and the resource folder, keeps the FMI state machine, checks value
  references, types and settability, and forwards the calls to pythonfmu's library (shipped
  next to it); after each call that may change the slave it reads the hidden String variable
  with value reference 0 (``_gustrom_error``, see ``gustrom.fmus._fmu_runtime``): a non-empty
  message is logged with status ``fmi2Error`` and the call returns ``fmi2Error``. ``fmi2Reset``
  clears the error (pythonfmu re-creates the Python object); an instance that pythonfmu itself
  declared fatal is re-instantiated on ``fmi2Reset`` and never touched again otherwise.

Example::

    from gustrom.builder.export.fmu_export import build_fmu
    path = build_fmu("gust_generator:GustGenerator", out_dir, module_prefix="gustrom_gustgen",
                     options={"n_stations": 8})
"""
from __future__ import annotations

import functools
import hashlib
import importlib.resources
import json
import logging
import re
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence, Union
from xml.etree import ElementTree as ET

import pythonfmu
from pythonfmu.builder import FmuBuilder

from gustrom.core.linear_model import LinearModel, ModelFileError
from gustrom.core.signals import GAF_UNIT, aero_rom_variables, coupled_rom_variables, stations_of

from .fmi_common import (SI_UNITS, FmuExportError, UnitExponents, c_compiler, deterministic_zip, serialise_xml,
                         unit_definitions as unit_definitions_node, update_hash)

log = logging.getLogger(__name__)

#: The packages copied into every FMU (their ``.py`` files): the physics core and the slaves.
PACKED_PACKAGES = ("core", "fmus")
ERROR_VARIABLE = "_gustrom_error"  # must match gustrom.fmus._fmu_runtime
DEPENDS_ATTRIBUTE = "gustromDependsOn"  # must match gustrom.fmus._fmu_runtime
OPTIONS_FILE = "gustrom_options.json"  # must match gustrom.fmus._fmu_runtime
INNER_LIBRARY = "libpythonfmu-export.so"  # must match gustrom.fmus._fmu_runtime (linux64)
BUILD_CHECK = "options-sha256={sha256} variables={count}"  # must match gustrom.fmus._fmu_runtime.BUILD_CHECK
FORMAT_VERSION = "gustrom-fmu-export-3"

ResourceValue = Union[bytes, Path, str]


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------
def build_fmu(
    slave: str,
    out_dir: Path,
    *,
    module_prefix: Optional[str] = None,
    extra_modules: Optional[Mapping[str, str]] = None,
    resources: Optional[Mapping[str, ResourceValue]] = None,
    options: Optional[Mapping[str, Any]] = None,
    units: Optional[Mapping[str, str]] = None,
    descriptions: Optional[Mapping[str, str]] = None,
    dependencies: Optional[Mapping[str, Sequence[str]]] = None,
    unit_definitions: Optional[Mapping[str, UnitExponents]] = None,
    model_description: Optional[str] = None,
    error_wrapper: Optional[bool] = None,
) -> Path:
    """Build a reproducible, validating FMI 2.0 co-simulation FMU of a gustrom slave class.

    Args:
        slave: ``"module:Class"``, a slave class of :mod:`gustrom.fmus` (or of ``extra_modules``)
            derived from ``gustrom.fmus._fmu_runtime.GustromSlave``.
        out_dir: destination folder; the FMU is written to ``out_dir / "<modelIdentifier>.fmu"``.
        module_prefix: prefix of the unique module names (default ``"gustrom_" + module``).
        extra_modules: more slave modules packed beside :mod:`gustrom.fmus` (name -> source).
        resources: extra files for ``resources/`` (plain file name -> bytes or a file path).
        options: build options, written as ``resources/gustrom_options.json`` and read by the
            slave at construction (e.g. ``n_stations``; ``start_values`` name -> value).
        units: variable name -> SI unit, overriding the slave's declaration.
        descriptions: variable name -> description, overriding the slave's.
        dependencies: output name -> names of the inputs it depends on directly.
        unit_definitions: extra units (name -> BaseUnit exponents, or None for no BaseUnit) besides
            :data:`SI_UNITS`.
        model_description: ``description`` attribute of the model (default: the slave's).
        error_wrapper: put the fmi2Error wrapper in front of pythonfmu's binary (True),
            don't (False) or only if a C compiler is found (None, default).

    Returns:
        Path of the written ``.fmu``.
    """
    module, _, class_name = slave.partition(":")
    if not (re.fullmatch(r"[A-Za-z_]\w*", module) and re.fullmatch(r"[A-Za-z_]\w*", class_name)):
        raise FmuExportError(f"slave {slave!r} must be 'module:Class'")
    out_dir = Path(out_dir)
    sources = packed_sources(dict(extra_modules or {}))
    if f"fmus/{module}.py" not in sources:
        raise FmuExportError(f"no slave module {module!r} in gustrom.fmus or extra_modules")
    prefix = module_prefix or f"gustrom_{module}"
    if not re.fullmatch(r"[A-Za-z_]\w*", prefix):
        raise FmuExportError(f"module_prefix {prefix!r} is not a Python identifier")
    resource_bytes = _resource_bytes(resources or {})
    options_json = json.dumps(dict(options or {}), sort_keys=True, indent=1).encode("utf-8")

    content = hashlib.sha256()
    for part in (FORMAT_VERSION, pythonfmu.__version__, prefix, slave):
        update_hash(content, part.encode("utf-8"))
    for name, data in {**sources, **resource_bytes}.items():
        update_hash(content, name.encode("utf-8"))
        update_hash(content, data)
    update_hash(content, options_json)
    module_name = f"{prefix}_{content.hexdigest()[:12]}"
    package_name = f"{module_name}_pkg"

    use_wrapper = error_wrapper
    compiler = c_compiler()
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
        files.mkdir()
        package = stage / package_name
        for rel, data in {"__init__.py": b"", **sources}.items():
            (package / rel).parent.mkdir(parents=True, exist_ok=True)
            (package / rel).write_bytes(data)
        script = stage / f"{module_name}.py"
        script.write_text(_slave_stub(package_name, module, class_name, sources[f"fmus/{module}.py"]),
                          encoding="utf-8")
        project_files = [package]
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
    root = _post_process_xml(root, content.hexdigest(), units=units or {}, descriptions=descriptions or {},
                             dependencies=dependencies or {}, unit_definitions=unit_definitions or {},
                             model_description=model_description, wrapper=use_wrapper)
    entries["modelDescription.xml"] = serialise_xml(root)
    if use_wrapper:
        lib = f"binaries/linux64/{model_identifier}.so"
        if lib not in entries:
            raise FmuExportError(f"pythonfmu produced no {lib}")
        entries[f"binaries/linux64/{INNER_LIBRARY}"] = entries[lib]
        entries[lib] = wrapper_library(compiler, root, module_name, options_json)

    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{model_identifier}.fmu"
    data = deterministic_zip(entries)
    tmp_target = target.with_suffix(".fmu.tmp")
    tmp_target.write_bytes(data)
    tmp_target.replace(target)
    return target


# ---------------------------------------------------------------------------------------------
# packing and pythonfmu
# ---------------------------------------------------------------------------------------------
def _slave_stub(package_name: str, module: str, class_name: str, source: bytes) -> str:
    """The FMU's slave module: it imports the slave class from the packed package ``package_name``.

    pythonfmu 0.7 executes this module again at every instantiation and releases a reference to
    its dict that it never took; the module therefore hands its dict to
    ``_fmu_runtime.hold_module_dict`` each time it runs. Defining no class here keeps the repeated
    execution from creating (and pythonfmu from leaking) a new class object per instance.
    """
    if not re.search(rf"^class {class_name}\(", source.decode("utf-8"), flags=re.M):
        raise FmuExportError(f"module {module!r} defines no class {class_name!r}")
    return (f'"""pythonfmu slave module: {class_name} of {package_name}.fmus.{module}."""\n'
            f"from {package_name}.fmus import _fmu_runtime\n"
            f"from {package_name}.fmus.{module} import {class_name}\n\n"
            f"_fmu_runtime.hold_module_dict(globals())\n")


def packed_sources(extra_modules: Mapping[str, str]) -> dict[str, bytes]:
    """Relative path -> bytes of every ``.py`` file of :data:`PACKED_PACKAGES`, plus ``extra_modules``."""
    sources: dict[str, bytes] = {}
    for package in PACKED_PACKAGES:
        folder = importlib.resources.files(f"gustrom.{package}")
        for entry in sorted(folder.iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".py"):
                sources[f"{package}/{entry.name}"] = entry.read_bytes()
    for name, text in sorted(extra_modules.items()):
        if not re.fullmatch(r"[A-Za-z_]\w*", name) or f"fmus/{name}.py" in sources:
            raise FmuExportError(f"extra module name {name!r} is not a new Python identifier")
        sources[f"fmus/{name}.py"] = text.encode("utf-8")
    return sources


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
                      unit_definitions: Mapping[str, UnitExponents],
                      model_description: Optional[str], wrapper: bool) -> ET.Element:
    known_units: dict[str, UnitExponents] = {**SI_UNITS, **unit_definitions}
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
        update_hash(guid_hash, ET.tostring(var, encoding="utf-8"))
    root.set("guid", "{" + str(uuid.UUID(bytes=guid_hash.digest()[:16], version=5)) + "}")
    root.attrib.pop("generationDateAndTime", None)
    root.set("generationTool", f"PythonFMU {pythonfmu.__version__} + gustrom.builder.export.fmu_export"
             + (" (fmi2Error wrapper)" if wrapper else ""))
    root.set("variableNamingConvention", "structured")
    if model_description is not None:
        root.set("description", model_description)

    # UnitDefinitions go right after CoSimulation (FMI 2.0 schema order)
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if used_units:
        children = list(root)
        root.insert(children.index(root.find("CoSimulation")) + 1, unit_definitions_node(used_units, known_units))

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


# ---------------------------------------------------------------------------------------------
# fmi2Error wrapper library
# ---------------------------------------------------------------------------------------------
#: wrapper letter of a variable: p fixed parameter, i input or tunable parameter, c calculated
#: parameter, o output, l local; x (value reference 0) is hidden from the host
_KIND = {("parameter", "fixed"): "p", ("parameter", "tunable"): "i", ("input", "continuous"): "i",
         ("input", "discrete"): "i", ("calculatedParameter", "fixed"): "c", ("calculatedParameter", "tunable"): "c"}


def wrapper_header(root: ET.Element, module_name: str, options_json: bytes) -> str:
    """``gustrom_fmu.h`` of the wrapper: GUID, slave module, build check and the variable table by value reference."""
    variables = list(root.find("ModelVariables"))
    refs = [int(v.get("valueReference")) for v in variables]
    if refs != list(range(1, len(variables) + 1)):
        raise FmuExportError("the value references must be 1, 2, ... in the order of the variables")
    names, types, kinds = [ERROR_VARIABLE], ["S"], ["x"]
    for var in variables:
        name = var.get("name")
        if not re.fullmatch(r"[A-Za-z0-9_.\[\],]+", name):
            raise FmuExportError(f"variable name {name!r} is not supported by the wrapper")
        causality = var.get("causality", "local")
        names.append(name)
        types.append({"Real": "R", "Integer": "I", "Boolean": "B", "String": "S"}[var[0].tag])
        kinds.append("o" if causality == "output" else _KIND.get((causality, var.get("variability", "continuous")), "l"))
    check = BUILD_CHECK.format(sha256=hashlib.sha256(options_json).hexdigest(), count=len(names))
    lines = [f'#define GR_GUID "{root.get("guid")}"', f'#define GR_MODULE "{module_name}"', f'#define GR_CHECK "{check}"',
             f"#define GR_NVARS {len(names)}u", f'static const char GR_TYPE[] = "{"".join(types)}";',
             f'static const char GR_KIND[] = "{"".join(kinds)}";', "static const char* const GR_NAME[] = {",
             *(f'    "{name}",' for name in names), "};"]
    return "\n".join(lines) + "\n"


def wrapper_library(compiler: str, root: ET.Element, module_name: str, options_json: bytes) -> bytes:
    """The wrapper binary of an FMU with model description ``root``, slave module and build options."""
    return _compile_error_wrapper(compiler, wrapper_header(root, module_name, options_json))


@functools.lru_cache(maxsize=8)
def _compile_error_wrapper(compiler: str, header: str) -> bytes:
    """Compile ``fmi2_error_wrapper.c`` with ``header`` into a shared library (deterministic flags, no debug info)."""
    with tempfile.TemporaryDirectory(prefix="gustrom_wrap_") as tmp:
        src = Path(tmp) / "gustrom_fmi2_wrapper.c"
        lib = Path(tmp) / "wrapper.so"
        src.write_bytes(importlib.resources.files(__package__).joinpath("fmi2_error_wrapper.c").read_bytes())
        (Path(tmp) / "gustrom_fmu.h").write_text(header, encoding="ascii")
        cmd = [compiler, "-std=c99", "-shared", "-fPIC", "-O2", "-g0", "-s", "-Wall", "-Wextra", "-Wno-unused-parameter", "-Werror",
               "-Wl,--build-id=none", "-o", str(lib), str(src), "-ldl", "-lpthread"]
        result = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        if result.returncode != 0:
            raise FmuExportError(f"compiling the fmi2Error wrapper failed:\n{result.stderr}")
        return lib.read_bytes()


def build_gust_generator(out_dir: Path, *, n_stations: int = 8, start_values: Optional[Mapping[str, Any]] = None,
                         **kwargs: Any) -> Path:
    """Build ``GustGenerator.fmu`` with ``n_stations`` gust stations (and optional start values)."""
    options = {"n_stations": int(n_stations)}
    if start_values:
        options["start_values"] = dict(start_values)
    return build_fmu("gust_generator:GustGenerator", out_dir, module_prefix="gustrom_gustgen",
                     options=options, **kwargs)


def build_flight_dynamics(out_dir: Path, *, start_values: Optional[Mapping[str, Any]] = None,
                          stations: Sequence[tuple[str, str]] = (), **kwargs: Any) -> Path:
    """Build ``FlightDynamics6DOF.fmu`` (optional start values, e.g. the aircraft's mass and trim) with the
    loads of the monitoring ``stations`` (name, axes kind; their parameters among the start values)."""
    options: dict[str, Any] = {"start_values": dict(start_values)} if start_values else {}
    if stations:
        options["stations"] = [[str(n), str(a)] for n, a in stations]
    return build_fmu("flight_dynamics:FlightDynamics6DOF", out_dir, module_prefix="gustrom_flightdyn",
                     options=options, **kwargs)


__all__ = ["build_fmu", "build_gust_generator", "build_flight_dynamics", "FmuExportError", "SI_UNITS"]


# ---------------------------------------------------------------------------------------------
# the ROM FMUs
# ---------------------------------------------------------------------------------------------
def build_coupled_rom(out_dir: Path, model_file: Path, **kwargs: Any) -> Path:
    """``CoupledGustROM.fmu`` (``gustrom.fmus.coupled_rom``) from a combined-ROM model file of the build."""
    kwargs.setdefault("module_prefix", "gustrom_coupledrom")
    return _build_rom_fmu("coupled_rom:CoupledGustROM", "coupled_rom.npz", coupled_rom_variables, out_dir,
                          model_file, **kwargs)


def build_gust_rom(out_dir: Path, model_file: Path, **kwargs: Any) -> Path:
    """``GustROM.fmu`` (``gustrom.fmus.gust_rom``) from the aerodynamic-ROM model file of the build."""
    kwargs.setdefault("module_prefix", "gustrom_gustrom")
    return _build_rom_fmu("gust_rom:GustROM", "gust_rom.npz", aero_rom_variables, out_dir, model_file, **kwargs)


def _build_rom_fmu(slave: str, resource_name: str, variables: Callable[[Sequence[tuple[str, str]]], dict[str, str]],
                   out_dir: Path, model_file: Path, **kwargs: Any) -> Path:
    """A ROM FMU around a checked :class:`LinearModel` file; ``variables(stations)`` maps its outputs to FMU names.

    The FMU publishes the outputs of ``variables`` for the monitoring stations of the model
    (:func:`gustrom.core.signals.stations_of` its outputs; their names travel in the options), in that order
    (:meth:`LinearModel.select_outputs`). The model travels as the canonical resource ``resource_name`` whose
    SHA-256 the options record (checked at instantiation), with the number and positions of the gust
    stations, the direction and the order; the output dependencies are the model's direct feedthrough; the GAF
    unit ``N/kg^0.5`` is declared without ``BaseUnit`` (no integer SI exponents; allowed by FMI 2.0).
    ``kwargs`` go to :func:`build_fmu`.
    """
    try:
        model = LinearModel.load(model_file)
        stations = stations_of(model.output_names)
        names = variables(stations)
        model = model.select_outputs(list(names))
    except (ModelFileError, ValueError) as exc:
        raise FmuExportError(str(exc)) from None
    if "station_x" not in model.extras or "direction" not in model.info:
        raise FmuExportError(f"{model_file}: the model has no gust stations (extra 'station_x', info 'direction')")
    resource = model.to_bytes()
    station_x = model.extras["station_x"]
    options = {"n_stations": int(station_x.size), "station_x": [float(x) for x in station_x],
               "direction": model.info["direction"], "rom_order": model.order, "rom_resource": resource_name,
               "rom_sha256": hashlib.sha256(resource).hexdigest(), "stations": [[n, a] for n, a in stations]}
    dependencies = {names[out]: deps for out, deps in model.feedthrough().items()}
    unit_definitions = {GAF_UNIT: None, **dict(kwargs.pop("unit_definitions", {}))}
    return build_fmu(slave, out_dir, resources={resource_name: resource}, options=options,
                     dependencies=dependencies, unit_definitions=unit_definitions, **kwargs)


__all__ += ["build_coupled_rom", "build_gust_rom"]
