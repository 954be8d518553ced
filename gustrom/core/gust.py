"""CS-25.341(a) discrete '1-cos' gust: profile, travel past the aircraft and design velocity.

Profile (CS-25.341(a)(2)), with s the distance the gust front has travelled past a point and
H the gust gradient (half the gust length)::

    U(s) = (U_ds / 2) (1 - cos(pi s / H))   for 0 <= s <= 2 H,   0 otherwise.

The gust is frozen in the air, which moves past the aircraft at the true airspeed U_inf: the
front passes the point x_front (body or stability x, forward positive) at t_start and the
point x at t_start + (x_front - x) / U_inf, so s(t) = U_inf (t - t_start) - (x_front - x) and
dU/dt = U_inf dU/ds.

Design gust velocity (CS-25.341(a)(5)): U_ds = U_ref F_g (H / 107 m)^(1/6) in EAS, with the
reference gust velocity U_ref = 17.07 m/s EAS at sea level, 13.41 m/s at 4572 m and 6.36 m/s
at 18288 m (linear in between) and the flight-profile alleviation factor (CS-25.341(a)(6))
F_g = (F_gz + F_gm) / 2, F_gz = 1 - Z_mo / 76200 m, F_gm = sqrt(R2 tan(pi R1 / 4)),
R1 = MLW / MTOW, R2 = MZFW / MTOW. It is converted to TAS with the ISA
(:func:`gustrom.core.atmosphere.tas_from_eas`).

Sign convention: U > 0 is an up-gust (the case that raises the load factor). In the z-down
axes of gustrom (body and stability axes) its vertical component is w = UP_GUST_SIGN U = -U;
a lateral gust is v = +U (air moving toward +y); an oblique gust, from 45° between the two, has
w = -U/√2 and v = +U/√2 (:data:`DIRECTION_COMPONENTS`).

The functions take Python floats (the scalar FMU code) or numpy arrays (elementwise).
"""
from __future__ import annotations

import math
from types import SimpleNamespace
from typing import TypeVar

import numpy as np

from .atmosphere import tas_from_eas

__all__ = [
    "UP_GUST_SIGN", "DIRECTION_COMPONENTS", "DIRECTION_CODES", "GRADIENT_MIN", "GRADIENT_MAX", "U_REF_POINTS",
    "one_minus_cosine", "penetration", "reference_gust_velocity_eas",
    "flight_profile_alleviation", "design_gust_velocity_eas", "design_gust_velocity_tas",
]

Value = TypeVar("Value", float, np.ndarray)

#: w = UP_GUST_SIGN * U: the z-down component of an up-gust U > 0.
UP_GUST_SIGN = -1.0
#: gust direction -> (w, v) per unit design velocity U > 0: up-gust, toward +y, and from 45° between them
DIRECTION_COMPONENTS = {"vertical": (UP_GUST_SIGN, 0.0), "lateral": (0.0, 1.0),
                        "oblique": (UP_GUST_SIGN * math.sqrt(0.5), math.sqrt(0.5))}
#: gust direction -> the GustGenerator's ``direction`` parameter
DIRECTION_CODES = {"vertical": 1, "lateral": 2, "oblique": 3}
GRADIENT_MIN, GRADIENT_MAX = 9.0, 107.0  #: CS-25 gust gradient range H, m
U_REF_POINTS = ((0.0, 17.07), (4572.0, 13.41), (18288.0, 6.36))  #: (altitude m, U_ref m/s EAS)
Z_MO_LIMIT = 76200.0  #: m, Z_mo at which F_gz reaches 0

_SCALAR = SimpleNamespace(pi=math.pi, cos=math.cos, sin=math.sin)
_ARRAY = SimpleNamespace(pi=np.pi, cos=np.cos, sin=np.sin)


def _shape(s, gradient: float, u_ds: float, xp: SimpleNamespace):
    """U and dU/ds of the '1-cos' profile inside the gust (0 <= s <= 2 H)."""
    arg = xp.pi * s / gradient
    return 0.5 * u_ds * (1.0 - xp.cos(arg)), 0.5 * u_ds * (xp.pi / gradient) * xp.sin(arg)


def one_minus_cosine(s: Value, gradient: float, u_ds: float) -> tuple[Value, Value]:
    """'1-cos' gust velocity U(s) and its slope dU/ds at penetration ``s`` (m), H = ``gradient``.

    Zero outside 0 <= s <= 2 H. ``s`` is a float or an array (then both results are arrays).
    """
    if isinstance(s, np.ndarray):
        inside = (s >= 0.0) & (s <= 2.0 * gradient)
        u, du = _shape(s, gradient, u_ds, _ARRAY)
        return np.where(inside, u, 0.0), np.where(inside, du, 0.0)
    if s < 0.0 or s > 2.0 * gradient:
        return 0.0, 0.0
    return _shape(s, gradient, u_ds, _SCALAR)


def penetration(t: Value, x: Value, x_front: float, airspeed: float, t_start: float) -> Value:
    """Distance (m) the gust front has travelled past the point ``x`` at time ``t`` (module docstring).

    The front passes ``x_front`` at ``t_start``; x is forward positive. Broadcasts over arrays.
    """
    return airspeed * (t - t_start) - (x_front - x)


def reference_gust_velocity_eas(altitude: float) -> float:
    """CS-25.341(a)(5)(i) reference gust velocity U_ref (m/s EAS) at ``altitude`` (m).

    Linear between the :data:`U_REF_POINTS`; raises ``ValueError`` outside 0..18288 m.
    """
    (h0, u0), (h1, u1), (h2, u2) = U_REF_POINTS
    if not math.isfinite(altitude) or altitude < h0 or altitude > h2:
        raise ValueError(f"'altitude' = {altitude!r} m is outside the CS-25 range "
                         f"[{h0}, {h2}] m (give an explicit 'amplitude' instead)")
    if altitude <= h1:
        return u0 + (u1 - u0) * (altitude - h0) / (h1 - h0)
    return u1 + (u2 - u1) * (altitude - h1) / (h2 - h1)


def flight_profile_alleviation(mlw: float, mtow: float, mzfw: float, zmo: float) -> float:
    """CS-25.341(a)(6) flight-profile alleviation factor F_g (masses in kg, Z_mo in m)."""
    for name, value in (("MLW", mlw), ("MTOW", mtow), ("MZFW", mzfw)):
        if not math.isfinite(value) or value <= 0.0:
            raise ValueError(f"'{name}' must be finite and > 0, got {value!r}")
    if mlw > mtow or mzfw > mtow:
        raise ValueError(f"'MLW' ({mlw!r}) and 'MZFW' ({mzfw!r}) must not exceed 'MTOW' ({mtow!r})")
    if not math.isfinite(zmo) or zmo < 0.0 or zmo >= Z_MO_LIMIT:
        raise ValueError(f"'Zmo' must be in [0, {Z_MO_LIMIT:g}) m, got {zmo!r}")
    r1, r2 = mlw / mtow, mzfw / mtow
    f_gz = 1.0 - zmo / Z_MO_LIMIT
    f_gm = math.sqrt(r2 * math.tan(math.pi * r1 / 4.0))
    return 0.5 * (f_gz + f_gm)


def design_gust_velocity_eas(gradient: float, fg: float, altitude: float) -> float:
    """CS-25.341(a)(5) design gust velocity U_ds = U_ref F_g (H / 107 m)^(1/6) (m/s EAS)."""
    return reference_gust_velocity_eas(altitude) * fg * (gradient / GRADIENT_MAX) ** (1.0 / 6.0)


def design_gust_velocity_tas(gradient: float, fg: float, altitude: float) -> float:
    """Design gust velocity U_ds (m/s TAS) for gust gradient H (m), F_g and pressure altitude (m)."""
    return tas_from_eas(design_gust_velocity_eas(gradient, fg, altitude), altitude)
