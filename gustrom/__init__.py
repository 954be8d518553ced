"""gustrom: reduced-order models for gust-load analysis of free-flying aircraft.

The package root is the public API: what a user needs to build and use a ROM from Python (README
"Python API"; docs/design.md for the concepts)::

    import gustrom
    fom = gustrom.assemble("default", preset="coarse")   # trimmed full-order model (FOM)
    modes = gustrom.identify(fom)                         # flight-dynamics eigenmodes
    basis = gustrom.pod(fom)                              # POD modes of the gust response
    rom = gustrom.reduce(fom, modes, basis)               # combined-basis ROM; rom.model: LinearModel

Everything else lives in the layers (``gustrom.core`` < ``gustrom.builder.aircraft`` <
``.fom`` < ``.reduction``, ``.verification`` < ``.export`` < ``.pipeline`` <
``gustrom.harness``), whose modules are importable but not part of this promise.
"""
from gustrom.core.version import VERSION as __version__

from gustrom.builder.aircraft.definition import Aircraft, available_presets, load_aircraft
from gustrom.builder.fom.coupled import FullOrderModel, assemble
from gustrom.builder.fom.derivatives import StabilityDerivatives, stability_derivatives
from gustrom.builder.fom.flight_modes import FlightMode, flight_modes
from gustrom.builder.fom.gust_field import TravellingGust, one_minus_cosine
from gustrom.builder.fom.time_domain import simulate_fom
from gustrom.builder.pipeline.build import BuildOptions, build
from gustrom.builder.pipeline.campaign import run_campaign as campaign
from gustrom.builder.pipeline.cases import fom_gust, station_gust
from gustrom.builder.pipeline.sweep_folder import run_sweep as sweep
from gustrom.builder.reduction.identification import Identification, identify
from gustrom.builder.reduction.pod import PODBasis, pod
from gustrom.builder.reduction.rom import ReducedModel, reduce
from gustrom.builder.verification.checks import Check, run_all as verify
from gustrom.core.errors import GustromError, InputError
from gustrom.core.linear_model import LinearModel
from gustrom.core.trace import Trace, read_csv as read_trace
from gustrom.harness.validate import run_validation as validate

__all__ = [
    "__version__",
    # errors
    "GustromError", "InputError",
    # aircraft and full-order model
    "Aircraft", "load_aircraft", "available_presets", "FullOrderModel", "assemble", "FlightMode", "flight_modes",
    "StabilityDerivatives", "stability_derivatives", "simulate_fom", "TravellingGust", "one_minus_cosine", "verify", "Check",
    # reduction
    "Identification", "identify", "PODBasis", "pod", "ReducedModel", "reduce", "station_gust", "fom_gust",
    # models and traces
    "LinearModel", "Trace", "read_trace",
    # the build and its validation
    "BuildOptions", "build", "validate", "sweep", "campaign",
]
