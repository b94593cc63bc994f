"""The closing Remark: "in the absence of disturbance we can choose rho arbitrarily"
(thm1.rho_range), outside Theorem 1's statement (rho >= 1).

Protocol 1's sync-error loop is block triangular with the blocks I kron (A - rho BB'P) and
I kron A - rho L-bar kron I; the second is Hurwitz for every rho > 0 (the graph-free
argument), so the loop synchronizes exactly where A - rho BB'P is Hurwitz. That set is
decided at its boundary rho*, not on a grid: proved on (0, 1] by the Routh-Hurwitz
determinants (verify.certify.certify_gain), for rho >= 1 by thm1.hurwitz_A_rhoBBP; the float
crossings of the Kronecker-sum pencil and checked Lyapunov certificates on a grid from 1e-3
are the cross-check.
"""

import numpy as np

from proofs.cases import argument_from, grid, hypotheses, mark_proof, not_applicable_case, result
from proofs.theorem1 import _certificate_case, _sync_matrix, graph_free_argument
from verify import claims
from verify.certify import certify_gain
from verify.claims import Case, Rigor, Verdict
from verify.numerics.lyapunov import hurwitz_certificate

# rho below 1 for the grid of the cross-check (the Remark: "we can choose rho arbitrarily")
LOW_RHO = tuple(float(x) for x in np.logspace(-3, 0, 13))
_hypotheses, _grid, _not_applicable, _result = hypotheses, grid, not_applicable_case, result


def _float_gain_boundary(A, B, P, tol):
    """rho* in floating point: the largest candidate crossing in (0, 1] (the Kronecker-sum
    pencil, verify.certify.certify_gain.float_crossings) below which A - rho BB'P is not certified
    Hurwitz, or 0 when it is certified Hurwitz below the smallest candidate and no candidate
    has an unstable side. Returns (rho* or None when undecided, the rho checked with their
    statuses)."""
    def status(rho):
        return hurwitz_certificate(A - rho * B @ B.T @ P, tol).status

    edges = sorted({c for c in certify_gain.float_crossings(A, B, P) if c <= 1.0})
    checked = {}
    for c in reversed(edges):
        below = c * (1 - FLOAT_SIDE)
        checked[below] = status(below)
        if checked[below] != "hurwitz":
            return c, checked
    low = (edges[0] if edges else 1.0) * FLOAT_SIDE
    checked[low] = status(low)
    return (0.0 if checked[low] == "hurwitz" else None), checked


#: The float check of a candidate crossing c looks just below it, at c (1 - FLOAT_SIDE).
FLOAT_SIDE = 1e-4


def _gain_proof(ws, model):
    """verify.certify.certify_gain.prove_gain_boundary on the enclosed P (a GainBoundary), or None
    when P is not proved (or the proofs are switched off)."""
    pc = ws.P_certified()
    if not pc.proved:
        return None
    return ws.memo(("thm1.gain_boundary",), lambda: certify_gain.prove_gain_boundary(
        model.A, model.B, pc.X))


def _rho_range_witness_case(gain):
    """The graph-free case of the proved witness: A - rho BB'P not Hurwitz at rho, hence the
    block-triangular sync-error loop of every graph is not Hurwitz there."""
    w = gain.witness_delta
    neg = [-w["enclosure"][1], -w["enclosure"][0]]
    case = Case("every graph", gain.witness_rho, None, neg[0], 0.0, Verdict.VIOLATED, extra={
                    "matrix": "A - rho BB'P (a diagonal block of every graph's loop)",
                    "lhs_is": f"-Delta_{w['k']}(rho), > 0 where A - rho BB'P is not Hurwitz",
                    "reason": f"A - rho BB'P is not Hurwitz at rho = {gain.witness_rho:.6g}: its "
                              f"Hurwitz determinant Delta_{w['k']} is in "
                              f"[{w['enclosure'][0]:.4g}, {w['enclosure'][1]:.4g}] < 0 (proved), "
                              "so no graph's loop synchronizes there"})
    return mark_proof(case, True, gain.reason, neg, [0.0, 0.0])


@claims.claim(
    "thm1.rho_range",
    ref="the closing Remark ('in the absence of disturbance we can choose rho arbitrarily'); "
        "not a step of Theorem 1's proof, so outside the theorem's verdict",
    statement="Without disturbance, Protocol 1 synchronizes for every rho > 0 (the Remark), "
              "beyond Theorem 1's rho >= 1.",
    uses=("thm1.hurwitz_A_rhoBBP", "thm1.hurwitz_T2", "cond.closed_lhp"))
def thm1_rho_range(ws):
    """The set of rho > 0 with synchronization: graph-free, A - rho BB'P must be Hurwitz
    (I kron A - rho L-bar kron I is, for every rho > 0, by the graph-free argument), which the
    LQ gain margin guarantees for rho > 1/2 only; below that it is model-dependent. Decided
    at rho*, not on a grid: the proof (verify.certify.certify_gain) on (0, 1],
    thm1.hurwitz_A_rhoBBP for rho >= 1; the grid's float certificates are a cross-check."""
    model = ws.model.with_full_state()
    P = ws.P().X
    rho_float, checked = _float_gain_boundary(model.A, model.B, P, ws.tol)
    gain = _gain_proof(ws, model)
    rho_star = _rho_star_value(gain, rho_float)
    near = (rho_star * (1 - 1e-3), rho_star * (1 + 1e-3)) if rho_star else ()
    rhos = sorted(set(LOW_RHO + tuple(_grid(ws)) + near))
    cases = []
    for graph in ws.graphs:
        failing = _hypotheses(ws, graph)
        for rho in rhos:
            if failing:
                cases.append(_not_applicable(graph, rho, failing))
                continue
            cert = ws.certificate("full", graph, rho)
            cases.append(_certificate_case(graph.name, rho, cert, "the sync-error loop",
                                           _sync_matrix(ws, graph, rho)))
    details = {"rho_star": rho_star, "rho_star_float": rho_float,
               "float_checks": {f"{k:.6g}": v for k, v in checked.items()},
               "gain_proof": gain.summary() if gain is not None else None,
               "graph_free": graph_free_argument(model.A),
               "lq_gain_margin": "A - rho BB'P is Hurwitz for every rho > 1/2 "
                                 "((A - rho BB'P)'P + P(A - rho BB'P) = -I - (2 rho - 1) PBB'P)"}
    if rho_star:
        details["corrected_statement"] = _corrected_range(gain, rho_star)
        guess = _closed_form(rho_star)
        if gain is None or not gain.decided or gain.rho_star[0] <= guess["value"] <= \
                gain.rho_star[1]:
            details["closed_form_guess"] = guess
    applicable = any(not _hypotheses(ws, g) for g in ws.graphs)
    if applicable and gain is not None and gain.decided and gain.witness_rho is not None:
        cases.append(_rho_range_witness_case(gain))
    result = _result(
        ws, "thm1.rho_range", cases, Rigor.NUMERICAL,
        method="rho* proved: the Routh-Hurwitz determinants of det(sI - A + rho BB'P) as "
               "polynomials in rho with ball coefficients on (0, 1] "
               "(verify.certify.certify_gain), "
               "thm1.hurwitz_A_rhoBBP for rho >= 1; in floating point, the crossings of the "
               "Kronecker-sum pencil and checked Lyapunov certificates on a rho grid from "
               "1e-3 (a cross-check)",
        coverage=f"every rho > 0 by the proof where it decides; {len(ws.graphs)} graph(s) x "
                 f"{len(rhos)} rho values by float certificates",
        holds_reason="every rho of the grid synchronizes", margin_kind="absolute",
        details=details)
    return _decide_rho_range(ws, result, gain, applicable, rho_float)


def _corrected_range(gain, rho_star):
    """Where Protocol 1 synchronizes without disturbance: the proof's regions of (0, 1]
    proved Hurwitz (there may be more than one interval) and every rho >= 1, else (no proof)
    rho > rho* in floating point."""
    if gain is None or not gain.decided:
        return (f"without disturbance Protocol 1 synchronizes for rho > rho* = {rho_star:.6g} "
                "(floating point), and not just below rho*")
    parts = [[a, b] for a, b, kind in gain.regions if kind == "hurwitz"]
    if parts and parts[-1][1] == certify_gain.RHO_HI:
        parts[-1][1] = np.inf                       # joined to every rho >= 1
    else:
        parts.append([certify_gain.RHO_HI, np.inf])
    text = " U ".join(f"({a:.10g}, {'infinity' if b == np.inf else format(b, '.10g')}"
                      f"{')' if b == np.inf else ']'}" for a, b in parts)
    lo, hi = gain.rho_star
    return (f"without disturbance Protocol 1 synchronizes exactly for rho in {text} (proved; "
            f"rho* in [{lo:.10g}, {hi:.10g}]" + (", the crossings between the intervals "
            "enclosed to the pieces in details.gain_proof.regions" if len(parts) > 1 else "")
            + "), and for no other rho > 0" + (" outside the undecided pieces" if gain.undecided
                                               else ""))


def _rho_star_value(gain, rho_float):
    """rho* for the reasons: the upper end of the proved enclosure, else the float value."""
    if gain is not None and gain.decided:
        return gain.rho_star[1]
    return rho_float


def _decide_rho_range(ws, result, gain, applicable, rho_float):
    """The verdict from the proof where it decides: violated with the proved witness
    (rho* > 0), or holds for every rho > 0 (rho* = 0, with thm1.hurwitz_A_rhoBBP for
    rho >= 1 and the graph-free argument for the network block, both proved); else the
    float cases decide, numerical, and say what the proof left open."""
    if not applicable or result.verdict is Verdict.NOT_APPLICABLE:
        return result
    if gain is None or not gain.decided:
        why = "P not proved" if gain is None else gain.reason
        result.details["certification"] = {"argument": {"proved": False, "reason": why}}
        if result.verdict is Verdict.HOLDS:
            if rho_float is None or rho_float > 0:
                result.verdict = Verdict.INCONCLUSIVE
                result.reason = ("the grid synchronizes, but rho* is not decided (float: "
                                 f"{rho_float}); the proof: {why}")
            else:
                result.reason += ("; float64 finds no crossing of the imaginary axis in (0, 1] "
                                  f"(not proved: {why})")
        return result
    if gain.witness_rho is not None:
        result.verdict, result.rigor = Verdict.VIOLATED, Rigor.CERTIFIED
        lo, hi = gain.rho_star
        result.reason = (f"the Remark fails: rho* in [{lo:.10g}, {hi:.10g}] > 0, proved: "
                         f"{gain.reason}; Theorem 1's rho >= 1 holds. "
                         f"{result.details.get('corrected_statement', '')}")
        result.details["certification"] = {
            "proved_cases": 1, "cases": 1,
            "witness": {"rho": gain.witness_rho, "hurwitz_determinant": gain.witness_delta},
            "rho_star_enclosure": [lo, hi]}
        proved = [c for c in result.cases if c.graph == "every graph"]
        if proved:
            result.witness = proved[0].to_dict()     # the proved witness, not a float case
        return result
    argument = argument_from(ws, ("thm1.hurwitz_A_rhoBBP", "cond.closed_lhp"), (
        "every rho > 0: (0, 1] by the Hurwitz determinants (" + gain.reason + "), rho >= 1 by "
        "thm1.hurwitz_A_rhoBBP, and I kron A - rho L-bar kron I for every rho > 0 by the "
        "graph-free argument"))
    if result.verdict is Verdict.HOLDS and argument["proved"]:
        result.rigor, result.proof_scope = Rigor.CERTIFIED, claims.STATEMENT
        result.reason = "rho* = 0: " + argument["reason"]
    result.details["certification"] = {"argument": argument}
    return result


def _closed_form(value):
    """A closed form for a boundary value, if sympy recognizes one (a guess, labelled so)."""
    import sympy

    guess = sympy.nsimplify(value, [sympy.sqrt(2), sympy.sqrt(3)], tolerance=1e-5)
    return {"expression": str(guess), "value": float(guess),
            "note": "nsimplify guess from the bisected value, not a proof"}
