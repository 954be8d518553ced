"""CoupledGustROM FMU: the paper's monolithic ROM (Eq. 13) — gust in, motion and loads out (docs/design.md §8).

Model (:class:`gustrom.builder.reduction.rom.ReducedModel`, real coordinates)::

    dz/dt = A z + B g + B' g_dot,      y = C z + D g + D' g_dot,

with g the gust velocity at the n_g gust stations (``gust.w[i]``, body axes, z down: an up-gust
is negative; ``gust.v[i]`` for a lateral ROM) and g_dot its rate (``gust.w_dot[i]``): the
GustGenerator's output names, so the two FMUs connect one to one (set GustGenerator's
``station.x[i]`` to this FMU's).

Outputs (SI, :data:`gustrom.core.signals.COUPLED_ROM_VARIABLES`): ``motion.x … motion.psi`` and
their ``_dot`` rates (perturbations in the trimmed stability frame), ``loads.F[1..3]`` (N) and
``loads.M[1..3]`` (N.m) (body-axis aerodynamic perturbations about the CG, apparent mass
included), ``CL``, ``Cm``, ``load_factor`` (increments), ``gaf[1..6]`` and, for each monitoring
station of the build, its six load increments ``<station>.<component>`` (aerodynamic + inertial, the
trace columns of the same names). ``station.x[i]``
(calculated parameters) are the gust-station positions of the ROM.

Initial state: the parameters ``initial.x … initial.psi`` (a rigid-body displacement χ0 of the
trimmed aircraft in stability axes, rates zero, air at rest; default 0) give z(0) = Z0 χ0 with
Z0 the ROM's oblique projection of the six unit displacements (the model's ``initial_map``).
Time stepping, feedthrough, resource checks and errors: ``_linear_rom_slave``.
"""
from __future__ import annotations

import numpy as np
from pythonfmu.enums import Fmi2Causality

from ..core.linear_model import LinearModel, ModelFileError
from ..core.signals import INITIAL_PARAMETERS, SIGNALS, Signal, coupled_rom_variables, station_signals
from . import _fmu_runtime as rt
from . import _linear_rom_slave as lrs

RESOURCE_NAME = "coupled_rom.npz"


class CoupledGustROM(lrs.LinearRomSlave):
    """FMI 2.0 co-simulation slave of the monolithic gust ROM (gust stations in, motion and loads out)."""

    author = "gustrom"
    description = ("Monolithic gust ROM (paper Eq. 13): gust velocities at the ROM stations in, rigid-body "
                   "motion, body-axis loads, CL, Cm, load factor and GAFs out (SI, rate hold)")
    what = "ROM"
    default_resource = RESOURCE_NAME

    def model_inputs(self) -> tuple[tuple[Signal, ...], tuple[Signal, ...]]:
        return self.gust_values, self.gust_rates

    def output_variables(self) -> list[lrs.Output]:
        signals = {**SIGNALS, **{s.name: s for s in station_signals(self.stations)}}
        return [(n, fmu, signals[n].unit, signals[n].description) for n, fmu in coupled_rom_variables(self.stations).items()]

    def register_parameters(self) -> None:
        super().register_parameters()
        for p in INITIAL_PARAMETERS:
            self.add_real(p.name, 0.0, causality=Fmi2Causality.parameter, unit=p.unit, description=p.description)

    def check_model(self, model: LinearModel) -> None:
        super().check_model(model)
        if model.extras.get("initial_map", np.zeros(0)).shape != (model.order, 6):
            raise ModelFileError(f"extra 'initial_map' must be ({model.order}, 6)")

    def check_parameters(self) -> None:
        super().check_parameters()
        for p in INITIAL_PARAMETERS:
            rt.check_finite(p.name, self.values[p.name])

    def initial_state(self) -> np.ndarray:
        chi0 = np.array([self.values[p.name] for p in INITIAL_PARAMETERS])
        return self.model.extras["initial_map"] @ chi0
