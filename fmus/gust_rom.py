"""GustROM FMU: the aerodynamic ROM of the split system GustGenerator -> GustROM <-> FlightDynamics6DOF.

Model (:class:`builder.aero_rom.AeroReducedModel`, real coordinates)::

    dz/dt = A z + B_motion a + B g,      f = C z + D_motion a + D g + D_rate g_dot,

with a = (motion.dV[1..3], motion.omega[1..3]) the relative-wind perturbation at the CG (m/s)
and the body rates (rad/s) — the FlightDynamics6DOF outputs of the same names —, g the gust
velocity at the n_g gust stations (``gust.w[i]``, body z down: an up-gust is negative;
``gust.v[i]`` for a lateral ROM) and g_dot its rate (``gust.w_dot[i]``) — the GustGenerator
outputs of the same names. The outputs f are the body-axis aerodynamic force and moment
perturbations about the CG, ``aero.F[1..3]`` (N) and ``aero.M[1..3]`` (N.m), without the
apparent-mass term (which FlightDynamics6DOF carries as its ``added_mass`` parameter): the
names of FlightDynamics6DOF's inputs, so the FMUs connect one to one.

Calculated parameters: ``station.x[i]`` (body x of the gust stations relative to the CG, forward
positive; set GustGenerator's ``station.x[i]`` to these) and ``added_mass[i,j]`` (the 6x6
apparent-mass matrix M_add of the ROM, informational: copy it to FlightDynamics6DOF's
parameters of the same names).

Time stepping: zero-order hold, as CoupledGustROM. fmi2DoStep(t, h) holds the inputs set for
time t, v_n = (a(t), g(t)), constant over [t, t + h] and advances the state exactly,

    z_{n+1} = Phi z_n + Gamma v_n,   Phi = e^{A h},   Gamma = int_0^h e^{A s} ds [B_motion, B],

from the matrix exponential of the augmented matrix (cached per distinct h). The outputs
f = C z + D_motion a + D g + D_rate g_dot use the current state and the current inputs: they
have direct feedthrough (declared in ModelStructure from the nonzero entries of D_motion, D and
D_rate), are recomputed whenever an input is set, and at the end of a step use the held inputs
until the host sets new ones. The state starts at z = 0; fmi2Reset returns to it.

The matrices travel as ``resources/gust_rom.npz`` (read with ``allow_pickle=False``). At
instantiation the slave checks the SHA-256 the builder wrote into the options, the shapes,
finiteness, the order and that n_g, the direction and the station positions match the
registered ones; a failed check, a non-finite input or a non-finite state is reported as
fmi2Error with the reason logged, never a crash.
"""
from __future__ import annotations

import os

import numpy as np

if __package__:
    from . import _fmu_runtime as rt
    from . import _rom_resource as rr
    from . import _aero_rom_resource as ar
else:  # inside an FMU: the helpers are top-level modules whose names are unique to this FMU
    import importlib

    rt = importlib.import_module(__name__ + "__fmu_runtime")
    rr = importlib.import_module(__name__ + "__rom_resource")
    ar = importlib.import_module(__name__ + "__aero_rom_resource")

from pythonfmu.enums import Fmi2Causality, Fmi2Variability

# pythonfmu's C++ loader finds the slave class with the regex ``^class (\w+)\(\s*Fmi2Slave\s*\):``
# so the base class must be spelled ``Fmi2Slave`` here; it is gustrom's error-handling base.
Fmi2Slave = rt.GustromSlave

MAX_CACHED_STEPS = 16  #: distinct step sizes whose (Phi, Gamma) are kept


class GustROM(Fmi2Slave):
    """FMI 2.0 co-simulation slave of the aerodynamic gust ROM (motion and gust in, body loads out)."""

    author = "gustrom"
    description = ("Aerodynamic gust ROM of the split system: body motion (motion.dV, motion.omega) and gust "
                   "velocities at the ROM stations in, body-axis aerodynamic load perturbations aero.F, aero.M "
                   "out (SI, zero-order hold)")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        opts = self.options
        n = int(opts.get("n_stations", 0))
        self.direction = str(opts.get("direction", "vertical"))
        station_x = [float(x) for x in opts.get("station_x", [])]
        if n < 1 or len(station_x) != n or self.direction not in ar.INPUT_BASES:
            # cannot happen for an FMU written by builder.fmu_export.build_gust_rom
            raise ValueError(f"build options need n_stations >= 1, {n} station_x and a known direction")
        self.n = n
        self.station_x = station_x
        self.u = np.zeros(6 + 2 * n)      # (a, g, g_dot) set by the host
        self.z = np.zeros(0)
        self.y = np.zeros(6)
        self.dirty = True
        self.zoh_cache = None
        self.rom = None
        self.resource_error = ""

        self.w_names, self.w_dot_names = ar.gust_input_names(self.direction, n)
        self.input_names = list(ar.MOTION_NAMES) + self.w_names + self.w_dot_names
        _, _, axis = ar.INPUT_BASES[self.direction]
        for i in range(n):
            self.register_variable(rt.RealVar(
                rt.structured("station.x", i + 1), unit="m", causality=Fmi2Causality.calculatedParameter,
                variability=Fmi2Variability.fixed,
                description=(f"body x of gust station {i + 1} relative to the CG (forward positive), "
                             f"fixed by the ROM: {station_x[i]:.9g} m"),
                getter=lambda i=i: self.station_x[i]))
        for i in range(6):
            for j in range(6):
                self.register_variable(rt.RealVar(
                    rt.structured("added_mass", i + 1, j + 1), unit=ar.added_mass_unit(i, j),
                    causality=Fmi2Causality.calculatedParameter, variability=Fmi2Variability.fixed,
                    description=(f"apparent-mass matrix entry ({i + 1},{j + 1}) of the ROM (informational: "
                                 "the FlightDynamics6DOF parameter of the same name)"),
                    getter=lambda i=i, j=j: self._added_mass(i, j)))
        texts = [m[2] for m in ar.MOTION_INPUTS]
        units = [m[1] for m in ar.MOTION_INPUTS]
        for i in range(n):
            texts.append(f"gust velocity at station {i + 1} ({axis}) (GustGenerator output)")
            units.append("m/s")
        for i in range(n):
            texts.append(f"time rate of {self.w_names[i]} (GustGenerator output)")
            units.append("m/s2")
        for k, name in enumerate(self.input_names):
            self.register_variable(rt.RealVar(
                name, unit=units[k], causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous, start=0.0, description=texts[k],
                getter=lambda k=k: float(self.u[k]), setter=lambda v, k=k: self._set_input(k, v)))
        for k, (name, unit, text) in enumerate(ar.OUTPUTS):
            self.register_variable(rt.RealVar(
                name, unit=unit, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                description=text, getter=lambda k=k: self._output(k)))
        self.finish_registration()
        try:
            self.rom = self._load_resource()
            self.z = np.zeros(self.rom["A"].shape[0])
        except ar.AeroRomResourceError as exc:
            self.resource_error = f"{self.instance_name}: aero ROM resource rejected: {exc}"
            self.fail(self.resource_error)

    # ----------------------------------------------------------------------------------------
    def _load_resource(self) -> dict:
        if not self.resources:
            raise ar.AeroRomResourceError("no resources folder")
        name = str(self.options.get("rom_resource", ar.RESOURCE_NAME))
        path = os.path.join(self.resources, name)
        if not os.path.isfile(path):
            raise ar.AeroRomResourceError(f"file {name!r} not found in the resources folder")
        expected = str(self.options.get("rom_sha256", ""))
        actual = rr.sha256_file(path)
        if actual != expected:
            raise ar.AeroRomResourceError(f"SHA-256 of {name!r} is {actual}, the build recorded "
                                          f"{expected or 'none'} (damaged or replaced resource)")
        order = self.options.get("rom_order")
        return ar.check_aero_rom(ar.load_npz(path), n_stations=self.n, station_x=self.station_x,
                                 direction=self.direction, order=None if order is None else int(order))

    def _added_mass(self, i: int, j: int) -> float:
        return float(self.rom["added_mass"][i, j]) if self.rom is not None else 0.0

    def _set_input(self, k: int, value: float) -> None:
        self.u[k] = float(value)
        self.dirty = True

    def _output(self, k: int) -> float:
        if self.dirty and self.rom is not None:
            rom, n = self.rom, self.n
            a, g, g_dot = self.u[:6], self.u[6:6 + n], self.u[6 + n:]
            self.y = rom["C"] @ self.z + rom["D_motion"] @ a + rom["D"] @ g + rom["D_rate"] @ g_dot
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
            self.zoh_cache = rr.ZohCache(rom["A"], np.hstack([rom["B_motion"], rom["B"]]), MAX_CACHED_STEPS)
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
        z = phi @ self.z + gamma @ self.u[:6 + self.n]
        if not np.all(np.isfinite(z)):
            raise rt.ParameterError("the aero ROM state became non-finite")
        self.z = z
        self.dirty = True
