"""What the theorem modules share: hypotheses per graph, the rho ladders, case builders for an
inequality lhs < rhs with enclosures, and the tail decision of a bound claim.

A bound "for every rho >= 1" is checked on the selection's rho >= 1 and the ladder
``SEARCH_RHO`` (1 to 1e6 in half decades), and decided beyond them by verify.claims.tail: the
ladder is extended as far as the rate of the true norm needs to settle, and a witness is evaluated
past a predicted crossing. Where the claims evaluate rho outside the user's selection they
say so in ``details["searched_beyond"]`` (the table marks the row).
"""

from verify import claims
from verify.numerics import conditions
from verify.claims import tail
from verify.claims import Case, Verdict
from verify.core.tolerances import DENSE_MAX_N

# The base ladder of the bound claims: where the search starts, not where it stops.
SEARCH_RHO = tail.ladder(1e6)
# network-size checks (dense n(N-1) matrices) only up to this N; beyond it the norms and
# Hurwitz certificates take the structured route (verify.structured.kron_norms), other dense checks
# say that they were not run
NETWORK_SIZE_MAX_N = DENSE_MAX_N
# relative error of a bound's constant (sums and products of SVD 2-norms)
FINAL_BOUND_REL_ERROR = 1e-9


def hypotheses(ws, graph, disturbance=False):
    """The failing hypotheses for this graph (empty when all hold): a spanning tree and eig(A)
    in the closed LHP for synchronization; with ``disturbance`` also im E in im B (the H2
    claims use E = B X)."""
    checks = [conditions.spanning_tree(graph), conditions.closed_lhp(ws.model.A, ws.tol)]
    if disturbance:
        checks.append(conditions.im_E_in_im_B(ws.model.B, ws.model.E))
    return [c for c in checks if c.holds is False]


def grid(ws, extra=()):
    """rho >= 1 of the selection, plus ``extra``, sorted."""
    return sorted({r for r in ws.selection.rhos if r >= 1} | set(extra))


def not_applicable_case(graph, rho, failing):
    return Case(graph.name, rho, None, None, None, Verdict.NOT_APPLICABLE,
                extra={"reason": "hypothesis fails: " + failing[0].reason})


def result(ws, cid, cases, rigor, method, coverage, holds_reason, margin_kind="relative",
           details=None):
    res = claims.summarize_cases(claims.REGISTRY[cid], cases, rigor, method=method,
                                 coverage=coverage, tol=ws.tol, holds_reason=holds_reason,
                                 margin_kind=margin_kind, details=details)
    if res.verdict is Verdict.NOT_APPLICABLE:
        # nothing was evaluated: no search beyond the selection, no coverage to claim
        res.details.pop("searched_beyond", None)
        res.coverage = "not evaluated: a hypothesis fails for this input"
    return res


def ratio(lhs, rhs):
    """lhs / rhs, with 0 / 0 = 0 (both sides vanish: no disturbance) and x / 0 = inf."""
    if rhs:
        return lhs / rhs
    return 0.0 if lhs == 0 else float("inf")


def bound_case(graph, rho, lhs, rhs, rhs_error=0.0, extra=None):
    """A case lhs < rhs where lhs is an enclosure (value, lower, upper): holds when
    upper < rhs - rhs_error, violated when lower > rhs + rhs_error. Both sides exactly 0
    (E = 0: no disturbance reaches the output, and the bound's constant vanishes) holds: the
    paper's strict '<' then comes from a Lyapunov inequality that is an equality, void."""
    value, lo, hi = lhs
    if hi == 0 and rhs == 0 and rhs_error == 0:
        verdict = Verdict.HOLDS
    elif hi < rhs - rhs_error:
        verdict = Verdict.HOLDS
    elif lo > rhs + rhs_error:
        verdict = Verdict.VIOLATED
    else:
        verdict = Verdict.INCONCLUSIVE
    return Case(graph, rho, None, value, rhs, verdict, lhs_enclosure=[lo, hi],
                rhs_enclosure=[rhs - rhs_error, rhs + rhs_error], extra=dict(extra or {}))


def worst_ratio(cases):
    ok = [c for c in cases if c.lhs is not None and c.rhs]
    if not ok:
        return None
    w = max(ok, key=lambda c: c.lhs / c.rhs)
    return {"graph": w.graph, "rho": w.rho, "ratio": w.lhs / w.rhs, "lhs": w.lhs, "rhs": w.rhs}


def corrected_verdict(upper, corrected):
    """Does the corrected bound hold on this case: upper < corrected (both known)."""
    return bool(upper is not None and corrected is not None and upper < corrected)


def all_corrected_hold(cases):
    """True only when every applicable case recorded ``corrected_holds`` True: a case that
    did not record it is missing evidence, which never counts as holding."""
    applicable = [c for c in cases if c.verdict is not Verdict.NOT_APPLICABLE]
    return bool(applicable) and all(c.extra.get("corrected_holds") is True for c in applicable)


def corrected_phrase(cases):
    """How the corrected bound fared, for a reason: "holds on every case", "FAILS at ...", or,
    when some applicable cases carry no values (an undecided tail), "holds on every evaluated
    case" with the number left unchecked -- never "FAILS" for missing evidence, and never
    "holds on every case" either (that is :func:`all_corrected_hold`'s strict reading)."""
    applicable = [c for c in cases if c.verdict is not Verdict.NOT_APPLICABLE]
    evaluated = [c for c in applicable if c.extra.get("corrected_holds") is not None]
    failed = [c for c in evaluated if c.extra["corrected_holds"] is not True]
    if failed:
        more = f" and {len(failed) - 1} more case(s)" if len(failed) > 1 else ""
        rho = "-" if failed[0].rho is None else f"{failed[0].rho:g}"
        return f"FAILS at graph={failed[0].graph}, rho={rho}{more}"
    if not evaluated:
        return "not evaluated on any case"
    missing = len(applicable) - len(evaluated)
    if missing:
        return (f"holds on every evaluated case ({len(evaluated)}); {missing} case(s) without "
                "values (an undecided tail) not checked")
    return "holds on every case"


def final_bound_cases(graph, rho, h2, n, rhs, corrected, name, constant, extra=None,
                      rhs_low=None):
    """The two cases of a final H2 bound (thm1.bound_M, thm2.bound_W): the stacked x-bar and
    the largest pairwise x_i - x_j (from the same Gramian), each against ``rhs`` and, as
    ``corrected_holds``, against the corrected bound. ``rhs_low``: where the bound is known
    only to lie in [rhs_low, rhs] (its constant built on W2's enclosure), a case holds below
    rhs_low and is violated above rhs only."""
    from verify.claims.records import pairwise_max

    base = dict(extra or {})
    error = FINAL_BOUND_REL_ERROR * rhs
    if rhs_low is not None and rhs_low < rhs:
        base["bound_range"] = [rhs_low, rhs]
        rhs, error = 0.5 * (rhs_low + rhs), 0.5 * (rhs - rhs_low) + error
    case = bound_case(graph.name, rho, (h2.value, h2.lower, h2.upper), rhs, error,
                      extra={**base, "output": "x-bar (stacked, node N as reference)"})
    arg, value, lo, hi, _, _ = pairwise_max(h2, graph.N, n)
    pair = bound_case(graph.name, rho, (value, lo, hi), rhs, error,
                      extra={**base, "output": f"pairwise x_{arg[0]} - x_{arg[1]} (the "
                                               "largest pair)", "pair": list(arg)})
    for c, upper in ((case, h2.upper), (pair, hi)):
        c.extra.update({name: constant, "corrected_bound": corrected,
                        "corrected_holds": corrected_verdict(upper, corrected),
                        "ratio": ratio(c.lhs, rhs),
                        "reason": f"{c.extra['output']}: H2 {c.lhs:.4g} vs {name}/rho "
                                  + (f"{rhs:.4g}" if "bound_range" not in base else
                                     f"in [{base['bound_range'][0]:.4g}, "
                                     f"{base['bound_range'][1]:.4g}] (W2 enclosed with a gap)")
                                  + f" (ratio {ratio(c.lhs, rhs):.3g})"})
    return case, pair


def output_key(case):
    """The output a final-bound case is about: "x-bar" or "pair" (final_bound_cases)."""
    return "x-bar" if case.extra["output"].startswith("x-bar") else "pair"


def output_case_at(ws, pair_at):
    """``case_at(key, rho)`` for decide_tails from ``pair_at(graph, rho)``, a builder of the
    (x-bar, pair) cases of a final bound: the case of the key's graph and output."""
    by_name = {g.name: g for g in ws.graphs}
    return lambda key, rho: next(c for c in pair_at(by_name[key[0]], rho)
                                 if output_key(c) == key[1])


def search_failure_case(ws, graph, rho, exc, rhs=None):
    """The inconclusive case of a rung whose numerics failed; its origin says whether the rho
    was the user's (it stays evidence-less but counted) or the search's (drop_search_failures
    then records it instead)."""
    origin = "user" if rho in ws.selection.rhos else "search"
    return Case(graph.name, rho, None, None, rhs, Verdict.INCONCLUSIVE,
                extra={"reason": str(exc), "origin": origin})


# ---------------------------------------------------------------------------------------------
# the tail


def decide_tails(cases, groups, bound_exponent, case_at, structural_of=None):
    """The tail decision of each group of cases (one graph and output each).

    Parameters
    ----------
    cases : list of Case
        All the claim's cases; extended in place with the rungs the tail search evaluates.
    groups : dict key -> list of Case
        The ladder's cases of each (graph, output), computable ones only.
    bound_exponent : float
        The bound is C rho^-bound_exponent.
    case_at : callable (key, rho) -> Case
    structural_of : callable key -> dict or None

    Returns
    -------
    dict key -> TailDecision
    """
    out = {}
    for key, group in groups.items():
        before = len(group)
        structural = structural_of(key) if structural_of else None
        # Once a case of the claim is violated its verdict is settled: a witness on this
        # group is still sought past its predicted crossing, but at one rho only (cost).
        settled = any(c.verdict is Verdict.VIOLATED for c in cases)
        factors = tail.WITNESS_FACTORS[:1] if settled else tail.WITNESS_FACTORS
        out[key] = tail.search_tail(lambda rho, key=key: case_at(key, rho), group,
                                    bound_exponent, structural, witness_factors=factors)
        for c in group[before:]:
            c.extra["origin"] = "tail"
            cases.append(c)
    return out


def tail_verdict_cases(decisions, covered=None):
    """Cases that carry what the tails decide into the claim's verdict.

    An unsettled or undecided tail makes the claim inconclusive (never holding), and so does
    a tail said to hold by a fitted rate alone: the sign of a fitted rate never decides a
    verdict (a rate from the loop's structure, confirmed on the ladder, is an argument). A
    ratio that grows makes the claim violated only through the witness case evaluated past
    the crossing (already a case). ``covered`` names an argument that covers every rho beyond
    the grid (then the tails are a cross-check only and add no case)."""
    if covered:
        return []
    out = []
    for key, d in decisions.items():
        structural = bool(d.structural and d.structural.get("confirmed"))
        if d.verdict_hint == "inconclusive":
            why = "tail undecided: " + d.argument
        elif d.verdict_hint == "holds" and not structural:
            why = ("tail undecided: beyond the ladder only a fitted rate says the bound holds ("
                   + d.argument + "), and the sign of a fitted rate never decides")
        else:
            continue
        out.append(Case(key[0] if isinstance(key, tuple) else key, None, None, None, None,
                        Verdict.INCONCLUSIVE,
                        extra={"output": key[1] if isinstance(key, tuple) else None,
                               "reason": why}))
    return out


def tail_summary(decisions):
    """JSON-ready tail decisions, keyed by 'graph' or 'graph / output'."""
    def name(key):
        return " / ".join(map(str, key)) if isinstance(key, tuple) else str(key)
    return {name(k): d.to_dict() for k, d in decisions.items()}


def tail_coverage(ws, decisions, base):
    """'the grid 1..rho_max and the rate argument' (what covers the rest), or what does not."""
    rho_max = max([max(ws.selection.rhos, default=1.0), SEARCH_RHO[-1]]
                  + [r for d in decisions.values() for r in d.evaluated_rho])
    kinds = sorted({d.kind for d in decisions.values()})
    return (f"{base}; beyond the grid (1..{rho_max:g}): the rate argument ({', '.join(kinds)}; "
            "see details.tail)")


def searched_beyond(ws, decisions=None, extra_rhos=SEARCH_RHO, why="the bound claims search "
                    "rho beyond the selection to decide 'for every rho >= 1'"):
    """details["searched_beyond"] when the claim evaluated rho outside the selection."""
    mine = set(ws.selection.rhos)
    rhos = set(extra_rhos) | {r for d in (decisions or {}).values() for r in d.evaluated_rho}
    outside = sorted(r for r in rhos if r not in mine)
    if not outside:
        return None
    return {"rho_max": outside[-1], "count": len(outside), "why": why}


def drop_search_failures(cases):
    """(kept, failures): cases the claim added beyond the selection (origin "search" or
    "tail") whose numerics failed are not evidence either way; they are recorded (the
    failures, with why) and the tail decision, fitted on the rungs that evaluated, covers
    that range. A failure at a rho of the user's selection stays a case (inconclusive)."""
    kept, failures = [], []
    for c in cases:
        if (c.extra.get("origin") in ("search", "tail") and c.lhs is None
                and c.verdict is Verdict.INCONCLUSIVE):
            failures.append({"graph": c.graph, "rho": c.rho, "output": c.extra.get("output"),
                             "reason": c.extra.get("reason")})
        else:
            kept.append(c)
    return kept, failures


def largest_growth(decisions):
    """The largest exponent g of ratio ~ rho^g among the tail decisions (None if none)."""
    return max((d.growth for d in decisions.values() if d.growth is not None), default=None)


def fmt_exponent(g):
    return "?" if g is None else f"{g:.3g}"


# ---------------------------------------------------------------------------------------------
# proofs in ball arithmetic


def mark_proof(case, proved, reason, lhs_enclosure=None, rhs_enclosure=None):
    """Record on a case whether its verdict is proved in ball arithmetic (``proof``), with the
    enclosures of its two sides where the proof gives them."""
    case.extra["proof"] = {"proved": bool(proved), "reason": reason}
    if proved:
        if lhs_enclosure is not None:
            case.lhs_enclosure = [float(x) for x in lhs_enclosure]
        if rhs_enclosure is not None:
            case.rhs_enclosure = [float(x) for x in rhs_enclosure]
    return case


def certify_result(res, cases, argument=None):
    """Rigor ``certified`` for a Result that holds when every applicable case's verdict is
    proved (``mark_proof``); its ``proof_scope`` is "statement" when the ``argument`` that
    covers what no case reaches (every rho >= 1, say) is given and proved too, else "cases".
    Otherwise the rigor stays and ``details["certification"]`` says what was not proved."""
    from verify.claims import CASES, STATEMENT, Rigor

    counted = [c for c in cases if c.verdict is not Verdict.NOT_APPLICABLE]
    proved = [c for c in counted if c.extra.get("proof", {}).get("proved")]
    missing = [c for c in counted if c not in proved]
    info = {"proved_cases": len(proved), "cases": len(counted)}
    if argument is not None:
        info["argument"] = argument
    if missing:
        first = missing[0]
        info["first_not_proved"] = {"graph": first.graph, "rho": first.rho,
                                    "reason": first.extra.get("proof", {}).get(
                                        "reason", "no proof attempted for this case")}
    res.details["certification"] = info
    argument_ok = argument is not None and argument.get("proved")
    if res.verdict is Verdict.HOLDS and counted and not missing:
        res.rigor = Rigor.CERTIFIED
        res.proof_scope = STATEMENT if argument_ok else CASES
        res.coverage += ("; proved in ball arithmetic: every case" +
                         (", and the argument in details.certification" if argument_ok else
                          " (the rest is not proved: details.certification.argument)"
                          if argument else " (only the cases: no argument covers the rest)"))
    elif res.verdict is Verdict.HOLDS and counted and argument_ok and argument.get("covers_cases"):
        # the argument proves the whole statement, the evaluated cases among its instances:
        # their float checks are cross-checks (none of them contradicts it: the claim holds)
        res.rigor, res.proof_scope = Rigor.CERTIFIED, STATEMENT
        res.coverage += (f"; proved by the argument for every instance, the {len(missing)} "
                         "case(s) not proved on their own among them (details.certification)")
    return res


def argument_from(ws, uses, reason, parts=None, covers_cases=False):
    """The argument covering what no case reaches, proved when every claim it rests on holds
    with rigor symbolic or certified in this run, for its statement (``proof_scope``
    "statement"; ``ws.results``; a claim not run counts as not proved).

    ``parts`` maps a use to a predicate on its Result: the argument needs only that part of
    the claim (are.Q's existence for every rho, not its uniqueness), which the predicate says
    is proved for every rho even where the claim's own scope is its cases. ``covers_cases``:
    the argument proves every instance of the statement, the evaluated cases included, so a
    case not proved on its own does not keep the claim numerical (certify_result)."""
    from verify.claims import STATEMENT, Rigor

    results = getattr(ws, "results", None) or {}
    parts = parts or {}
    missing, cases_only = [], []
    for u in uses:
        r = results.get(u)
        if r is None or r.verdict is not Verdict.HOLDS or r.rigor not in (Rigor.SYMBOLIC,
                                                                           Rigor.CERTIFIED):
            missing.append(u)
        elif r.proof_scope != STATEMENT and not (u in parts and parts[u](r)):
            cases_only.append(u)
    if missing:
        reason += f" (not proved: {', '.join(missing)} not proved in this run)"
    if cases_only:
        reason += (f" (not proved beyond the cases: {', '.join(cases_only)} is proved on its "
                   "evaluated cases only)")
    return {"proved": not missing and not cases_only, "reason": reason, "rests_on": list(uses),
            "covers_cases": bool(covers_cases)}
