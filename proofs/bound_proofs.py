"""The bound claims decided with proof: both sides of lhs < rhs enclosed in ball arithmetic.

A case holds with proof when the upper end of lhs is below the lower end of rhs, and is
violated with proof when the lower end of lhs is above the upper end of rhs; otherwise the
proof does not decide it and the case keeps its floating-point verdict, numerical, with both
enclosures recorded (``details.proof``). A proved verdict overrides the float one (it never
disagreed on the paper's example; if it does, the case says so). The claim is ``certified``
when it is violated and a violating case is proved (the witness), or when it holds, every
case is proved and so is the argument for what no case reaches.

The enclosures come from ``verify.certify.certify_norms`` (H2 from a Gramian bounded in ball
arithmetic), ``verify.certify.certify_constants`` (M, W and their factors) and the enclosed P and
Q_rho (``verify.certify.certify_riccati``), so the loops are the paper's, not their float copies.
"""

import numpy as np

from proofs.cases import mark_proof
from verify import certify
from verify.certify import certify_loops, certify_norms
from verify.core.outward import fmt_enclosure
from verify.claims import workspace
from verify.claims import Rigor, Verdict
from verify.core.errors import VerifyError
from verify.core.tolerances import DENSE_MAX_N

__all__ = ["decide_by_enclosures", "certify_bound_result", "t3_proof", "final_bound_proof",
           "loop_h2_enclosures", "scaled_enclosure"]


def decide_by_enclosures(case, lhs, rhs, what):
    """Decide lhs < rhs on a case from proved enclosures [lo, hi] (either None: not proved)."""
    if lhs is None or rhs is None:
        missing = "left side" if lhs is None else "right side"
        return mark_proof(case, False, f"{what}: the {missing} is not enclosed")
    if not _encloses(rhs, case.rhs):
        # the enclosure must be of this case's right side (a scaled bound, a negative
        # control, is another inequality): a proof of a different one proves nothing here
        return mark_proof(case, False, f"{what}: the enclosed right side {_fmt(rhs)} is not "
                                       f"this case's ({case.rhs:.8g})")
    if lhs[1] < rhs[0]:
        proved = Verdict.HOLDS
    elif lhs[0] > rhs[1]:
        proved = Verdict.VIOLATED
    else:
        case.extra["proof"] = {"proved": False, "lhs_enclosure": list(lhs),
                               "rhs_enclosure": list(rhs),
                               "reason": f"{what}: the enclosures overlap ({_fmt(lhs)} vs "
                                         f"{_fmt(rhs)}): not decided by the proof"}
        return case
    if proved is not case.verdict:
        case.extra["float_verdict"] = case.verdict.value
        case.verdict = proved
    word = "below" if proved is Verdict.HOLDS else "above"
    return mark_proof(case, True, f"{what}: {_fmt(lhs)} {word} {_fmt(rhs)}", lhs, rhs)


#: How far (relative) a case's float right side may lie outside its proved enclosure: the
#: float constants use W2's sampled value and the float P, both inside or within rounding.
RHS_AGREEMENT = 1e-6


def _encloses(enc, value):
    if value is None or not np.isfinite(value):
        return True
    slack = RHS_AGREEMENT * abs(value)
    return enc[0] - slack <= value <= enc[1] + slack


def _fmt(enc):
    return fmt_enclosure(enc[0], enc[1], 8)


def certify_bound_result(res, cases, argument=None):
    """Rigor ``certified`` for a bound claim (see the module docstring); the reason of what
    was not proved goes to ``details.certification``."""
    from proofs.cases import certify_result

    if res.verdict is not Verdict.VIOLATED:
        return certify_result(res, cases, argument)
    witnesses = [c for c in cases if c.verdict is Verdict.VIOLATED
                 and c.extra.get("proof", {}).get("proved")]
    counted = [c for c in cases if c.verdict is not Verdict.NOT_APPLICABLE]
    info = {"proved_cases": sum(1 for c in counted if c.extra.get("proof", {}).get("proved")),
            "cases": len(counted)}
    if witnesses:
        def ratio(c):
            return c.lhs_enclosure[0] / c.rhs_enclosure[1] if c.rhs_enclosure[1] > 0 \
                else float("inf")

        def entry(c):
            return {"graph": c.graph, "rho": c.rho, "delta": c.delta,
                    "lhs_enclosure": c.lhs_enclosure, "rhs_enclosure": c.rhs_enclosure,
                    "proved_ratio_at_least": ratio(c)}

        info["witness"] = entry(max(witnesses, key=ratio))
        info["witness_by_graph"] = {g: entry(max((c for c in witnesses if c.graph == g),
                                                 key=ratio))
                                    for g in sorted({c.graph for c in witnesses})}
        res.rigor = Rigor.CERTIFIED
        res.coverage += ("; the violation proved in ball arithmetic on "
                         f"{len(witnesses)} case(s) (details.certification.witness)")
    else:
        info["first_not_proved"] = "no violating case is proved"
    res.details["certification"] = info
    return res


def scaled_enclosure(enc, factor_lo, factor_hi=None):
    """[lo, hi] of a positive factor times an enclosure, rounded outward."""
    from flint import arb

    factor_hi = factor_lo if factor_hi is None else factor_hi
    with certify.working_precision():
        return [certify.lower_float(arb(enc[0]) * arb(factor_lo)),
                certify.upper_float(arb(enc[1]) * arb(factor_hi))]


def _over_rho(enc, rho, root=False):
    """[lo, hi] / rho (or / sqrt(rho)), rounded outward."""
    from flint import arb

    with certify.working_precision():
        r = arb(float(rho))
        r = r.sqrt() if root else r
        return [certify.lower_float(arb(enc[0]) / r), certify.upper_float(arb(enc[1]) / r)]


# ---------------------------------------------------------------------------------------------
# thm1.h2_T3_PiBX, thm1.h2_T3_B


def t3_proof(ws, graph, which, case):
    """Prove a case of the T3 bounds: ||(sI - A + rho BB'P)^-1 Bin||_H2 times the exact
    Kronecker factor, against C / rho with C from the enclosed factors."""
    from flint import arb

    if case.lhs is None or case.rho is None:
        return case
    consts = ws.constants_certified(graph)
    P = ws.P_certified()
    what = "H2 and bound enclosed"
    if not (P.proved and consts.proved):
        return mark_proof(case, False, "not enclosed: " + (P.reason if not P.proved
                                                           else consts.reason))
    with certify.working_precision():
        model = ws.model.with_full_state()
        B = certify.ball_matrix(model.B)
        if which == "PiBX":
            from flint import arb_mat

            from verify.certify.certify_constants import exact_X

            Bin = B * arb_mat(exact_X(model))
            k = arb(2 * (graph.N - 1))          # tr(Pi Pi') = tr(I + 11') over N - 1 rows
            f = consts.get
            c_lo = arb(f("norm_Pi")[0]) ** 2 * arb(f("norm_X")[0]) ** 2 * arb(f("norm_Pinv")[0])
            c_hi = arb(f("norm_Pi")[1]) ** 2 * arb(f("norm_X")[1]) ** 2 * arb(f("norm_Pinv")[1])
            const = [certify.lower_float(c_lo), certify.upper_float(c_hi)]
        else:
            Bin = B
            k = arb(graph.N - 1)
            const = consts.get("norm_Pinv")
        enc = certify_norms.h2_enclosure(certify_loops.gain_matrix(model, P.X, case.rho), Bin,
                                         np.eye(model.n), ws.tol)
        if not enc.proved:
            return mark_proof(case, False, "the H2 norm is not enclosed: " + enc.reason)
        root = k.sqrt()
        lhs = scaled_enclosure(enc.interval, certify.lower_float(root), certify.upper_float(root))
    return decide_by_enclosures(case, lhs, _over_rho(const, case.rho), what)


# ---------------------------------------------------------------------------------------------
# thm1.bound_M, thm2.bound_W


def _exact_sum(terms):
    """The sum of float terms (exact values) in ball arithmetic."""
    from flint import arb

    total = arb(0)
    for x in terms:
        total += arb(float(x))
    return total


def _pair_trace(M, N, n, i, j):
    """tr of the (x_i - x_j) output's block of the float matrix M (x-bar coordinates, node N
    the reference), in ball arithmetic."""
    terms = []
    for c in range(n):
        a = (i - 1) * n + c
        if j == N:
            terms.append(M[a, a])
        else:
            b = (j - 1) * n + c
            terms.extend((M[a, a], M[b, b], -M[a, b], -M[b, a]))
    return _exact_sum(terms)


def _xbar_and_pairs(gram, N, n):
    """(x-bar enclosure, [lo, hi] of the largest pairwise norm) from one Gramian enclosure;
    the traces are sums of the float Gramian's and certificate's entries, exact in arb."""
    if not gram.proved:
        return gram.h2_from_traces(None, None), None
    size = (N - 1) * n
    with certify.working_precision():
        xbar = gram.h2_from_traces(_exact_sum(np.diag(gram.W)[:size]),
                                   _exact_sum(np.diag(gram.Y)[:size]))
        los, his = [], []
        for i in range(1, N):
            for j in range(i + 1, N + 1):
                e = gram.h2_from_traces(_pair_trace(gram.W, N, n, i, j),
                                        _pair_trace(gram.Y, N, n, i, j))
                if not e.proved:
                    return xbar, None
                los.append(e.lower)
                his.append(e.upper)
    return xbar, [max(los), max(his)]


def final_bound_proof(ws, graph, cases, constant, protocol="full", delta=None, scale=1.0):
    """Prove the (x-bar, pair) cases of thm1.bound_M (``constant`` "M") or thm2.bound_W ("W")
    at one rho: the sync-error loop of the enclosed P (and Q_rho) in the proof's coordinates,
    its Gramian enclosed, against the enclosure of M / rho or W / rho. Protocol 1 beyond
    DIRECT_RHO_MAX goes through the exactly time-scaled loop (H2 divided by sqrt(rho))."""
    rho = cases[0].rho
    scaled = protocol == "full" and rho > workspace.DIRECT_RHO_MAX
    if ws.structured(graph) or (rho > workspace.DIRECT_RHO_MAX and not scaled):
        for c in cases:
            mark_proof(c, False, f"not attempted: the Gramian proof is dense (N <= "
                                 f"{DENSE_MAX_N}), and direct for Protocol 2 (rho <= "
                                 f"{workspace.DIRECT_RHO_MAX:g})")
        return cases
    consts = ws.constants_certified(graph)
    P = ws.P_certified()
    Q = ws.Q_certified(rho, delta) if protocol == "partial" else None
    missing = (P.reason if not P.proved else consts.reason if not consts.proved
               else Q.reason if Q is not None and not Q.proved else None)
    if missing is not None:
        for c in cases:
            mark_proof(c, False, "not enclosed: " + missing)
        return cases
    gram, xbar, pair = loop_h2_enclosures(ws, graph, P, Q, rho, delta, protocol)
    if gram is None:
        for c in cases:
            mark_proof(c, False, "no float Gramian to start from")
        return cases
    rhs = _over_rho(scaled_enclosure(consts.get(constant), float(scale)), rho)
    what = f"H2 and {constant} / rho enclosed" + (f" (times {scale:g})" if scale != 1 else "")
    for c in cases:
        enc = xbar if c.extra["output"].startswith("x-bar") else pair
        if enc is None or not getattr(enc, "proved", True):
            mark_proof(c, False, "the H2 norm is not enclosed: " + (
                gram.reason if not gram.proved else "a pair's Gramian block"))
            continue
        decide_by_enclosures(c, enc.interval if hasattr(enc, "interval") else enc, rhs, what)
    return cases


def loop_h2_enclosures(ws, graph, P, Q, rho, delta, protocol):
    """(Gramian enclosure, x-bar NormEnclosure, [lo, hi] of the largest pairwise H2 norm or
    None) of the sync-error loop built from the enclosed P (and Q_rho), in the proof's
    coordinates; Protocol 1 beyond DIRECT_RHO_MAX through the exactly time-scaled loop. All
    three None when no float Gramian can be had to start from. Memoized in the workspace:
    the bound claims and example.h2_decreases_in_rho share it."""
    def compute():
        model = ws.model.with_full_state() if protocol == "full" else ws.model
        scaled = protocol == "full" and rho > workspace.DIRECT_RHO_MAX
        with certify.working_precision():
            gram = _loop_gramian(ws, graph, model, P, Q, rho, delta, protocol, scaled)
            if gram is None:
                return None, None, None
            xbar, pair = _xbar_and_pairs(gram, graph.N, model.n)
            if scaled and xbar.proved and pair is not None:
                xbar = certify_norms.NormEnclosure(*_over_rho(xbar.interval, rho, root=True),
                                                   True, xbar.reason + "; time-scaled loop")
                pair = _over_rho(pair, rho, root=True)
        return gram, xbar, pair

    return ws.memo(("certify.loop_h2", graph.key, protocol, float(rho),
                    None if delta is None else float(delta)), compute)


def _loop_gramian(ws, graph, model, P, Q, rho, delta, protocol, scaled):
    """The Gramian enclosure of the loop's proof realization (or of the time-scaled one),
    or None when no float Gramian can be had to start from."""
    # the input of the proof's coordinates depends on the graph and protocol only
    B = ws.memo(("certify.sync_input", graph.key, protocol),
                lambda: certify_loops.sync_input(model, graph, protocol))
    if scaled:
        A = certify_loops.sync_matrix_full_scaled(model, graph, P.X, rho)
        return certify_norms.gramian_enclosure(A, B, ws.tol)
    if protocol == "full":
        A = certify_loops.sync_matrix_full(model, graph, P.X, rho)
    else:
        A = certify_loops.sync_matrix_partial(model, graph, P.X, Q.X, rho, delta)
    try:
        h2 = ws.h2(protocol, graph, rho, delta)
    except VerifyError:
        return None
    return certify_norms.gramian_enclosure(A, B, ws.tol, (h2.certificate, h2.gramian))


# ---------------------------------------------------------------------------------------------
# thm2.tweinf


def tweinf_proof(ws, graph, case):
    """Prove a case of (tweinf): ||T_{w e-bar}||_Hinf = ||L-bar Pi|| ||G_o||_Hinf (the exact
    Kronecker factorization), G_o = (sI - A_o)^-1 E with A_o = A - delta^-2 Q_rho C'C from the
    enclosed Q_rho, against ||L-bar|| ||Pi|| / rho from the enclosed norms."""
    from flint import arb

    if case.lhs is None or case.rho is None or case.delta is None:
        return case
    consts = ws.constants_certified(graph)
    Q = ws.Q_certified(case.rho, case.delta)
    if not (Q.proved and consts.proved):
        return mark_proof(case, False, "not enclosed: " + (Q.reason if not Q.proved
                                                           else consts.reason))
    m = ws.model
    with certify.working_precision():
        d = arb(float(case.delta))
        Cb = certify.ball_matrix(m.C)   # C'C formed in ball arithmetic from the exact C
        Ao = certify.ball_matrix(m.A) - Q.X * (Cb.transpose() * Cb) * (1 / (d * d))
        go = certify_norms.hinf_enclosure(Ao, m.E, np.eye(m.n), ws.tol, balance=True)
        if not go.proved:
            return mark_proof(case, False, "||G_o||_Hinf not enclosed: " + go.reason)
        s = ws.memo(("certify.norm_LbarPi", graph.key), lambda: (
            certify_norms.spectral_norm_enclosure(
                certify_loops.reduced_laplacian_ball(graph)
                * certify.ball_matrix(np.asarray(graph.pi(), float)))))
        lhs = scaled_enclosure(go.interval, s.lower, s.upper)
        lb, pi = consts.get("norm_Lbar"), consts.get("norm_Pi")
        rhs = _over_rho(scaled_enclosure(lb, pi[0], pi[1]), case.rho)
    return decide_by_enclosures(case, lhs, rhs, "||L-bar Pi|| ||G_o||_Hinf and the bound "
                                                "enclosed")
