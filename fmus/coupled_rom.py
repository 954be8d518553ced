"""CoupledGustROM FMU: the paper's monolithic ROM (Eq. 13) — gust in, motion and loads out.

Model (:class:`builder.rom.ReducedModel`, real coordinates)::

    dz/dt = A z + B g + B' g_dot,      y = C z + D g + D' g_dot,

with g the gust velocity at the n_g gust stations (``gust.w[i]``, flight-dynamics body axes,
z down: an up-gust is negative; ``gust.v[i]`` for a lateral ROM) and g_dot its rate
(``gust.w_dot[i]``). The input names are the GustGenerator's output names, so the two FMUs
connect one to one (GustGenerator's ``station.x[i]`` must be set to this FMU's).

Outputs (SI; map from the ROM's ``output_names`` in ``fmus/_rom_resource.OUTPUTS``):
``motion.x, motion.y, motion.z, motion.phi, motion.theta, motion.psi`` and their ``_dot``
rates (perturbations in the trimmed stability frame), ``loads.F[1..3]`` (N) and
``loads.M[1..3]`` (N.m) (body-axis aerodynamic perturbations about the CG), ``CL``, ``Cm``,
``load_factor`` (increments) and ``gaf[1..6]`` (generalised aerodynamic forces of the
mass-normalised rigid-body modes, N/kg^0.5). ``station.x[i]`` (calculated parameters) are the
gust-station positions of the ROM (body x relative to the CG, forward positive).

Time stepping: zero-order hold. fmi2DoStep(t, h) holds the inputs set for time t,
v_n = (g(t), g_dot(t)), constant over [t, t + h] and advances the state exactly for that input,

    z_{n+1} = Phi z_n + Gamma v_n,   Phi = e^{A h},   Gamma = int_0^h e^{A s} ds [B, B'],

from the matrix exponential of the augmented matrix [[A, B, B'], [0, 0, 0]] h, computed once per
distinct h (cached). The outputs are y = C z + D g + D' g_dot with the current state and the
current inputs: they have direct feedthrough (declared in ModelStructure from the nonzero
entries of D and D'), are recomputed whenever an input is set, and at the end of a step use
the held inputs until the host sets new ones. The state starts at z = 0 (trimmed flight, still
air); fmi2Reset returns to it. Compared with the exact first-order hold of
``ReducedModel.simulate`` for sampled inputs the scheme is first-order accurate in h.

The ROM matrices travel as ``resources/coupled_rom.npz`` (read with ``allow_pickle=False``).
At instantiation the slave checks the SHA-256 the builder wrote into the options, the shapes
(A r x r, B and B' r x n_g, C n_y x r, D and D' n_y x n_g), finiteness, the output order, and
that n_g and the station positions match the registered ones; a failed check, a non-finite
input or a non-finite state is reported as fmi2Error with the reason logged (at the first
call after instantiation for a bad resource), never a crash.
"""
from __future__ import annotations

import os

import numpy as np

if __package__:
    from . import _fmu_runtime as rt
    from . import _rom_resource as rr
else:  # inside an FMU: the helpers are top-level modules whose names are unique to this FMU
    import importlib

    rt = importlib.import_module(__name__ + "__fmu_runtime")
    rr = importlib.import_module(__name__ + "__rom_resource")

from pythonfmu.enums import Fmi2Causality, Fmi2Variability

# pythonfmu's C++ loader finds the slave class with the regex ``^class (\w+)\(\s*Fmi2Slave\s*\):``
# so the base class must be spelled ``Fmi2Slave`` here; it is gustrom's error-handling base.
Fmi2Slave = rt.GustromSlave

MAX_CACHED_STEPS = 16  #: distinct step sizes whose (Phi, Gamma) are kept


class CoupledGustROM(Fmi2Slave):
    """FMI 2.0 co-simulation slave of the monolithic gust ROM (gust stations in, motion and loads out)."""

    author = "gustrom"
    description = ("Monolithic gust ROM (paper Eq. 13): gust velocities at the ROM stations in, rigid-body "
                   "motion, body-axis loads, CL, Cm, load factor and GAFs out (SI, zero-order hold)")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        opts = self.options
        n = int(opts.get("n_stations", 0))
        self.direction = str(opts.get("direction", "vertical"))
        station_x = [float(x) for x in opts.get("station_x", [])]
        if n < 1 or len(station_x) != n or self.direction not in rr.INPUT_BASES:
            # cannot happen for an FMU written by builder.fmu_export.build_coupled_rom
            raise ValueError(f"build options need n_stations >= 1, {n} station_x and a known direction")
        self.n = n
        self.station_x = station_x
        n_y = len(rr.OUTPUTS)
        self.u = np.zeros(2 * n)          # (g, g_dot) set by the host
        self.z = np.zeros(0)
        self.y = np.zeros(n_y)
        self.dirty = True
        self.zoh_cache = None
        self.rom = None
        self.resource_error = ""

        self.w_names, self.w_dot_names = rr.input_names(self.direction, n)
        self.input_names = self.w_names + self.w_dot_names
        _, _, axis = rr.INPUT_BASES[self.direction]
        for i in range(n):
            self.register_variable(rt.RealVar(
                rt.structured("station.x", i + 1), unit="m", causality=Fmi2Causality.calculatedParameter,
                variability=Fmi2Variability.fixed,
                description=(f"body x of gust station {i + 1} relative to the CG (forward positive), "
                             f"fixed by the ROM: {station_x[i]:.9g} m"),
                getter=lambda i=i: self.station_x[i]))
        for k, name in enumerate(self.input_names):
            rate = k >= n
            i = k - n if rate else k
            text = (f"time rate of {self.w_names[i]}" if rate else
                    f"gust velocity at station {i + 1} ({axis})")
            self.register_variable(rt.RealVar(
                name, unit="m/s2" if rate else "m/s", causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous, start=0.0, description=text,
                getter=lambda k=k: float(self.u[k]), setter=lambda v, k=k: self._set_input(k, v)))
        for k, (_, name, unit, text) in enumerate(rr.OUTPUTS):
            self.register_variable(rt.RealVar(
                name, unit=unit, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                description=text, getter=lambda k=k: self._output(k)))
        self.finish_registration()
        try:
            self.rom = self._load_resource()
            self.z = np.zeros(self.rom["A"].shape[0])
        except rr.RomResourceError as exc:
            self.resource_error = f"{self.instance_name}: ROM resource rejected: {exc}"
            self.fail(self.resource_error)

    # ----------------------------------------------------------------------------------------
    def _load_resource(self) -> dict:
        if not self.resources:
            raise rr.RomResourceError("no resources folder")
        name = str(self.options.get("rom_resource", rr.RESOURCE_NAME))
        path = os.path.join(self.resources, name)
        if not os.path.isfile(path):
            raise rr.RomResourceError(f"file {name!r} not found in the resources folder")
        expected = str(self.options.get("rom_sha256", ""))
        actual = rr.sha256_file(path)
        if actual != expected:
            raise rr.RomResourceError(f"SHA-256 of {name!r} is {actual}, the build recorded {expected or 'none'} "
                                      "(damaged or replaced resource)")
        return rr.check_rom(rr.load_npz(path), n_stations=self.n, station_x=self.station_x,
                            direction=self.direction)

    def _set_input(self, k: int, value: float) -> None:
        self.u[k] = float(value)
        self.dirty = True

    def _output(self, k: int) -> float:
        if self.dirty and self.rom is not None:
            rom, n = self.rom, self.n
            g, g_dot = self.u[:n], self.u[n:]
            self.y = rom["C"] @ self.z + rom["D"] @ g + rom["D_rate"] @ g_dot
            self.dirty = False
        return float(self.y[k])

    def _check_input_values(self) -> None:
        k = rr.first_non_finite(self.u)
        if k is not None:
            raise rt.ParameterError(f"input '{self.input_names[k]}' must be finite, got {self.u[k]!r}")

    def discretisation(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma) of the zero-order hold for step h (cached per distinct h)."""
        if self.zoh_cache is None:
            rom = self.rom
            self.zoh_cache = rr.ZohCache(rom["A"], np.hstack([rom["B"], rom["B_rate"]]), MAX_CACHED_STEPS)
        try:
            return self.zoh_cache.get(h)
        except OverflowError as exc:
            raise rt.ParameterError(str(exc)) from exc

    # -- GustromSlave interface ---------------------------------------------------------------
    def check_parameters(self) -> None:
        if self.resource_error:
            raise rt.ParameterError(self.resource_error)

    def start(self) -> None:
        self._check_input_values()
        self.z = np.zeros(self.rom["A"].shape[0])
        self.dirty = True

    def advance(self, t: float, dt: float) -> None:
        self._check_input_values()
        phi, gamma = self.discretisation(dt)
        z = phi @ self.z + gamma @ self.u
        if not np.all(np.isfinite(z)):
            raise rt.ParameterError("the ROM state became non-finite")
        self.z = z
        self.dirty = True
