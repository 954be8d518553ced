"""Inertial loads at a monitoring station, nonlinear in the body rates (docs/design.md §2.5).

One implementation for the FOM (:mod:`gustrom.builder.fom.station_loads`) and the
FlightDynamics6DOF FMU (``gustrom.fmus.flight_dynamics``; ``fmus/native/gustrom_station_loads.c``
is its C twin, checked against it to 1e-9). The masses outboard of the cut have mass m, first
moment h = ∫ r dm and inertia J_O about the CG (body axes); an element at r accelerates by
a + ω̇ × r + ω × (ω × r), so the resultant of gravity and the d'Alembert forces on them is

    F = m (g_b − a) − ω̇ × h − ω × (ω × h),
    M_O = h × (g_b − a) − J_O ω̇ − ω × (J_O ω),    M = M_O − p × F

about the station point p, returned in the station's axes (R F, R M) with R the rotation body →
station axes. With g_b the gravity *perturbation* from the 1 g trim (a = ω = ω̇ = 0 there) the
result is the increment from the 1 g trim value, since the loads are affine in g_b.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["StationInertia", "inertial_loads"]


@dataclass(frozen=True)
class StationInertia:
    """The outboard masses and the cut of one station (body axes about the CG, SI)."""

    mass: float                 # kg
    first: np.ndarray           # (3,) h = ∫ r dm, kg m
    inertia: np.ndarray         # (3, 3) J_O, kg m²
    point: np.ndarray           # (3,) station reference point p, m
    rotation: np.ndarray        # (3, 3) body vector → station-axes components


def inertial_loads(st: StationInertia, a_cg: np.ndarray, omega_dot: np.ndarray, gravity: np.ndarray,
                   omega: np.ndarray | None = None) -> np.ndarray:
    """Station loads (6,) = (R F, R M) of the outboard masses (module docstring); ω = 0 if None."""
    h, j = np.asarray(st.first, float), np.asarray(st.inertia, float)
    w = np.zeros(3) if omega is None else np.asarray(omega, float)
    net = np.asarray(gravity, float) - np.asarray(a_cg, float)
    wd = np.asarray(omega_dot, float)
    f = st.mass * net - np.cross(wd, h) - np.cross(w, np.cross(w, h))
    m_cg = np.cross(h, net) - j @ wd - np.cross(w, j @ w)
    m = m_cg - np.cross(np.asarray(st.point, float), f)
    return np.concatenate([st.rotation @ f, st.rotation @ m])
