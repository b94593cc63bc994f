"""The solvability conditions (verify.numerics.conditions, proofs/conditions.py) and their
necessity (proofs/necessity.py): built-in models satisfy every condition, each fixture fails the
one it is built to fail (not_applicable, with a reason naming the cause), and the necessity
witnesses are checked together with negative controls."""

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from verify import claims
from verify.numerics import conditions, conditions_exact
from verify.claims import Rigor, Verdict
from verify.systems.graph import Graph
from verify.systems.graph_families import builtin_graph
from verify.systems.model import BUILTIN_MODEL_NAMES, AgentModel, builtin_model
from verify.systems.model_io import load_model
from verify.claims.workspace import Selection, Workspace, default_cases, default_selection

from conftest import make_model

DATA = Path(__file__).parent / "data" / "models"
COND_IDS = ("cond.stabilizable", "cond.detectable", "cond.closed_lhp",
            "cond.min_phase_left_invertible", "cond.spanning_tree", "cond.imE_in_imB")
NEC_IDS = ("nec.stabilizable", "nec.detectable", "nec.spanning_tree", "nec.closed_lhp",
           "nec.imE_in_imB", "nec.min_phase_left_invertible")


@pytest.fixture(scope="module", autouse=True)
def registry():
    claims.load_all()


def workspace(model, graphs=("paper-N3",)):
    graphs = [g if isinstance(g, Graph) else builtin_graph(g) for g in graphs]
    return Workspace(Selection(model, graphs, default_cases([4.0], 0.0004)))


def run(claim_id, ws):
    return claims.REGISTRY[claim_id].check(ws)


def all_conditions(m):
    return {"stabilizable": conditions.stabilizable(m.A, m.B),
            "detectable": conditions.detectable(m.A, m.C),
            "closed_lhp": conditions.closed_lhp(m.A),
            "min_phase_left_invertible": conditions.min_phase_left_invertible(m.A, m.E, m.C),
            "im_E_in_im_B": conditions.im_E_in_im_B(m.B, m.E)}


# ------------------------------------------------------------------ built-in models hold


@pytest.mark.parametrize("name", BUILTIN_MODEL_NAMES)
def test_builtin_models_satisfy_every_condition(name):
    m = builtin_model(name)
    for key, cond in all_conditions(m).items():
        assert cond.holds is True, (name, key, cond.reason)
        assert set(cond.letters) == {"thm1", "thm2"}
    ws = workspace(m, ("paper-N3", "paper-N20"))
    for cid in COND_IDS:
        result = run(cid, ws)
        assert result.verdict is Verdict.HOLDS, (name, cid, result.reason)
        assert result.claim.uses == ()
        assert "rank_factor" in result.tolerance


def test_paper_model_details():
    m = builtin_model("paper")
    z = conditions.min_phase_left_invertible(m.A, m.E, m.C)
    assert z.holds and z.data["zeros"] == [] and z.data["normal_rank"] == 4
    assert "no finite invariant zeros" in z.reason
    im = conditions.im_E_in_im_B(m.B, m.E)
    assert np.allclose(im.data["X"], [[1.0]]) and im.data["residual"] == 0.0
    stab = conditions.stabilizable(m.A, m.B)
    assert stab.data["sigma_min"] == pytest.approx(1.0)
    assert stab.letters == {"thm1": "(a)", "thm2": "(a)"}
    assert conditions.detectable(m.A, m.C).letters == {"thm1": None, "thm2": "(a)"}


def test_mimo4_zero_at_minus_one():
    m = builtin_model("mimo4")
    z = conditions.invariant_zeros(m.A, m.E, m.C)
    assert z["left_invertible"] and np.allclose(z["zeros"], [-1.0])
    assert np.allclose(z["square_pencil_zeros"], [-1.0])  # the p == w cross-check
    assert max(z["zero_residuals"]) < 1e-12


# --------------------------------------------------------------- failing fixture models

FIXTURES = {
    # file: (claim that fails, words its reason must contain, conditions that fail)
    "cond_unstable": ("cond.closed_lhp", ["eigenvalue 1"], {"closed_lhp"}),
    "cond_unstabilizable": ("cond.stabilizable", ["uncontrollable", "lambda = 0",
                                                  "q = [0, 0, 1]"], {"stabilizable"}),
    "cond_undetectable": ("cond.detectable", ["unobservable", "lambda = 0", "v = [0, 0, 1]"],
                          {"detectable", "min_phase_left_invertible"}),
    "cond_E_outside_B": ("cond.imE_in_imB", ["im E is not in im B", "column(s) [1]"],
                         {"im_E_in_im_B"}),
    "cond_nonminphase": ("cond.min_phase_left_invertible", ["zero at s = 1"],
                         {"min_phase_left_invertible"}),
    "cond_not_left_invertible": ("cond.min_phase_left_invertible",
                                 ["not left invertible", "normal rank 3 < n + w = 4"],
                                 {"min_phase_left_invertible"}),
}


@pytest.mark.parametrize("fixture", sorted(FIXTURES))
def test_fixture_fails_its_condition(fixture):
    claim_id, words, failing = FIXTURES[fixture]
    m = load_model(DATA / f"{fixture}.toml")
    conds = all_conditions(m)
    assert {k for k, c in conds.items() if c.holds is not True} == failing, \
        {k: c.reason for k, c in conds.items()}
    ws = workspace(m)
    result = run(claim_id, ws)
    assert result.verdict is Verdict.NOT_APPLICABLE
    assert result.reason.startswith("hypothesis fails for this input: ")
    for word in words:
        assert word in result.reason, result.reason
    for cid in COND_IDS:  # nothing escapes, every verdict is one of the rule's three
        assert run(cid, ws).verdict in (Verdict.HOLDS, Verdict.NOT_APPLICABLE,
                                        Verdict.INCONCLUSIVE)


def test_uncontrollable_mode_in_open_rhp_is_named():
    m = make_model([[0, 1, 0], [0, 0, 0], [0, 0, 1]], [[0], [1], [0]],
                   C=[[1, 0, 0], [0, 0, 1]])
    cond = conditions.stabilizable(m.A, m.B)
    # A singular value under the rank band is only "possibly lost": confirmed exactly.
    assert cond.holds is False and cond.data["rigor"] == "symbolic"
    assert "lambda = 1" in cond.reason and "q = [0, 0, 1]" in cond.reason
    assert cond.data["n_rhp"] == 1 and cond.data["exact_lost_poly"] == ["1", "-1"]
    assert run("cond.stabilizable", workspace(m)).verdict is Verdict.NOT_APPLICABLE


def test_square_but_not_left_invertible():
    # p = w = 2 but the two disturbance columns coincide: det of the system matrix is 0.
    m = make_model([[0, 1], [0, 0]], [[0], [1]], C=np.eye(2), E=[[0, 0], [1, 1]])
    cond = conditions.min_phase_left_invertible(m.A, m.E, m.C)
    assert cond.holds is False and "normal rank 3 < n + w = 4" in cond.reason
    assert cond.data["square_pencil_zeros"] == []  # every eigenvalue of the pencil indeterminate


def test_zero_on_the_axis_is_settled_exactly():
    # C = e2 on the double integrator: (s)/s^2 has the invariant zero s = 0 (on the axis).
    m = make_model([[0, 1], [0, 0]], [[0], [1]], C=[[0, 1]])
    cond = conditions.min_phase_left_invertible(m.A, m.E, m.C)
    assert cond.holds is False and cond.data["rigor"] == "symbolic"
    assert "s = 0" in cond.reason and cond.data["exact_zero_poly"] == ["1", "0"]


def test_stable_uncontrollable_mode_near_axis_is_settled_exactly():
    m = make_model([[0, 1, 0], [0, 0, 0], [0, 0, -1e-7]], [[0], [1], [0]])
    cond = conditions.stabilizable(m.A, m.B)
    assert cond.holds is True and cond.data["rigor"] == "symbolic"
    result = run("cond.stabilizable", workspace(m))
    assert result.verdict is Verdict.HOLDS and result.rigor.value == "symbolic"


def test_undecidable_when_too_large_for_the_exact_test():
    n = conditions.EXACT_MAX_ORDER + 1  # n integrators, only the first one actuated
    B = np.zeros((n, 1))
    B[0, 0] = 1
    m = make_model(np.zeros((n, n)), B)
    cond = conditions.stabilizable(m.A, m.B)
    assert cond.holds is None and "too large" in cond.reason
    result = run("cond.stabilizable", workspace(m))
    assert result.verdict is Verdict.INCONCLUSIVE
    assert result.reason.startswith("undecidable within tolerance")


def test_graph_without_spanning_tree():
    ws = workspace(builtin_model("paper"), ("paper-N3", "nospan:5:1"))
    result = run("cond.spanning_tree", ws)
    assert result.verdict is Verdict.NOT_APPLICABLE
    assert "nospan:5:1" in result.reason and "no directed spanning tree" in result.reason
    assert [c.verdict for c in result.cases] == [Verdict.HOLDS, Verdict.NOT_APPLICABLE]
    assert result.cases[1].extra["condition"]["data"]["unreached_nodes"]


# ------------------------------------------------------- zeros: independent cross-checks


ZERO_SYSTEMS = {
    "non-minimum-phase": ([[0, 1], [0, 0]], [[0], [1]], [[-1, 1]], [1.0]),
    "tall, common zero": ([[0, 1], [0, 0]], [[0], [1]], [[-1, 1], [-2, 2]], [1.0]),
    # Each output alone has a zero (+1, -1), jointly none: a random compression of the two
    # outputs would report a spurious zero; the exact reduction must not.
    "tall, no common zero": ([[0, 1], [0, 0]], [[0], [1]], [[-1, 1], [1, 1]], []),
    "paper, full state": ([[0, 1, 0], [0, 0, 1], [0, 0, 0]], [[0], [0], [1]], np.eye(3), []),
}


@pytest.mark.parametrize("name", sorted(ZERO_SYSTEMS))
def test_zeros_of_tall_and_square_systems(name):
    A, E, C, expected = (np.asarray(x, float) for x in ZERO_SYSTEMS[name])
    z = conditions.invariant_zeros(A, E, C)
    assert z["left_invertible"]
    assert len(z["zeros"]) == len(expected)
    assert matched_distance(z["zeros"], expected) < 1e-10
    exact = conditions_exact._exact_zero_poly(A, E, C)
    assert len(exact) - 1 == len(expected)  # degree of the exact zero polynomial


def test_zeros_agree_with_slycot_on_random_systems():
    control = pytest.importorskip("control")
    pytest.importorskip("slycot")
    rng = np.random.default_rng(7)
    for n, w, p in [(4, 1, 1), (5, 2, 2), (4, 2, 3), (6, 1, 2), (5, 3, 3)]:
        A, E, C = (rng.standard_normal(s) for s in ((n, n), (n, w), (p, n)))
        ours = conditions.invariant_zeros(A, E, C)["zeros"]
        theirs = control.ss(A, E, C, np.zeros((p, w))).zeros()
        assert len(ours) == len(theirs), (n, w, p)
        assert matched_distance(ours, theirs) < 1e-8, (n, w, p, ours, theirs)


def matched_distance(a, b):
    """Largest distance between two sets of complex numbers under the best matching."""
    from scipy.optimize import linear_sum_assignment

    if len(a) == 0:
        return 0.0
    cost = np.abs(np.subtract.outer(np.asarray(a), np.asarray(b)))
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


def test_hurwitz_exact_against_numpy_roots():
    rng = np.random.default_rng(3)
    for _ in range(200):
        roots = rng.integers(-3, 3, size=rng.integers(1, 6)) + 0.5 * rng.integers(0, 2)
        coeffs = np.poly(roots)
        exact = [Fraction(float(c)).limit_denominator(10**6) for c in coeffs]
        assert conditions.hurwitz_exact(exact) == bool(np.all(roots < 0)), roots
    assert not conditions.hurwitz_exact([1, 0, 1])  # s^2 + 1: roots on the axis
    assert conditions.hurwitz_exact([1, 2, 1]) and conditions.hurwitz_exact([5])


def test_pbh_vector_is_a_left_eigenvector():
    m = load_model(DATA / "cond_unstabilizable.toml")
    mode = [d for d in conditions.stabilizable(m.A, m.B).data["modes"]
            if d["sigma_min"] == 0.0][0]
    q = np.array([complex(*x) for x in mode["vector"]])
    lam = complex(*mode["eigenvalue"])
    assert np.allclose(q.conj() @ m.A, lam * q.conj()) and np.allclose(q.conj() @ m.B, 0)


# --------------------------------------------------------------------------- necessity


@pytest.fixture(scope="module")
def default_results():
    ws = Workspace(default_selection())
    return {cid: run(cid, ws) for cid in NEC_IDS}


def test_necessity_claims_hold_on_the_default_selection(default_results):
    for cid, result in default_results.items():
        assert result.verdict is Verdict.HOLDS, (cid, result.reason)
        assert result.claim.uses == ()
        assert "only if" in result.claim.ref
    general = {"nec.stabilizable", "nec.detectable", "nec.spanning_tree", "nec.closed_lhp",
               "nec.imE_in_imB"}
    for cid, result in default_results.items():
        basis = result.details["basis"]
        if cid in general:
            assert basis == "witnessed-general" and "general argument" in result.reason
        else:
            assert basis.startswith("witnessed-for-paper-protocol")
            assert "saberi-lin-stoorvogel" in basis and "saberi-lin-stoorvogel" in result.reason
    for cid in ("nec.stabilizable", "nec.detectable", "nec.spanning_tree"):
        assert default_results[cid].rigor.value == "symbolic"


def test_uncontrollable_witness_identity_and_negative_control():
    from proofs import necessity as nec
    from proofs import necessity_modes as necm

    paper = builtin_model("paper")
    graph = builtin_graph("paper-N3")
    for lam in (0.0, 1.0):
        model, q = nec.uncontrollable_witness(paper, lam)
        check = necm.check_uncontrollable_mode(model, q, lam, graph)
        assert check["witness"] and check["exact"]
        assert all(r["residual"] == 0.0 for r in check["loops"])
    # Negative controls: e3 is a left eigenvector of the paper's A (lambda = 0) but a
    # controllable one (e3'B = 1); a perturbed witness vector is not an eigenvector.
    q = np.array([0.0, 0.0, 1.0])
    rejected = necm.check_uncontrollable_mode(paper, q, 0.0, graph)
    assert not rejected["witness"] and rejected["coupling"] == 1.0
    assert all(r["residual"] > 0 for r in rejected["loops"])
    model, q = nec.uncontrollable_witness(paper, 0.0)
    perturbed = q + 1e-3 * np.eye(4)[0]
    assert not necm.check_uncontrollable_mode(model, perturbed, 0.0, graph)["witness"]


def test_unobservable_witness_identity_and_negative_control():
    from proofs import necessity as nec
    from proofs import necessity_modes as necm

    paper = builtin_model("paper")
    graph = builtin_graph("paper-N20")
    model, v = nec.unobservable_witness(paper, 1.0)
    check = necm.check_unobservable_mode(model, v, 1.0, graph)
    assert check["witness"] and check["exact"]
    assert conditions.detectable(model.A, model.C).holds is False
    assert conditions.stabilizable(model.A, model.B).holds is True
    # e1 is an eigenvector of the paper's A (lambda = 0) but observable (C e1 = 1).
    rejected = necm.check_unobservable_mode(paper, np.eye(3)[0], 0.0, graph)
    assert not rejected["witness"] and rejected["coupling"] == 1.0
    assert all(r["class"] == "fails" for r in rejected["loops"])


def test_spanning_tree_witness_and_negative_control():
    from proofs import necessity_limits as necl

    paper = builtin_model("paper")
    ws = workspace(paper)
    P = ws.P().X
    mode = necl.marginal_mode(paper.A, ws.tol)
    assert mode[0] == 0.0 and mode[2] and np.allclose(mode[1], [1, 0, 0])
    for graph in (builtin_graph("nospan:5:1"), necl._two_components()):
        null = necl.laplacian_null_vector(graph)
        assert null["exact"] and null["exact_residual_zero"]
        assert np.allclose(graph.reduced_laplacian() @ null["vector"], 0, atol=1e-12)
        w = necl.spanning_tree_witness(paper, graph, 4.0, P, mode)
        assert w["holds"] and w["not_certified"] and w["exact"]
    # A graph with a spanning tree has a nonsingular L-bar (Lemma LbarL): no witness.
    for name in ("paper-N3", "paper-N20", "ring:5"):
        assert necl.laplacian_null_vector(builtin_graph(name)) is None
        assert necl.spanning_tree_witness(paper, builtin_graph(name), 4.0, P, mode) is None
    # A Hurwitz A has no marginal mode.
    assert necl.marginal_mode(-np.eye(2), ws.tol) is None


def test_closed_lhp_witness_unstable_for_small_epsilon(default_results):
    res = default_results["nec.closed_lhp"]
    small = res.details["epsilon_cases"]
    assert small and all(c["status"] == "unstable" and c["unstable_count"] >= 1 for c in small)
    # the exact argument witnesses it (symbolic); the float certificates agree beside it
    assert all(c.verdict is Verdict.HOLDS and c.extra["exact"] and c.extra["eps"] > 0
               for c in res.cases)
    assert res.rigor is Rigor.SYMBOLIC
    assert any(c["status"] == "hurwitz" for c in res.details["large_epsilon_information"])


def test_imE_witness_plateaus_while_control_decays(default_results):
    case = default_results["nec.imE_in_imB"].cases[0]
    assert case.extra["ratio_witness"] > 0.5 > case.extra["ratio_control"]
    assert min(case.extra["h2_witness"]) > 1.0
    assert case.extra["condition"]["holds"] is False


def test_min_phase_witness_admits_no_delta(default_results):
    result = default_results["nec.min_phase_left_invertible"]
    assert result.details["condition"]["holds"] is False
    for case in result.cases:
        assert "yes" not in case.extra["answers"] and "no" in case.extra["answers"]
        assert "yes" in case.extra["control_answers"]


def test_necessity_on_a_model_with_hurwitz_A_falls_back_to_the_paper_model():
    m = make_model([[-1.0, 0.0], [0.0, -2.0]], [[1.0], [1.0]])
    result = run("nec.spanning_tree", workspace(m))
    assert result.verdict is Verdict.HOLDS
    assert result.details["witness_model"] == "paper"
    assert "Hurwitz" in result.details["notes"][0]


# ------------------------------------------ two-sided bands, settled exactly on the stored data


def exact_product(*Ms):
    """The product of integer/dyadic matrices, exactly (Fractions), and as stored floats;
    asserts that the floats are the exact values (the test data are what they claim)."""
    F = [[[Fraction(float(x)) for x in row] for row in np.asarray(M, float)] for M in Ms]
    P = F[0]
    for Q in F[1:]:
        P = [[sum(P[i][k] * Q[k][j] for k in range(len(Q))) for j in range(len(Q[0]))]
             for i in range(len(P))]
    A = np.array([[float(x) for x in row] for row in P])
    assert all(Fraction(A[i, j]) == P[i][j] for i in range(len(P)) for j in range(len(P[0])))
    return A


def unimodular_conjugate(T, J):
    """T J T^-1 for an integer T with det +-1 (so T^-1 is an integer matrix), exactly."""
    T = np.asarray(T, float)
    Ti = np.round(np.linalg.inv(T))
    assert np.array_equal(exact_product(T, Ti), np.eye(len(T)))
    return exact_product(T, J, Ti)


#: A unimodular T that scatters the computed eigenvalues of the 3x3 Jordan block at 0.
T3 = [[2, 3, 1], [1, 2, 1], [1, 1, 1]]
J3 = np.diag([1.0, 1.0], 1)


def closed_lhp_claim(A):
    return run("cond.closed_lhp", workspace(make_model(A, np.eye(len(A))[:, :1])))


def test_closed_lhp_exact_eigenvalue_at_plus_1e9_fails():
    jordan = unimodular_conjugate(T3, J3)  # a Jordan block at 0 beside the mode at 1e-9
    for A in (np.diag([-1.0, 1e-9]), np.block([[jordan, np.zeros((3, 1))],
                                                [np.zeros((1, 3)), np.array([[1e-9]])]])):
        cond = conditions.closed_lhp(A)
        assert 0 < cond.data["max_real_part"] <= cond.data["band"]  # inside the band
        assert cond.holds is False and cond.data["rigor"] == "symbolic"
        assert cond.data["n_rhp"] == 1 and "1e-09" in cond.reason
        result = closed_lhp_claim(A)
        assert result.verdict is Verdict.NOT_APPLICABLE and result.rigor.value == "symbolic"


def test_closed_lhp_exact_eigenvalue_at_minus_1e9_holds():
    cond = conditions.closed_lhp(np.diag([-1.0, -1e-9]))
    assert -cond.data["band"] <= cond.data["max_real_part"] < 0
    assert cond.holds is True and cond.data["rigor"] == "symbolic"
    assert (cond.data["n_rhp"], cond.data["n_axis"], cond.data["n_lhp"]) == (0, 0, 2)


def test_closed_lhp_nilpotent_jordan_block_holds_exactly():
    A = unimodular_conjugate(T3, J3)  # exactly nilpotent, A^3 = 0
    assert not np.any(np.linalg.matrix_power(A, 3))
    cond = conditions.closed_lhp(A)
    # The computed eigenvalues scatter around 0, some into the right half plane.
    assert 0 < cond.data["max_real_part"] <= cond.data["band"]
    assert cond.holds is True and cond.data["rigor"] == "symbolic"
    assert (cond.data["n_rhp"], cond.data["n_axis"], cond.data["n_lhp"]) == (0, 3, 0)
    assert "3 on the imaginary axis" in cond.reason
    result = closed_lhp_claim(A)
    assert result.verdict is Verdict.HOLDS and result.rigor.value == "symbolic"
    assert conditions.closed_lhp(J3).data["n_axis"] == 3  # the shift itself (computed exactly)


def test_closed_lhp_perturbed_jordan_block_fails_exactly():
    # T (J3 + eps e3 e1') T^-1 with eps = 2^-40: eigenvalues the cube roots of eps, one real
    # positive (about 9.7e-5), inside the band 3e-4 of the axis.
    Je = J3.copy()
    Je[2, 0] = 2.0**-40
    cond = conditions.closed_lhp(unimodular_conjugate(T3, Je))
    assert abs(cond.data["max_real_part"]) <= cond.data["band"]
    assert cond.holds is False and cond.data["rigor"] == "symbolic"
    assert (cond.data["n_rhp"], cond.data["n_lhp"]) == (1, 2)


def test_closed_lhp_pair_on_the_axis_holds():
    for A in ([[0.0, 1.0], [-1.0, 0.0]], np.kron(np.eye(2), [[0.0, 1.0], [-1.0, 0.0]])
              + np.kron([[0.0, 1.0], [0.0, 0.0]], np.eye(2))):  # +-j twice, defective
        cond = conditions.closed_lhp(np.asarray(A))
        assert cond.holds is True and cond.data["rigor"] == "symbolic"
        assert cond.data["n_axis"] == len(A) and "0+1j" in cond.reason


#: Unimodular T with T [[0, 1], [2^-40, -1]] T^-1 stored exactly and, in float64, computed
#: eigenvalues both left of the axis, although one exact eigenvalue is +9.1e-13.
T_DISAGREE = ([[35, 2], [17, 1]], [[-54, 11], [-5, 1]], [[289, 52], [50, 9]],
              [[-14, -103], [3, 22]])


def test_closed_lhp_float_and_exact_answers_differ():
    computed = []
    for T in T_DISAGREE:
        A = unimodular_conjugate(T, [[0.0, 1.0], [2.0**-40, -1.0]])
        cond = conditions.closed_lhp(A)
        computed.append(cond.data["max_real_part"])
        assert abs(cond.data["max_real_part"]) <= cond.data["band"]
        assert cond.holds is False and cond.data["rigor"] == "symbolic", cond.reason
        assert cond.data["n_rhp"] == 1 and cond.data["n_lhp"] == 1
        # Negative control: [[0, 1], [-2^-40, -1]] has both eigenvalues in the open LHP.
        control = conditions.closed_lhp(unimodular_conjugate(T, [[0.0, 1.0],
                                                                 [-(2.0**-40), -1.0]]))
        assert control.holds is True and control.data["n_lhp"] == 2
    # The point of the test: float64 puts every eigenvalue left of the axis (the old
    # one-sided rule said "holds"), the exact answer is the opposite.
    assert min(computed) < 0


def test_closed_lhp_undecidable_beyond_the_exact_order():
    n = conditions.EXACT_SPECTRUM_MAX_ORDER + 1
    cond = conditions.closed_lhp(np.zeros((n, n)))
    assert cond.holds is None and "too large" in cond.reason
    assert closed_lhp_claim(np.zeros((n, n))).verdict is Verdict.INCONCLUSIVE
    # Negative control: far from the axis float64 decides, whatever the size.
    assert conditions.closed_lhp(-np.eye(n)).holds is True
    assert conditions.closed_lhp(np.eye(n)).holds is False


def test_tiny_coupling_is_exactly_stabilizable_and_zero_coupling_is_not():
    A = np.diag([-1.0, 1.0])
    cond = conditions.stabilizable(A, [[1.0], [1e-13]])
    lam1 = [d for d in cond.data["modes"] if d["eigenvalue"][0] > 0][0]
    assert lam1["sigma_min"] <= cond.data["rank_band"]  # float64 cannot tell
    assert cond.holds is True and cond.data["rigor"] == "symbolic"
    assert cond.data["exact_lost_poly"] == ["1"] and "controllable" in cond.reason
    m = make_model(A, [[1.0], [1e-13]])
    result = run("cond.stabilizable", workspace(m))
    assert result.verdict is Verdict.HOLDS and result.rigor.value == "symbolic"
    # Negative control: exactly zero coupling, the mode at +1 is uncontrollable.
    cond = conditions.stabilizable(A, [[1.0], [0.0]])
    assert cond.holds is False and cond.data["rigor"] == "symbolic"
    assert "lambda = 1" in cond.reason and cond.data["n_rhp"] == 1
    m = make_model(A, [[1.0], [0.0]])
    assert run("cond.stabilizable", workspace(m)).verdict is Verdict.NOT_APPLICABLE


def test_tiny_output_coupling_is_exactly_detectable_and_zero_is_not():
    A = np.diag([-1.0, 1.0])
    cond = conditions.detectable(A, [[1.0, 1e-13]])
    assert cond.holds is True and cond.data["rigor"] == "symbolic"
    cond = conditions.detectable(A, [[1.0, 0.0]])
    assert cond.holds is False and cond.data["rigor"] == "symbolic"
    assert "unobservable" in cond.reason and "lambda = 1" in cond.reason


def test_pbh_singular_value_inside_the_eigenvalue_band_is_settled_exactly():
    # sigma ~ 1e-9 is far above the rank tolerance but below rank tolerance + eigenvalue
    # band (the singular value at the exact eigenvalue may differ by that much).
    cond = conditions.stabilizable(np.diag([-1.0, 1.0]), [[1.0], [1e-9]])
    assert cond.data["rank_tolerance"] < cond.data["sigma_min"] <= cond.data["rank_band"]
    assert cond.holds is True and cond.data["rigor"] == "symbolic"


def test_uncontrollable_mode_on_either_side_of_the_axis_inside_the_band():
    for lam, holds in ((1e-9, False), (-1e-9, True), (0.0, False)):
        A = [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, lam]]
        cond = conditions.stabilizable(A, [[0.0], [1.0], [0.0]])
        assert abs(lam) <= cond.data["band"]
        assert cond.holds is holds and cond.data["rigor"] == "symbolic", (lam, cond.reason)
        assert cond.data["n_rhp"] == (lam > 0) and cond.data["n_axis"] == (lam == 0)


def test_uncontrollable_unstable_mode_of_a_large_model_is_undecidable():
    n = conditions.EXACT_MAX_ORDER  # n + m = EXACT_MAX_ORDER + 1
    A = np.diag([-1.0] * (n - 1) + [1.0])
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    cond = conditions.stabilizable(A, B)
    # sigma = 0 at lambda = 1 is only "possibly lost": no float guess reported as a decision.
    assert cond.holds is None and "too large" in cond.reason and "lambda = 1" in cond.reason
    assert run("cond.stabilizable", workspace(make_model(A, B))).verdict is \
        Verdict.INCONCLUSIVE
    # Negative control: the same model with the mode actuated is decided in float64.
    B[-1, 0] = 1.0
    cond = conditions.stabilizable(A, B)
    assert cond.holds is True and cond.data["rigor"] == "numerical"


def triple_integrator_with_output(c0, c1, c2):
    """(A, E, C) = chain of 3 integrators, E = e3, C = [c0, c1, c2]: the zeros are the
    roots of c2 s^2 + c1 s + c0 (the transfer function (c0 + c1 s + c2 s^2) / s^3)."""
    A = np.diag([1.0, 1.0], 1)
    return A, np.array([[0.0], [0.0], [1.0]]), np.array([[c0, c1, c2]])


def test_zero_inside_the_band_is_located_exactly():
    eps = 2.0**-40
    # (s - eps)(s + 1) = s^2 + (1 - eps) s - eps: a zero 9.1e-13 right of the axis.
    cond = conditions.min_phase_left_invertible(*triple_integrator_with_output(-eps, 1 - eps,
                                                                               1.0))
    assert max(z[0] for z in cond.data["zeros"]) <= cond.data["band"]
    assert cond.holds is False and cond.data["rigor"] == "symbolic"
    assert cond.data["n_rhp"] == 1 and cond.data["n_lhp"] == 1
    # Negative control: (s + eps)(s + 1), both zeros in the open left half plane.
    cond = conditions.min_phase_left_invertible(*triple_integrator_with_output(eps, 1 + eps,
                                                                               1.0))
    assert cond.holds is True and cond.data["rigor"] == "symbolic"
    assert cond.data["n_lhp"] == 2
    # A double zero exactly at 0 (on the axis): not minimum phase.
    cond = conditions.min_phase_left_invertible(*triple_integrator_with_output(0.0, 0.0, 1.0))
    assert cond.holds is False and cond.data["n_axis"] == 2 and "s = 0" in cond.reason


def test_deficient_normal_rank_is_confirmed_exactly():
    m = make_model([[0, 1], [0, 0]], [[0], [1]], C=np.eye(2), E=[[0, 0], [1, 1]])
    cond = conditions.min_phase_left_invertible(m.A, m.E, m.C)
    assert cond.holds is False and cond.data["rigor"] == "symbolic"
    assert cond.data["exact_zero_poly"] == []
    # Negative control: distinct disturbance columns, left invertible, no finite zeros.
    cond = conditions.min_phase_left_invertible(m.A, np.eye(2), m.C)
    assert cond.holds is True


def test_exact_constants_are_recorded():
    result = run("cond.closed_lhp", workspace(builtin_model("paper")))
    for key in ("exact_spectrum_max_order", "root_max_prec", "exact_max_order"):
        assert key in result.tolerance
    assert result.rigor.value == "symbolic"  # the paper's A = triple integrator: on the axis


def test_is_hurwitz_is_three_valued_and_exact_on_the_axis():
    from verify.numerics.conditions import is_hurwitz

    assert is_hurwitz([[0, 1], [-2, -0.5]]) is True
    assert is_hurwitz([[-1e-300]]) is True            # exactly left of the axis
    assert is_hurwitz([[0, 1], [-1, 0]]) is False     # +-i on the axis: closed, not open
    assert is_hurwitz([[0, 1], [0, 0]]) is False
    assert is_hurwitz([[0.5]]) is False


def test_a_missing_spanning_tree_means_what_a_says():
    # the consequence depends on A: Hurwitz agents are not "unsynchronizable"
    from proofs.conditions import no_spanning_tree_consequence
    from verify.report.report_doc import finding_text

    ws_damped = Workspace(Selection(
        AgentModel("damped", [[0, 1], [-2, -0.5]], [[0], [1]], [[1, 0.5]], [[0], [2]]),
        [builtin_graph("nospan:6:1")], default_cases([4.0])))
    ws_paper = Workspace(Selection(builtin_model("paper"), [builtin_graph("nospan:6:1")],
                                   default_cases([4.0])))
    claims.load_all()
    damped = claims.REGISTRY["cond.spanning_tree"].check(ws_damped)
    paper = claims.REGISTRY["cond.spanning_tree"].check(ws_paper)
    assert damped.details["a_hurwitz"] is True and paper.details["a_hurwitz"] is False
    damped_text = finding_text(damped.to_dict())
    paper_text = finding_text(paper.to_dict())
    assert "no H2 almost synchronization" in damped_text
    assert "no protocol synchronizes" not in damped_text
    assert "A not being Hurwitz, no protocol synchronizes" in paper_text
    assert "not decided" in no_spanning_tree_consequence(None)
