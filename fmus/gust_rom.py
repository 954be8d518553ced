"""GustROM FMU: the aerodynamic ROM of the split system GustGenerator → GustROM ⇄ FlightDynamics6DOF.

Model (:func:`gustrom.builder.reduction.aero_rom.build_aero_rom`, docs/design.md §7)::

    dz/dt = A z + B_a a + B_g g,      y = C z + D_a a + D_g g + D_g' g_dot,

with a = (motion.dV[1..3], motion.omega[1..3]) the relative-wind perturbation at the CG (m/s)
and the body rates (rad/s) — the FlightDynamics6DOF outputs of the same names, as are their rates
``motion.dV_dot``, ``motion.omega_dot`` (they shape the hold of a over a step; leave them 0 for a
zero-order hold of the motion) —, g the gust velocity at the n_g gust stations and g_dot its
rate — the GustGenerator outputs of the same names. The outputs
(:data:`gustrom.core.signals.AERO_ROM_VARIABLES`) are the body-axis aerodynamic force and moment
perturbations about the CG ``aero.F[1..3]``, ``aero.M[1..3]`` without the apparent-mass term
(FlightDynamics6DOF carries it as its ``added_mass``) — FlightDynamics6DOF's input names —, and,
linear in them, ``CL``, ``Cm`` and ``gaf[1..6]`` (without the turning of the trim loads, which
the 6-DOF block rotates with the body), and for each monitoring station of the build the aerodynamic part
of its loads without the apparent-mass term, ``aero.<station>.<component>`` — FlightDynamics6DOF's inputs
of those names, to which it adds the apparent-mass and inertial parts.

Calculated parameters: ``station.x[i]`` and ``added_mass[i,j]`` (the ROM's 6 × 6 apparent-mass
matrix M_add, informational: copy it to FlightDynamics6DOF's parameters of the same names).
Time stepping, feedthrough, resource checks and errors: ``_linear_rom_slave``.
"""
from __future__ import annotations

import numpy as np
from pythonfmu.enums import Fmi2Causality, Fmi2Variability

from ..core.linear_model import LinearModel, ModelFileError
from ..core.signals import (AERO_ROM_SIGNALS, MOTION_INPUTS, MOTION_RATES, Signal, added_mass_parameter,
                            aero_rom_variables, station_signals)
from . import _fmu_runtime as rt
from . import _linear_rom_slave as lrs

RESOURCE_NAME = "gust_rom.npz"


class GustROM(lrs.LinearRomSlave):
    """FMI 2.0 co-simulation slave of the aerodynamic gust ROM (motion and gust in, body loads out)."""

    author = "gustrom"
    description = ("Aerodynamic gust ROM of the split system: body motion (motion.dV, motion.omega) and gust "
                   "velocities at the ROM stations in, body-axis aerodynamic load perturbations aero.F, aero.M, "
                   "CL, Cm and GAFs out (SI, rate hold)")
    what = "aero ROM"
    default_resource = RESOURCE_NAME

    def model_inputs(self) -> tuple[tuple[Signal, ...], tuple[Signal, ...]]:
        return MOTION_INPUTS + self.gust_values, MOTION_RATES + self.gust_rates

    def output_variables(self) -> list[lrs.Output]:
        names = aero_rom_variables(self.stations)
        signals = AERO_ROM_SIGNALS + station_signals(self.stations, aerodynamic_only=True)
        return [(s.name, names[s.name], s.unit, s.description) for s in signals]

    def register_parameters(self) -> None:
        super().register_parameters()
        for i in range(6):
            for j in range(6):
                p = added_mass_parameter(i, j)
                self.register_variable(rt.RealVar(
                    p.name, unit=p.unit, causality=Fmi2Causality.calculatedParameter, variability=Fmi2Variability.fixed,
                    description=p.description, getter=lambda i=i, j=j: self._added_mass(i, j)))

    def check_model(self, model: LinearModel) -> None:
        super().check_model(model)
        if model.extras.get("added_mass", np.zeros(0)).shape != (6, 6):
            raise ModelFileError("extra 'added_mass' must be 6 x 6")

    def _added_mass(self, i: int, j: int) -> float:
        return float(self.model.extras["added_mass"][i, j]) if self.model is not None else 0.0
