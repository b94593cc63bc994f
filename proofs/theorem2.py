"""Theorem 2 (mainthm4): Protocol 2 (pscp3), partial-state coupling, step by step.

The proof: with x-tilde_i = x-hat_i - x-hat_N, e = x-bar - chi-bar and
e-bar = (L-bar kron I) x-bar - x-tilde, the sync-error loop becomes block triangular
(newsystem3):
    x-bar' = I kron (A - rho BB'P) x-bar + rho (I kron BB'P) e + (Pi kron E) w,
    e-bar' = I kron A_o e-bar + (L-bar Pi kron E) w,        A_o = A - delta^-2 Q_rho C'C,
    e'     = (I kron A - rho L-bar kron I) e + rho e-bar + (Pi kron E) w.
Its three diagonal blocks are Hurwitz, so the loop synchronizes without disturbance. The
Lyapunov function V0 = e-bar' (I kron Q^-1) e-bar gives the dissipation inequality
V0' <= -rho^2 |e-bar|^2 + ||L-bar||^2 ||Pi||^2 |w|^2, hence (tweinf)
||T_{w e-bar}||_Hinf <= ||L-bar|| ||Pi|| / rho. With E = B X, T_{w x-bar} = T3^-1 (I kron B) T0,
T0 = Pi kron X + rho^2 (I kron B'P) T2^-1 T_{w e-bar} + rho (I kron B'P) T2^-1 (Pi kron BX),
and the H2 bounds of Theorem 1's proof give ||T_{w x-bar}||_H2 < W / rho.

The change of coordinates is an involution: with
    T = [[I, 0, 0], [L-bar kron I, -I, 0], [I, 0, -I]]   ((x-bar, x-tilde, chi-bar) ->
                                                           (x-bar, e-bar, e)),
T^2 = I, so the block-triangular realization (protocols.ClosedLoop.proof) is T A_red T,
T B_red, C_red T = C_red. It is checked symbolically (sympy, generic blocks) and numerically on
every case (N <= 30).

Numerics. delta_max(rho) falls like rho^-3 for the paper's model, so at delta = auto the loop
mixes delta^-2 ~ rho^6 with entries of order one. In the original coordinates the Hurwitz
certificate of the 3n(N-1)-state loop fails beyond rho ~ 1e2 (N = 3) or ~ 20 (N = 20); in the
block-triangular coordinates (the observer's delta^-2 gain in one diagonal block, no
cancellation of large terms) it stays decidable much further, and ws.h2 computes the H2 norm
there (the same transfer matrix). thm2.sync therefore decides by (a) the diagonal blocks and
records (b), the original coordinates, where float64 decides; thm2.bound_W compares the two
H2 computations where both are trustworthy. H-infinity norms of the high-gain observer
G_o = (sI - A_o)^-1 E are computed after exact scalings (powers of two): balancing, a scalar
moved between input and output, and s = a sigma.
"""

import numpy as np

from proofs.cases import (FINAL_BOUND_REL_ERROR, NETWORK_SIZE_MAX_N, SEARCH_RHO, hypotheses,
                          result, worst_ratio)
from proofs.cases import argument_from, certify_result, mark_proof
from proofs.theorem1 import closed_lhp_proof, graph_free_argument, network_block_proof
from proofs.riccati import existence_for_every_rho
from verify import certify, claims
from verify.certify import certify_loops, certify_lyapunov
from verify.numerics import norms
from verify.claims import tail
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import NotApplicableError, UntrustworthyError, VerifyError
from verify.numerics.lyapunov import hurwitz_certificate, norm2_upper
from verify.core.tolerances import EPS

CONDITION_IDS = ("cond.stabilizable", "cond.detectable", "cond.closed_lhp",
                 "cond.min_phase_left_invertible", "cond.spanning_tree", "cond.imE_in_imB")
SYNC_USES = CONDITION_IDS + ("are.P", "are.Q", "lemma1.spectrum", "thm1.hurwitz_A_rhoBBP",
                             "thm1.hurwitz_T2")

# The change of coordinates T A_red T = A_new: its float64 evaluation is accurate to
# SIMILARITY_FACTOR * dim * eps * ||T||^2 ||A_red|| (two products of inner dimension dim);
# a relative residual above SIMILARITY_VIOLATION cannot be rounding: the coordinates are wrong.
SIMILARITY_FACTOR = 100.0
SIMILARITY_VIOLATION = 1e-6
# The V0 identity is evaluated in mpmath at this many digits on the float64 Q (exact as a
# rational), for n <= riccati_mp.MAX_ORDER; it holds to V0_IDENTITY_REL_TOL relative to its
# terms (its residual is Q^-1 Res Q^-1, Res the residual of (arespecial3) that are.Q accepts),
# and a relative residual above V0_IDENTITY_VIOLATION means Q does not solve (arespecial3).
V0_DPS = 50
V0_IDENTITY_REL_TOL = 1e-6
V0_IDENTITY_VIOLATION = 1e-3
# The congruence Q^-1 Res Q^-1 = (identity residual) is exact algebra; in mpmath it must hold
# to this relative accuracy (the working precision less the digits lost to cond(Q)^2).
V0_CONGRUENCE_TOL = 1e-20
# Gram identities (Young's inequality) are exact Kronecker algebra; float64 reproduces them to
# GRAM_FACTOR * dim * eps * ||H||^2.
GRAM_FACTOR = 100.0
# ||L-bar Pi|| <= ||L-bar|| ||Pi||: SVD-based 2-norms, accurate to NORM_FACTOR * N * eps.
NORM_FACTOR = 100.0
# The strict cross-check of V0: ||rho G_o||_Hinf < V0_STRICT_GAMMA_FACTOR by a strictly
# feasible bounded real LMI (cvxpy + Clarabel, re-checked), slack
# verify.numerics.lmi.DEFAULT_SLACK.
V0_STRICT_GAMMA_FACTOR = 1.01
# Relative error of the right sides built from 2-norms (SVD), as in thm1 (1e-9 for W / rho).
NORM_REL_ERROR = 1e-12
BOUND_REL_ERROR = FINAL_BOUND_REL_ERROR
# Two H-infinity intervals (network size, factorization) agree when they overlap after
# widening each by this relative amount (the Hamiltonian iteration's gap is 2e-6).
HINF_AGREEMENT = 1e-8
# The factorization T_{w x-bar} = T3^-1 (I kron B) T0 at these s, on one case; the two
# evaluations agree to FACTORIZATION_FACTOR * eps * cond(sI - A_red) (relative).
FACTORIZATION_S = (0.3j, 1j, 0.5 + 2j, 10j)
FACTORIZATION_FACTOR = 1e3

TOLERANCES = {
    "similarity_factor": SIMILARITY_FACTOR, "similarity_violation": SIMILARITY_VIOLATION,
    "v0_dps": V0_DPS, "v0_identity_rel_tol": V0_IDENTITY_REL_TOL,
    "v0_identity_violation": V0_IDENTITY_VIOLATION, "v0_congruence_tol": V0_CONGRUENCE_TOL,
    "gram_factor": GRAM_FACTOR, "norm_factor": NORM_FACTOR,
    "v0_strict_gamma_factor": V0_STRICT_GAMMA_FACTOR, "norm_rel_error": NORM_REL_ERROR,
    "bound_rel_error": BOUND_REL_ERROR, "hinf_agreement": HINF_AGREEMENT,
    "factorization_s": [str(s) for s in FACTORIZATION_S],
    "factorization_factor": FACTORIZATION_FACTOR,
    "network_size_max_n": NETWORK_SIZE_MAX_N, "search_rho": list(SEARCH_RHO),
    "tail": tail.constants(),
}
_hypotheses, _result, _worst_ratio = hypotheses, result, worst_ratio


# ---------------------------------------------------------------------------------------------
# cases and shared data


def _specs(ws, search=False):
    """(rho, delta spec, origin) of the selection with rho >= 1, each once, in order; with
    ``search`` also SEARCH_RHO at delta = auto (origin "search")."""
    seen, out = set(), []
    for c in ws.selection.cases:
        if c.rho >= 1 and (c.rho, c.delta) not in seen:
            seen.add((c.rho, c.delta))
            out.append((c.rho, c.delta, c.origin))
    if search:
        for rho in SEARCH_RHO:
            if (rho, "auto") not in seen:
                seen.add((rho, "auto"))
                out.append((rho, "auto", "search"))
    return out


def _auto_rhos(ws):
    """The rho >= 1 at delta = auto: the selection's and the search ladder, sorted."""
    return sorted({r for r, d, _ in _specs(ws, search=True) if d == "auto"})


def resolve(ws, rho, spec):
    """(delta, how, Q solution) of a case; raises the workspace's VerifyError."""
    delta, how = ws.delta_for(rho, spec)
    return delta, how, ws.Q(rho, delta)


def _failure_case(graph_name, rho, spec, exc, rhs=None):
    """A case whose delta or Q_rho could not be had: not_applicable for an explicit delta
    without admissible Q_rho (a hypothesis of the case fails), inconclusive otherwise (for
    delta = auto the theorem's hypotheses guarantee some delta, so a failed search is a limit
    of the search's range or precision)."""
    if isinstance(exc, NotApplicableError) and spec != "auto":
        verdict, reason = Verdict.NOT_APPLICABLE, f"hypothesis fails: {exc}"
    elif isinstance(exc, NotApplicableError):
        verdict = Verdict.INCONCLUSIVE
        reason = (f"delta = auto: the delta search found no admissible delta ({exc}); a "
                  "limit of the search's range and precision, not a failing hypothesis")
    else:
        verdict, reason = Verdict.INCONCLUSIVE, str(exc)
    return Case(graph_name, rho, None, None, rhs, verdict,
                extra={"delta_spec": spec, "reason": reason})


def _hyp_not_applicable(graph, rho, spec, failing):
    return Case(graph.name, rho, None, None, None, Verdict.NOT_APPLICABLE,
                extra={"delta_spec": spec, "reason": "hypothesis fails: " + failing[0].reason})


def _res(ws, cid, cases, rigor, method, coverage, holds_reason, margin_kind="relative",
         details=None):
    """theorem1's _result with this module's named tolerances recorded beside ws.tol."""
    result = _result(ws, cid, cases, rigor, method, coverage, holds_reason,
                     margin_kind=margin_kind, details=details)
    result.tolerance = {**result.tolerance, "theorem2": TOLERANCES}
    return result


def agent(ws, rho, delta):
    """The agent-size matrices of a case: P, Q, A3 = A - rho BB'P, A_o = A - delta^-2 QC'C,
    X = B^+ E."""
    def compute():
        m = ws.model
        P, Q = ws.P().X, ws.Q(rho, delta).X
        return {"P": P, "Q": Q, "A3": m.A - rho * m.B @ m.B.T @ P,
                "Ao": m.A - Q @ m.C.T @ m.C / delta**2, "X": np.linalg.pinv(m.B) @ m.E}
    return ws.memo(("thm2.agent", rho, delta), compute)


def similarity_check(sync_error, new, T):
    """Residuals of T A_red T = A_new, T B_red = B_new, C_red T = C_new, T T = I, against the
    rounding band of their evaluation.

    Returns
    -------
    dict
        ``holds`` True (within the band), False (beyond SIMILARITY_VIOLATION, relative) or
        None (in between), the relative residuals and the band.
    """
    dim = len(T)
    nt, na, nb = norm2_upper(T), norm2_upper(sync_error.A), norm2_upper(sync_error.B)
    rA = norm2_upper(T @ sync_error.A @ T - new.A)
    rB = norm2_upper(T @ sync_error.B - new.B)
    rC = norm2_upper(sync_error.C @ T - new.C)
    rT = norm2_upper(T @ T - np.eye(dim))
    band = SIMILARITY_FACTOR * dim * EPS
    rel = {"A": rA / (nt**2 * na), "B": rB / (nt * max(nb, EPS)), "C": rC / nt, "TT": rT / nt**2}
    worst = max(rel.values())
    holds = True if worst <= band else (False if worst > SIMILARITY_VIOLATION else None)
    return {"holds": holds, "relative_residuals": rel, "band": band,
            "reason": f"T A_red T = A_new, T B_red = B_new, C_red T = C_new, T^2 = I: largest "
                      f"relative residual {worst:.1e} (band {band:.1e})"}


def symbolic_similarity(k=2, n=2):
    """The change of coordinates in exact algebra (sympy), with generic blocks A, G = BB'P,
    K = delta^-2 Q C'C (n x n), L-bar (k x k), E (n x 1) and a symbol rho: T^2 = I,
    T A_red T = A_new and T B_red = B_new identically."""
    import sympy as sp

    def gen(name, r, c):
        return sp.Matrix(r, c, lambda i, j: sp.Symbol(f"{name}{i}{j}"))

    A, G, K, L, E = gen("a", n, n), gen("g", n, n), gen("k", n, n), gen("l", k, k), \
        gen("e", n, 1)
    rho = sp.Symbol("rho", positive=True)
    kron = sp.kronecker_product
    Ik, In, I, Z = sp.eye(k), sp.eye(n), sp.eye(k * n), sp.zeros(k * n, k * n)
    Pi = sp.Matrix.hstack(Ik, -sp.ones(k, 1))
    F = rho * G
    A_red = sp.Matrix(sp.BlockMatrix([
        [kron(Ik, A), Z, -kron(Ik, F)],
        [kron(L, K), kron(Ik, A - K), -kron(L, F)],
        [Z, rho * I, kron(Ik, A - F) - rho * kron(L, In)]]))
    B_red = sp.Matrix.vstack(kron(Pi, E), sp.zeros(2 * k * n, k + 1))
    A_new = sp.Matrix(sp.BlockMatrix([
        [kron(Ik, A - F), Z, rho * kron(Ik, G)],
        [Z, kron(Ik, A - K), Z],
        [Z, rho * I, kron(Ik, A) - rho * kron(L, In)]]))
    B_new = sp.Matrix.vstack(kron(Pi, E), kron(L * Pi, E), kron(Pi, E))
    T = sp.Matrix(sp.BlockMatrix([[I, Z, Z], [kron(L, In), -I, Z], [I, Z, -I]]))
    ok = {"T^2 = I": (T * T - sp.eye(3 * k * n)).expand() == sp.zeros(3 * k * n),
          "T A_red T = A_new": (T * A_red * T - A_new).expand() == sp.zeros(3 * k * n),
          "T B_red = B_new": (T * B_red - B_new).expand() == sp.zeros(3 * k * n, k + 1)}
    return {"holds": all(ok.values()), "identities": ok, "sizes": {"k": k, "n": n},
            "note": "exact algebra with generic blocks of these sizes; the derivation is "
                    "block algebra (Kronecker mixed products), the same for every size"}


def hinf_scaled(A, B, C, tol):
    """||C (sI - A)^-1 B||_Hinf (verify.numerics.norms.hinf_norm, which runs on an exactly scaled
    copy: the high-gain observer A_o spans delta^-2 ~ rho^6 against entries of order one)."""
    return norms.hinf_norm(A, B, C, tol)


def observer_hinf(ws, rho, delta):
    """||G_o||_Hinf, G_o = (sI - A_o)^-1 E (agent size)."""
    def compute():
        m = ws.model
        return hinf_scaled(agent(ws, rho, delta)["Ao"], m.E, np.eye(m.n), ws.tol)
    return ws.memo(("thm2.hinf_Go", rho, delta), compute)


def loop_h2(ws, graph, rho, delta):
    """||T_{w x-bar}||_H2 of Protocol 2 (ws.h2: the Gramian of the sync-error realization in
    the proof's block-triangular coordinates, protocols.ClosedLoop.proof, with its rigorous
    error bound) up to NETWORK_SIZE_MAX_N, the structured Kronecker route with its error
    bounds beyond it (no dense matrix).

    Raises
    ------
    UntrustworthyError
        float64 fails (the reason says so).
    NotApplicableError
        No admissible Q_rho at this delta.
    """
    def compute():
        try:   # dense up to NETWORK_SIZE_MAX_N, the structured route beyond it
            return ws.h2("partial", graph, rho, delta)
        except NotApplicableError:
            raise
        except VerifyError as exc:
            order = 3 * ws.model.n * (graph.N - 1)
            raise UntrustworthyError(
                f"float64 H2 of the {order}-state loop fails its certificate or error bound "
                f"(block-triangular coordinates): {exc}") from None
    return ws.memo(("thm2.h2", graph.key, rho, delta), compute)


def proof_similarity(ws, graph, rho, delta):
    """The change of coordinates of the case, checked (similarity_check on the workspace's
    loop: sync_error, proof, to_proof)."""
    def compute():
        loop = ws.loop("partial", graph, rho, delta)
        return similarity_check(loop.sync_error, loop.proof, loop.to_proof)
    return ws.memo(("thm2.similarity", graph.key, rho, delta), compute)


def original_certificate(ws, graph, rho, delta):
    """The checked certificate of the sync-error realization in its original coordinates
    (x-bar, x-tilde, chi-bar): independent of the block-triangular form."""
    return ws.memo(("thm2.cert_original", graph.key, rho, delta), lambda: hurwitz_certificate(
        ws.loop("partial", graph, rho, delta).sync_error.A, ws.tol))


def original_h2(ws, graph, rho, delta):
    """H2 of T_{w x-bar} in the original coordinates where their certificate decides, else
    the reason it is not trustworthy (a dict either way)."""
    def compute():
        if ws.structured(graph):   # a dense cross-check: not built beyond the cap
            return {"trustworthy": False, "reason": f"not computed for N = {graph.N} > "
                    f"{NETWORK_SIZE_MAX_N}: the original coordinates are dense"}
        cert = original_certificate(ws, graph, rho, delta)
        red = ws.loop("partial", graph, rho, delta).sync_error
        try:
            h = norms.h2_norm(red.A, red.B, red.C, ws.tol, certificate=cert)
        except VerifyError as exc:
            return {"trustworthy": False, "reason": str(exc)}
        return {"trustworthy": True, "value": h.value, "lower": h.lower, "upper": h.upper}
    return ws.memo(("thm2.h2_original", graph.key, rho, delta), compute)


# ---------------------------------------------------------------------------------------------
# thm2.sync


def _agent_certificate(ws, key, matrix):
    return ws.memo(("thm2.cert", key), lambda: hurwitz_certificate(matrix, ws.tol))


def _network_block(ws, graph, rho):
    """I kron A - rho L-bar kron I: a checked certificate (N <= cap), else the graph-free
    argument (eigenvalues mu - rho lambda with Re mu <= 0 < Re lambda by Lemma 1)."""
    def compute():
        n = ws.model.n
        if graph.N > NETWORK_SIZE_MAX_N:
            return None
        Lbar = np.asarray(graph.reduced_laplacian(), float)
        A2 = np.kron(np.eye(graph.N - 1), ws.model.A) - rho * np.kron(Lbar, np.eye(n))
        return hurwitz_certificate(A2, ws.tol)
    return ws.memo(("thm2.netblock", graph.key, rho), compute)


NETWORK_BLOCK = "I kron A - rho L-bar kron I"


def decide_sync(blocks, direct=None, whole=None, similarity_holds=None, graph_free=None):
    """The verdict of one sync case from its certificates.

    Parameters
    ----------
    blocks : dict name -> HurwitzCertificate
        (a) the diagonal blocks of (newsystem3); the network block may be missing when
        ``graph_free`` decides it (N beyond the cap).
    direct : HurwitzCertificate or None
        (b) the full sync-error realization in its original coordinates.
    whole : HurwitzCertificate or None
        The full block-triangular matrix (ws.certificate), recorded beside (a).
    similarity_holds : bool or None
        The change of coordinates checked (None: not checked at network size).
    graph_free : dict or None
        thm1.graph_free_argument, for the network block when it is not in ``blocks``.

    Returns
    -------
    verdict, decided_by, reason, lhs
        lhs: a certified upper bound on the spectral abscissa (None when undecided).
    """
    status = {k: v.status for k, v in blocks.items()}
    if NETWORK_BLOCK not in blocks:
        status[NETWORK_BLOCK] = "hurwitz" if graph_free and graph_free["holds"] else "undecided"
    unstable = [k for k, v in status.items() if v == "unstable"]
    a_holds = all(v == "hurwitz" for v in status.values())
    decay = min(v.decay_bound for v in blocks.values()) if a_holds else None
    b = direct.status if direct is not None else "skipped"
    if unstable:
        return (Verdict.VIOLATED, "(a)", f"(a): {', '.join(unstable)} certified unstable "
                "(inertia of a checked Lyapunov solution): (newsystem3) has an unstable mode",
                None)
    if b == "unstable":
        return (Verdict.VIOLATED, "(b)", "(b): the sync-error realization is certified "
                f"unstable ({direct.reason})" + ("; (a) contradicts it" if a_holds else ""),
                None)
    if whole is not None and whole.status == "unstable":
        return (Verdict.VIOLATED, "block-triangular matrix", "the block-triangular matrix is "
                f"certified unstable ({whole.reason})", None)
    if similarity_holds is False:
        if b == "hurwitz":
            return (Verdict.HOLDS, "(b) only", "(b) " + direct.reason + "; the change of "
                    "coordinates to (newsystem3) fails, so (a) does not apply",
                    -direct.decay_bound)
        return (Verdict.INCONCLUSIVE, "-", "the change of coordinates to (newsystem3) fails "
                "and (b) does not decide", None)
    if not a_holds:
        why = "; ".join(f"{k}: {blocks[k].reason}" for k, v in status.items()
                        if v != "hurwitz" and k in blocks)
        if b == "hurwitz":
            return (Verdict.HOLDS, "(b) only", f"(b) {direct.reason}; (a) undecided: {why}",
                    -direct.decay_bound)
        return Verdict.INCONCLUSIVE, "-", f"(a) undecided: {why}", None
    head = f"(a) the three blocks certified Hurwitz (decay >= {decay:.4g})"
    if b == "hurwitz":
        return Verdict.HOLDS, "(a) and (b)", f"{head}; (b) {direct.reason}", -decay
    why = direct.reason if direct is not None else \
        f"skipped (N beyond the network-size cap {NETWORK_SIZE_MAX_N})"
    return Verdict.HOLDS, "(a)", f"{head}; (b) undecided: {why}", -decay


def sync_case(ws, graph, rho, spec):
    """One case of thm2.sync: (a) the three diagonal blocks, (b) the certificate of the full
    sync-error realization in its original coordinates, the certificate of the whole
    block-triangular matrix and the similarity residual (N <= cap)."""
    try:
        delta, how, _ = resolve(ws, rho, spec)
        a = agent(ws, rho, delta)
    except VerifyError as exc:
        return _failure_case(graph.name, rho, spec, exc, rhs=0.0)
    blocks = {"A - rho BB'P": _agent_certificate(ws, ("A3", rho), a["A3"]),
              "A_o = A - delta^-2 Q C'C": _agent_certificate(ws, ("Ao", rho, delta), a["Ao"])}
    net = _network_block(ws, graph, rho)
    free = graph_free_argument(ws.model.A)
    if net is not None:
        blocks[NETWORK_BLOCK] = net
    extra = {"delta_spec": spec, "delta_how": how,
             "blocks": {k: v.summary() for k, v in blocks.items()}}
    if net is None:
        extra["blocks"][NETWORK_BLOCK] = {
            "status": "hurwitz" if free["holds"] else "undecided",
            "reason": f"N > {NETWORK_SIZE_MAX_N}: the graph-free argument with Lemma 1 "
                      "(lemma1.spectrum, cond.spanning_tree): " + free["argument"]}
    direct = sim = None
    # dense up to NETWORK_SIZE_MAX_N, above it the structured certificate
    # (verify.structured.kron_norms)
    whole = ws.certificate("partial", graph, rho, delta)
    extra["block_triangular"] = whole.summary()
    if graph.N <= NETWORK_SIZE_MAX_N:
        direct = original_certificate(ws, graph, rho, delta)
        sim = proof_similarity(ws, graph, rho, delta)
        extra.update({"direct": direct.summary(), "similarity": sim})
    else:
        extra["direct"] = {"status": "skipped", "reason": f"N > {NETWORK_SIZE_MAX_N}"}
        extra["similarity"] = {"holds": None, "reason": "skipped (network-size cap); the "
                               "change of coordinates is checked symbolically"}
    verdict, by, reason, lhs = decide_sync(blocks, direct, whole,
                                           sim["holds"] if sim else None, free)
    extra.update({"decided_by": by, "reason": reason})
    case = Case(graph.name, rho, delta, lhs, 0.0, verdict, extra=extra)
    return _prove_sync(ws, graph, rho, delta, blocks, free, case)


def _prove_sync(ws, graph, rho, delta, blocks, free, case):
    """(a) in ball arithmetic: A - rho BB'P from the enclosed P, A_o from the enclosed Q_rho
    (its Hurwitz proof is part of that enclosure), the network block from its float
    certificate on the exact L-bar, or (N beyond the cap) the graph-free argument, which is
    exact when cond.closed_lhp is decided exactly. The block-triangular structure of
    (newsystem3) (checked symbolically) then makes the sync-error matrix Hurwitz."""
    if case.verdict is not Verdict.HOLDS:
        return mark_proof(case, False, "the float verdict is not 'holds'")
    proofs = {}
    pc, qc = ws.P_certified(), ws.Q_certified(rho, delta)
    gain_cert = blocks["A - rho BB'P"]
    if pc.proved and gain_cert.Y is not None:
        proofs["A - rho BB'P"] = ws.memo(("gain_proof", rho), lambda: _gain_proof(
            ws, pc, rho, gain_cert.Y))
    proofs["A_o = A - delta^-2 Q C'C"] = qc.stabilizing if qc.proved else None
    net = blocks.get(NETWORK_BLOCK)
    if net is not None and net.Y is not None:
        proofs[NETWORK_BLOCK] = network_block_proof(ws, graph, rho, net.Y)
    failed = [k for k in ("A - rho BB'P", "A_o = A - delta^-2 Q C'C")
              if proofs.get(k) is None or not proofs[k].proved]
    if net is not None and not (proofs.get(NETWORK_BLOCK) and proofs[NETWORK_BLOCK].proved):
        failed.append(NETWORK_BLOCK)
    exact_free = net is None and free["holds"] and closed_lhp_proof(ws)["proved"]
    if net is None and not exact_free:
        failed.append(NETWORK_BLOCK + " (graph-free argument not exact)")
    case.extra["proofs"] = {k: (v.summary() if v is not None else None)
                            for k, v in proofs.items()}
    if failed:
        why = "; ".join(f"{k}: {proofs[k].reason if proofs.get(k) else 'not proved'}"
                        for k in failed)
        if not pc.proved:
            why = "P not proved: " + pc.reason
        elif not qc.proved:
            why = "Q_rho not proved: " + qc.reason
        return mark_proof(case, False, why)
    decay = min(v.decay for v in proofs.values())
    # the block-triangular matrix's eigenvalues are its blocks': its abscissa is the largest
    lower = max(v.abscissa_enclosure[0] for v in proofs.values())
    return mark_proof(case, True, "(a) the three blocks proved Hurwitz in ball arithmetic "
                      f"(decay >= {decay:.4g})", lhs_enclosure=[lower, -decay])


def _gain_proof(ws, pc, rho, Y):
    with certify.working_precision():
        return certify_lyapunov.prove_hurwitz(
            certify_loops.gain_matrix(ws.model, pc.X, rho), Y)


def _rho_range(cases):
    """The (rho, delta) of some cases, listed, with the largest rho."""
    pts = sorted((c.rho, c.delta) for c in cases if c.rho is not None)
    return {"cases": [list(p) for p in pts], "max_rho": pts[-1][0] if pts else None}


def per_case(ws, case_fn):
    """``case_fn(ws, graph, rho, spec)`` on every graph and (rho, delta) case of the
    selection, or not_applicable where the graph's hypotheses fail; each case records its
    origin (paper, sweep or user)."""
    cases = []
    for graph in ws.graphs:
        failing = _hypotheses(ws, graph)
        for rho, spec, origin in _specs(ws):
            case = _hyp_not_applicable(graph, rho, spec, failing) if failing else \
                case_fn(ws, graph, rho, spec)
            case.extra["origin"] = origin
            cases.append(case)
    return cases


@claims.claim(
    "thm2.sync",
    ref="Theorem 2 (mainthm4), part 2; proof via (newsystem3)",
    statement="Without disturbance, Protocol 2 (pscp3) achieves state synchronization for "
              "every graph with a directed spanning tree and every rho >= 1 (at the case's "
              "delta): the blocks I kron (A - rho BB'P), I kron A_o and I kron A - rho L-bar "
              "kron I of (newsystem3) are Hurwitz.",
    uses=SYNC_USES)
def thm2_sync(ws):
    cases = per_case(ws, sync_case)
    symbolic = ws.memo(("thm2.symbolic_similarity",), symbolic_similarity)
    decided = {}
    for c in cases:
        decided[c.extra.get("decided_by", "-")] = decided.get(c.extra.get("decided_by", "-"),
                                                              0) + 1
    details = {"symbolic_similarity": symbolic, "decided_by_counts": decided,
               "graph_free": graph_free_argument(ws.model.A),
               "original_coordinates_decide": {
                   g.name: _rho_range([c for c in cases if c.graph == g.name and
                                       c.extra.get("direct", {}).get("status") == "hurwitz"])
                   for g in ws.graphs},
               "original_coordinates_undecided": {
                   g.name: _rho_range([c for c in cases if c.graph == g.name and
                                       c.extra.get("direct", {}).get("status") == "undecided"])
                   for g in ws.graphs}}
    if not symbolic["holds"]:
        cases.append(Case(None, None, None, None, None, Verdict.VIOLATED,
                          extra={"reason": "the change of coordinates fails symbolically"}))
    res = _res(
        ws, "thm2.sync", cases, Rigor.NUMERICAL,
        method="(a) checked Lyapunov certificates of the three diagonal blocks of "
               "(newsystem3) (agent size for A - rho BB'P and A_o, network size for the "
               "network block); (b) the checked certificate of the full sync-error "
               "realization where float64 decides; the change of coordinates T (an "
               "involution) checked by its residual and symbolically",
        coverage=f"{len(ws.graphs)} graph(s) x {len(_specs(ws))} (rho, delta) case(s) with rho "
                 ">= 1; beyond them the blocks A - rho BB'P (all rho >= 1/2) and I kron A - rho "
                 "L-bar kron I (all rho > 0) by the shared arguments, and A_o Hurwitz by the "
                 "stabilizing Q_rho, whose existence for every rho rests on are.Q",
        holds_reason="every case synchronizes: " + ", ".join(
            f"{k}: {v}" for k, v in decided.items()) + " case(s) decided by that",
        margin_kind="absolute", details=details)
    return certify_result(res, cases, argument_from(ws, (
        "thm1.hurwitz_A_rhoBBP", "thm1.hurwitz_T2", "are.Q"), (
        "beyond the cases: (newsystem3) is block triangular (checked symbolically) with blocks "
        "I kron (A - rho BB'P) (all rho >= 1, thm1.hurwitz_A_rhoBBP), I kron A - rho L-bar "
        "kron I (all rho > 0, thm1.hurwitz_T2) and I kron A_o, Hurwitz for the stabilizing "
        "Q_rho of each rho (are.Q: proved on its cases; its existence for every rho proved "
        "for an integrator chain, else cited)"), parts={"are.Q": existence_for_every_rho}))


# ---------------------------------------------------------------------------------------------
# the theorem


# Part 1's "only if": the necessity of each condition (proofs.necessity).
NECESSITY = ("nec.stabilizable", "nec.detectable", "nec.closed_lhp",
             "nec.min_phase_left_invertible", "nec.spanning_tree", "nec.imE_in_imB")
STEPS = ("thm2.sync", "thm2.V0", "thm2.tweinf", "thm2.bound_W", "thm2.almost")
STATEMENT = ("thm2.sync", "thm2.almost") + NECESSITY


@claims.claim(
    "thm2",
    ref="Theorem 2 (mainthm4)",
    statement="Part 1: the problem is solvable only if (a)-(e) hold (the nec.* claims); part 2: "
              "Protocol 2 solves the scale-free H2-ASSWLIE problem by partial-state coupling: "
              "synchronization for every rho >= 1 and H2 almost synchronization as rho grows; "
              "proved by the steps listed in uses.",
    uses=CONDITION_IDS + ("are.P", "are.Q", "lemma1.spectrum") + NECESSITY + STEPS)
def thm2(ws):
    return claims.statement_result(claims.REGISTRY["thm2"], ws.results, STATEMENT,
                                   applies=("thm2.sync", "thm2.almost"))
