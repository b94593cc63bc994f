"""verify.numerics.simulate: exact discretization, trajectories and the Monte Carlo estimator.

Every number is compared with an independent computation: closed forms (scalar
Ornstein-Uhlenbeck, Brownian motion), the Gramian route Q_h = X - Phi X Phi', scipy's expm,
and repeated seeds for the honesty of the standard error.
"""

import warnings

import numpy as np
import pytest
import scipy.linalg as sla

from verify.numerics import simulate
from verify.core.errors import InputError, UntrustworthyError
from verify.systems.graph_families import builtin_graph
from verify.claims.workspace import Selection, Workspace, default_cases

from conftest import random_stable


def ou(a, b, h):
    """Closed forms of dx = -a x dt + b dW over a step h."""
    return np.exp(-a * h), b**2 * (1 - np.exp(-2 * a * h)) / (2 * a)


@pytest.fixture(scope="module")
def paper_ws():
    from verify.systems.model import builtin_model

    return Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                               default_cases([4.0, 10.0], 0.0004)))


# ---------------------------------------------------------------------------------------------
# discretization


@pytest.mark.parametrize("a, b, h", [(0.7, 1.3, 0.1), (0.7, 1.3, 25.0), (2e4, 3.0, 1.0)])
def test_scalar_ou_step_matches_closed_form(a, b, h):
    d = simulate.discretize([[-a]], [[b]], h)
    phi, q = ou(a, b, h)
    assert d.Phi[0, 0] == pytest.approx(phi, rel=1e-12, abs=1e-300)
    assert d.Q[0, 0] == pytest.approx(q, rel=1e-12)


def test_intensity_scales_the_step_covariance():
    d1 = simulate.discretize([[-1.0]], [[1.0]], 0.5)
    d2 = simulate.discretize([[-1.0]], [[1.0]], 0.5, intensity=2.0)
    assert d2.Q[0, 0] == pytest.approx(2 * d1.Q[0, 0], rel=1e-14)


def test_van_loan_agrees_with_the_gramian_route(rng):
    # Q_h = X - Phi X Phi' for Hurwitz A: a second, independent computation
    A, B, _ = random_stable(rng, 6, 2, 1)
    h = 0.8
    d = simulate.discretize(A, B, h)
    X = sla.solve_continuous_lyapunov(A, -B @ B.T)
    Phi = sla.expm(A * h)
    assert np.allclose(d.Phi, Phi, rtol=1e-10, atol=1e-12)
    ref = X - Phi @ X @ Phi.T
    assert np.linalg.norm(d.Q - ref, 2) <= 1e-9 * np.linalg.norm(ref, 2)
    st = simulate.stationarity_residual(d, X)
    assert st["holds"] and st["relative"] < 1e-10


def test_stiff_protocol2_loop_discretizes_exactly(paper_ws):
    # the high-gain loop (||A|| ~ 1.5e5 at rho = 10, delta = 4e-4) at a step of ~2 s
    h2 = paper_ws.h2("partial", paper_ws.graphs[0], 10.0, 0.0004)
    red = paper_ws.loop("partial", paper_ws.graphs[0], 10.0, 0.0004).proof
    d = simulate.discretize(red.A, red.B, 2.0)
    assert d.doublings >= 15
    assert d.checks["min_eigenvalue"] >= -d.checks["band"]
    X = np.asarray(h2.gramian, float)
    st = simulate.stationarity_residual(d, X)
    assert st["holds"] and st["relative"] < 1e-9
    # a single Van Loan exponential at the full step loses the covariance to cancellation
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")  # the overflow is the point
        Phi1, Q1 = simulate._van_loan(red.A, red.B @ red.B.T, 2.0)
    assert not (np.isfinite(Q1).all() and np.linalg.norm(X - Phi1 @ X @ Phi1.T - Q1, 2)
                <= 1e-6 * np.linalg.norm(X, 2))


def test_stationarity_check_detects_a_wrong_covariance(rng):
    A, B, _ = random_stable(rng, 4, 1, 1)
    d = simulate.discretize(A, B, 0.5)
    X = sla.solve_continuous_lyapunov(A, -B @ B.T)
    assert not simulate.stationarity_residual(d, 1.01 * X)["holds"]


def test_marginally_stable_matrix_discretizes():
    # Brownian motion: A = 0, Q_h = h B B'
    d = simulate.discretize(np.zeros((2, 2)), [[1.0], [2.0]], 0.3)
    assert np.allclose(d.Phi, np.eye(2))
    assert np.allclose(d.Q, 0.3 * np.array([[1, 2], [2, 4]]), rtol=1e-13)
    assert np.linalg.matrix_rank(d.factor) == 1  # rank one
    assert np.allclose(d.factor, d.factor.T)  # the symmetric square root: unique


def test_psd_factor_clips_rounding_and_refuses_indefinite():
    v = np.array([[1.0], [1.0]]) / np.sqrt(2)
    S = v @ v.T + np.diag([-1e-18, 1e-18])
    F, info = simulate.psd_factor(S)
    assert info["rank"] == 1 and np.allclose(F @ F.T, v @ v.T, atol=1e-15)
    with pytest.raises(UntrustworthyError, match="not positive semidefinite"):
        simulate.psd_factor(np.diag([1.0, -1e-3]))
    with pytest.raises(UntrustworthyError, match="not finite"):
        simulate.psd_factor(np.diag([1.0, np.nan]))


@pytest.mark.parametrize("kwargs, field", [
    ({"A": [[np.nan]], "B": [[1.0]], "h": 1.0}, "A"),
    ({"A": [[-1.0]], "B": [[1.0]], "h": 0.0}, "h"),
    ({"A": [[-1.0]], "B": [[1.0]], "h": 1.0, "intensity": -1.0}, "intensity"),
    ({"A": [[-1.0, 0.0]], "B": [[1.0]], "h": 1.0}, "A"),
    ({"A": [[-1.0]], "B": [[1.0], [2.0]], "h": 1.0}, "B"),
])
def test_bad_input_is_refused(kwargs, field):
    with pytest.raises(InputError) as err:
        simulate.discretize(**kwargs)
    assert err.value.field == field


# ---------------------------------------------------------------------------------------------
# trajectories


def test_deterministic_trajectory_matches_expm(rng):
    A, _, _ = random_stable(rng, 5, 1, 1)
    x0 = rng.standard_normal(5)
    t, x = simulate.deterministic_trajectory(A, x0, 0.1, 30)
    assert t[-1] == pytest.approx(3.0)
    assert np.allclose(x[-1], sla.expm(3.0 * A) @ x0, rtol=1e-10, atol=1e-13)


def test_marginal_network_loop_keeps_the_sync_subspace(paper_ws):
    # starting synchronized (every agent the same state, protocol states 0), x-bar stays 0
    loop = paper_ws.loop("partial", paper_ws.graphs[0], 4.0, 0.0004)
    net = loop.network
    x0 = np.zeros(net.order)
    x0[:loop.N * loop.n] = np.tile([1.0, -0.5, 0.25], loop.N)
    _, x = simulate.deterministic_trajectory(net.A, x0, 0.05, 200)
    assert np.max(np.abs(x @ net.C.T)) <= 1e-9 * np.max(np.abs(x))


def test_shared_noise_is_brownian_motion_for_a_zero_drift():
    # A = 0, B = b: x is b W exactly, and W is the same path whatever A is
    b = np.array([[2.0]])
    t, x, dW = simulate.shared_noise_trajectory(np.zeros((1, 1)), b, [0.0], 0.01, 500, 7)
    assert np.allclose(x[1:, 0], 2.0 * np.cumsum(dW[:, 0]), rtol=1e-12, atol=1e-12)
    _, _, dW2 = simulate.shared_noise_trajectory([[-50.0]], b, [0.0], 0.01, 500, 7)
    assert np.array_equal(dW, dW2)
    _, _, dW3 = simulate.shared_noise_trajectory([[-50.0]], b, [0.0], 0.01, 500, 8)
    assert not np.array_equal(dW, dW3)


def test_noisy_trajectory_variance_from_rest():
    # from x0 = 0, Var x(t) = b^2 (1 - e^{-2at}) / (2a): many replicas as columns
    a, b, h, steps, r = 0.8, 1.5, 0.25, 8, 20000
    _, x = simulate.noisy_trajectory([[-a]], [[b]], np.zeros((1, r)), h, steps, seed=3)
    var = x[-1, 0].var()
    exact = ou(a, b, h * steps)[1]
    assert abs(var - exact) <= 4 * exact * np.sqrt(2 / r)


# ---------------------------------------------------------------------------------------------
# Monte Carlo


def _ou_mc(seed, a=0.9, b=1.2, intensity=1.0, replicas=32, steps=16):
    X = np.array([[b**2 / (2 * a)]])
    mc = simulate.monte_carlo_second_moment([[-a]], [[b]], [np.eye(1)], X, 1 / a, steps,
                                            replicas, seed, intensity=intensity)
    return mc, X[0, 0]


def test_monte_carlo_matches_the_ou_closed_form():
    mc, exact = _ou_mc(11, replicas=256, steps=32)
    assert abs(mc.estimates[0] - exact) <= 3 * mc.standard_errors[0]
    assert mc.standard_errors[0] < 0.05 * exact
    assert mc.stationarity["holds"]


def test_standard_error_is_honest_over_seeds():
    # for an honest SE, z = (estimate - exact) / SE is ~ N(0, 1) (t with 31 dof) over seeds
    z = np.array([(m.estimates[0] - e) / m.standard_errors[0]
                  for m, e in (_ou_mc(seed) for seed in range(300))])
    assert np.mean(np.abs(z) <= 3) >= 0.97
    assert 0.58 <= np.mean(np.abs(z) <= 1) <= 0.78
    assert 0.85 <= z.std() <= 1.2
    assert abs(z.mean()) <= 0.2


def test_wrong_intensity_is_detected():
    mc, exact = _ou_mc(5, intensity=2.0, replicas=128, steps=32)
    assert (mc.estimates[0] - exact) > 10 * mc.standard_errors[0]
    assert mc.estimates[0] == pytest.approx(2 * exact, rel=0.1)


def test_wrong_start_covariance_is_detected():
    # B scaled by 1.5 in the simulation but not in X: the paths relax to 2.25 X
    a, b = 0.9, 1.2
    X = np.array([[b**2 / (2 * a)]])
    mc = simulate.monte_carlo_second_moment([[-a]], [[1.5 * b]], [np.eye(1)], X, 1 / a, 32,
                                            128, 1)
    assert not mc.stationarity["holds"]
    assert mc.estimates[0] - X[0, 0] > 10 * mc.standard_errors[0]


def test_monte_carlo_is_reproducible_by_seed():
    m1, _ = _ou_mc(42)
    m2, _ = _ou_mc(42)
    m3, _ = _ou_mc(43)
    assert np.array_equal(m1.replica_means, m2.replica_means)
    assert not np.array_equal(m1.replica_means, m3.replica_means)


def test_zero_start_with_burn_in_agrees_with_the_gramian(paper_ws):
    # independent of the Gramian start: from rest, discard 12 decay times, then average
    h2 = paper_ws.h2("full", paper_ws.graphs[0], 4.0)
    red = paper_ws.loop("full", paper_ws.graphs[0], 4.0).proof
    a = simulate.slowest_decay_rate(red.A)
    burn, steps, r = 12, 24, 400
    _, x = simulate.noisy_trajectory(red.A, red.B, np.zeros((red.order, r)), 1 / a,
                                     burn + steps, seed=9)
    z2 = np.einsum("kpr->kr", np.einsum("pn,knr->kpr", red.C, x[burn + 1:]) ** 2)
    per_replica = z2.mean(axis=0)
    est, se = per_replica.mean(), per_replica.std(ddof=1) / np.sqrt(r)
    assert abs(est - h2.value**2) <= 3 * se


def test_monte_carlo_refuses_bad_counts():
    with pytest.raises(InputError):
        simulate.monte_carlo_second_moment([[-1.0]], [[1.0]], [np.eye(1)], [[0.5]], 1.0, 4,
                                           1, 0)
    with pytest.raises(InputError):
        simulate.monte_carlo_second_moment([[-1.0]], [[1.0]], [np.eye(2)], [[0.5]], 1.0, 4,
                                           8, 0)


def test_slowest_decay_rate_refuses_unstable():
    with pytest.raises(UntrustworthyError):
        simulate.slowest_decay_rate([[0.1]])
