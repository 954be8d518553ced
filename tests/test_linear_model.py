"""gustrom.core.linear_model and .discretisation against independent solutions: closed forms, SciPy's expm
and ODE integrator, the direct transfer function; the file form and its checks."""
from __future__ import annotations

import hashlib
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as la
from scipy.integrate import solve_ivp

from gustrom.core.discretisation import expm, linear_hold
from gustrom.core.linear_model import LinearModel, ModelFileError
from gustrom.core.signals import Signal

U = (Signal("u1", "m/s", "first input"), Signal("u2", "m/s", "second input"))
UD = (Signal("u1_dot", "m/s2", "rate of u1"), Signal("u2_dot", "m/s2", "rate of u2"))
Y = (Signal("y1", "N", "first output"), Signal("y2", "N.m", "second output"), Signal("y3", "1", "third output"))


def model(seed: int = 0, **changes) -> LinearModel:
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((4, 4))
    a -= (np.max(np.linalg.eigvals(a).real) + 0.5) * np.eye(4)
    m = LinearModel(a, rng.standard_normal((4, 2)), 0.3 * rng.standard_normal((4, 2)), rng.standard_normal((3, 4)),
                    rng.standard_normal((3, 2)), rng.standard_normal((3, 2)), U, UD, Y,
                    extras={"station_x": np.array([1.0, -2.0])}, info={"direction": "vertical"})
    return replace(m, **changes) if changes else m


def test_expm_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    for scale in (1e-3, 0.5, 5.0, 80.0):
        m = rng.standard_normal((20, 20)) * scale / 4
        ref = la.expm(m)
        assert np.max(np.abs(expm(m) - ref)) <= 1e-13 * np.max(np.abs(ref))


def test_hold_is_exact_for_a_ramp() -> None:
    # ż = −2z + v, v = t: z(t) = t/2 − 1/4 + e^{−2t}/4 from z(0) = 0
    phi, g0, g1 = linear_hold(np.array([[-2.0]]), np.array([[1.0]]), 0.1)
    z, t = 0.0, 0.0
    for _ in range(30):
        z = phi[0, 0] * z + g0[0, 0] * t + g1[0, 0] * 0.1
        t += 0.1
    assert z == pytest.approx(t / 2 - 0.25 + np.exp(-2 * t) / 4, abs=1e-14)


def test_a_large_input_matrix_costs_the_state_transition_no_accuracy() -> None:
    """Φ of the hold is e^{Ah} to round-off however large B is (the Van Loan matrix carries Bh/β, β = 2^k):
    with Bh as it is (‖Bh‖ ~ 1e5) the extra squarings put 3.6e-12 into Φ — an integrator's drift over a run.
    Γ₀, Γ₁ against the closed forms of an integrator and a first-order lag."""
    rng = np.random.default_rng(3)
    a = np.diag([0.0, -1.0, -50.0]) + 0.1 * rng.standard_normal((3, 3))
    a[0] = [0.0, 1.0, 0.0]
    b = 1e7 * rng.standard_normal((3, 4))
    h = 0.004
    phi, g0, g1 = linear_hold(a, b, h)
    assert np.max(np.abs(phi - la.expm(a * h))) <= 1e-15
    big = la.expm(np.block([[a * h, b * h, np.zeros((3, 4))], [np.zeros((4, 7)), np.eye(4)],
                            [np.zeros((4, 11))]]))
    for mine, ref in ((g0, big[:3, 3:7]), (g1, big[:3, 7:])):
        assert np.max(np.abs(mine - ref)) <= 1e-13 * np.max(np.abs(ref))
    lam, bb = -3.0, np.array([[5e8]])
    _, g0, g1 = linear_hold(np.array([[lam]]), bb, h)
    assert g0[0, 0] == pytest.approx(bb[0, 0] * np.expm1(lam * h) / lam, rel=1e-14)
    assert g1[0, 0] == pytest.approx(bb[0, 0] * (np.expm1(lam * h) - lam * h) / (lam ** 2 * h), rel=1e-12)


@pytest.mark.parametrize("hold", ["rate", "linear"])
def test_simulate_matches_an_ode_integrator(hold) -> None:
    """Inputs u(t) = (sin 3t, t²): the rate hold is second order, the linear hold too; both against solve_ivp."""
    m = model()
    dt, n = 0.001, 1001
    t = dt * np.arange(n)
    u = np.column_stack([np.sin(3 * t), t**2])
    u_dot = np.column_stack([3 * np.cos(3 * t), 2 * t])

    def rhs(tt, x):
        return m.A @ x + m.B @ np.array([np.sin(3 * tt), tt**2]) + m.B_rate @ np.array([3 * np.cos(3 * tt), 2 * tt])

    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(4), t_eval=t, rtol=1e-12, atol=1e-14, method="DOP853")
    ref = sol.y.T @ m.C.T + u @ m.D.T + u_dot @ m.D_rate.T
    y = m.simulate(u, u_dot, dt, hold=hold).array()
    assert np.max(np.abs(y - ref)) < 1e-5 * np.max(np.abs(ref))


def test_rate_hold_is_exact_for_inputs_linear_in_time() -> None:
    """For u = u0 + c t the rate hold is exact at any step (closed form through the augmented expm)."""
    m = model(2)
    u0, c = np.array([0.3, -1.0]), np.array([2.0, 0.5])
    for dt in (0.5, 0.05):
        t = dt * np.arange(9)
        y = m.simulate(u0 + np.outer(t, c), np.tile(c, (9, 1)), dt).array()[-1]
        # exact: x(T) from the augmented system d/dt (x, u) with u̇ = c constant
        aug = np.zeros((4 + 2 + 1, 4 + 2 + 1))
        aug[:4, :4], aug[:4, 4:6], aug[:4, 6] = m.A, m.B, m.B_rate @ c
        aug[4:6, 6] = c
        x = la.expm(aug * t[-1]) @ np.concatenate([np.zeros(4), u0, [1.0]])
        exact = m.C @ x[:4] + m.D @ x[4:6] + m.D_rate @ c
        np.testing.assert_allclose(y, exact, rtol=1e-11, atol=1e-12)


def test_frequency_response_is_the_transfer_function() -> None:
    m = model(3)
    s = 0.2 + 1.7j
    u_hat = np.array([1.0, 0.5 - 0.2j])
    direct = (m.C @ la.solve(s * np.eye(4) - m.A, m.B + s * m.B_rate) + m.D + s * m.D_rate) @ u_hat
    np.testing.assert_allclose(m.frequency_response(s, u_hat), direct, rtol=1e-13)


def test_feedthrough_names_the_direct_inputs() -> None:
    m = model(4, B_rate=np.zeros((4, 2)), D=np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 2.0]]),
              D_rate=np.array([[0.0, 0.0], [0.0, 0.0], [3.0, 0.0]]))
    assert m.feedthrough() == {"y1": ["u1"], "y2": [], "y3": ["u2", "u1_dot"]}


@pytest.mark.parametrize("changes, text", [
    ({"A": np.zeros((4, 3))}, "'A' must be square"),
    ({"B": np.zeros((4, 3))}, "'B' has shape (4, 3), expected (4, 2)"),
    ({"D_rate": np.zeros((2, 2))}, "'D_rate' has shape"),
    ({"C": np.full((3, 4), np.nan)}, "'C' has a non-finite entry at (0, 0)"),
    ({"rates": UD[:1]}, "1 rate inputs"),
    ({"outputs": (Y[0], Y[0], Y[1])}, "output names are not unique"),
    ({"extras": {"station_x": np.array([np.inf])}}, "extra station_x"),
])
def test_construction_checks_name_the_problem(changes, text) -> None:
    with pytest.raises(ValueError, match=text.replace("(", r"\(").replace(")", r"\)")):
        model(**changes)


def test_file_round_trip_is_exact_and_byte_reproducible(tmp_path) -> None:
    m = model(5)
    path = m.save(tmp_path / "m.npz")
    back = LinearModel.load(path, sha256=hashlib.sha256(path.read_bytes()).hexdigest())
    for key in ("A", "B", "B_rate", "C", "D", "D_rate"):
        np.testing.assert_array_equal(getattr(back, key), getattr(m, key))
    assert back.inputs == m.inputs and back.rates == m.rates and back.outputs == m.outputs
    assert back.info == m.info and np.array_equal(back.extras["station_x"], m.extras["station_x"])
    assert back.to_bytes() == m.to_bytes() == model(5).to_bytes()


def test_bad_files_are_refused_with_their_name(tmp_path) -> None:
    good = model(6).save(tmp_path / "good.npz")
    with pytest.raises(ModelFileError, match="good.npz: SHA-256"):
        LinearModel.load(good, sha256="0" * 64)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelFileError, match="junk.npz: not a valid gustrom model file"):
        LinearModel.load(tmp_path / "junk.npz")
    with pytest.raises(ModelFileError, match="missing.npz: cannot read"):
        LinearModel.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "other.npz", A=np.eye(2))
    with pytest.raises(ModelFileError, match="other.npz: not a gustrom.LinearModel file"):
        LinearModel.load(tmp_path / "other.npz")
    np.savez(tmp_path / "pickled.npz", schema=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ModelFileError, match="pickled.npz: not a valid gustrom model file"):
        LinearModel.load(tmp_path / "pickled.npz")


def test_require_names_what_differs() -> None:
    m = model(7)
    m.require(["u1", "u2"], ["u1_dot", "u2_dot"], ["y1", "y2", "y3"], extras={"station_x": (2,)},
              info={"direction": "vertical"})
    with pytest.raises(ModelFileError, match="outputs"):
        m.require(["u1", "u2"], ["u1_dot", "u2_dot"], ["y1", "y3", "y2"])
    with pytest.raises(ModelFileError, match="'station_x' is \\(2,\\), expected shape \\(3,\\)"):
        m.require(["u1", "u2"], ["u1_dot", "u2_dot"], ["y1", "y2", "y3"], extras={"station_x": (3,)})
    with pytest.raises(ModelFileError, match="direction is 'vertical', expected 'lateral'"):
        m.require(["u1", "u2"], ["u1_dot", "u2_dot"], ["y1", "y2", "y3"], info={"direction": "lateral"})


def test_select_outputs_keeps_the_rows_of_the_named_outputs() -> None:
    m = model(8)
    part = m.select_outputs(["y3", "y1"])
    assert part.output_names == ("y3", "y1")
    for key in ("C", "D", "D_rate"):
        np.testing.assert_array_equal(getattr(part, key), getattr(m, key)[[2, 0]])
    assert part.A is not None and np.array_equal(part.A, m.A) and part.extras.keys() == m.extras.keys()
    assert m.select_outputs(list(m.output_names)).to_bytes() == m.to_bytes()
    with pytest.raises(ModelFileError, match=r"lack \['y9'\]"):
        m.select_outputs(["y1", "y9"])
