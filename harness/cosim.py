"""Fixed-step co-simulation master for FMI 2.0 co-simulation FMUs on fmpy's ``FMU2Slave``.

Connections join an output of one slave to an input of another (:func:`connect_by_name` joins
equal names: GustGenerator ``gust.w[i]`` → GustROM ``gust.w[i]``, FlightDynamics6DOF
``motion.dV[j]`` → GustROM, GustROM ``aero.F[j]`` → FlightDynamics6DOF). The communication
step h is fixed; inputs are held constant over a step (zero-order hold). Three calling orders:

At every communication point the connections are copied in *dependency order*
(:func:`refresh_levels`): an output with direct feedthrough (GustROM's loads from the motion
and the gust; FlightDynamics6DOF's accelerations ``motion.dV_dot``, ``loads`` from the loads)
is read only after the inputs it depends on are set, so the recorded outputs at t_n are
consistent with the inputs at t_n.

``jacobi`` (default)
    The inputs of every slave are set from the outputs at t_n (refresh); the results at t_n are
    recorded; then every slave steps over [t_n, t_n + h] (``fmi2DoStep``) with the inputs of
    t_n. All slaves see inputs from t_n — the steps could run in parallel — which is what the
    ROM FMUs' rate hold expects: they extrapolate an input from t_n with its rate (its value
    at t_{n+1} would lead by a step).

``gauss-seidel``
    The slaves step one after the other in ``order``; before its step, a slave's inputs are set
    from the latest outputs of its sources — at t_{n+1} for a source that has already stepped,
    at t_n otherwise. With the order GustGenerator, FlightDynamics6DOF, GustROM the 6-DOF block
    flies [t_n, t_{n+1}] with the loads of t_n and the aerodynamic ROM starts from the gust and
    the motion of t_{n+1} (a backward hold: right for zero-order-hold slaves, a one-step lead
    for the ROM FMUs' rate hold, which costs accuracy: README). After the last slave has stepped the
    inputs are refreshed once more, so that feedthrough outputs recorded at t_{n+1} see inputs
    of t_{n+1}.

``jacobi-no-refresh``
    libcosim's fixed-step algorithm (and fmpy's SSP master): every slave steps with the inputs set
    after the previous step; the outputs are recorded as they are after the step, then every
    connection is copied once from them. A feedthrough output is not refreshed after its inputs
    change, so it reaches its target (and the record) one step late. At t0 the connections are
    refreshed as in ``jacobi`` (libcosim iterates its transfers during initialisation). Here to
    check libcosim against a second implementation of its algorithm.

Coupled through FlightDynamics6DOF, whose load inputs are held over a step, both are
first-order accurate in h; :mod:`gustrom.harness.validate` measures the order.

fmpy pitfalls handled here: fmpy's native logger proxy (which formats the messages' varargs)
keeps one global pointer to the latest Python logger, whatever instance logs — so all instances
share one process-wide logger that files each message under the instance name the FMU passes
(instance names are made unique), and the callback objects live as long as the process; each FMU is extracted once per process into its own temporary directory (a loaded shared
library is never overwritten); every instance is terminated and freed by :meth:`Slave.close`
(also on errors, via :class:`Master` as a context manager).
"""
from __future__ import annotations

import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Slave

from gustrom.builder.export.system_structure import Connection, fmu_ports

SCHEMES = ("gauss-seidel", "jacobi", "jacobi-no-refresh")
PROGRESS_STEPS = 1000      #: Master.run reports progress every this many steps

_KEEP_ALIVE: list = []          # callback structures of every instance (see the module docstring)
_MESSAGES: dict[str, list[tuple[int, str]]] = {}   # instance name -> (status, message)
_INSTANCES = iter(range(1, 1 << 62))               # makes instance names unique in the process
_SHARED: dict = {}                                 # the one logger callback object
_EXTRACTED: dict[str, str] = {}  # FMU path -> unzip directory (one per FMU per process)


class CoSimulationError(RuntimeError):
    """A slave refused a call (fmi2Error/fmi2Fatal); the message carries the slave's log."""


def extracted(fmu: Path) -> str:
    """Unzip directory of ``fmu`` (extracted once per process into a fresh temporary directory)."""
    key = str(Path(fmu).resolve())
    if key not in _EXTRACTED:
        _EXTRACTED[key] = fmpy.extract(key, tempfile.mkdtemp(prefix=Path(fmu).stem + "_"))
    return _EXTRACTED[key]


def _log(env, instance, status, category, message) -> None:
    """The process-wide FMI logger: files a message under the instance that logged it."""
    name = instance.decode(errors="replace") if instance else ""
    _MESSAGES.setdefault(name, []).append((int(status), message.decode(errors="replace") if message else ""))


def _callbacks():
    """fmi2CallbackFunctions with the shared logger (kept alive by the caller)."""
    from ctypes import byref

    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    if "logger" not in _SHARED:
        _SHARED["logger"] = fmi2CallbackLoggerTYPE(_log)
    cb = fmi2CallbackFunctions()
    cb.logger = _SHARED["logger"]
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    addLoggerProxy(byref(cb))
    return cb


def start_values(fmu: Path) -> dict[str, float]:
    """Start values of an FMU's Real variables that declare one (e.g. the builder's parameters)."""
    md = fmpy.read_model_description(str(fmu))
    return {v.name: float(v.start) for v in md.modelVariables if v.type == "Real" and v.start is not None}


class Interface:
    """What a master knows of an FMU before instantiating it: value references, ports, output dependencies."""

    def __init__(self, name: str, fmu: Path) -> None:
        self.name = name
        self.fmu_path = Path(fmu)
        self.md = fmpy.read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.variables.items()}
        ports = fmu_ports(fmu)
        self.inputs, self.outputs = list(ports.inputs), list(ports.outputs)
        self.output_dependencies = {u.variable.name: tuple(d.name for d in (u.dependencies or ()))
                                    for u in self.md.outputs}

    def refs(self, names: Sequence[str]) -> list[int]:
        unknown = [n for n in names if n not in self.vr]
        if unknown:
            raise KeyError(f"{self.name} ({self.md.modelName}) has no variables {unknown}")
        return [self.vr[n] for n in names]


class Slave(Interface):
    """One FMU instance under fmpy: logged messages, set/get by variable name."""

    def __init__(self, name: str, fmu: Path) -> None:
        super().__init__(name, fmu)
        self.instance_name = f"{name}#{next(_INSTANCES)}"
        self.messages = _MESSAGES.setdefault(self.instance_name, [])
        self.instance = FMU2Slave(guid=self.md.guid, unzipDirectory=extracted(fmu),
                                  modelIdentifier=self.md.coSimulation.modelIdentifier,
                                  instanceName=self.instance_name)
        callbacks = _callbacks()
        self.instance.instantiate(callbacks=callbacks)
        _KEEP_ALIVE.append(callbacks)
        self.open = True
        self.step_s = 0.0

    def errors(self) -> str:
        """The slave's logged warnings and errors, one per line."""
        return "\n".join(m for s, m in self.messages if s >= 1)

    def call(self, what: str, fn: Callable, *args):
        """Call an FMI function; raise CoSimulationError naming the slave and its log on failure."""
        try:
            return fn(*args)
        except Exception as exc:
            raise CoSimulationError(f"{self.name}: {what} failed ({exc}); log: {self.errors() or '-'}") from None

    def initialise(self, start_values: Mapping[str, float], t0: float) -> None:
        """setupExperiment, enterInitializationMode, set parameters/start values, exitInitializationMode."""
        self.call("setupExperiment", self.instance.setupExperiment, None, t0)
        self.call("enterInitializationMode", self.instance.enterInitializationMode)
        for name, value in start_values.items():
            self.set_values([name], [value])
        self.call("exitInitializationMode", self.instance.exitInitializationMode)

    def set_values(self, names: Sequence[str], values: Iterable[float]) -> None:
        values = list(values)
        refs = self.refs(names)
        reals = [(r, v) for r, v, n in zip(refs, values, names) if self.variables[n].type == "Real"]
        ints = [(r, v) for r, v, n in zip(refs, values, names) if self.variables[n].type in ("Integer", "Enumeration")]
        bools = [(r, v) for r, v, n in zip(refs, values, names) if self.variables[n].type == "Boolean"]
        if reals:
            self.call("setReal", self.instance.setReal, [r for r, _ in reals], [float(v) for _, v in reals])
        if ints:
            self.call("setInteger", self.instance.setInteger, [r for r, _ in ints], [int(v) for _, v in ints])
        if bools:
            self.call("setBoolean", self.instance.setBoolean, [r for r, _ in bools], [bool(v) for _, v in bools])

    def get_reals(self, refs: list[int]) -> list[float]:
        return self.call("getReal", self.instance.getReal, refs)

    def step(self, t: float, h: float) -> None:
        start = _time.perf_counter()
        self.call(f"doStep at t = {t:.6g} s", self.instance.doStep, t, h)
        self.step_s += _time.perf_counter() - start

    def close(self) -> None:
        """fmi2Terminate (if possible) and fmi2FreeInstance, once."""
        if not self.open:
            return
        self.open = False
        try:
            self.instance.terminate()
        except Exception:  # an instance in the error state cannot terminate; it is still freed
            pass
        self.instance.freeInstance()


def refresh_levels(slaves: Mapping[str, Interface], connections: Sequence[Connection]) -> list[list[Connection]]:
    """Connections grouped in the order they must be copied for consistent outputs at one instant.

    A connection from an output with direct feedthrough (its declared dependencies) must wait
    for the connections that set those inputs: level(c) = 1 + max level of the connections
    feeding the inputs c's output depends on (0 if none). A cycle — an algebraic loop a
    fixed-step master cannot resolve — raises ValueError naming the connections.
    """
    feeding = {(c.target, c.input): c for c in connections}
    level: dict[Connection, int] = {}

    def depth(c: Connection, path: tuple) -> int:
        if c in level:
            return level[c]
        if c in path:
            loop = " -> ".join(f"{x.source}.{x.output}" for x in path[path.index(c):])
            raise ValueError(f"algebraic loop through direct feedthrough: {loop}")
        deps = slaves[c.source].output_dependencies.get(c.output, ())
        below = [feeding[(c.source, d)] for d in deps if (c.source, d) in feeding]
        level[c] = 1 + max((depth(b, path + (c,)) for b in below), default=-1)
        return level[c]

    for c in connections:
        depth(c, ())
    n = 1 + max(level.values(), default=-1)
    return [[c for c in connections if level[c] == k] for k in range(n)]


def transfer_groups(interfaces: Mapping[str, Interface], connections: Sequence[Connection]
                    ) -> list[tuple[str, list[int], str, list[int]]]:
    """The connections as vectorised copies: (source, output refs, target, input refs) per slave pair."""
    groups: dict[tuple[str, str], tuple[list[int], list[int]]] = {}
    for c in connections:
        src_refs, dst_refs = groups.setdefault((c.source, c.target), ([], []))
        src_refs.append(interfaces[c.source].vr[c.output])
        dst_refs.append(interfaces[c.target].vr[c.input])
    return [(s, a, t, b) for (s, t), (a, b) in groups.items()]


def step_count(t0: float, t_end: float, h: float) -> int:
    """The number of communication steps h in [t0, t_end] (ValueError unless whole and >= 1)."""
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"communication step must be finite and > 0, got {h!r}")
    n = int(round((t_end - t0) / h))
    if n < 1 or abs(t0 + n * h - t_end) > 1e-9 * max(1.0, abs(t_end)):
        raise ValueError(f"t_end - t0 = {t_end - t0!r} s is not a whole number of steps h = {h!r} s")
    return n


@dataclass
class Result:
    """Recorded outputs: ``time`` (n,) and ``values[(slave, variable)]`` (n,), the wall time of the
    co-simulation loop and of each slave's doStep calls (``step_s``; empty where the master cannot tell)."""

    time: np.ndarray
    values: dict[tuple[str, str], np.ndarray]
    wall_s: float
    step_s: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, key: tuple[str, str]) -> np.ndarray:
        return self.values[key]


class Master:
    """Fixed-step master over named slaves (module docstring for the two calling orders)."""

    def __init__(self, slaves: Mapping[str, Slave], connections: Sequence[Connection], order: Sequence[str],
                 scheme: str = "jacobi") -> None:
        if scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
        if sorted(order) != sorted(slaves):
            raise ValueError(f"order {list(order)} must name every slave {sorted(slaves)} once")
        self.slaves, self.order, self.scheme = dict(slaves), list(order), scheme
        self.links = {target: self._transfers([c for c in connections if c.target == target]) for target in self.order}
        self.levels = [self._transfers(level) for level in refresh_levels(self.slaves, connections)]
        self.levels_flat = self._transfers(connections)

    def _transfers(self, connections: Sequence[Connection]) -> list[tuple[Slave, list[int], Slave, list[int]]]:
        return [(self.slaves[s], a, self.slaves[t], b) for s, a, t, b in transfer_groups(self.slaves, connections)]

    def __enter__(self) -> "Master":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        for s in self.slaves.values():
            s.close()

    def refresh(self) -> None:
        """Copy every connection, level by level (:func:`refresh_levels`): consistent outputs at this instant."""
        for level in self.levels:
            self._copy(level)

    def update_inputs(self, target: str) -> None:
        """Set the inputs of ``target`` from the current outputs of its sources."""
        self._copy(self.links[target])

    def copy_once(self) -> None:
        """Copy every connection from the outputs as they are now, all read before any is set (no refresh)."""
        values = [src.get_reals(src_refs) for src, src_refs, _, _ in self.levels_flat]
        for (_, _, dst, dst_refs), v in zip(self.levels_flat, values):
            dst.call("setReal", dst.instance.setReal, dst_refs, v)

    @staticmethod
    def _copy(transfers) -> None:
        for src, src_refs, dst, dst_refs in transfers:
            dst.call("setReal", dst.instance.setReal, dst_refs, src.get_reals(src_refs))

    def run(self, start_values: Mapping[str, Mapping[str, float]], t_end: float, h: float,
            record: Sequence[tuple[str, str]], t0: float = 0.0,
            progress: Callable[[int], object] | None = None) -> Result:
        """Initialise every slave, co-simulate [t0, t_end] with step h, record ``record`` at every point;
        ``progress(k)`` (e.g. a tqdm bar's update) after every k steps."""
        n = step_count(t0, t_end, h)
        for name in self.order:
            self.slaves[name].initialise(start_values.get(name, {}), t0)
            self.slaves[name].step_s = 0.0
        by_slave: dict[str, tuple[list[int], list[int]]] = {}
        for k, (s, var) in enumerate(record):
            refs, cols = by_slave.setdefault(s, ([], []))
            refs.append(self.slaves[s].refs([var])[0])
            cols.append(k)
        data = np.empty((n + 1, len(record)))
        wall = _time.perf_counter()
        refreshed = self.scheme != "jacobi-no-refresh"
        for i in range(n + 1):
            if refreshed or i == 0:
                self.refresh()
            for s, (refs, cols) in by_slave.items():
                data[i, cols] = self.slaves[s].get_reals(refs)
            if not refreshed:
                self.copy_once()
            if i == n:
                break
            if progress is not None and i % PROGRESS_STEPS == 0:
                progress(min(PROGRESS_STEPS, n - i))
            t = t0 + i * h
            if self.scheme == "gauss-seidel":
                for k, name in enumerate(self.order):
                    if k:
                        self.update_inputs(name)
                    self.slaves[name].step(t, h)
            else:
                for name in self.order:
                    self.slaves[name].step(t, h)
        wall = _time.perf_counter() - wall
        time = t0 + h * np.arange(n + 1)
        return Result(time, {key: data[:, k] for k, key in enumerate(record)}, wall,
                      {name: s.step_s for name, s in self.slaves.items()})
