"""The Riccati solutions: residuals, closed forms, both methods, delta_max, refusals."""

import mpmath as mp
import numpy as np
import pytest

from verify.numerics import riccati
from verify.core.errors import InputError, NotApplicableError
from verify.systems.model import builtin_model

from conftest import make_model


@pytest.mark.parametrize("method", ["schur", "care"])
def test_P_double_integrator_closed_form(method):
    # A'P + PA - PBB'P + I = 0 for the double integrator gives P = [[sqrt3, 1], [1, sqrt3]].
    sol = riccati.solve_P(builtin_model("double-integrator"), method)
    assert np.allclose(sol.X, [[np.sqrt(3), 1], [1, np.sqrt(3)]], rtol=1e-12, atol=1e-12)
    assert sol.relative_residual < 1e-13
    assert sol.certificate.certified


@pytest.mark.parametrize("name", ["paper", "double-integrator", "mimo4", "oscillator"])
def test_P_residual_definite_and_methods_agree(name):
    model = builtin_model(name)
    sol = riccati.solve_P_checked(model)
    residual, scale = riccati.riccati_residual_P(model.A, model.B, sol.X)
    assert np.linalg.norm(residual, 2) / scale < 1e-12
    assert np.allclose(sol.X, sol.X.T)
    assert np.linalg.eigvalsh(sol.X)[0] > 0
    assert sol.agreement < 1e-10
    assert max(np.linalg.eigvals(sol.closed_loop).real) < 0


def test_P_refused_when_not_stabilizable():
    # An uncontrollable unstable mode: no stabilizing solution exists.
    model = make_model([[1.0, 0.0], [0.0, -1.0]], [[0.0], [1.0]])
    with pytest.raises(NotApplicableError):
        riccati.solve_P(model)


def scalar_q(a, c, e, rho, delta):
    """The positive stabilizing root of (k) q^2 - 2 a q - e^2 = 0, k = c^2/delta^2 - rho^2."""
    k = c**2 / delta**2 - rho**2
    return (a + np.sqrt(a**2 + k * e**2)) / k


@pytest.mark.parametrize("method", ["schur", "care"])
def test_Q_scalar_closed_form(method):
    model = make_model([[-1.0]], [[1.0]], [[1.0]], [[1.0]])
    sol = riccati.solve_Q(model, 2.0, 0.1, method)
    assert sol.X[0, 0] == pytest.approx(scalar_q(-1.0, 1.0, 1.0, 2.0, 0.1), rel=1e-12)


def test_delta_max_scalar_closed_form():
    # For a = -1, c = e = 1 the admissible deltas end where the Hamiltonian's eigenvalues
    # +-sqrt(1 + c^2/delta^2 - rho^2) reach the axis: delta_max = 1 / sqrt(rho^2 - 1).
    model = make_model([[-1.0]], [[1.0]], [[1.0]], [[1.0]])
    dmax = riccati.delta_max(model, 2.0)
    assert dmax == pytest.approx(1 / np.sqrt(3), rel=2e-6)
    assert riccati.admissible_Q(model, 2.0, 0.999 * dmax)
    assert not riccati.admissible_Q(model, 2.0, 1.01 * dmax)


@pytest.mark.parametrize("rho", [4.0, 6.0, 10.0])
def test_Q_paper_cases_residual_and_hurwitz(paper, rho):
    sol = riccati.solve_Q_checked(paper, rho, 0.0004)
    residual, scale = riccati.riccati_residual_Q(paper.A, paper.C, paper.E, sol.X, rho, 0.0004)
    assert np.linalg.norm(residual, 2) / scale < 1e-9
    assert sol.min_eigenvalue > 0
    assert sol.agreement < 1e-6
    assert sol.certificate.certified  # A - delta^-2 Q C'C Hurwitz


def mp_Q(rho, delta, dps=50):
    """Q_rho of the paper's model in 50-digit arithmetic from the Hamiltonian's eigenvectors,
    an implementation independent of verify.numerics.riccati."""
    mp.mp.dps = dps
    A = mp.matrix([[0, 1, 0], [0, 0, 1], [0, 0, 0]])
    C = mp.matrix([[1, 0, 0]])
    E = mp.matrix([[0], [0], [1]])
    G = C.T * C / mp.mpf(delta) ** 2 - mp.mpf(rho) ** 2 * mp.eye(3)
    EE = E * E.T
    H = mp.matrix(6, 6)
    for i in range(3):
        for j in range(3):
            H[i, j], H[i, j + 3] = A[j, i], -G[i, j]
            H[i + 3, j], H[i + 3, j + 3] = -EE[i, j], -A[i, j]
    ev, V = mp.eig(H)
    stable = [k for k in range(6) if mp.re(ev[k]) < 0]
    U1 = mp.matrix([[V[i, k] for k in stable] for i in range(3)])
    U2 = mp.matrix([[V[i + 3, k] for k in stable] for i in range(3)])
    Q = U2 * U1 ** -1
    return np.array([[float(mp.re(Q[i, j])) for j in range(3)] for i in range(3)])


@pytest.mark.parametrize("rho", [4.0, 10.0])
def test_Q_agrees_with_high_precision(paper, rho):
    sol = riccati.solve_Q_checked(paper, rho, 0.0004)
    ref = mp_Q(rho, "0.0004")
    assert np.linalg.norm(sol.X - ref, 2) / np.linalg.norm(ref, 2) < 1e-6


def test_delta_max_brackets_the_paper_delta(paper):
    # delta_max(10) is just above the paper's 0.0004: the case is admissible, barely.
    dmax = riccati.delta_max(paper, 10.0)
    assert 0.0004 < dmax < 0.00045
    assert riccati.admissible_Q(paper, 10.0, 0.0004)
    assert not riccati.admissible_Q(paper, 10.0, 1.05 * dmax)


def test_Q_not_applicable_beyond_delta_max(paper):
    # Negative control: delta = 0.01 > delta_max(4) ~ 0.0062 admits no Q_rho > 0.
    with pytest.raises(NotApplicableError):
        riccati.solve_Q(paper, 4.0, 0.01)


def test_choose_delta(paper):
    assert riccati.choose_delta(paper, 4.0, 0.0004) == (0.0004, "explicit")
    delta, how = riccati.choose_delta(paper, 4.0, "auto")
    assert how.startswith("auto") and delta == pytest.approx(riccati.delta_max(paper, 4.0) / 2)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_rho_delta(paper, bad):
    with pytest.raises(InputError, match="rho"):
        riccati.solve_Q(paper, bad, 0.001)
    with pytest.raises(InputError, match="delta"):
        riccati.solve_Q(paper, 4.0, bad)


@pytest.mark.parametrize("delta", [0.01, 10.0])
def test_a_delta_above_delta_max_says_so_and_what_to_do(delta):
    from verify import claims
    from verify.claims import Verdict
    from verify.claims.workspace import CaseSpec, Selection, Workspace
    from verify.systems.graph_families import builtin_graph

    claims.load_all()
    ws = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                             [CaseSpec(4.0, delta, "user")]))
    with pytest.raises(NotApplicableError) as exc:
        ws.Q(4.0, delta)
    dmax = riccati.delta_max(builtin_model("paper"), 4.0)
    assert str(exc.value).startswith(f"delta = {delta:g} > delta_max(4) = {dmax:.6g}")
    assert "use a smaller delta, or auto" in str(exc.value)
    result = claims.REGISTRY["are.Q"].check(ws)
    assert result.verdict is Verdict.NOT_APPLICABLE and "> delta_max(4)" in result.reason


def test_a_delta_below_delta_max_is_not_told_to_shrink():
    # negative control: an admissible delta solves; the advice appears only above delta_max
    from verify.claims.workspace import CaseSpec, Selection, Workspace
    from verify.systems.graph_families import builtin_graph

    ws = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                             [CaseSpec(4.0, 0.001, "user")]))
    assert ws.Q(4.0, 0.001).X.shape == (3, 3)
