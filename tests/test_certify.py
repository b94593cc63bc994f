"""verify.certify, certify_riccati, certify_lyapunov, certify_loops: proofs in ball arithmetic.

Each proof is checked against an independent computation (eigvalsh, scipy's CARE, the float
enumeration, the float loop matrices), and each has negative controls: inputs definite by less
than the rounding of the test, semidefinite, unstable, or without a solution, which must never
come out proved.
"""

import numpy as np
import pytest
import scipy.linalg as sla
from flint import arb, arb_mat, fmpq, fmpq_mat

from verify import certify
from verify.certify import certify_loops, certify_lyapunov, certify_riccati
from verify.numerics import riccati
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.claims.workspace import Workspace, default_selection


@pytest.fixture(scope="module")
def ws():
    return Workspace(default_selection())


# ---------------------------------------------------------------------------------------------
# definiteness


def _spd(n, smallest, seed):
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    d = np.linspace(1.0, 3.0, n)
    d[0] = smallest
    M = Q @ np.diag(d) @ Q.T
    return (M + M.T) / 2


@pytest.mark.parametrize("n", [3, 12, 60])
def test_lower_bound_is_below_the_true_smallest_eigenvalue(n):
    for seed in range(5):
        M = _spd(n, 0.3, seed)
        d = certify.positive_definite(M)
        assert d.holds is True
        true_min = np.linalg.eigvalsh(M)[0]
        assert 0 < d.bound <= true_min * (1 + 1e-12)
        assert d.bound > 0.98 * true_min * 0.99


def test_indefinite_by_a_little_is_never_proved_definite():
    # lambda_min = -1e-10 relative: Rump's float Cholesky may succeed on M itself, but the
    # criterion must not call it definite; the answer is False (witness) or None
    for seed in range(10):
        for n in (4, 50):
            M = _spd(n, -1e-10, seed)
            assert certify.positive_definite(M).holds is not True


def test_definite_by_less_than_the_rounding_cannot_be_decided():
    # n > BALL_LDL_MAX: only Rump's criterion, whose backward error bound is ~1e-13 here
    M = _spd(60, 1e-17, 1)
    d = certify.positive_definite(M)
    assert d.holds is None and "cannot be decided" in d.reason
    # a ball whose radius exceeds the margin: undecided even for a small matrix
    B = arb_mat([[arb(1), arb(0)], [arb(0), arb(1e-10, 1e-9)]])
    assert certify.positive_definite(B).holds is None


def test_exact_float_data_are_decided_exactly_when_small():
    # 1e-18 is an exact binary rational: the ball LDL' proves it, however small
    assert certify.positive_definite(np.diag([1.0, 1e-18])).holds is True
    d = certify.positive_definite(np.diag([1.0, -1e-12]))
    assert d.holds is False and d.bound <= -1e-12 * (1 - 1e-12)


def test_semidefinite_matrices_are_not_definite():
    ones = np.ones((2, 2))
    assert certify.positive_definite(ones).holds is False
    assert certify.positive_definite(fmpq_mat([[1, 1], [1, 1]])).holds is False
    # Gram matrix of rank 2 in R^5, exact rationals
    V = fmpq_mat([[1, 2], [0, 1], [3, fmpq(1, 3)], [1, 1], [2, 0]])
    assert certify.positive_definite(V * V.transpose()).holds is False
    assert certify.positive_definite(V.transpose() * V).holds is True


def test_repeated_eigenvalues_of_a_kronecker_product():
    # I kron M: every eigenvalue 20-fold; no eigenvalue enclosure is needed
    M = np.kron(np.eye(20), np.array([[2.0, 1.0], [1.0, 2.0]]))
    d = certify.positive_definite(M)
    assert d.holds is True and 0.98 <= d.bound <= 1.0
    assert certify.negative_definite(-M).holds is True
    assert certify.negative_definite(M).holds is False


def test_three_routes_agree():
    # Rump (float), LDL' in balls, LDL' over Q: the same answers on small integer matrices
    rng = np.random.default_rng(3)
    for _ in range(20):
        K = rng.integers(-3, 4, size=(4, 4))
        M = (K @ K.T - rng.integers(0, 6) * np.eye(4)).astype(float)
        exact = certify.positive_definite(fmpq_mat(M.astype(int).tolist())).holds
        rump = certify.positive_definite(M).holds
        pivots, bad = certify._ldl_pivots(certify.ball_matrix(M))
        ball = True if bad is None else (False if pivots[bad] <= 0 else None)
        assert rump in (exact, None) and ball in (exact, None)
        assert exact == (np.linalg.eigvalsh(M)[0] > 1e-9) or abs(np.linalg.eigvalsh(M)[0]) < 1e-9


def test_lambda_max_enclosure_contains_the_eigenvalue():
    for seed in range(5):
        M = _spd(8, -0.5, seed) - 1.5 * np.eye(8)
        # eigvalsh is accurate to a few ulps of ||M||, the enclosures are rigorous
        slack = 1e-14 * np.abs(M).sum()
        lo, hi = certify.lambda_max_enclosure(M)
        top = np.linalg.eigvalsh(M)[-1]
        assert lo - slack <= top <= hi + slack and hi - lo < 1e-9
        lo_min, hi_min = certify.lambda_min_enclosure(M)
        assert lo_min - slack <= np.linalg.eigvalsh(M)[0] <= hi_min + slack


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError):
        certify.positive_definite(np.ones((2, 3)))
    with pytest.raises(ValueError):
        certify.positive_definite(fmpq_mat([[1, 2], [3, 4]]))
    assert certify.positive_definite(np.array([[np.inf, 0], [0, 1]])).holds is None


# ---------------------------------------------------------------------------------------------
# Hurwitz proofs


def test_hurwitz_proof_and_its_decay():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((6, 6)) - 4 * np.eye(6)
    proof = certify_lyapunov.prove_hurwitz(A)
    assert proof.proved
    assert 0 < proof.decay <= -np.max(np.linalg.eigvals(A).real)


@pytest.mark.parametrize("A", [
    np.diag(np.ones(9), 1),                           # Jordan block at 0
    np.diag([-1.0, 1e-3]),                            # one eigenvalue at +1e-3
    np.array([[0.0, 1.0], [-1.0, 0.0]]),              # on the axis
])
def test_hurwitz_is_never_proved_for_a_non_hurwitz_matrix(A):
    assert not certify_lyapunov.prove_hurwitz(A).proved


def test_a_ball_that_contains_an_unstable_matrix_is_not_proved():
    Y = np.eye(1)
    A = arb_mat([[arb(-1e-10, 1e-9)]])
    assert not certify_lyapunov.prove_hurwitz(A, Y).proved
    assert certify_lyapunov.prove_hurwitz(arb_mat([[arb(-1e-10, 1e-11)]]), Y).proved


# ---------------------------------------------------------------------------------------------
# Riccati enclosures


def test_P_enclosure_against_scipy(ws):
    proof = ws.P_certified()
    assert proof.proved
    mid, rad = certify.mid_rad(proof.X)
    m = ws.model
    scipy_P = sla.solve_continuous_are(m.A, m.B, np.eye(m.n), np.eye(m.m))
    assert np.abs(mid - scipy_P).max() <= 1e-10 * np.abs(scipy_P).max()
    assert proof.enclosure.radius < 1e-20 and rad.max() < 1e-15   # rad: float rounding of mid
    lo, hi = proof.lambda_min
    assert lo <= np.linalg.eigvalsh(scipy_P)[0] * (1 + 1e-9) and lo > 0
    # the residual at the enclosure contains zero
    a, G, q = certify_riccati.care_data_P_ball(m)
    F = certify_riccati.residual(a, G, q, proof.X)
    assert F.contains(arb_mat(m.n, m.n))


def test_Q_enclosure_against_the_checked_solution(ws):
    # the float64 Q_rho is off by ~2e-9 relative here (delta^-2 = 6e6): the enclosure shows
    # it; the float path's first-order forward error estimate has the right order (it is an
    # estimate, not a bound: here it is 0.8 of the actual error, which is why the proof
    # replaces it)
    from proofs.riccati import _eigenvalue_error

    sol = ws.Q(4.0, 0.0004)
    proof = ws.Q_certified(4.0, 0.0004)
    assert proof.proved
    mid, _ = certify.mid_rad(proof.X)
    actual = np.linalg.norm(mid - sol.X, 2)
    assert actual <= 1e-7 * np.abs(sol.X).max()
    assert 0.1 * actual <= _eigenvalue_error(sol) <= 10 * actual


def test_an_equation_without_a_real_solution_is_not_enclosed():
    # -X^2 - 1 = 0 has no real solution: Newton from 1 wanders, Krawczyk must fail
    a, G, q = arb_mat([[0]]), arb_mat([[1]]), arb_mat([[-1]])
    enc = certify_riccati.enclose_care(a, G, q, np.array([[1.0]]))
    assert not enc.ok


def test_a_singular_riccati_equation_is_not_enclosed():
    # -X^2 = 0: a double root, the Jacobian is singular there
    a, G, q = arb_mat([[0]]), arb_mat([[1]]), arb_mat([[0]])
    enc = certify_riccati.enclose_care(a, G, q, np.array([[1e-9]]))
    assert not enc.ok


def test_a_nearly_singular_equation_is_enclosed_correctly_or_not_at_all():
    # -X^2 + q = 0 with q = 2^-100: X = 2^-50 (nearly a double root)
    q = 2.0 ** -100
    a, G, qb = arb_mat([[0]]), arb_mat([[1]]), arb_mat([[q]])
    enc = certify_riccati.enclose_care(a, G, qb, np.array([[2.0 ** -50 * 1.01]]))
    if enc.ok:
        assert enc.X[0, 0].contains(arb(2.0 ** -50))


def test_Q_beyond_delta_max_is_not_proved(ws):
    # past delta_max no positive definite stabilizing solution exists: whatever float answer
    # is fed in, the proof must not go through
    dmax, _ = ws.delta_max(4.0)
    Q = ws.Q(4.0, dmax / 2).X
    proof = certify_riccati.certified_Q(ws.model, 4.0, 2 * dmax, Q)
    assert not proof.proved


def test_solution_count_against_the_float_enumeration(ws):
    a, G, q = riccati.care_data_P(ws.model)
    sols, complete = riccati.all_symmetric_solutions(a, G, q)
    count = certify_riccati.count_solutions(*certify_riccati.care_data_P_ball(ws.model))
    assert complete and count["decided"]
    assert count["symmetric"] == len(sols)
    assert count["positive_definite"] == sum(np.linalg.eigvalsh(s)[0] > 0 for s in sols) == 1


def test_solution_count_of_a_two_positive_definite_case():
    # X^2 = diag(1, 4) has 4 diagonal real symmetric solutions (+-1, +-2); only (1, 2) is
    # positive definite. With a = -I: -2X - X^2 + 3 I = 0, roots X = 1 and -3 per entry.
    a = arb_mat([[-1, 0], [0, -1]])
    G = arb_mat([[1, 0], [0, 1]])
    q = arb_mat([[3, 0], [0, 8]])
    count = certify_riccati.count_solutions(a, G, q)
    # per entry -2x - x^2 + c = 0: c = 3 -> {1, -3}; c = 8 -> {2, -4}
    assert count["decided"] and count["symmetric"] == 4 and count["positive_definite"] == 1


# ---------------------------------------------------------------------------------------------
# the proofs' matrices


def test_ball_matrices_match_the_float_ones(ws):
    pc = ws.P_certified()
    model = ws.model.with_full_state()
    graph = ws.graphs[0]
    with certify.working_precision():
        M = certify_loops.sync_matrix_full(model, graph, pc.X, 6.0)
        mid, rad = certify.mid_rad(M)
        Lbar, _ = certify.mid_rad(certify_loops.reduced_laplacian_ball(builtin_graph("star:7")))
    assert np.abs(mid - ws.loop("full", graph, 6.0).proof.A).max() < 1e-12
    assert np.array_equal(Lbar, builtin_graph("star:7").reduced_laplacian())


def test_v0_identity_contains_zero_only_at_the_solution(ws):
    pc = ws.Q_certified(4.0, 0.0004)
    with certify.working_precision():
        D = certify_loops.identity_v0(ws.model, pc.X, 4.0, 0.0004)
        assert D.contains(arb_mat(3, 3))
        wrong = pc.X * arb(1 + 1e-6)
        assert not certify_loops.identity_v0(ws.model, wrong, 4.0, 0.0004).contains(
            arb_mat(3, 3))


def test_gain_inequality_fails_for_a_wrong_P(ws):
    # negative control for thm1.hurwitz_A_rhoBBP's proof: P scaled down is no certificate
    model = ws.model.with_full_state()
    pc = ws.P_certified()
    with certify.working_precision():
        assert certify.negative_definite(certify_loops.gain_lyapunov(model, pc.X, 1.0)).holds
        bad = certify.negative_definite(certify_loops.gain_lyapunov(model, pc.X * arb(-1), 1.0))
    assert bad.holds is not True


def test_network_block_of_a_graph_without_spanning_tree_is_not_proved():
    g = builtin_graph("nospan:6:1")
    model = builtin_model("paper")
    with certify.working_precision():
        M = certify_loops.network_block(model, g, 4.0)
    assert not certify_lyapunov.prove_hurwitz(M).proved


def test_the_krawczyk_slope_is_exact_for_any_two_matrices():
    # F(Y) - F(Z) = S(Y, Z) vec(Y - Z) for nonsymmetric Y, Z: the identity Krawczyk rests on
    rng = np.random.default_rng(5)
    n = 3
    a = rng.standard_normal((n, n))
    G = rng.standard_normal((n, n))
    G = G + G.T
    q = np.eye(n)
    Y, Z = rng.standard_normal((n, n)), rng.standard_normal((n, n))
    with certify.working_precision(200):
        ab, Gb, qb, Yb, Zb = (certify.ball_matrix(M) for M in (a, G, q, Y, Z))
        lhs = certify_riccati._vec(certify_riccati.residual(ab, Gb, qb, Yb)
                                   - certify_riccati.residual(ab, Gb, qb, Zb))
        rhs = certify_riccati._slope(ab, Gb, Yb, Zb) * certify_riccati._vec(Yb - Zb)
        assert (lhs - rhs).contains(arb_mat(n * n, 1))
        # a derivative at one end instead of the slope misses the quadratic term H G H
        wrong = certify_riccati._slope(ab, Gb, Yb, Yb) * certify_riccati._vec(Yb - Zb)
        assert not (lhs - wrong).contains(arb_mat(n * n, 1))


def test_float_ends_are_rounded_outward():
    # found by an adversarial review: mid -+ rad and |mid| + rad in round-to-nearest can land
    # inside the true value; the ends come from the balls themselves
    import mpmath as mp

    a, G, q = arb_mat([[0]]), arb_mat([[1]]), arb_mat([[2]])      # X = sqrt(2)
    enc = certify_riccati.enclose_care(a, G, q, np.array([[1.4]]))
    lo, hi = enc.bounds()
    with mp.workdps(40):
        assert mp.mpf(lo[0, 0]) < mp.sqrt(2) < mp.mpf(hi[0, 0])
    # |1| + 2^-53 is 1 in round-to-nearest; the bound must exceed the exact 1 + 2^-53
    bound = certify.frobenius_upper(np.array([[1.0]]), np.array([[2.0 ** -53]]))
    assert arb(bound) > arb(1) + arb(2.0 ** -53)


def test_a_ball_given_as_float_mid_and_rad():
    # (mid, rad) stands for |M - mid| <= rad entrywise: definite when the radius is small,
    # undecided (never "holds") when the ball reaches a singular matrix
    mid = np.diag([1.0, 2.0, 3.0])
    small = certify.positive_definite((mid, np.full((3, 3), 1e-3)))
    assert small.holds is True and 0.98 < small.bound < 1.0   # shift 0.99, ||rad||_F = 3e-3
    wide = certify.positive_definite((mid, np.full((3, 3), 1.0)))   # holds diag(0, 1, 2)
    assert wide.holds is not True
    # the same as the arb ball it stands for
    ball = certify.ball_matrix(mid, np.full((3, 3), 1.0))
    assert certify.positive_definite(ball).holds is wide.holds


def test_mid_rad_contains_every_entry_of_a_product():
    # the vectorized conversion back to floats must enclose each entry of a ball product
    rng = np.random.default_rng(3)
    with certify.working_precision():
        A = certify.ball_matrix(rng.standard_normal((12, 12)))
        B = certify.ball_matrix(rng.standard_normal((12, 12)), np.full((12, 12), 1e-20))
        M = A * B * (arb(1) / 3)
        mid, rad = certify.mid_rad(M)
        for i in range(12):
            for j in range(12):
                assert arb(float(mid[i, j]), float(rad[i, j])).contains(M[i, j])
        exact = certify.ball_matrix(np.array([[0.1, 3.0]]))
        assert (certify.mid_rad(exact)[1] == 0).all()
