"""Theorem 1 (mainthm2): Protocol 1, full-state coupling, step by step.

The proof: with e = x-bar - chi-bar the sync-error loop is block triangular, (newsystem2)
x-bar' = I kron (A - rho BB'P) x-bar + rho (I kron BB'P) e + (Pi kron E) w and (newsystem22)
e' = (I kron A - rho L-bar kron I) e + (Pi kron E) w; T3 = sI - I kron (A - rho BB'P) and
T2 = sI - (I kron A - rho L-bar kron I). Two Lyapunov inequalities with the certificates
Theta0 = ||Pi||^2 ||X||^2 P^-1 / rho and Theta = P^-1 / rho bound the H2 norms of
T3^-1 (Pi kron BX) and T3^-1 (I kron B); W2 bounds rho ||T2^-1||_Hinf; together they give
||T_{w x-bar}||_H2 < M / rho. This module holds the synchronization and Lyapunov steps and the
statement; the H2 bounds are in proofs.theorem1_h2.
"""

import numpy as np

from proofs.cases import (NETWORK_SIZE_MAX_N, SEARCH_RHO, argument_from, certify_result, grid,
                          hypotheses, mark_proof, not_applicable_case, result)
from verify import certify, claims
from verify.certify import certify_loops, certify_lyapunov
from verify.numerics import conditions, norms
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import NotApplicableError, VerifyError
from verify.numerics.lyapunov import hurwitz_certificate
from verify.core.tolerances import EPS

SYNC_USES = ("cond.stabilizable", "cond.closed_lhp", "cond.spanning_tree", "are.P",
             "lemma1.spectrum")

# the shared helpers (proofs.cases), under the names this module has always used
_hypotheses, _grid, _not_applicable, _result = hypotheses, grid, not_applicable_case, result


# ---------------------------------------------------------------------------------------------
# certificates


def _certificate_case(graph_name, rho, cert, what, matrix=None):
    """lhs = certified upper bound on the spectral abscissa, rhs = 0. For a certified
    unstable matrix lhs is the computed spectral abscissa of ``matrix`` (the instability is
    proved by the inertia of the certificate; the number only sizes the margin)."""
    case = Case(graph_name, rho, None, None, 0.0, Verdict.INCONCLUSIVE,
                extra={"matrix": what, "certificate": cert.summary(), "reason": cert.reason})
    if cert.status == "hurwitz":
        case.lhs, case.verdict = -cert.decay_bound, Verdict.HOLDS
    elif cert.status == "unstable":
        case.verdict = Verdict.VIOLATED
        if callable(matrix):
            matrix = matrix()
        if matrix is not None:
            case.lhs = float(np.max(np.linalg.eigvals(matrix).real))
        case.extra["reason"] = (f"{what} has {cert.unstable_count} unstable mode(s) "
                                "(inertia of a checked Lyapunov solution)")
    return case


# ---------------------------------------------------------------------------------------------
# synchronization


def graph_free_argument(A):
    """The step of the proof that needs no graph: for Re(lambda) > 0 and rho > 0,
    A - rho lambda I has the eigenvalues mu - rho lambda, Re(mu - rho lambda) =
    Re(mu) - rho Re(lambda) < 0 when Re(mu) <= 0: exact, given eig(A) in the closed LHP."""
    cond = conditions.closed_lhp(A)
    return {"holds": cond.holds, "argument": graph_free_argument.__doc__.split(":", 1)[1]
            .strip().replace("\n   ", ""), "closed_lhp": cond.reason,
            "rigor": cond.data.get("rigor", "numerical")}


def sync_cases(ws, protocol="full"):
    """Hurwitz certificates of the sync-error realization on every graph and rho >= 1."""
    cases = []
    for graph in ws.graphs:
        failing = _hypotheses(ws, graph)
        for rho in _grid(ws):
            if failing:
                cases.append(_not_applicable(graph, rho, failing))
                continue
            try:
                cert = ws.certificate(protocol, graph, rho)
            except VerifyError as exc:
                verdict = Verdict.NOT_APPLICABLE if isinstance(exc, NotApplicableError) \
                    else Verdict.INCONCLUSIVE
                cases.append(Case(graph.name, rho, None, None, 0.0, verdict,
                                  extra={"reason": str(exc)}))
                continue
            case = _certificate_case(graph.name, rho, cert, "the sync-error loop",
                                     _sync_matrix(ws, graph, rho))
            if protocol == "full":
                _prove_sync_case(ws, graph, rho, cert, case)
            cases.append(case)
    return cases


def _prove_sync_case(ws, graph, rho, cert, case):
    """The float certificate Y of the sync-error matrix proved in ball arithmetic on the
    matrix built from the enclosed P (dense cases only)."""
    if case.verdict is not Verdict.HOLDS:
        return mark_proof(case, False, "the float verdict is not 'holds'")
    if ws.structured(graph) or cert.Y is None:
        return mark_proof(case, False, f"N > {NETWORK_SIZE_MAX_N}: structured float certificate")
    pc = ws.P_certified()
    if not pc.proved:
        return mark_proof(case, False, "P not proved: " + pc.reason)
    with certify.working_precision():
        proof = certify_lyapunov.prove_hurwitz(certify_loops.sync_matrix_full(
            ws.model.with_full_state(), graph, pc.X, rho), cert.Y)
    return mark_proof(case, proof.proved, proof.reason, lhs_enclosure=proof.abscissa_enclosure)


def _sync_matrix(ws, graph, rho):
    """The dense sync-error matrix for the margin of an unstable case, built only then and
    only where dense (beyond, the structured certificate names the unstable block)."""
    return None if ws.structured(graph) else (lambda: ws.loop("full", graph, rho).proof.A)


@claims.claim(
    "thm1.sync",
    ref="Theorem 1 (mainthm2), part 2; proof via (newsystem2), (newsystem22), (boundapl)",
    statement="Without disturbance, Protocol 1 achieves state synchronization (synch_org) for "
              "every graph with a directed spanning tree and every rho >= 1.",
    uses=SYNC_USES + ("thm1.hurwitz_A_rhoBBP", "thm1.hurwitz_T2"))
def thm1_sync(ws):
    cases = sync_cases(ws)
    res = _result(
        ws, "thm1.sync", cases, Rigor.NUMERICAL,
        method="checked Lyapunov certificate A Y + Y A' = -I on the sync-error realization "
               "(x-bar, chi-bar); inertia theorem",
        coverage=f"{len(ws.graphs)} graph(s) x {len(_grid(ws))} rho value(s) >= 1 by "
                 "certificates; every rho >= 1 by the block-triangular argument: A - rho BB'P "
                 "is Hurwitz for all rho >= 1/2 (thm1.hurwitz_A_rhoBBP, one certificate P) and "
                 "I kron A - rho L-bar kron I for all rho > 0 (thm1.hurwitz_T2, graph-free)",
        holds_reason="every sync-error loop is certified Hurwitz (margin: the smallest "
                     "certified decay rate)",
        margin_kind="absolute", details={"graph_free": graph_free_argument(ws.model.A)})
    return certify_result(res, cases, argument_from(ws, SYNC_ARGUMENT, (
        "every rho >= 1 and every graph with a spanning tree: the sync-error matrix is block "
        "triangular in (x-bar, e) with blocks I kron (A - rho BB'P) and I kron A - rho L-bar "
        "kron I, Hurwitz for all such rho by thm1.hurwitz_A_rhoBBP and thm1.hurwitz_T2"),
        covers_cases=True))


#: What the argument for every rho >= 1 rests on (thm1.sync).
SYNC_ARGUMENT = ("thm1.hurwitz_A_rhoBBP", "thm1.hurwitz_T2")


# ---------------------------------------------------------------------------------------------
# Hurwitz steps


def gain_case(model, P, rho):
    """lambda_max((A - rho BB'P)'P + P(A - rho BB'P)) < 0, and the residual of the identity
    that makes it -I - (2 rho - 1) PBB'P (exact given (arespecial))."""
    B = model.B
    Acl = model.A - rho * B @ B.T @ P
    lhs = Acl.T @ P + P @ Acl
    identity = np.linalg.norm(lhs - (-np.eye(model.n) - (2 * rho - 1) * P @ B @ B.T @ P), 2)
    top = float(np.linalg.eigvalsh((lhs + lhs.T) / 2)[-1])
    err = identity + 100 * model.n * EPS * np.linalg.norm(lhs, 2)
    return Case(None, rho, None, top, 0.0, claims.case_verdict(top, 0.0, err),
                extra={"identity_residual": identity,
                       "reason": f"lambda_max = {top:.4g} with P > 0"})


@claims.claim(
    "thm1.hurwitz_A_rhoBBP",
    ref="proof of Theorem 1: A - rho BB'P is asymptotically stable, from (arespecial)",
    statement="A - rho BB'P is Hurwitz for every rho >= 1, with P as Lyapunov certificate: "
              "(A - rho BB'P)'P + P(A - rho BB'P) = -I - (2 rho - 1) PBB'P.",
    uses=("are.P",))
def thm1_hurwitz_A_rhoBBP(ws):
    """One certificate for all rho >= 1: the identity is affine in rho, so its residual at
    rho = 1 and the ARE residual bound it everywhere; the right side is <= -I for rho >= 1/2."""
    model = ws.model.with_full_state()
    P = ws.P().X
    cases = [gain_case(model, P, rho) for rho in _grid(ws, SEARCH_RHO)]
    argument = _prove_gain(ws, model, cases)
    res = _result(
        ws, "thm1.hurwitz_A_rhoBBP", cases, Rigor.NUMERICAL,
        method="the Lyapunov identity with P, its residual, and lambda_max of the left side",
        coverage="all rho >= 1 by the shared certificate P (the identity is affine in rho); "
                 f"evaluated at {len(cases)} rho values up to {max(c.rho for c in cases):g}",
        holds_reason="(A - rho BB'P)'P + P(A - rho BB'P) <= -I for every rho >= 1/2, P > 0",
        margin_kind="absolute")
    return certify_result(res, cases, argument)


def _prove_gain(ws, model, cases):
    """Every case's lambda_max enclosed from the enclosed P, and the argument for all rho >= 1:
    the left side is M(1) - 2 (rho - 1) PBB'P, and PBB'P = (PB)(PB)' is a Gram matrix, so
    M(1) < 0 (proved) gives M(rho) < 0 for every rho >= 1."""
    pc = ws.P_certified()
    if not pc.proved:
        for case in cases:
            mark_proof(case, False, "P not proved: " + pc.reason)
        return {"proved": False, "reason": "P not proved: " + pc.reason}
    with certify.working_precision():
        for case in cases:
            enc = certify.lambda_max_enclosure(certify_loops.gain_lyapunov(model, pc.X, case.rho))
            mark_proof(case, enc is not None and enc[1] < 0,
                       f"lambda_max in {enc}" if enc else "lambda_max not enclosed",
                       lhs_enclosure=enc)
        at_one = certify.negative_definite(certify_loops.gain_lyapunov(model, pc.X, 1.0))
    return {"proved": bool(at_one.holds), "reason": (
        "for all rho >= 1: M(rho) = M(1) - 2 (rho - 1) PBB'P with PBB'P = (PB)(PB)' >= 0, and "
        f"M(1) < 0 proved in ball arithmetic on the enclosed P ({at_one.reason})")}


@claims.claim(
    "thm1.hurwitz_T2",
    ref="proof of Theorem 1, (boundapl)",
    statement="I kron A - rho L-bar kron I is Hurwitz for every rho >= 1 and every graph with "
              "a directed spanning tree (its eigenvalues are mu - rho lambda, lambda in "
              "eig(L-bar), Re lambda > 0).",
    uses=("lemma1.spectrum", "cond.closed_lhp"))
def thm1_hurwitz_T2(ws):
    cases = []
    n = ws.model.n
    for graph in ws.graphs:
        failing = _hypotheses(ws, graph)
        Lbar = np.asarray(graph.reduced_laplacian(), float)
        for rho in _grid(ws):
            if failing:
                cases.append(_not_applicable(graph, rho, failing))
                continue
            if ws.structured(graph):
                case = _certificate_case(graph.name, rho, ws.t2_certificate(graph, rho),
                                         "I kron A - rho L-bar kron I")
                lhp = closed_lhp_proof(ws)
                cases.append(mark_proof(
                    case, case.verdict is Verdict.HOLDS and lhp["proved"],
                    f"N > {NETWORK_SIZE_MAX_N}: by the graph-free argument, with {lhp['how']}"
                    if lhp["proved"] else f"N > {NETWORK_SIZE_MAX_N}: structured float "
                    f"certificate; {lhp['how']}"))
                continue
            A2 = np.kron(np.eye(graph.N - 1), ws.model.A) - rho * np.kron(Lbar, np.eye(n))
            cert = hurwitz_certificate(A2, ws.tol)
            case = _certificate_case(graph.name, rho, cert, "I kron A - rho L-bar kron I", A2)
            cases.append(prove_network_block(ws, graph, rho, cert, case))
    res = _result(
        ws, "thm1.hurwitz_T2", cases, Rigor.NUMERICAL,
        method="checked Lyapunov certificate (not computed eigenvalues: L-bar may be defective); "
               "for N > 30 the structured one (a checked certificate of L-bar and of "
               "A - beta I, verify.structured.kron_norms)",
        coverage=f"every rho > 0 by the graph-free argument (eigenvalues mu - rho lambda: Re "
                 "mu <= 0 by cond.closed_lhp, Re lambda > 0 by lemma1.spectrum), exact; "
                 f"checked by certificates on {len(ws.graphs)} graph(s) x {len(_grid(ws))} rho "
                 "value(s)",
        holds_reason="certified Hurwitz on every case", margin_kind="absolute",
        details={"graph_free": graph_free_argument(ws.model.A)})
    argument = argument_from(ws, ("lemma1.spectrum",), (
        "every rho > 0 and every graph with a spanning tree: the eigenvalues are mu - rho "
        "lambda with Re mu <= 0 (cond.closed_lhp) and Re lambda > 0 (lambda != 0 an "
        "eigenvalue of L by lemma1.spectrum, Re lambda >= 0 with equality only at 0 by "
        "Gershgorin's discs |z - l_ii| <= l_ii)"))
    lhp = closed_lhp_proof(ws)
    argument["reason"] += f"; Re mu <= 0: {lhp['how']}"
    argument["proved"] = argument["proved"] and lhp["proved"]
    return certify_result(res, cases, argument)


def closed_lhp_proof(ws):
    """Re lambda(A) <= 0 proved: cond.closed_lhp decided exactly (symbolic) in this run, or A
    proved Hurwitz in ball arithmetic (a robustly stable agent, which the exact decision does
    not need to reach)."""
    def compute():
        done = (getattr(ws, "results", None) or {}).get("cond.closed_lhp")
        if done is not None and done.verdict is Verdict.HOLDS and done.rigor is Rigor.SYMBOLIC:
            return {"proved": True, "how": "cond.closed_lhp decided exactly"}
        if not ws.certifying:
            return {"proved": False, "how": "certification switched off"}
        proof = certify_lyapunov.prove_hurwitz(np.asarray(ws.model.A, float))
        if proof.proved:
            return {"proved": True, "how": "A proved Hurwitz in ball arithmetic"}
        return {"proved": False, "how": "cond.closed_lhp not decided exactly and A not proved "
                                        "Hurwitz (" + proof.reason + ")"}
    return ws.memo(("closed_lhp_proof",), compute)


def prove_network_block(ws, graph, rho, cert, case):
    """The float certificate of I kron A - rho L-bar kron I proved in ball arithmetic (the
    graph's exact weights)."""
    if case.verdict is not Verdict.HOLDS or cert.Y is None:
        return mark_proof(case, False, "the float verdict is not 'holds'")
    proof = network_block_proof(ws, graph, rho, cert.Y)
    return mark_proof(case, proof.proved, proof.reason, lhs_enclosure=proof.abscissa_enclosure)


def network_block_proof(ws, graph, rho, Y):
    """HurwitzProof of I kron A - rho L-bar kron I from the float certificate Y (memoized:
    thm1.hurwitz_T2 and thm2.sync share it)."""
    def compute():
        if not ws.certifying:
            return certify_lyapunov.HurwitzProof(False, None, "certification switched off")
        with certify.working_precision():
            return certify_lyapunov.prove_hurwitz(
                certify_loops.network_block(ws.model, graph, rho), Y)
    return ws.memo(("network_block_proof", graph.key, rho), compute)


# ---------------------------------------------------------------------------------------------
# the Lyapunov inequalities with the paper's certificates


def _agent_data(ws, rho):
    model = ws.model.with_full_state()
    P = ws.P().X
    X = np.linalg.pinv(model.B) @ model.E
    return model, P, X, model.A - rho * model.B @ model.B.T @ P


def _kronecker_bound_proof(graph, X):
    """Pi Pi' kron BXX'B' <= ||Pi||^2 ||X||^2 I kron BB', proved from its structure:
    c I kron BB' - Pi Pi' kron BXX'B' = (||Pi||^2 I - Pi Pi') kron BXX'B'
    + ||Pi||^2 I kron B (||X||^2 I - XX') B', a sum of Kronecker products of positive
    semidefinite factors. Pi Pi' = I + 11' has the eigenvalues 1 (N-2 times) and N, so
    ||Pi||^2 = N and N I - Pi Pi' has the eigenvalues N - 1 and 0 (exact); ||X||^2 I - XX' is
    PSD by the definition of the spectral norm (its eigenvalues are ||X||^2 - sigma_i^2)."""
    import sympy

    N = graph.N
    Pi = sympy.Matrix(N - 1, N, lambda i, j: 1 if i == j else (-1 if j == N - 1 else 0)) \
        if N <= 12 else None
    exact = None
    if Pi is not None:
        gram = Pi * Pi.T
        # N I - Pi Pi' has the eigenvalues N - 1 (N - 2 times) and 0 (once): only 0 for N = 2
        eigenvalues = set((N * sympy.eye(N - 1) - gram).eigenvals())
        exact = bool(gram == sympy.eye(N - 1) + sympy.ones(N - 1, N - 1)
                     and eigenvalues <= {0, N - 1} and 0 in eigenvalues)
    s = np.linalg.svd(X, compute_uv=False)
    return {"graph": graph.name,
            "Pi_Pi_T_equals_I_plus_11T_exact": exact if exact is not None else
            "closed form (N > 12: not expanded)",
            "norm_Pi_squared": N,
            "X_singular_values": s.tolist(),
            "holds": exact is not False,
            "argument": _kronecker_bound_proof.__doc__.replace("\n    ", " ")}


def _lyapunov_case(ws, rho, Theta, Acl, S, label):
    """lambda_max(Acl Theta + Theta Acl' + S) < 0, beyond the rounding of its evaluation."""
    M = Acl @ Theta + Theta @ Acl.T + S
    M = (M + M.T) / 2
    top = float(np.linalg.eigvalsh(M)[-1])
    err = 100 * len(M) * EPS * (2 * np.linalg.norm(Acl, 2) * np.linalg.norm(Theta, 2)
                                + np.linalg.norm(S, 2))
    return Case(None, rho, None, top, 0.0, claims.case_verdict(top, 0.0, err),
                extra={"inequality": label, "error_band": err,
                       "reason": f"lambda_max = {top:.4g} (band {err:.1e})"})


def _h2_lmi_cross_check(Acl, Bin, h2_gramian):
    """trace-minimizing LMI (cvxpy + Clarabel), re-checked; its optimum is ||.||_H2^2."""
    from verify.numerics import lmi

    res = lmi.h2_lmi(Acl, Bin, np.eye(len(Acl)))
    out = {"status": res.status, "ok": bool(res.verdict_ok), "reason": res.reason}
    if res.verdict_ok:
        out["h2_lmi"] = float(np.sqrt(max(res.value, 0.0)))
        out["h2_gramian"] = h2_gramian
        gap = abs(out["h2_lmi"] - h2_gramian)
        out["relative_difference"] = gap / h2_gramian if h2_gramian > 0 else gap
    return out


def _theta_claim(ws, cid, which):
    """thm1.theta0 (which = "PiBX") or thm1.theta (which = "B")."""
    cases, lmi_checks, kron = [], {}, None
    image = conditions.im_E_in_im_B(ws.model.B, ws.model.E)
    if which == "PiBX" and image.holds is False:
        return claims.Result(claims.REGISTRY[cid], Verdict.NOT_APPLICABLE, Rigor.NUMERICAL,
                             "hypothesis fails: " + image.reason, tolerance=ws.tol.as_dict())
    for rho in _grid(ws, SEARCH_RHO):
        model, P, X, Acl = _agent_data(ws, rho)
        Pinv = np.linalg.inv(P)
        if which == "B":
            Theta, S, label = Pinv / rho, model.B @ model.B.T, "Theta Acl' + Acl Theta + BB'"
            identity_rhs = -Pinv @ Pinv / rho - (1 - 1 / rho) * model.B @ model.B.T
            Bin = model.B
        else:
            # agent size, the paper's writing with ||Pi||^2 ||X||^2 BB' in place of the
            # Kronecker term (checked separately)
            c = max(g.N for g in ws.graphs) * np.linalg.norm(X, 2) ** 2
            Theta, S = c * Pinv / rho, c * model.B @ model.B.T
            label = "Theta0 Acl' + Acl Theta0 + ||Pi||^2 ||X||^2 BB'"
            identity_rhs = -c * Pinv @ Pinv / rho - c * (1 - 1 / rho) * model.B @ model.B.T
            Bin = model.B @ X
        case = _lyapunov_case(ws, rho, Theta, Acl, S, label)
        lhs = Acl @ Theta + Theta @ Acl.T + S
        case.extra["identity_residual"] = float(np.linalg.norm(lhs - identity_rhs, 2))
        cases.append(case)
        h2 = norms.h2_norm(Acl, Bin, np.eye(model.n), ws.tol).value
        if rho in ws.selection.rhos or rho in (1.0, SEARCH_RHO[-1]):
            lmi_checks[str(rho)] = _h2_lmi_cross_check(Acl, Bin, h2)
    details = {"lmi_cross_check": lmi_checks}
    network = _network_theta0(ws) if which == "PiBX" else []
    if which == "PiBX":
        details["network_size_cases"] = len(network)
        kron = [_kronecker_bound_proof(g, np.linalg.pinv(ws.model.B) @ ws.model.E)
                for g in ws.graphs]
        details["kronecker_bound"] = kron
        details["paper_equality_as_written"] = (
            "false: Theta0 Acl' + Acl Theta0 + Pi Pi' kron BXX'B' is not equal to the agent-"
            "size right side; the step holds as the inequality <= (the Kronecker bound)")
    argument = _prove_theta(ws, cases, which)
    for case in network:
        mark_proof(case, argument["proved"] and all(k["holds"] for k in kron),
                   "at most I kron (the agent-size matrix) by the Kronecker bound, which is "
                   "proved negative definite for every rho >= 1")
    cases.extend(network)
    for k in kron or ():
        if not k["holds"]:
            cases.append(Case(k["graph"], None, None, None, None, Verdict.INCONCLUSIVE,
                              extra={"reason": "the Kronecker bound's structural proof failed "
                                               f"on {k['graph']}"}))
    bad_lmi = [k for k, v in lmi_checks.items() if not v["ok"]
               or v.get("relative_difference", 0) > 1e-4]
    if bad_lmi:
        details["lmi_note"] = f"LMI cross-check not confirmed at rho = {bad_lmi}"
    res = _result(
        ws, cid, cases, Rigor.NUMERICAL,
        method="the paper's certificate put into the inequality (lambda_max with its rounding "
               "band) and the identity from (arespecial); an H2 LMI (cvxpy + Clarabel) as a "
               "second method for the norm it bounds",
        coverage=f"all rho >= 1 by the certificate (affine in 1/rho); evaluated at "
                 f"{len([c for c in cases if c.graph is None])} rho values up to "
                 f"{SEARCH_RHO[-1]:g}",
        holds_reason="the inequality holds strictly at every rho with the paper's certificate",
        margin_kind="absolute", details=details)
    return certify_result(res, cases, argument)


def _theta_scale(ws, which):
    X = np.linalg.pinv(ws.model.B) @ ws.model.E
    return 1.0 if which == "B" else max(g.N for g in ws.graphs) * np.linalg.norm(X, 2) ** 2


def _prove_theta(ws, cases, which):
    """Each agent-size case enclosed from the enclosed P, and the argument for all rho >= 1:
    with t = 1/rho the matrix is c (t (A P^-1 + P^-1 A') - BB') = t M(1) + (1 - t)(-c BB'),
    exact algebra (P P^-1 = I), so M(1) < 0 (proved) and -c BB' <= 0 (a Gram matrix) give
    M(rho) < 0 for every t in (0, 1]."""
    model = ws.model.with_full_state()
    scale = _theta_scale(ws, which)
    agent_cases = [c for c in cases if c.graph is None]
    pc = ws.P_certified()
    if not pc.proved or not scale > 0:
        why = "P not proved: " + pc.reason if not pc.proved else "the scale is not positive"
        for case in agent_cases:
            mark_proof(case, False, why)
        return {"proved": False, "reason": why}
    with certify.working_precision():
        for case in agent_cases:
            enc = certify.lambda_max_enclosure(
                certify_loops.theta_matrix(model, pc.X, case.rho, scale))
            mark_proof(case, enc is not None and enc[1] < 0,
                       f"lambda_max in {enc}" if enc else "lambda_max not enclosed",
                       lhs_enclosure=enc)
    at_one = theta_at_one(ws)
    return {"proved": bool(at_one.holds), "reason": (
        "for all rho >= 1: the matrix is t M(1) + (1 - t)(-c BB') with t = 1/rho in (0, 1], "
        "-c BB' <= 0, and M(1) < 0 proved on the enclosed P (at c = 1; c > 0 scales it) "
        f"({at_one.reason})")}


def theta_at_one(ws):
    """M(1) = Acl Theta + Theta Acl' + BB' at rho = 1 with Theta = P^-1 (thm1.theta's matrix;
    thm1.theta0's is c times it) proved negative definite on the enclosed P: with thm1's
    convexity in 1/rho, the Lyapunov inequalities of Theta and Theta0 for every rho >= 1.
    A verify.certify.Definiteness (holds False with the reason when P is not proved)."""
    def compute():
        pc = ws.P_certified()
        if not pc.proved:
            return certify.Definiteness(None, None, "none", "P not proved: " + pc.reason)
        with certify.working_precision():
            return certify.negative_definite(certify_loops.theta_matrix(
                ws.model.with_full_state(), pc.X, 1.0, 1.0))
    return ws.memo(("thm1.theta_at_one",), compute)


def _network_theta0(ws):
    """(I kron Acl)(I kron Theta0) + (I kron Theta0)(I kron Acl)' + Pi Pi' kron BXX'B' < 0 at
    network size (N <= NETWORK_SIZE_MAX_N), Theta0 with the graph's own ||Pi||^2 = N."""
    out = []
    for graph in ws.graphs:
        if graph.N > NETWORK_SIZE_MAX_N or _hypotheses(ws, graph):
            continue
        Pi = np.asarray(graph.pi(), float)
        for rho in _grid(ws):
            model, P, X, Acl = _agent_data(ws, rho)
            c = graph.N * np.linalg.norm(X, 2) ** 2
            k = graph.N - 1
            Theta = np.kron(np.eye(k), c * np.linalg.inv(P) / rho)
            A_net = np.kron(np.eye(k), Acl)
            S = np.kron(Pi @ Pi.T, model.B @ X @ X.T @ model.B.T)
            case = _lyapunov_case(ws, rho, Theta, A_net, S, "network size, I kron Theta0")
            case.graph = graph.name
            out.append(case)
    return out


@claims.claim(
    "thm1.theta0",
    ref="proof of Theorem 1: Theta0 = ||Pi||^2 ||X||^2 P^-1 / rho",
    statement="Theta0 (A - rho BB'P)' + (A - rho BB'P) Theta0 + Pi Pi' kron BXX'B' < 0 (read "
              "as I kron Theta0 at network size), = -||Pi||^2 ||X||^2 (P^-2 / rho + (1 - 1/rho) "
              "BB') at agent size.",
    uses=("are.P", "cond.imE_in_imB"))
def thm1_theta0(ws):
    return _theta_claim(ws, "thm1.theta0", "PiBX")


@claims.claim(
    "thm1.theta",
    ref="proof of Theorem 1: Theta = P^-1 / rho",
    statement="Theta (A - rho BB'P)' + (A - rho BB'P) Theta + BB' = -P^-2 / rho - "
              "(1 - 1/rho) BB' < 0 for rho >= 1.",
    uses=("are.P",))
def thm1_theta(ws):
    return _theta_claim(ws, "thm1.theta", "B")


# Part 1's "only if": the necessity of each condition (proofs.necessity). The closing Remark
# (thm1.rho_range, rho < 1) is not a step of the proof and stays outside the theorem.
NECESSITY = ("nec.stabilizable", "nec.closed_lhp", "nec.spanning_tree", "nec.imE_in_imB")
STEPS = ("thm1.sync", "thm1.hurwitz_A_rhoBBP", "thm1.hurwitz_T2", "thm1.theta0", "thm1.theta",
         "thm1.h2_T3_PiBX", "thm1.h2_T3_B", "thm1.W2", "thm1.bound_M", "thm1.almost")
STATEMENT = ("thm1.sync", "thm1.almost") + NECESSITY


@claims.claim(
    "thm1",
    ref="Theorem 1 (mainthm2)",
    statement="Part 1: the problem is solvable only if (a)-(d) hold (the nec.* claims); part 2: "
              "Protocol 1 solves the scale-free H2-ASSWLIE problem: synchronization for every "
              "rho >= 1 and H2 almost synchronization as rho grows; proved by the steps listed "
              "in uses.",
    uses=SYNC_USES + ("cond.imE_in_imB",) + NECESSITY + STEPS)
def thm1(ws):
    return claims.statement_result(claims.REGISTRY["thm1"], ws.results, STATEMENT,
                                   applies=("thm1.sync", "thm1.almost"))
