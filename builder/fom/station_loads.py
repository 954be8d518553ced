"""Shear, bending and torque at the monitoring stations: external and inertial parts (docs/design.md §2.5).

Convention (loads engineering): the station load is the resultant of every force acting on
the part outboard of the cut — aerodynamic, gravity and the d'Alembert inertial forces —
with the moment about the station's reference point p. It equals the load the outboard part
exerts on the inboard part through the cut. Vectors are in body axes (x fwd, y right, z down)
about the CG and are returned in the station's axes (:mod:`gustrom.builder.aircraft.stations`)
as (F, M) = (R F_b, R M_b).

External (aerodynamic) part, forces f_k at points r_k outboard of the cut:

    F = Σ f_k,    M = Σ (r_k − p) × f_k.

Inertial part of the outboard masses (moments m, h = ∫ r dm, J_O = inertia about the CG) for
the CG acceleration a, angular rate ω and acceleration ω̇ and gravity g_b (all body axes); a
mass element at r accelerates by a + ω̇ × r + ω × (ω × r), so

    F = m (g_b − a) − ω̇ × h − ω × (ω × h),
    M_O = h × (g_b − a) − J_O ω̇ − ω × (J_O ω),    M = M_O − p × F,

(own inertias of point masses and the line masses' distributed inertia are in J_O). Linear
about trim (ω = 0) this is a 6 × 9 operator on (a, ω̇, g_b).
"""
from __future__ import annotations

import numpy as np

from gustrom.builder.aircraft.stations import Station
from gustrom.core.atmosphere import G0
from gustrom.core.signals import STATION_LOAD_NAMES as LOAD_NAMES
from gustrom.core.station_inertia import StationInertia, inertial_loads as core_inertial_loads

from .loads import load_transfer
from .rigid_body import skew

__all__ = [
    "LOAD_NAMES", "force_transfer", "external_loads", "inertial_operator", "inertial_loads", "station_inertia",
    "gravity_body",
]

def _to_station(station: Station, f: np.ndarray, m: np.ndarray) -> np.ndarray:
    return np.concatenate([station.rotation @ f, station.rotation @ m])


def force_transfer(station: Station, points: np.ndarray) -> np.ndarray:
    """T (..., 6, 3): station loads of a unit force at each point, [R; R [(r − p)×]] (no mask)."""
    return load_transfer(station.point, station.rotation, points)


def external_loads(station: Station, points: np.ndarray, forces: np.ndarray,
                   on_surface: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Station loads (6,) of forces (..., 3) at points (..., 3), and the outboard mask (...,).

    ``on_surface`` (...,) marks the points of the station's surface (all points if None).
    """
    mask = station.is_outboard(points)
    if on_surface is not None:
        mask &= np.asarray(on_surface, bool)
    r = np.asarray(points, float)[mask]
    f = np.asarray(forces, float)[mask]
    return _to_station(station, f.sum(axis=0), np.cross(r - station.point, f).sum(axis=0)), mask


def inertial_operator(station: Station) -> np.ndarray:
    """L (6 × 9) with loads = L (a, ω̇, g_b): the inertial loads linear about ω = 0 (module docstring)."""
    mm = station.mass
    m, hx, j = mm.mass, skew(mm.first), mm.inertia()
    eye = np.eye(3)
    force = np.hstack([-m * eye, hx, m * eye])
    moment = np.hstack([-hx, -j, hx]) - skew(station.point) @ force
    rot = np.kron(np.eye(2), station.rotation)
    return rot @ np.vstack([force, moment])


def station_inertia(station: Station) -> StationInertia:
    """The outboard masses and cut of ``station`` (:class:`gustrom.core.station_inertia.StationInertia`)."""
    mm = station.mass
    return StationInertia(mm.mass, mm.first, mm.inertia(), station.point, station.rotation)


def inertial_loads(station: Station, a_cg: np.ndarray, omega_dot: np.ndarray, gravity: np.ndarray,
                   omega: np.ndarray | None = None) -> np.ndarray:
    """Inertial station loads (6,) including the centripetal ω × (ω × r) and gyroscopic ω × J ω terms
    (:func:`gustrom.core.station_inertia.inertial_loads`)."""
    return core_inertial_loads(station_inertia(station), a_cg, omega_dot, gravity, omega)


def gravity_body(theta: float, phi: float = 0.0, g: float = G0) -> np.ndarray:
    """Gravity in body axes for pitch θ and roll φ (rad): g (−sin θ, sin φ cos θ, cos φ cos θ)."""
    return g * np.array([-np.sin(theta), np.sin(phi) * np.cos(theta), np.cos(phi) * np.cos(theta)])

