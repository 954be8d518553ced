"""Time-domain response of the linear FOM (and of the fluid model alone) by implicit integration.

The trapezoidal rule (Crank–Nicolson; A-stable, second order) for dw/dt = A w + b(t):

    (I − h/2 A) w_{n+1} = (I + h/2 A) w_n + h/2 (b_n + b_{n+1}),

and since I − h/2 A = −(h/2)(A − σI) with σ = 2/h, each step is one product with A and one
shifted solve with the factorisation made once for σ (O(n_f) per step).

Traces of the coupled FOM hold, per time: χ = (x, y, z, φ, θ, ψ) and χ̇ (stability axes), the
body-axis aerodynamic force and moment perturbations about the CG, ΔC_L, ΔC_m, the load-factor
increment, the six generalised forces and the monitoring-station load increments
(:attr:`FullOrderModel.signals`).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from tqdm import tqdm

from gustrom.core.signals import TRACE_SIGNALS, Signal
from gustrom.core.trace import Trace

from .aerodynamics import AIRCRAFT_ROWS, AeroStateSpace
from .coupled import FullOrderModel
from .gust_field import TravellingGust

Forcing = Callable[[float], np.ndarray]


def trapezoidal(apply: Callable[[np.ndarray], np.ndarray], solve_shifted: Callable[[np.ndarray], np.ndarray],
                dt: float, w0: np.ndarray, forcing: Forcing, n_steps: int,
                record: Callable[[int, float, np.ndarray, np.ndarray], None], progress: str | None = None) -> np.ndarray:
    """Integrate dw/dt = A w + b(t) with the trapezoidal rule; ``solve_shifted`` is (A − (2/dt) I)⁻¹.

    ``record(step, t, w, b)`` is called at every time level including t = 0. Returns the final state.
    """
    sigma = 2.0 / dt
    w = np.array(w0, dtype=float)
    b = forcing(0.0)
    record(0, 0.0, w, b)
    steps = range(1, n_steps + 1)
    if progress:
        steps = tqdm(steps, desc=progress, unit="step", leave=False, mininterval=0.5)
    for n in steps:
        t = n * dt
        b_next = forcing(t)
        rhs = w + 0.5 * dt * (apply(w) + b + b_next)
        w = -sigma * solve_shifted(rhs)
        b = b_next
        record(n, t, w, b)
    return w


def stack_outputs(out: dict[str, np.ndarray]) -> np.ndarray:
    """:meth:`FullOrderModel.outputs` of one state (n,) or a batch (n, k) as the vector (n_y,) or (n_y, k)
    in the order of :attr:`FullOrderModel.signals`."""
    scalars = [np.asarray(out[key])[None, ...] for key in ("CL", "Cm", "load_factor")]
    stations = out["stations"].reshape((-1,) + out["stations"].shape[2:])
    return np.concatenate([out["chi"], out["chi_dot"], out["force_body"], out["moment_body"], *scalars, out["gaf"],
                           stations])


def simulate_fom(fom: FullOrderModel, t_end: float, dt: float, *, gust: TravellingGust | None = None,
                 direction: str = "vertical", w0: np.ndarray | None = None,
                 progress: str | None = None, gusts: Mapping[str, TravellingGust] | None = None) -> Trace:
    """Linear FOM response to a travelling gust and/or an initial disturbance ``w0``.

    ``gust`` blows along ``direction``; ``gusts`` instead maps gust directions to the gusts that blow
    along them at the same time (e.g. a gust from 45°: a vertical and a lateral component).
    """
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"simulate_fom: need dt > 0 and t_end > 0 (got dt={dt}, t_end={t_end})")
    if gust is not None and gusts is not None:
        raise ValueError("simulate_fom: give gust (with direction) or gusts, not both")
    fields = dict(gusts) if gusts is not None else ({direction: gust} if gust is not None else {})
    n_steps = int(round(t_end / dt))
    solver = fom.shifted(2.0 / dt)
    zero_u = np.zeros(fom.lattice.n_panels)
    zero_w = np.zeros(fom.n)

    def gusts_at(t: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {d: g(t) for d, g in fields.items()}

    def forcing(t: float) -> np.ndarray:
        parts = [fom.gust_input(d, u, du) for d, (u, du) in gusts_at(t).items()]
        return sum(parts[1:], parts[0]) if parts else fom.gust_input(direction, zero_u, zero_u)

    data = np.zeros((n_steps + 1, len(fom.signals)))

    def record(n: int, t: float, w: np.ndarray, b: np.ndarray) -> None:
        at = list(gusts_at(t).items())
        d0, (u0, du0) = at[0] if at else (direction, (zero_u, zero_u))
        y = stack_outputs(fom.outputs(w, fom.apply(w) + b, d0, u0, du0))
        for d, (u, du) in at[1:]:            # the other directions' direct feedthrough
            y = y + stack_outputs(fom.outputs(zero_w, zero_w, d, u, du))
        data[n] = y

    start = np.zeros(fom.n) if w0 is None else w0
    trapezoidal(fom.apply, solver.solve, dt, start, forcing, n_steps, record, progress)
    return trace_of(dt * np.arange(n_steps + 1), data, fom.signals)


def trace_of(time: np.ndarray, data: np.ndarray, signals: tuple[Signal, ...] = TRACE_SIGNALS) -> Trace:
    """A trace of ``signals`` (default :data:`gustrom.core.signals.TRACE_SIGNALS`) from their values (n_t, n_y)."""
    return Trace(time, {s.name: data[:, i] for i, s in enumerate(signals)}, {s.name: s.unit for s in signals})


def simulate_aero(aero: AeroStateSpace, t_end: float, dt: float,
                  motion: Callable[[float], tuple[np.ndarray, np.ndarray]], gust: TravellingGust | None = None,
                  direction: str = "vertical", rows: slice = AIRCRAFT_ROWS) -> tuple[np.ndarray, np.ndarray]:
    """Loads history (n_t, 6) of the fluid model alone under prescribed motion a(t), ȧ(t) and gust.

    ``rows`` picks the load sets (:meth:`AeroStateSpace.loads`): e.g. ``ALL_ROWS`` for (n_t, 6k).
    """
    n_steps = int(round(t_end / dt))
    solver = aero.shifted(2.0 / dt)
    zero_u = np.zeros(aero.lattice.n_panels)

    def inputs(t: float):
        a, a_dot = motion(t)
        u, du = gust(t) if gust is not None else (zero_u, zero_u)
        return a, a_dot, u, du

    def forcing(t: float) -> np.ndarray:
        a, _, u, _ = inputs(t)
        return aero.B_a @ a + aero.gust_input(direction, u)

    loads = np.zeros((n_steps + 1, aero.load_rows.C_w[rows].shape[0]))

    def record(n: int, t: float, w: np.ndarray, b: np.ndarray) -> None:
        a, a_dot, u, du = inputs(t)
        loads[n] = aero.loads(w, a, a_dot, direction, u, du, rows)

    trapezoidal(aero.apply_ff, solver.solve, dt, np.zeros(aero.n_fluid), forcing, n_steps, record)
    return dt * np.arange(n_steps + 1), loads
