"""Common slave of the two ROM FMUs: a :class:`LinearModel` stepped by the rate hold (docs/design.md §8).

The FMU's real inputs are the model's inputs u followed by the inputs carrying their rates u̇
(``gust.w_dot[i]`` of ``gust.w[i]``, GustROM's ``motion.dV_dot[j]`` of ``motion.dV[j]``).
fmi2DoStep(t, h) extrapolates u from its value and rate set for time t over [t, t + h] and
advances the state exactly for that input (:class:`gustrom.core.linear_model.RateHold`: state
ξ = x − B′u, matrix exponential cached per distinct h). The outputs use the current state and
inputs, so they have direct feedthrough (declared from the model's nonzero entries), are
recomputed whenever an input is set and, at the end of a step, use the inputs of its start
until the host sets new ones. The state starts at x(0) (:meth:`LinearRomSlave.initial_state`;
zero unless a subclass says otherwise); fmi2Reset returns to it.

The model travels as the resource named in the build options, loaded with the SHA-256 the
builder recorded and checked against the FMU's registered inputs, rate inputs, outputs and gust
stations. A failed check, a non-finite input or a non-finite state is fmi2Error with the reason
logged (for a bad resource at the first call after instantiation), never a crash.
"""
from __future__ import annotations

import os
from typing import Any, Sequence

import numpy as np
from pythonfmu.enums import Fmi2Causality, Fmi2Variability

from ..core.linear_model import LinearModel, ModelFileError, RateHold
from ..core.signals import Signal, gust_inputs, station_parameter
from . import _fmu_runtime as rt

MAX_CACHED_STEPS = 16  #: distinct step sizes whose discretisation is kept

#: (model output name, FMU variable name, unit, description) of one output
Output = tuple[str, str, str, str]


class LinearRomSlave(rt.GustromSlave):
    """Rate-hold slave of a LinearModel resource (module docstring).

    Subclasses define :attr:`what`, :attr:`default_resource`, :meth:`model_inputs` and
    :meth:`output_variables`, and may extend :meth:`register_parameters`, :meth:`check_model`
    and :meth:`initial_state`.
    """

    what = "ROM"                 #: name of the model in messages
    default_resource = ""        #: resource file name if the options do not give one

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        opts = self.options
        n = int(opts.get("n_stations", 0))
        self.direction = str(opts.get("direction", "vertical"))
        self.station_x = [float(x) for x in opts.get("station_x", [])]
        if n < 1 or len(self.station_x) != n:  # cannot happen for an FMU written by gustrom's export
            raise ValueError(f"build options need n_stations >= 1 and {n} station_x")
        self.n = n
        self.stations = tuple((str(name), str(axes)) for name, axes in opts.get("stations", []))
        self.gust_values, self.gust_rates = gust_inputs(self.direction, n)
        self.u_signals, self.rate_signals = self.model_inputs()
        self.outputs = list(self.output_variables())
        self.m = len(self.u_signals)
        self.v = np.zeros(2 * self.m)                # u then u̇
        self.y = np.zeros(len(self.outputs))
        self.xi = np.zeros(0)
        self.dirty = True
        self.model: LinearModel | None = None
        self.stepper: RateHold | None = None
        self.resource_error = ""
        self.register_parameters()
        for k, s in enumerate((*self.u_signals, *self.rate_signals)):
            self.register_variable(rt.RealVar(
                s.name, unit=s.unit, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                start=0.0, description=s.description,
                getter=lambda k=k: float(self.v[k]), setter=lambda value, k=k: self._set_input(k, value)))
        for k, (_, name, unit, text) in enumerate(self.outputs):
            self.register_variable(rt.RealVar(
                name, unit=unit, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                description=text, getter=lambda k=k: self._output(k)))
        self.finish_registration()
        try:
            self.model = self._load_model()
            self.stepper = RateHold(self.model, MAX_CACHED_STEPS)
            self.xi = np.zeros(self.model.order)
        except ModelFileError as exc:
            self.resource_error = f"{self.instance_name}: {self.what} resource rejected: {exc}"
            self.fail(self.resource_error)

    # -- subclass interface --------------------------------------------------------------------
    def model_inputs(self) -> tuple[tuple[Signal, ...], tuple[Signal, ...]]:
        """The model's inputs u and the inputs carrying their rates, in the model's order."""
        raise NotImplementedError

    def output_variables(self) -> Sequence[Output]:
        """The FMU outputs: (model output name, FMU name, unit, description), in the model's output order."""
        raise NotImplementedError

    def check_model(self, model: LinearModel) -> None:
        """Raise ModelFileError if ``model`` is not this FMU's (inputs, outputs, stations)."""
        model.require([s.name for s in self.u_signals], [s.name for s in self.rate_signals], [o[0] for o in self.outputs],
                      extras={"station_x": (self.n,)}, info={"direction": self.direction})
        if not np.array_equal(model.extras["station_x"], np.asarray(self.station_x)):
            raise ModelFileError("station_x differ from the station positions registered in the FMU")
        order = self.options.get("rom_order")
        if order is not None and model.order != int(order):
            raise ModelFileError(f"order {model.order}, the build recorded {int(order)}")

    def register_parameters(self) -> None:
        """Register the station positions (calculated parameters); subclasses add their own."""
        for i, x in enumerate(self.station_x):
            p = station_parameter(i, x)
            self.register_variable(rt.RealVar(
                p.name, unit=p.unit, causality=Fmi2Causality.calculatedParameter, variability=Fmi2Variability.fixed,
                description=p.description, getter=lambda x=x: x))

    def initial_state(self) -> np.ndarray:
        """State x(0) at the start of a run (zero: trimmed flight in still air)."""
        return np.zeros(self.model.order)

    # -- resource ------------------------------------------------------------------------------
    def _load_model(self) -> LinearModel:
        if not self.resources:
            raise ModelFileError("no resources folder")
        name = str(self.options.get("rom_resource", self.default_resource))
        path = os.path.join(self.resources, name)
        if not os.path.isfile(path):
            raise ModelFileError(f"file {name!r} not found in the resources folder")
        model = LinearModel.load(path, sha256=str(self.options.get("rom_sha256", "")))
        self.check_model(model)
        return model

    # -- inputs and outputs --------------------------------------------------------------------
    def _set_input(self, k: int, value: float) -> None:
        self.v[k] = float(value)
        self.dirty = True

    def _output(self, k: int) -> float:
        if self.dirty and self.stepper is not None:
            self.y = self.stepper.outputs(self.xi, self.v[:self.m], self.v[self.m:])
            self.dirty = False
        return float(self.y[k])

    def _check_input_values(self) -> None:
        bad = np.flatnonzero(~np.isfinite(self.v))
        if bad.size:
            names = (*self.u_signals, *self.rate_signals)
            raise rt.ParameterError(f"input '{names[bad[0]].name}' must be finite, got {self.v[bad[0]]!r}")

    # -- GustromSlave interface ----------------------------------------------------------------
    def check_parameters(self) -> None:
        if self.resource_error:
            raise rt.ParameterError(self.resource_error)

    def start(self) -> None:
        self._check_input_values()
        self.xi = self.stepper.start(self.initial_state(), self.v[:self.m])
        self.dirty = True

    def advance(self, t: float, dt: float) -> None:
        self._check_input_values()
        try:
            xi = self.stepper.step(self.xi, self.v[:self.m], self.v[self.m:], dt)
        except OverflowError as exc:
            raise rt.ParameterError(str(exc)) from exc
        if not np.all(np.isfinite(xi)):
            raise rt.ParameterError(f"the {self.what} state became non-finite")
        self.xi = xi
        self.dirty = True
