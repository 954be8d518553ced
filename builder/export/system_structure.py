"""The structure of the FMU systems of a build: ports, name-matched connections, the split system's SSP file.

The FMUs connect by equal names (docs/design.md §7, §8): GustGenerator ``gust.w[i]`` → GustROM or
CoupledGustROM ``gust.w[i]`` (and ``gust.v[i]`` → ``gust.v[i]``, rates likewise, for a ROM that takes the
lateral gust too), FlightDynamics6DOF ``motion.dV[j]`` → GustROM, GustROM ``aero.F[j]`` →
FlightDynamics6DOF. The split system is GustGenerator → GustROM ⇄ FlightDynamics6DOF (members in
:data:`SPLIT_ORDER`), the coupled one GustGenerator → CoupledGustROM.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import fmpy

from .ssp import write_ssp

SPLIT_ORDER = ("GustGenerator", "FlightDynamics6DOF", "GustROM")
COUPLED_ORDER = ("GustGenerator", "CoupledGustROM")


@dataclass(frozen=True)
class Ports:
    """Input and output names of an FMU (model-description order)."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


def fmu_ports(fmu: Path) -> Ports:
    """The inputs and outputs of an FMU, read from its model description."""
    md = fmpy.read_model_description(str(fmu))
    return Ports(tuple(v.name for v in md.modelVariables if v.causality == "input"),
                 tuple(v.name for v in md.modelVariables if v.causality == "output"))


@dataclass(frozen=True)
class Connection:
    """Output ``source.output`` feeds input ``target.input``."""

    source: str
    output: str
    target: str
    input: str


def connect_by_name(slaves: Mapping[str, Ports]) -> list[Connection]:
    """Every output of one FMU whose name is an input of another, in order (anything with ``inputs`` and
    ``outputs``, e.g. :class:`Ports` or a running slave).

    Raises ValueError if an input would be fed by two sources.
    """
    fed: dict[tuple[str, str], str] = {}
    out = []
    for src_name, src in slaves.items():
        for dst_name, dst in slaves.items():
            if dst_name == src_name:
                continue
            for var in dst.inputs:
                if var in src.outputs:
                    if (dst_name, var) in fed:
                        raise ValueError(f"input {dst_name}.{var} is fed by {fed[dst_name, var]} and {src_name}")
                    fed[dst_name, var] = src_name
                    out.append(Connection(src_name, var, dst_name, var))
    return out


def write_split_system_ssp(path: Path, fmus: Mapping[str, Path], gust: Mapping[str, float], stop_time: float,
                           step_size: float) -> Path:
    """``path``: the split system as SSP 1.0, its FMUs inside, the GustGenerator's parameters ``gust``.

    The other FMUs keep the build's start values (mass, inertia, trim, added mass, station positions).
    """
    connections = connect_by_name({n: fmu_ports(fmus[n]) for n in SPLIT_ORDER})
    return write_ssp(Path(path), [(n, fmus[n]) for n in SPLIT_ORDER],
                     [(c.source, c.output, c.target, c.input) for c in connections], {"GustGenerator": dict(gust)},
                     system_name="GustSystem", start_time=0.0, stop_time=stop_time, step_size=step_size)
