"""H2 almost synchronization, decided by argument: "the H2 norm tends to 0 as rho grows".

A limit is never decided by a finite series. What decides here:

* **holds**: the corrected theorem's bound ||T_{w x-bar}||_H2 <= K / sqrt(rho) for every
  rho >= 1 (proofs.corrected: K = M_c for Protocol 1, W_c for Protocol 2 at every admissible
  delta), so for every gamma > 0 each rho > (K / gamma)^2 gives H2 < gamma; certified when
  the argument's pieces are proved. Where K cannot be had (no W2 at this size), Protocol 1's
  limit system: H2 = (c + o(1)) rho^-1/2 with c = ||G_0||_H2 finite (verify.claims.asymptotics),
  numerical.
* **violated**: only a proved positive lower bound uniform in rho (verify.certify.certify_lower: E
  outside im B leaves a part of x-bar that no input moves directly), never a plateau seen on
  a ladder.
* the ladder (1 .. 1e6, Aitken's extrapolation and the decay exponent, verify.claims.tail) is a
  cross-check: where it does not see the decay, it is extended past the crossover rho where
  c rho^-1/2 (or K rho^-1/2) meets the last value; a disagreement that remains is
  inconclusive, with both stated; a computed norm above a proved bound is inconclusive too
  (the toolkit contradicts itself).
"""

import math

import numpy as np

from proofs.cases import (mark_proof, not_applicable_case, hypotheses, argument_from,
                          certify_result, result, searched_beyond)
from proofs.corrected import corrected_argument
from proofs.riccati import existence_for_every_rho
from proofs.theorem1_h2 import STRUCTURAL_ARGUMENT, h2_series, limit_coefficients, loop_h2
from verify.certify import certify_lower
from verify.core.outward import fmt_outward
from verify import claims
from verify.claims import tail
from verify.claims import Case, Rigor, Verdict
from verify.core.errors import VerifyError

__all__ = ["almost_case", "CROSSOVER_FACTORS", "CROSSOVER_DECAY", "EXTEND_RHO_MAX"]

#: Past the crossover rho_x the series is evaluated at rho_x times each of these.
CROSSOVER_FACTORS = (1.0, 10.0, 100.0)
#: An extended value below this fraction of the ladder's last value confirms the decay.
CROSSOVER_DECAY = 0.5
#: The largest rho evaluated for the cross-check (Protocol 1's time-scaled loop reaches far;
#: Protocol 2 stops where delta = auto leaves float64).
EXTEND_RHO_MAX = {"full": 1e16, "partial": tail.RHO_LIMIT}
#: A computed norm above a proved bound by more than this (relative) is a contradiction.
CONTRADICTION_REL = 1e-6


def _decided(argument, limit, lower):
    """(verdict, proved, how) from the arguments, before the cross-check."""
    if lower is not None and lower.get("proved") and lower["value"] > 0:
        return Verdict.VIOLATED, True, (
            f"the H2 norm is at least {lower['value']:.6g} for every rho and every protocol: "
            f"{lower['reason']}")
    K = argument.get("K") if argument else None
    if K is not None and math.isfinite(K):
        word = "proved" if argument["proved"] else "in floating point"
        return Verdict.HOLDS, bool(argument["proved"]), (
            f"H2 <= K / sqrt(rho) with K = {fmt_outward(K, True)} for every rho >= 1 ({word}: "
            f"{argument['reason']}); so for every gamma > 0 each rho > (K / gamma)^2 gives "
            "H2 < gamma")
    if limit is not None and math.isfinite(limit) and limit > 0:
        return Verdict.HOLDS, False, (
            f"H2 = ({limit:.6g} + o(1)) rho^-1/2 by the limit system ({STRUCTURAL_ARGUMENT}), "
            "in floating point" + (f"; the corrected bound is not available: "
                                   f"{argument['reason']}" if argument else ""))
    return Verdict.INCONCLUSIVE, False, (
        "no argument decides the limit" + (f": {argument['reason']}" if argument else ""))


def _cross_check(series, argument, limit, extend, protocol):
    """What the ladder says, and, where it does not see the decay, the values past the
    crossover: (agrees or None, text, record)."""
    decision = tail.decide_limit(series)
    record = {"ladder": decision}
    if not series:
        return None, "no rung of the ladder could be computed", record
    if decision["verdict"] == "holds":
        return True, "the ladder agrees (" + decision["argument"] + ")", record
    top_rho, last = series[-1]
    c = limit if limit else (argument or {}).get("K")
    if extend is None or not c or not last > 0:
        return None, "the ladder does not see the decay (" + decision["argument"] + \
            "), and it cannot be extended", record
    rho_x = max((c / last) ** 2, top_rho * 10)
    points, failures = [], []
    for f in CROSSOVER_FACTORS:
        rho = rho_x * f
        if rho > EXTEND_RHO_MAX[protocol]:
            failures.append(f"rho = {rho:.3g} is beyond {EXTEND_RHO_MAX[protocol]:g}")
            break
        try:
            points.append((rho, float(extend(rho))))
        except VerifyError as exc:
            failures.append(f"rho = {rho:.3g}: {exc}")
    record.update(crossover_rho=rho_x, extended=[list(p) for p in points],
                  extension_failures=failures)
    head = (f"the ladder to rho = {top_rho:g} does not see the decay ({decision['argument']}); "
            f"the crossover, where {c:.4g} rho^-1/2 meets its last value {last:.4g}, is near "
            f"rho = {rho_x:.3g}")
    if not points:
        return None, head + "; past it nothing could be evaluated (" + "; ".join(failures) + \
            ")", record
    decays = points[-1][1] < CROSSOVER_DECAY * last
    shown = ", ".join(f"H2({r:.3g}) = {v:.4g}" for r, v in points)
    return decays, head + (f"; past it the norm decays: {shown}" if decays else
                           f"; past it the norm still does not decay: {shown}"), record


def almost_case(graph, series, argument=None, limit=None, lower=None, extend=None,
                protocol="full", skipped=()):
    """The verdict of 'tends to 0' on one graph (the module docstring's rules).

    Parameters
    ----------
    graph : Graph
    series : list of (rho, H2)
        The ladder's values (the cross-check).
    argument : dict or None
        proofs.corrected.corrected_argument.
    limit : float or None
        Protocol 1's limit-system coefficient c.
    lower : dict or None
        A lower bound uniform in rho: ``value``, ``proved``, ``reason``.
    extend : callable rho -> float, or None
        The H2 norm at a rho beyond the ladder (may raise VerifyError).
    """
    verdict, proved, how = _decided(argument, limit, lower)
    agrees, text, record = (None, "not run", {}) if verdict is Verdict.VIOLATED else \
        _cross_check(series, argument, limit, extend, protocol)
    reason = how + "; cross-check: " + text
    if verdict is Verdict.HOLDS and agrees is False:
        verdict, proved = Verdict.INCONCLUSIVE, False
        reason = "the argument and the computation disagree: " + reason
    elif verdict is Verdict.HOLDS and agrees is None and not proved:
        verdict = Verdict.INCONCLUSIVE
        reason = "the numerical argument is not confirmed by the computation: " + reason
    if verdict is Verdict.HOLDS and argument and argument.get("proved"):
        above = [(r, v) for r, v in series + [tuple(p) for p in record.get("extended", [])]
                 if v > argument["K"] / np.sqrt(r) * (1 + CONTRADICTION_REL)]
        if above:
            verdict, proved = Verdict.INCONCLUSIVE, False
            reason = (f"the computed H2({above[0][0]:g}) = {above[0][1]:.6g} exceeds the proved "
                      f"bound {argument['K'] / np.sqrt(above[0][0]):.6g}: the toolkit contradicts "
                      "itself; " + reason)
    if skipped:
        reason += (f"; {len(skipped)} rung(s) of the ladder could not be computed (first, rho = "
                   f"{skipped[0]['rho']:g}: {skipped[0]['reason']})")
    fit = (record.get("ladder") or {}).get("fit") or {}
    top = series[-1] if series else (None, None)
    rhs = argument["K"] / np.sqrt(top[0]) if argument and argument.get("K") and top[0] else None
    case = Case(graph.name, top[0], None, top[1], rhs, verdict,
                extra={"decay_exponent": fit.get("exponent"), "limit": record.get("ladder"),
                       "cross_check": record, "structural_coefficient": limit,
                       "corrected_argument": argument, "lower_bound": lower,
                       "reason": reason})
    return mark_proof(case, proved and verdict is not Verdict.INCONCLUSIVE,
                      how if proved else "the argument is not proved: " + how)


def _result(ws, cid, cases, protocol, argument):
    res = result(
        ws, cid, cases, Rigor.NUMERICAL,
        method=("the corrected bound H2 <= K / sqrt(rho) for every rho >= 1 (proofs.corrected)"
                + (", else the limit system H2 = (c + o(1)) rho^-1/2" if protocol == "full"
                   else "") + "; a proved lower bound uniform in rho for a violation; the "
                "ladder 1..1e6 (Aitken's extrapolation, the decay exponent) extended past the "
                "crossover as a cross-check"),
        coverage=f"{len(ws.graphs)} graph(s): rho -> infinity by the argument; the ladder "
                 "1..1e6 as the cross-check",
        holds_reason="the H2 norm tends to 0: " + "; ".join(
            f"{c.graph}: {c.extra['reason']}" for c in cases if c.verdict is Verdict.HOLDS),
        details={"fits": {c.graph: c.extra.get("limit") for c in cases},
                 "searched_beyond": searched_beyond(ws)})
    res.tolerance.update(almost={"crossover_factors": list(CROSSOVER_FACTORS),
                                 "crossover_decay": CROSSOVER_DECAY,
                                 "extend_rho_max": EXTEND_RHO_MAX[protocol],
                                 "contradiction_rel": CONTRADICTION_REL},
                         tail=tail.constants())
    if protocol == "partial":
        from proofs.theorem2 import TOLERANCES

        res.tolerance["theorem2"] = TOLERANCES
    if res.verdict is Verdict.HOLDS and len(cases) > 1:
        res.reason = "the H2 norm tends to 0 on every graph: " + "; ".join(
            f"{c.graph}: H2 <= {fmt_outward(c.extra['corrected_argument']['K'], True)} / sqrt(rho)"
            if (c.extra.get("corrected_argument") or {}).get("K") else
            f"{c.graph}: {c.extra['reason'][:80]}" for c in cases
            if c.verdict is Verdict.HOLDS)
    return certify_result(res, cases, argument)


@claims.claim(
    "thm1.almost",
    ref="Theorem 1 (mainthm2) part 2: 'for any gamma > 0, the H2 norm from w to x_i - x_j is "
        "less than gamma by choosing rho sufficiently large'",
    statement="||T_{w(x_i - x_j)}||_H2 tends to 0 as rho grows.",
    uses=("thm1.sync", "cond.imE_in_imB"))
def thm1_almost(ws):
    cases = []
    for graph in ws.graphs:
        failing = hypotheses(ws, graph, disturbance=True)
        if failing:
            cases.append(not_applicable_case(graph, None, failing))
            continue
        try:
            c = limit_coefficients(ws, graph)["xbar"]
        except VerifyError:
            c = None
        cases.append(almost_case(
            graph, h2_series(ws, graph), corrected_argument(ws, graph, "full"), c,
            lower=certify_lower.h2_lower_bound(ws.model, graph.N),
            extend=lambda rho, g=graph: loop_h2(ws, g, rho).value, protocol="full"))
    return _result(ws, "thm1.almost", cases, "full", {
        "proved": True, "reason": "the limit follows from the bound for every rho >= 1 on "
                                  "each graph (details in each case)"})


@claims.claim(
    "thm2.almost",
    ref="Theorem 2 (mainthm4) part 2: 'for any gamma > 0, the H2 norm from w to x_i - x_j is "
        "less than gamma by choosing rho sufficiently large'",
    statement="||T_{w(x_i - x_j)}||_H2 of Protocol 2 tends to 0 as rho grows (delta = auto).",
    uses=("thm2.sync",))
def thm2_almost(ws):
    from proofs.theorem2 import _hyp_not_applicable, loop_h2 as loop_h2_partial, resolve
    from proofs.theorem2_h2 import auto_series

    cases = []
    for graph in ws.graphs:
        failing = hypotheses(ws, graph, disturbance=True)
        if failing:
            cases.append(_hyp_not_applicable(graph, None, "auto", failing))
            continue
        series, skipped = auto_series(ws, graph)

        def extend(rho, g=graph):
            delta, _, _ = resolve(ws, rho, "auto")
            return loop_h2_partial(ws, g, rho, delta).value
        case = almost_case(graph, series, corrected_argument(ws, graph, "partial"),
                           lower=certify_lower.h2_lower_bound(ws.model, graph.N),
                           extend=extend, protocol="partial", skipped=skipped)
        case.extra["skipped"] = skipped
        cases.append(case)
    return _result(ws, "thm2.almost", cases, "partial", argument_from(ws, ("are.Q",), (
        "the bound holds at every admissible delta; that some delta is admissible for every "
        "large rho is are.Q's existence part (proved for an integrator chain by the scaled "
        "family, else cited: the paper's minimum phase and left invertible)"),
        parts={"are.Q": existence_for_every_rho}))
