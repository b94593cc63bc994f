"""Theorem 2 step by step: each claim on the paper's case, its headline numbers two ways, and
a negative control per claim."""

import control
import numpy as np
import pytest

from proofs import theorem2, theorem2_h2, theorem2_v0
from verify import claims
from verify.numerics import lmi, norms
from verify.claims import Verdict
from verify.systems.graph_families import builtin_graph
from verify.numerics.lyapunov import balance, hurwitz_certificate
from verify.systems.model import builtin_model
from verify.core.tolerances import DEFAULT
from verify.claims.workspace import Selection, Workspace, default_cases

claims.load_all()

RHO, DELTA = 4.0, 0.0004


@pytest.fixture(scope="module")
def ws():
    """paper-N3 at the paper's rho = 4, delta = 0.0004 (bound_W and almost add the ladder
    1..1e6 at delta = auto)."""
    w = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                            default_cases([RHO], DELTA)))
    claims.run_claims(claims.select(["thm2", "thm2.*"]), w)
    return w


def result(ws, cid):
    return ws.results[cid]


def paper_case(res):
    return [c for c in res.cases if c.rho == RHO and c.delta == DELTA]


# --------------------------------------------------------------------------------- verdicts


def test_verdicts_on_the_paper_case(ws):
    for cid in ("thm2.sync", "thm2.V0", "thm2.tweinf", "thm2.almost"):
        assert result(ws, cid).verdict is Verdict.HOLDS, (cid, result(ws, cid).reason)
    # the paper's own case is below W / rho, but the search finds rho where it is not
    bound = result(ws, "thm2.bound_W")
    assert bound.verdict is Verdict.VIOLATED
    assert all(c.verdict is Verdict.HOLDS for c in paper_case(bound))
    assert bound.witness["rho"] > 1e4 and bound.details["worst_ratio"]["ratio"] > 1
    assert bound.details["corrected_holds_on_every_case"]
    assert bound.details["ratio_growth_exponent"] == pytest.approx(0.5, abs=0.05)
    # the statement: its own checks hold, a step of its proof does not
    thm = result(ws, "thm2")
    assert thm.verdict is Verdict.INCONCLUSIVE and "thm2.bound_W" in thm.reason
    assert set(claims.REGISTRY["thm2"].uses) >= set(theorem2.CONDITION_IDS) | {
        "are.P", "are.Q", "lemma1.spectrum", *theorem2.STEPS}


def test_results_record_the_named_tolerances(ws):
    for cid in theorem2.STEPS:
        assert result(ws, cid).tolerance["theorem2"] == theorem2.TOLERANCES


# --------------------------------------------------------------------------------- thm2.sync


def test_sync_decided_two_ways_on_the_paper_case(ws):
    case, = paper_case(result(ws, "thm2.sync"))
    assert case.extra["decided_by"] == "(a) and (b)"
    assert all(b["status"] == "hurwitz" for b in case.extra["blocks"].values())
    assert case.extra["similarity"]["holds"] is True
    # the two certified decay rates bound the same spectrum: the eigenvalues of the loop
    eigs = np.linalg.eigvals(ws.loop("partial", ws.graphs[0], RHO, DELTA).sync_error.A)
    assert eigs.real.max() <= case.lhs + 1e-9
    assert result(ws, "thm2.sync").details["symbolic_similarity"]["holds"]


def test_sync_negative_controls(ws):
    graph, model = ws.graphs[0], ws.model
    a = theorem2.agent(ws, RHO, DELTA)
    Lbar = np.asarray(graph.reduced_laplacian(), float)
    good = {"A - rho BB'P": hurwitz_certificate(a["A3"]),
            "A_o = A - delta^-2 Q C'C": hurwitz_certificate(a["Ao"])}
    # an unstable network block: I kron A - rho L-bar kron I with rho = -1
    bad_net = np.kron(np.eye(graph.N - 1), model.A) + np.kron(Lbar, np.eye(model.n))
    blocks = {**good, theorem2.NETWORK_BLOCK: hurwitz_certificate(bad_net)}
    verdict, by, reason, _ = theorem2.decide_sync(blocks)
    assert verdict is Verdict.VIOLATED and theorem2.NETWORK_BLOCK in reason
    # the graph-free argument fails when A has an eigenvalue in the open right half plane
    free = theorem2.graph_free_argument(model.A + np.eye(model.n))
    assert not free["holds"]
    assert theorem2.decide_sync(good, graph_free=free)[0] is Verdict.INCONCLUSIVE
    # an undecided (b) leaves the case to (a)
    undecided = hurwitz_certificate(np.zeros((2, 2)))
    assert undecided.status == "undecided"
    blocks = {**good, theorem2.NETWORK_BLOCK: hurwitz_certificate(
        np.kron(np.eye(graph.N - 1), model.A) - RHO * np.kron(Lbar, np.eye(model.n)))}
    assert theorem2.decide_sync(blocks, undecided)[:2] == (Verdict.HOLDS, "(a)")


def test_similarity_negative_control(ws):
    loop = ws.loop("partial", ws.graphs[0], RHO, DELTA)
    assert theorem2.similarity_check(loop.sync_error, loop.proof, loop.to_proof)["holds"]
    # a proof realization with a spurious x-bar -> e-bar coupling is not the image of the loop
    k = (loop.N - 1) * loop.n
    A = loop.proof.A.copy()
    A[k:2 * k, :k] += 1e-3 * np.abs(A).max()
    wrong = type(loop.proof)(A, loop.proof.B, loop.proof.C, loop.proof.blocks)
    assert theorem2.similarity_check(loop.sync_error, wrong, loop.to_proof)["holds"] is False


# ------------------------------------------------------------------------------------ thm2.V0


def test_V0_steps_and_negative_controls(ws):
    m, a = ws.model, theorem2.agent(ws, RHO, DELTA)
    ident = theorem2_v0.identity_check(m.A, m.C, m.E, a["Q"], RHO, DELTA)
    assert ident["verdict"] is Verdict.HOLDS
    assert ident["relative_residual"] <= theorem2.V0_IDENTITY_REL_TOL
    # the identity is the congruence of (arespecial3) by Q^-1, to the working precision
    assert ident["congruence_residual"] <= theorem2.V0_CONGRUENCE_TOL
    # in float64 the same residual, within rounding of the inverse
    flt = theorem2_v0._identity_float(m.A, m.C, m.E, a["Q"], RHO, DELTA)
    assert flt["relative_residual"] == pytest.approx(ident["relative_residual"], rel=1e-3)
    # Q replaced by 0.5 Q breaks the identity
    half = theorem2_v0.identity_check(m.A, m.C, m.E, 0.5 * a["Q"], RHO, DELTA)
    assert half["verdict"] is Verdict.VIOLATED and half["relative_residual"] > 0.1
    graph = ws.graphs[0]
    Lbar, Pi = np.asarray(graph.reduced_laplacian(), float), np.asarray(graph.pi(), float)
    assert theorem2_v0.young_check(Lbar, Pi, ident["Qinv_E"])["verdict"] is Verdict.HOLDS
    # twice the cross term is not covered by the Gram matrix
    assert theorem2_v0.young_check(Lbar, Pi, ident["Qinv_E"], 2.0)["verdict"] is Verdict.VIOLATED
    step3 = theorem2_v0.norm_product_check(Lbar, Pi)
    assert step3["verdict"] is Verdict.HOLDS and step3["lhs"] < step3["rhs"]
    # the strict cross-check certifies rho ||G_o|| < 1.01, and cannot certify below the norm
    assert theorem2_v0.strict_v0_check(a["Ao"], m.E, RHO)["ok"]
    g = theorem2.observer_hinf(ws, RHO, DELTA)
    assert not theorem2_v0.strict_v0_check(a["Ao"], m.E, RHO, 0.9 * RHO * g.lower)["ok"]


def test_V0_dissipation_along_trajectories(ws):
    """The inequality itself on random (e-bar, w): V0' + rho^2 |e|^2 - ||L-bar||^2 ||Pi||^2
    |w|^2 <= 0 (its matrix is only semidefinite, so sampled here, proved by the steps)."""
    m, a = ws.model, theorem2.agent(ws, RHO, DELTA)
    graph = ws.graphs[0]
    Lbar, Pi = np.asarray(graph.reduced_laplacian(), float), np.asarray(graph.pi(), float)
    k, n = graph.N - 1, m.n
    Qi = np.linalg.inv(a["Q"])
    gamma2 = (np.linalg.norm(Lbar, 2) * np.linalg.norm(Pi, 2)) ** 2
    rng = np.random.default_rng(7)
    A_e = np.kron(np.eye(k), a["Ao"])
    B_e = np.kron(Lbar @ Pi, m.E)
    X = np.kron(np.eye(k), Qi)
    for _ in range(200):
        e, w = rng.standard_normal(k * n), rng.standard_normal(graph.N)
        de = A_e @ e + B_e @ w
        v_dot = de @ X @ e + e @ X @ de
        supply = -RHO**2 * e @ e + gamma2 * w @ w
        assert v_dot <= supply + 1e-7 * (abs(v_dot) + abs(supply))


# ------------------------------------------------------------------------------- thm2.tweinf


def test_tweinf_two_ways_and_negative_control(ws):
    case, = paper_case(result(ws, "thm2.tweinf"))
    assert case.verdict is Verdict.HOLDS
    net = case.extra["network_size"]
    assert net["agrees_with_factorization"]
    assert net["upper"] == pytest.approx(case.lhs, rel=1e-5)
    # third way: the bounded real LMI on G_o (cvxpy + Clarabel) times ||L-bar Pi||
    a = theorem2.agent(ws, RHO, DELTA)
    res = lmi.hinf_lmi(a["Ao"], ws.model.E, np.eye(ws.model.n))
    assert res.verdict_ok
    assert res.gamma * case.extra["norm_LbarPi"] == pytest.approx(case.lhs, rel=1e-6)
    # fourth: a frequency sweep never exceeds the upper end
    w = np.logspace(-2, 3, 400)
    sweep = max(norms.sigma_max(a["Ao"], ws.model.E, np.eye(ws.model.n), x) for x in w)
    assert sweep <= case.extra["hinf_G_o"]["upper"] * (1 + 1e-9)
    # negative control: the bound times 0.01 is violated
    bad = theorem2_h2.tweinf_case(ws, ws.graphs[0], RHO, DELTA, scale=0.01)
    assert bad.verdict is Verdict.VIOLATED


def test_hinf_scaling_is_exact_where_the_plain_iteration_works():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((4, 4))
    A -= (np.linalg.eigvals(A).real.max() + 0.5) * np.eye(4)
    A = np.diag([1.0, 8.0, 64.0, 512.0]) @ A @ np.diag([1.0, 1 / 8, 1 / 64, 1 / 512])
    B, C = rng.standard_normal((4, 2)), rng.standard_normal((3, 4))
    plain, scaled = norms.hinf_norm(A, B, C), theorem2.hinf_scaled(A, B, C, DEFAULT)
    assert scaled.lower <= plain.upper * (1 + 1e-9) and plain.lower <= scaled.upper * (1 + 1e-9)


# ------------------------------------------------------------------------------ thm2.bound_W


def test_bound_W_h2_two_ways_and_negative_control(ws):
    graph = ws.graphs[0]
    bound = result(ws, "thm2.bound_W")
    xbar, = [c for c in paper_case(bound) if c.extra["output"].startswith("x-bar")]
    h2 = xbar.lhs
    # second way: the Gramian in the original coordinates (x-bar, x-tilde, chi-bar)
    orig = xbar.extra["original_coordinates"]
    assert orig["trustworthy"] and orig["value"] == pytest.approx(h2, rel=1e-9)
    # third: python-control on the loop; fourth: the H2 LMI (cvxpy + Clarabel) on the
    # balanced proof realization (an exact similarity), re-checked
    loop = ws.loop("partial", graph, RHO, DELTA)
    red = loop.sync_error
    assert control.norm(control.ss(red.A, red.B, red.C, 0), p=2) == pytest.approx(h2, rel=1e-8)
    Ab, t = balance(loop.proof.A)
    res = lmi.h2_lmi(Ab, loop.proof.B / t[:, None], loop.proof.C * t[None, :])
    assert res.verdict_ok and np.sqrt(res.value) == pytest.approx(h2, rel=1e-7)
    # the pairwise maximum is a row block of the same Gramian
    pair, = [c for c in paper_case(bound) if c.extra["output"].startswith("pairwise")]
    i, j = pair.extra["pair"]
    from verify.systems.protocols import pairwise_selector
    S = pairwise_selector(i, j, graph.N, ws.model.n)
    assert norms.h2_norm(red.A, red.B, S @ red.C).value == pytest.approx(pair.lhs, rel=1e-8)
    # the paper's factorization step T_{w x-bar} = T3^-1 (I kron B) T0
    assert bound.details["factorization"]["holds"]
    # negative control: W / rho times 0.01 is violated on the paper's case
    scaled, _ = theorem2_h2.bound_W_cases(ws, scale=0.01)
    assert all(c.verdict is Verdict.VIOLATED for c in scaled
               if c.rho == RHO and c.delta == DELTA)


def test_bound_W_witness_is_recomputed(ws):
    """The violation at the worst case, recomputed by an independent route: Q_rho from mpmath
    at the witness's own delta, the loop built agent by agent (no Kronecker products, no
    proof coordinates), reduced exactly to x_i - x_N coordinates, and the Gramian from the
    Kronecker-form Lyapunov system solved in ball arithmetic (python-flint arb, 300 bits):
    float64 cannot evaluate this loop at rho = 1e6, delta ~ 1e-19 in these coordinates."""
    import flint

    from verify.numerics import riccati_mp

    w = result(ws, "thm2.bound_W").witness
    rho, delta = w["rho"], w["delta"]
    m, graph = ws.model, ws.graphs[0]
    old_prec = flint.ctx.prec
    flint.ctx.prec = 300
    try:
        Q = riccati_mp.solve_Q_mp(m, rho, delta).X
        N, n, q = graph.N, m.n, m.E.shape[1]
        Lap = np.asarray(graph.laplacian(), float)

        def arb(M):
            return [[flint.arb(str(x)) if not isinstance(x, float) else flint.arb(x)
                     for x in row] for row in M]

        A, B, C, E = (arb(np.asarray(X, float)) for X in (m.A, m.B, m.C, m.E))
        Qa = [[flint.arb(str(Q[i, j])) for j in range(n)] for i in range(n)]
        P = arb(ws.P().X)
        d2, r = flint.arb(delta) ** 2, flint.arb(rho)

        def mul(X, Y):
            return [[sum((X[i][k] * Y[k][j] for k in range(len(Y))), flint.arb(0))
                     for j in range(len(Y[0]))] for i in range(len(X))]

        def T(X):
            return [list(c) for c in zip(*X)]

        K = [[x / d2 for x in row] for row in mul(Qa, T(C))]          # delta^-2 Q C'
        KC, G = mul(K, C), [[r * x for x in row] for row in mul(mul(B, T(B)), P)]
        dim = 3 * n * N
        Anet = [[flint.arb(0)] * dim for _ in range(dim)]
        Bnet = [[flint.arb(0)] * (N * q) for _ in range(dim)]

        def add(i, pi, j, pj, X, f=1):
            for a in range(n):
                for b in range(n):
                    Anet[(3 * i + pi) * n + a][(3 * j + pj) * n + b] += f * X[a][b]

        I_n = [[flint.arb(1 if a == b else 0) for b in range(n)] for a in range(n)]
        for i in range(N):             # per agent (x, x-hat, chi), Protocol 2 (pscp3)
            add(i, 0, i, 0, A)
            add(i, 0, i, 2, G, -1)
            add(i, 1, i, 1, A)
            add(i, 1, i, 1, KC, -1)
            add(i, 2, i, 2, A)
            add(i, 2, i, 2, G, -1)
            add(i, 2, i, 1, [[r * x for x in row] for row in I_n])
            for a in range(n):
                for b in range(q):
                    Bnet[3 * i * n + a][i * q + b] = E[a][b]
            for j in range(N):
                lij = flint.arb(float(Lap[i, j]))
                if Lap[i, j] != 0:
                    add(i, 1, j, 0, [[lij * x for x in row] for row in KC])
                    add(i, 1, j, 2, [[lij * x for x in row] for row in G], -1)
                    add(i, 2, j, 2, [[lij * r * x for x in row] for row in I_n], -1)
        # exact reduction to z_i = state_i - state_N (i < N): A_red = Pi A_net [I; 0]
        k = 3 * n
        red = (N - 1) * k
        Ar = [[Anet[a][b] - Anet[(N - 1) * k + a % k][b] for b in range(red)] for a in range(red)]
        Br = [[Bnet[a][b] - Bnet[(N - 1) * k + a % k][b] for b in range(N * q)]
              for a in range(red)]
        # Lyapunov Ar W + W Ar' + Br Br' = 0 in Kronecker form, W symmetric
        BB = mul(Br, T(Br))
        big = flint.arb_mat(red * red, red * red)
        for a in range(red):
            for b in range(red):
                row = a * red + b
                for c in range(red):
                    if Ar[a][c] != 0:
                        big[row, c * red + b] += Ar[a][c]
                    if Ar[b][c] != 0:
                        big[row, a * red + c] += Ar[b][c]
        rhs = flint.arb_mat(red * red, 1, [-BB[a][b] for a in range(red) for b in range(red)])
        Wv = big.solve(rhs)
        # the output x-bar: the x part of each z_i
        h2sq = sum((Wv[(i * k + a) * red + i * k + a, 0] for i in range(N - 1)
                    for a in range(n)), flint.arb(0))
        h2 = h2sq.sqrt()
    finally:
        flint.ctx.prec = old_prec
    W = ws.constants(graph)["W"]
    lo, hi = float(h2.lower()), float(h2.upper())
    assert hi - lo < 1e-6 * lo                       # the enclosure is tight
    assert lo <= w["lhs"] * (1 + 1e-6) and w["lhs"] <= hi * (1 + 1e-6) + 1e-12
    assert lo > W / rho * (1 + 1e-6)                 # the violation, proved for this loop


# ------------------------------------------------------------------------------- thm2.almost


def test_almost_decays_like_rho_to_minus_one_half(ws):
    res = result(ws, "thm2.almost")
    assert res.verdict is Verdict.HOLDS
    case, = res.cases
    assert case.extra["decay_exponent"] == pytest.approx(0.5, abs=0.02)
    assert case.extra["limit"]["verdict"] == "holds"
    assert case.extra["corrected_argument"]["proved"] and case.extra["proof"]["proved"]
    # negative control: the same series on top of a plateau (1000 times its last value, flat
    # to 1 % over the last decade) contradicts the proved bound K / sqrt(rho) at the top of
    # the ladder: the toolkit contradicts itself, inconclusive (never a violation from a
    # finite series)
    from proofs.almost import almost_case

    series = theorem2_h2.auto_series(ws, ws.graphs[0])[0]
    flat = [(r, v + 1000 * series[-1][1]) for r, v in series]
    argument = case.extra["corrected_argument"]
    contradicted = almost_case(ws.graphs[0], flat, argument, protocol="partial")
    assert contradicted.verdict is Verdict.INCONCLUSIVE
    assert "disagree" in contradicted.extra["reason"] or "contradicts" in \
        contradicted.extra["reason"]


# ---------------------------------------------------------------------- not applicable, models


def test_no_admissible_Q_at_the_given_delta_is_not_applicable():
    w = Workspace(Selection(builtin_model("paper"), [builtin_graph("paper-N3")],
                            default_cases([RHO], 1.0)))
    for case in (theorem2.sync_case(w, w.graphs[0], RHO, 1.0),
                 theorem2_v0.v0_case(w, w.graphs[0], RHO, 1.0),
                 theorem2_h2.tweinf_case(w, w.graphs[0], RHO, 1.0)):
        assert case.verdict is Verdict.NOT_APPLICABLE and "hypothesis fails" in \
            case.extra["reason"]


@pytest.mark.parametrize("model, claim_ids", [
    ("double-integrator", ["thm2", "thm2.*"]),
    # 80 s on two cores (its Q_rho needs mpmath along the tail): with the slow checks
    pytest.param("mimo4", ["thm2.sync", "thm2.V0", "thm2.tweinf"], marks=pytest.mark.slow)])
def test_other_models_end_to_end(model, claim_ids):
    w = Workspace(Selection(builtin_model(model), [builtin_graph("paper-N3")],
                            default_cases([RHO], "auto")))
    results = {r.claim.id: r for r in claims.run_claims(claims.select(claim_ids), w)}
    for cid in ("thm2.sync", "thm2.V0", "thm2.tweinf"):
        own = results[cid]
        # their own cases hold (a dependency may gate the verdict, e.g. are.Q's uniqueness);
        # tweinf's tail case may be undecided where the two rates agree within the fit and the
        # estimated ratio grows by a hair (mimo4: rho^7e-5, its sign set by rounding): that
        # is the tail rule's honest answer, never a violation or a toolkit failure
        evaluated = [c for c in own.cases if c.rho is not None]
        tails = [c for c in own.cases if c.rho is None]
        assert evaluated and all(c.verdict is Verdict.HOLDS for c in evaluated), \
            (model, cid, own.reason)
        assert all(c.verdict is Verdict.HOLDS or (
            c.verdict is Verdict.INCONCLUSIVE and "not decided" in c.extra.get("reason", ""))
            for c in tails), (model, cid, own.reason)
        assert not own.details.get("internal_error")
    if "thm2" in results:
        assert results["thm2.bound_W"].details["corrected_holds_on_every_case"]
        assert results["thm2.almost"].verdict is Verdict.HOLDS


def test_V0_identity_steps_are_recorded_not_counted():
    """(2) Young's inequality and (3) the norm product are identities: they never make the
    claim hold or violated; a broken evaluation of one is inconclusive (the toolkit's own
    algebra), and step (1) alone decides."""
    def steps(identity, young, norm):
        return {"identity": {"verdict": identity}, "young": {"verdict": young},
                "norm_product": {"verdict": norm}}

    H, V, I = Verdict.HOLDS, Verdict.VIOLATED, Verdict.INCONCLUSIVE
    s = steps(H, H, H)
    assert theorem2_v0.v0_verdict(s) is H
    assert s["young"]["kind"].startswith("identity") and s["identity"]["kind"] == "check"
    assert theorem2_v0.v0_verdict(steps(V, H, H)) is V
    assert theorem2_v0.v0_verdict(steps(I, H, H)) is I
    assert theorem2_v0.v0_verdict(steps(H, V, H)) is I           # never a violation of the paper
    assert theorem2_v0.v0_verdict(steps(H, H, V)) is I
    assert theorem2_v0.v0_verdict(steps(V, V, H)) is V
