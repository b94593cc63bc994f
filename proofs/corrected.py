"""The corrected Theorems 1 and 2: ||T_{w x-bar}||_H2 < K / sqrt(rho) for every rho >= 1.

The paper bounds each H2 norm of its proofs by the 2-norm of a Lyapunov certificate
(Theta0, Theta) where the trace belongs: Theta A' + A Theta + BB' < 0 with A Hurwitz gives
W <= Theta for the Gramian W, so ||T||_H2^2 = tr W <= tr Theta, not ||Theta|| (thm1.h2_T3_*
are violated for that reason). Redone with the trace, the paper's own steps give, for every
rho >= 1,

    ||T3^-1 (Pi kron BX)||_H2 <= ||Pi|| ||X|| sqrt((N - 1) tr(P^-1) / rho)     (Theta0),
    ||T3^-1 (I kron B)||_H2   <= sqrt((N - 1) tr(P^-1) / rho)                  (Theta),
    ||rho (I kron B'P) T2^-1 (Pi kron BX)||_Hinf <= ||B'P|| W2 ||Pi|| ||BX||   (W2),

and with ||G1 G2||_H2 <= ||G1||_H2 ||G2||_Hinf and the triangle inequality

    Theorem 1:  ||T_{w x-bar}||_H2 <= M_c / sqrt(rho),
                M_c = ||Pi|| sqrt((N - 1) tr(P^-1)) (||X|| + W2 ||B'P|| ||BX||);
    Theorem 2:  ||T_{w x-bar}||_H2 <= W_c / sqrt(rho),
                W_c = ||Pi|| sqrt((N - 1) tr(P^-1)) (||X|| + W2 ||B'P|| (||L-bar|| + ||BX||)),

the second at every delta for which (arespecial3) has a solution Q_rho > 0 (T0's term
rho^2 (I kron B'P) T2^-1 T_we with ||T_we||_Hinf <= ||L-bar|| ||Pi|| / rho, thm2.tweinf by
thm2.V0's dissipation inequality). Every pair x_i - x_j obeys the same bound: its block of
T3^-1 is (sI - Acl)^-1 times (e_i - e_j)' Pi kron ., of norm sqrt 2, which gives
sqrt 2 sqrt(tr(P^-1) / rho) (||X|| + W2 ||B'P|| ||Pi|| (...)) <= K / sqrt(rho) for N >= 3
(||Pi|| sqrt(N - 1) >= sqrt 2 and sqrt(N - 1) >= sqrt 2), and for N = 2 the pair is x-bar.

The argument is proved when its pieces are: P enclosed, M(1) < 0 on it (thm1.theta's and
thm1.theta0's convexity in 1/rho), W2 proved for every rho >= 1, K enclosed from proved
factors (verify.certify.certify_constants), and, for Theorem 2, step (1) of V0 proved symbolically.
Then K's upper end is a proved constant; otherwise the float constants (W2's sampled upper
value) give K, numerical. The corrected theorems are the claims thm1.corrected and
thm2.corrected, and thm1.almost / thm2.almost conclude "tends to 0" from them.
"""

import numpy as np

from proofs.cases import (SEARCH_RHO, final_bound_cases, grid, hypotheses, not_applicable_case,
                          result)
from proofs.theorem1 import theta_at_one
from verify import claims
from verify.claims import STATEMENT, Case, Rigor, Verdict
from verify.core.outward import fmt_enclosure
from verify.core.errors import VerifyError

__all__ = ["corrected_argument", "corrected_result", "CONSTANT_KEY", "ARGUMENT"]

#: The claims whose steps the argument repeats (checked against this run's verdicts).
STEPS = {"full": ("thm1.theta0", "thm1.theta", "thm1.W2"),
         "partial": ("thm1.theta0", "thm1.theta", "thm1.W2", "thm2.V0", "thm2.tweinf")}
#: The constant of each protocol's corrected bound in verify.claims.bounds.constants.
CONSTANT_KEY = {"full": "M_corrected", "partial": "W_corrected"}
ARGUMENT = {
    "full": ("for every rho >= 1 and every pair: ||T_{w x-bar}||_H2 <= ||T3^-1 (Pi kron BX)||_H2"
             " + ||T3^-1 (I kron B)||_H2 ||rho (I kron B'P) T2^-1 (Pi kron BX)||_Hinf <= M_c / "
             "sqrt(rho), with the traces of Theta0 and Theta (thm1.theta0, thm1.theta: every "
             "rho >= 1) and W2 (every rho >= 1)"),
    "partial": ("for every rho >= 1, every delta with a solution Q_rho > 0 of (arespecial3) "
                "and every pair: ||T_{w x-bar}||_H2 <= ||T3^-1 (Pi kron BX)||_H2 + "
                "||T3^-1 (I kron B)||_H2 (rho^2 ||B'P|| ||T2^-1||_Hinf ||T_we||_Hinf + rho "
                "||B'P|| ||T2^-1||_Hinf ||Pi|| ||BX||) <= W_c / sqrt(rho), with the traces of "
                "Theta0 and Theta, W2 and (tweinf) by V0 (every such rho and delta)"),
}


def corrected_argument(ws, graph, protocol):
    """The corrected bound K / sqrt(rho) on one graph, and whether its argument is proved.

    Parameters
    ----------
    ws : Workspace
    graph : Graph
    protocol : {"full", "partial"}

    Returns
    -------
    dict
        ``K`` (the proved upper end of K's enclosure when ``proved``, else the float value),
        ``K_enclosure`` ([lo, hi] or None), ``K_float``, ``proved`` (bool), ``reason``,
        ``missing`` (the pieces not proved); or ``K`` None with the reason when not even the
        float constants can be had (N beyond the dense W2, say).
    """
    base = ws.memo(("corrected_argument", graph.key, protocol),
                   lambda: _argument(ws, graph, protocol))
    return _checked_against_the_run(ws, base, protocol)


def _checked_against_the_run(ws, argument, protocol):
    """The argument as this run's own verdicts on its steps allow (checked at each call, not
    memoized: the steps may be decided after the argument was first computed): a proof never
    rests on a step the same run calls undecided."""
    done = getattr(ws, "results", None) or {}
    against = [f"{cid} ({done[cid].verdict.value} in this run)" for cid in STEPS[protocol]
               if cid in done and done[cid].verdict is not Verdict.HOLDS]
    if not against or not argument["proved"]:
        return argument
    out = dict(argument, proved=False, K=argument["K_float"],
               missing=argument["missing"] + against)
    out["reason"] = f"{argument['reason']}; not proved: it repeats {', '.join(against)}"
    return out


def _argument(ws, graph, protocol):
    key = CONSTANT_KEY[protocol]
    try:
        K_float = float(ws.constants(graph)[key])
    except VerifyError as exc:
        return {"K": None, "K_enclosure": None, "K_float": None, "proved": False,
                "missing": ["the constants"], "reason": f"{key} not computed: {exc}"}
    missing = []
    pc = ws.P_certified()
    if not pc.proved:
        missing.append("P (" + pc.reason + ")")
    theta = theta_at_one(ws)
    if not theta.holds:
        missing.append("M(1) < 0 (" + theta.reason + ")")
    w2 = ws.W2_certified(graph)
    if not w2.proved:
        missing.append("W2 (" + w2.reason + ")")
    cc = ws.constants_certified(graph)
    enclosure = cc.get(key)
    if enclosure is None:
        missing.append(f"{key} enclosed ({cc.reason})")
    if protocol == "partial":
        from proofs.theorem2_v0 import symbolic_step_one

        if not symbolic_step_one()["holds"]:
            missing.append("V0's step (1) symbolically")
    proved = not missing
    K = enclosure[1] if proved else K_float
    name = "M_c" if protocol == "full" else "W_c"
    reason = (f"{ARGUMENT[protocol]}; {name} in {fmt_enclosure(enclosure[0], enclosure[1], 8)} "
              "(proved)" if proved else
              f"{ARGUMENT[protocol]}; {name} = {K_float:.8g} in floating point (W2's sampled "
              f"upper value; not proved: {'; '.join(missing)})")
    return {"K": float(K), "K_enclosure": enclosure, "K_float": K_float, "proved": proved,
            "missing": missing, "reason": reason}


# ---------------------------------------------------------------------------------------------
# the claims


def _loop_h2(ws, graph, rho, protocol, spec):
    """(H2 result, delta) of the sync-error loop at one rho (Protocol 2 at the delta spec)."""
    if protocol == "full":
        return ws.h2_protocol1(graph, rho), None
    delta, _ = ws.delta_for(rho, spec)
    return ws.h2("partial", graph, rho, delta), delta


def _rhos(ws, protocol):
    """(rho, delta spec) of the cross-check: the selection's rho >= 1 and the ladder; for
    Protocol 2 the selection's (rho, delta) and the ladder at delta = auto."""
    if protocol == "full":
        return [(rho, None) for rho in grid(ws, SEARCH_RHO)]
    from proofs.theorem2 import _specs

    return [(rho, spec) for rho, spec, _ in _specs(ws, search=True)]


def _graph_cases(ws, graph, protocol, argument):
    """The float cross-check on one graph: x-bar and the largest pair against K / sqrt(rho)
    on every rho the claim evaluates (the argument covers every rho; these check it)."""
    out, failures = [], []
    K = argument["K"]
    for rho, spec in _rhos(ws, protocol):
        try:
            h2, delta = _loop_h2(ws, graph, rho, protocol, spec)
        except VerifyError as exc:
            failures.append({"rho": rho, "delta": spec, "reason": str(exc)})
            continue
        bound = K / np.sqrt(rho)
        pair = final_bound_cases(graph, rho, h2, ws.model.n, bound, bound, "K", K)
        for c in pair:
            c.delta = delta
            c.extra["role"] = "cross-check of the argument"
            c.extra["reason"] = c.extra["reason"].replace("K/rho", "K/sqrt(rho)")
        out.extend(pair)
    return out, failures


def corrected_result(ws, cid, protocol):
    """thm1.corrected (protocol "full") or thm2.corrected ("partial")."""
    cases, arguments, failures = [], {}, {}
    for graph in ws.graphs:
        failing = hypotheses(ws, graph, disturbance=True)
        if failing:
            cases.append(not_applicable_case(graph, None, failing))
            continue
        arg = corrected_argument(ws, graph, protocol)
        arguments[graph.name] = arg
        if arg["K"] is None:
            cases.append(Case(graph.name, None, None, None, None, Verdict.INCONCLUSIVE,
                              extra={"reason": arg["reason"]}))
            continue
        mine, failures[graph.name] = _graph_cases(ws, graph, protocol, arg)
        cases.extend(mine)
    name = "M_c" if protocol == "full" else "W_c"
    worst = max((c.lhs / c.rhs for c in cases if c.lhs is not None and c.rhs), default=None)
    res = result(
        ws, cid, cases, Rigor.NUMERICAL,
        method=f"the argument ({ARGUMENT[protocol]}), {name} enclosed from proved factors; "
               "the true H2 norms (x-bar and the largest pair) on the selection and the ladder "
               "1..1e6 as a cross-check",
        coverage=f"every rho >= 1 by the argument; {len(arguments)} graph(s) cross-checked on "
                 "the selection's rho and the ladder 1..1e6" + (
                     " at delta = auto" if protocol == "partial" else ""),
        holds_reason=(f"below {name} / sqrt(rho) on every case cross-checked (largest ratio "
                      f"{worst:.3g}), and for every rho >= 1 by the argument" if worst
                      else "by the argument"),
        details={"arguments": arguments, "search_failures": failures,
                 "statement": f"||T_{{w x-bar}}||_H2 < {name} / sqrt(rho) and "
                              f"||T_{{w (x_i - x_j)}}||_H2 < {name} / sqrt(rho) for every "
                              "rho >= 1" + (" (every admissible delta)" if protocol == "partial"
                                            else "")})
    applicable = list(arguments.values())
    if res.verdict is Verdict.HOLDS and applicable and all(a["proved"] for a in applicable):
        res.rigor, res.proof_scope = Rigor.CERTIFIED, STATEMENT
        res.details["certification"] = {"argument": {
            "proved": True, "reason": "; ".join(f"{g}: {a['reason']}"
                                                for g, a in arguments.items())}}
    elif res.verdict is Verdict.HOLDS:
        res.details["certification"] = {"argument": {
            "proved": False, "reason": "; ".join(f"{g}: {a['reason']}"
                                                 for g, a in arguments.items())}}
    return res


@claims.claim(
    "thm1.corrected",
    ref="Theorem 1 (mainthm2), corrected: the proof's last step with the trace of the "
        "Lyapunov certificates in place of their norm",
    statement="||T_{w x-bar}||_H2 < M_c / sqrt(rho) and ||T_{w(x_i - x_j)}||_H2 < M_c / "
              "sqrt(rho) for every rho >= 1, M_c = ||Pi|| sqrt((N-1) tr(P^-1)) (||X|| + W2 "
              "||B'P|| ||BX||).",
    uses=("thm1.theta0", "thm1.theta", "thm1.W2", "thm1.sync", "cond.imE_in_imB"))
def thm1_corrected(ws):
    return corrected_result(ws, "thm1.corrected", "full")


@claims.claim(
    "thm2.corrected",
    ref="Theorem 2 (mainthm4), corrected: the proof's last step with the trace of the "
        "Lyapunov certificates in place of their norm",
    statement="||T_{w x-bar}||_H2 < W_c / sqrt(rho) and ||T_{w(x_i - x_j)}||_H2 < W_c / "
              "sqrt(rho) for every rho >= 1 and every delta with a solution Q_rho > 0 of "
              "(arespecial3), W_c = ||Pi|| sqrt((N-1) tr(P^-1)) (||X|| + W2 ||B'P|| (||L-bar|| "
              "+ ||BX||)).",
    uses=("thm1.theta0", "thm1.theta", "thm1.W2", "thm2.tweinf", "thm2.sync",
          "cond.imE_in_imB"))
def thm2_corrected(ws):
    return corrected_result(ws, "thm2.corrected", "partial")

