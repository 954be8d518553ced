"""The split-system aerodynamic ROM against the FOM's own loads under the FOM's own motion."""
import numpy as np
import pytest

from builder.aero_rom import build_aero_rom
from builder.cases import fom_gust, station_gust
from builder.gust_stations import gust_stations
from builder.identification import identify
from builder.pod import pod
from builder.time_domain import trapezoidal


@pytest.fixture(scope="module")
def aero_rom(coarse_fom):
    st, N = gust_stations(coarse_fom)
    return build_aero_rom(coarse_fom, identify(coarse_fom, check=False), pod(coarse_fom), N, st)


def test_stable_and_apparent_mass_convention(coarse_fom, aero_rom):
    assert np.linalg.eigvals(aero_rom.A).real.max() < 0
    # the 6-DOF block's added mass reproduces the FOM's D_ȧ ȧ with ȧ = S ν̇
    nu_dot = np.array([0.1, -0.2, 0.3, 0.01, -0.02, 0.03])
    s = np.diag([-1.0, -1.0, -1.0, 1.0, 1.0, 1.0])
    assert np.allclose(-aero_rom.added_mass @ nu_dot, coarse_fom.aero.D_adot @ (s @ nu_dot))


def test_loads_under_the_foms_motion(coarse_fom, aero_rom):
    f, dt, n, H = coarse_fom, 0.002, 1200, 30.0
    amp = 1e-4 * f.speed
    gust = fom_gust(f, H, amp)
    a_hist, loads = [], []

    def forcing(t):
        u, du = gust(t)
        return f.gust_input("vertical", u, du)

    def record(k, t, w, b):
        u, du = gust(t)
        a, a_dot = f.motion_inputs(w[f.n_fluid:], (f.apply(w) + b)[f.n_fluid:])
        a_hist.append(a)
        loads.append(f.aero.loads(w[:f.n_fluid], a, a_dot, "vertical", u, du) - f.aero.D_adot @ a_dot)

    trapezoidal(f.apply, f.shifted(2 / dt).solve, dt, np.zeros(f.n), forcing, n, record)
    time = dt * np.arange(n + 1)
    g, gd = station_gust(f, aero_rom, H, amp, time)
    y = aero_rom.simulate(np.array(a_hist), g, gd, dt)
    ref = np.array(loads)
    for j in (0, 2, 4):                                   # Fx, Fz, My (the symmetric gust's loads)
        peak = np.max(np.abs(ref[:, j]))
        assert np.sqrt(np.mean((y[:, j] - ref[:, j]) ** 2)) / peak < 1e-3
