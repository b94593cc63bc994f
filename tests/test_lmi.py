"""LMI cross-checks: known optima, the Gramian / Hamiltonian methods, fail-closed statuses.

Accuracies asserted here were measured (module docstring of verify.numerics.lmi): with Clarabel's
tolerances at 1e-9 the worst relative disagreement over 80 random systems was 2.5e-9 for
both H2^2 and H-infinity; the tests allow 1e-7.
"""

import cvxpy as cp
import numpy as np
import pytest
from scipy import linalg

from verify.numerics import lmi, norms
from verify.core.errors import InputError

from conftest import random_stable

H2_REL = 1e-7      # measured worst 2.5e-9
HINF_REL = 1e-7    # measured worst 2.5e-9
GAMMA_STEP = 1e-4  # relative distance of the gamma probes above / below the norm

REFERENCES = lmi.reference_problems()
IDS = [rp.name for rp in REFERENCES]
NOT_USED = {"infeasible", "infeasible_inaccurate", "failed"}


def random_systems(count=6, seed0=0):
    out = []
    for seed in range(seed0, seed0 + count):
        rng = np.random.default_rng(seed)
        n, m, p = int(rng.integers(2, 9)), int(rng.integers(1, 4)), int(rng.integers(1, 4))
        A, B, C = random_stable(rng, n, m, p, shift=0.05)
        out.append((A * 10.0 ** rng.uniform(-2, 2), B, C))
    return out


RANDOM = random_systems()


def lyapunov_solution(A, S):
    """X with A X + X A' + S = 0."""
    X = linalg.solve_continuous_lyapunov(A, -S)
    return (X + X.T) / 2


# ----------------------------------------------------------------------------------------------
# Reference problems with known optima, through every solver function


def test_reference_values_are_the_closed_forms():
    # Independent of the LMIs: the closed forms agree with the Gramian / Hamiltonian methods.
    for rp in REFERENCES:
        assert norms.h2_norm(rp.A, rp.B, rp.C).value ** 2 == pytest.approx(rp.h2_squared,
                                                                          rel=1e-12)
        hi = norms.hinf_norm(rp.A, rp.B, rp.C)
        assert hi.lower <= rp.hinf * (1 + 1e-12) and rp.hinf <= hi.upper * (1 + 1e-12)


def test_second_order_peak_by_frequency_grid():
    # The normalization of the lightly damped reference: DC gain 1, peak 1/(2 zeta sqrt(1-zeta^2))
    # at w = wn sqrt(1 - 2 zeta^2).
    rp = next(r for r in REFERENCES if r.name.startswith("second order zeta=0.05"))
    zeta, wn = 0.05, 1.0
    w_peak = wn * np.sqrt(1 - 2 * zeta ** 2)
    assert norms.sigma_max(rp.A, rp.B, rp.C, 0.0) == pytest.approx(1.0, rel=1e-14)
    assert norms.sigma_max(rp.A, rp.B, rp.C, w_peak) == pytest.approx(rp.hinf, rel=1e-12)
    grid = np.linspace(0.9, 1.1, 2001)
    assert max(norms.sigma_max(rp.A, rp.B, rp.C, w) for w in grid) <= rp.hinf * (1 + 1e-12)


@pytest.mark.parametrize("rp", REFERENCES, ids=IDS)
def test_h2_lmi_reference(rp):
    res = lmi.h2_lmi(rp.A, rp.B, rp.C)
    assert res.status == "optimal" and res.verdict_ok, res.reason
    assert res.value == pytest.approx(rp.h2_squared, rel=H2_REL)
    assert res.recheck["lambda_max"] <= res.recheck["feasibility_band"]
    assert res.upper_bound_squared is None  # slack 0: approximate, not a certified bound
    assert res.solver_stats["clarabel_status"] == "Solved"
    assert res.solver_stats["iterations"] > 0


@pytest.mark.parametrize("rp", REFERENCES, ids=IDS)
def test_h2_lmi_strict_slack_reference(rp):
    slack = 1e-6 * np.linalg.norm(rp.B @ rp.B.T, 2)
    res = lmi.h2_lmi(rp.A, rp.B, rp.C, strict_slack=slack)
    assert res.verdict_ok, res.reason
    assert res.recheck["strict_margin"] > 0 and res.recheck["theta_margin"] > 0
    assert res.upper_bound_squared > rp.h2_squared
    # The optimum is exactly tr(C W C') + slack tr(C Y C') with A Y + Y A' = -I: every feasible
    # Theta dominates W + slack Y, which is itself feasible.
    Y = lyapunov_solution(rp.A, np.eye(rp.A.shape[0]))
    expected = rp.h2_squared + slack * np.trace(rp.C @ Y @ rp.C.T)
    assert res.upper_bound_squared == pytest.approx(expected, rel=H2_REL)


@pytest.mark.parametrize("rp", REFERENCES, ids=IDS)
def test_hinf_lmi_reference(rp):
    res = lmi.hinf_lmi(rp.A, rp.B, rp.C)
    assert res.status == "optimal" and res.verdict_ok, res.reason
    assert res.gamma == pytest.approx(rp.hinf, rel=HINF_REL)
    assert res.value == pytest.approx(rp.hinf ** 2, rel=2 * HINF_REL)
    assert res.variables["gamma"] == res.gamma
    assert res.recheck["lambda_max"] <= res.recheck["feasibility_band"]


@pytest.mark.parametrize("rp", REFERENCES, ids=IDS)
def test_bounded_real_feasible_reference(rp):
    above = lmi.bounded_real_feasible(rp.A, rp.B, rp.C, rp.hinf * (1 + GAMMA_STEP))
    assert above.status == "optimal" and above.verdict_ok, above.reason
    assert above.recheck["strict_margin"] > 0 and above.recheck["x_margin"] > 0
    below = lmi.bounded_real_feasible(rp.A, rp.B, rp.C, rp.hinf * (1 - GAMMA_STEP))
    assert below.status == "infeasible" and not below.verdict_ok
    assert below.value is None and below.variables == {}


@pytest.mark.parametrize("rp", REFERENCES, ids=IDS)
def test_lyapunov_inequality_reference(rp):
    n = rp.A.shape[0]
    S = rp.B @ rp.B.T
    W = lyapunov_solution(rp.A, S)
    Y = lyapunov_solution(rp.A, np.eye(n))
    good = lmi.lyapunov_inequality(rp.A, S, W + 1e-3 * Y)  # A Th + Th A' + S = -1e-3 I
    assert good.holds and good.theta_positive
    assert good.lambda_max == pytest.approx(-1e-3, rel=1e-6)
    wrong = lmi.lyapunov_inequality(rp.A, S, 0.5 * W)  # leaves + S / 2 >= 0
    assert wrong.verdict == "violated" and not wrong.holds
    v = wrong.witness
    assert v @ (rp.A @ (0.5 * W) + 0.5 * W @ rp.A.T + S) @ v > wrong.band


def test_lyapunov_inequality_exact_boundary_is_undecided():
    # Theta = W exactly for 1/(s+2): A W + W A' + BB' = -1/2 - 1/2 + 1 = 0 in exact arithmetic.
    check = lmi.lyapunov_inequality([[-2.0]], [[1.0]], [[0.25]])
    assert check.lambda_max == 0.0 and check.verdict == "undecided" and not check.holds


def test_lyapunov_inequality_symmetrizes_and_records_asymmetry():
    A = np.array([[-1.0, 2.0], [0.0, -3.0]])
    Theta = np.array([[1.0, 0.1], [0.0, 1.0]])
    check = lmi.lyapunov_inequality(A, np.eye(2) * 0.1, Theta)
    assert check.asymmetry == pytest.approx(0.05)
    sym = lmi.lyapunov_inequality(A, np.eye(2) * 0.1, (Theta + Theta.T) / 2)
    assert check.lambda_max == sym.lambda_max


# ----------------------------------------------------------------------------------------------
# Random stable systems against the Gramian and the Hamiltonian iteration


@pytest.mark.parametrize("k", range(len(RANDOM)))
def test_random_systems_against_norms(k):
    A, B, C = RANDOM[k]
    h2 = norms.h2_norm(A, B, C)
    hi = norms.hinf_norm(A, B, C)
    r2 = lmi.h2_lmi(A, B, C)
    assert r2.verdict_ok, r2.reason
    assert r2.value == pytest.approx(h2.value ** 2, rel=H2_REL)
    rinf = lmi.hinf_lmi(A, B, C)
    assert rinf.verdict_ok, rinf.reason
    assert hi.lower * (1 - HINF_REL) <= rinf.gamma <= hi.upper * (1 + HINF_REL)


@pytest.mark.parametrize("k", range(len(RANDOM)))
def test_random_strict_h2_upper_bound(k):
    A, B, C = RANDOM[k]
    h2 = norms.h2_norm(A, B, C)
    slack = 1e-6 * np.linalg.norm(B @ B.T, 2)
    res = lmi.h2_lmi(A, B, C, strict_slack=slack)
    assert res.verdict_ok, res.reason
    assert res.upper_bound_squared >= h2.upper ** 2  # above the Gramian's whole error band
    assert res.upper_bound_squared <= h2.value ** 2 * (1 + 1e-3)  # and close to it
    Y = lyapunov_solution(A, np.eye(A.shape[0]))
    expected = h2.value ** 2 + slack * np.trace(C @ Y @ C.T)
    assert res.upper_bound_squared == pytest.approx(expected, rel=H2_REL)


@pytest.mark.parametrize("k", range(len(RANDOM)))
def test_random_bounded_real_brackets_the_norm(k):
    A, B, C = RANDOM[k]
    hi = norms.hinf_norm(A, B, C)
    above = lmi.bounded_real_feasible(A, B, C, hi.upper * (1 + GAMMA_STEP))
    assert above.verdict_ok, above.reason
    # Below the norm no certificate can exist. Clarabel's infeasibility detection is not
    # reliable here (NumericalError on some systems), but every outcome fails closed.
    below = lmi.bounded_real_feasible(A, B, C, hi.lower * (1 - GAMMA_STEP))
    assert not below.verdict_ok and below.status in NOT_USED


# ----------------------------------------------------------------------------------------------
# Statuses, fail-closed


def test_unstable_lyapunov_lmi_is_infeasible():
    res = lmi.h2_lmi([[1.0]], [[1.0]], [[1.0]])
    assert res.status == "infeasible" and not res.verdict_ok
    assert res.solver_stats["clarabel_status"] == "PrimalInfeasible"
    A = np.array([[0.5, 1.0], [0.0, -1.0]])  # unstable mode 0.5, controllable from B
    res = lmi.h2_lmi(A, np.array([[0.0], [1.0]]), np.eye(2), strict_slack=1e-3)
    assert res.status == "infeasible" and not res.verdict_ok


def test_unstable_system_gets_no_hinf_certificate():
    # 1/(s-1) has sup |G(jw)| = 1 < 10, and the bounded real LMI at gamma = 10 is feasible,
    # but only with X < 0: the re-check of X > 0 refuses it (the system is not stable).
    res = lmi.bounded_real_feasible([[1.0]], [[1.0]], [[1.0]], 10.0)
    assert res.status == "optimal" and not res.verdict_ok
    assert res.recheck["x_min"] < 0 and "X > 0" in res.reason
    assert lmi.hinf_lmi([[1.0]], [[1.0]], [[1.0]]).status == "infeasible"


@pytest.mark.parametrize("cvxpy_status, ours", [
    (cp.OPTIMAL, "optimal"), (cp.OPTIMAL_INACCURATE, "inaccurate"),
    (cp.INFEASIBLE, "infeasible"), (cp.INFEASIBLE_INACCURATE, "infeasible_inaccurate"),
    (cp.UNBOUNDED, "unbounded"), (cp.UNBOUNDED_INACCURATE, "unbounded_inaccurate"),
    (cp.USER_LIMIT, "failed"), (cp.SOLVER_ERROR, "failed"), (None, "failed"),
    ("something new", "failed"), (42, "failed")])
def test_status_map(cvxpy_status, ours):
    assert lmi.map_status(cvxpy_status) == ours


def _patched_solve(monkeypatch, status=None, after=None, raise_error=False):
    """Replace cvxpy.Problem.solve: run it, then overwrite the status / corrupt the answer."""
    original = cp.Problem.solve

    def fake(self, *args, **kwargs):
        if raise_error:
            raise cp.error.SolverError("injected failure")
        value = original(self, *args, **kwargs)
        if after is not None:
            after(self)
        if status != "keep":
            self._status = status
        return value

    monkeypatch.setattr(cp.Problem, "solve", fake)


SCALAR = REFERENCES[0]


@pytest.mark.parametrize("fake_status", [cp.USER_LIMIT, None, "bogus"])
def test_unknown_status_fails_closed(monkeypatch, fake_status):
    _patched_solve(monkeypatch, status=fake_status)
    for res in (lmi.h2_lmi(SCALAR.A, SCALAR.B, SCALAR.C), lmi.hinf_lmi(SCALAR.A, SCALAR.B,
                                                                      SCALAR.C)):
        assert res.status == "failed" and not res.verdict_ok
        assert res.value is None and res.variables == {}


def test_optimal_inaccurate_is_not_used(monkeypatch):
    _patched_solve(monkeypatch, status=cp.OPTIMAL_INACCURATE)
    res = lmi.h2_lmi(SCALAR.A, SCALAR.B, SCALAR.C)
    assert res.status == "inaccurate" and not res.verdict_ok and res.value is None
    res = lmi.bounded_real_feasible(SCALAR.A, SCALAR.B, SCALAR.C, 2 * SCALAR.hinf)
    assert res.status == "inaccurate" and not res.verdict_ok


def test_solver_exception_fails_closed(monkeypatch):
    _patched_solve(monkeypatch, raise_error=True)
    res = lmi.hinf_lmi(SCALAR.A, SCALAR.B, SCALAR.C)
    assert res.status == "failed" and not res.verdict_ok
    assert "injected failure" in res.solver_stats["error"] and "injected" in res.reason


def test_optimal_is_not_evidence_without_the_recheck(monkeypatch):
    # The solver says "optimal", but the point handed back is corrupted: the re-check refuses.
    def halve(problem):
        for v in problem.variables():
            v.value = 0.5 * v.value

    _patched_solve(monkeypatch, status="keep", after=halve)
    res = lmi.h2_lmi(SCALAR.A, SCALAR.B, SCALAR.C)
    assert res.status == "optimal" and not res.verdict_ok
    assert res.recheck["lambda_max"] > res.recheck["feasibility_band"]
    res = lmi.hinf_lmi(SCALAR.A, SCALAR.B, SCALAR.C)
    assert res.status == "optimal" and not res.verdict_ok


def test_solve_reports_stats_and_tolerances():
    X = cp.Variable((2, 2), symmetric=True)
    problem = cp.Problem(cp.Minimize(cp.trace(X)), [X >> np.eye(2)])
    out = lmi.solve(problem, lmi.LMITolerances(tol_feas=1e-8))
    assert out.status == "optimal" and out.usable and out.cvxpy_status == cp.OPTIMAL
    assert out.solver_stats["clarabel_status"] == "Solved"
    assert out.solver_stats["iterations"] >= 1 and out.solver_stats["solve_time"] >= 0
    settings = problem._solver_cache[cp.CLARABEL].get_settings()
    assert settings.tol_feas == 1e-8 and settings.tol_gap_rel == lmi.LMI_DEFAULT.tol_gap_rel
    assert lmi.LMI_DEFAULT.as_dict()["tol_feas"] == lmi.LMI_DEFAULT.tol_feas


def test_result_records_tolerances_and_normalization():
    A = np.array([[-1000.0, 0.0], [0.0, -3.0]])
    B, C = np.array([[100.0], [1.0]]), np.array([[0.1, 0.01]])  # norms ~ 2^6.6, 2^-3.3
    res = lmi.h2_lmi(A, B, C)
    assert res.verdict_ok
    assert res.recheck["normalization"] == {"a": 1024.0, "b": 128.0, "c": 0.125}
    assert res.recheck["tolerances"] == lmi.LMI_DEFAULT.as_dict()
    assert res.value == pytest.approx(norms.h2_norm(A, B, C).value ** 2, rel=H2_REL)
    assert set(res.summary()) >= {"status", "value", "verdict_ok", "reason", "recheck"}


@pytest.mark.parametrize("call, field", [
    (lambda: lmi.h2_lmi(np.ones((2, 3)), np.ones((2, 1)), np.ones((1, 2))), "A"),
    (lambda: lmi.h2_lmi(-np.eye(2), np.ones((3, 1)), np.ones((1, 2))), "B"),
    (lambda: lmi.hinf_lmi(-np.eye(2), np.ones((2, 1)), np.ones((1, 3))), "C"),
    (lambda: lmi.hinf_lmi([[np.nan]], [[1.0]], [[1.0]]), "A"),
    (lambda: lmi.h2_lmi([[-1.0]], [[1.0]], [[1.0]], strict_slack=-1.0), "strict_slack"),
    (lambda: lmi.bounded_real_feasible([[-1.0]], [[1.0]], [[1.0]], 0.0), "gamma"),
    (lambda: lmi.bounded_real_feasible([[-1.0]], [[1.0]], [[1.0]], 2.0, slack=-1), "slack"),
    (lambda: lmi.lyapunov_inequality(-np.eye(2), np.eye(3), np.eye(2)), "S")])
def test_bad_input_is_refused(call, field):
    with pytest.raises(InputError) as err:
        call()
    assert err.value.field == field
