"""The solvability conditions of Theorems 1 and 2, one claim each.

Each condition is a hypothesis, not a statement the paper proves: it holds for the input, or
it fails, in which case the theorems (and every claim that assumes the condition) do not
apply to this input. So a failing condition is ``not_applicable`` with the reason
"hypothesis fails for this input: ...", never ``violated``; ``inconclusive`` when neither
floating point nor the exact test can decide (the quantity sits inside its rounding band, on
either side, and the model is too large for exact arithmetic). A decision taken in exact
arithmetic on the stored data has rigor ``symbolic``. The numbers behind each decision
(eigenvalues tested, singular values, zeros, ranks, X and the residual, the exact root
counts) are in the case's ``condition.data``.
"""

from verify import claims
from verify.numerics import conditions
from verify.claims import Case, Result, Rigor, Verdict

T1, T2 = "Theorem 1 (mainthm2)", "Theorem 2 (mainthm4)"
HYPOTHESIS_FAILS = "hypothesis fails for this input: "
UNDECIDABLE = "undecidable within tolerance: "


def _verdict(cond):
    """(verdict, reason) of one condition, by the lead's rule."""
    if cond.holds is True:
        return Verdict.HOLDS, cond.reason
    if cond.holds is False:
        return Verdict.NOT_APPLICABLE, HYPOTHESIS_FAILS + cond.reason
    return Verdict.INCONCLUSIVE, UNDECIDABLE + cond.reason


def _case(cond, graph=None, lhs=None, rhs=None):
    verdict, reason = _verdict(cond)
    return Case(graph, None, None, lhs, rhs, verdict,
                extra={"reason": reason, "condition": cond.to_dict()})


def _tolerance(ws, **extra):
    return {**ws.tol.as_dict(), **conditions.constants(), **extra}


def _rigor(conds):
    return claims.weakest_rigor([c.data.get("rigor", "numerical") for c in conds])


def _single(claim_id, cond, ws, method, coverage, lhs=None, rhs=None,
            margin_kind="relative"):
    """The Result of a condition on the model (one case)."""
    case = _case(cond, lhs=lhs, rhs=rhs)
    margin = None
    if case.verdict is Verdict.HOLDS and lhs is not None and rhs is not None:
        margin = (claims.relative_margin(lhs, rhs) if margin_kind == "relative"
                  else float(rhs - lhs))
    return Result(claims.REGISTRY[claim_id], case.verdict, _rigor([cond]),
                  case.extra["reason"], coverage=coverage, method=method, margin=margin,
                  margin_kind=margin_kind, tolerance=_tolerance(ws), cases=[case],
                  details={"letters": cond.letters}, proof_scope=claims.STATEMENT)


def _pbh_margin(cond):
    """lhs = rank band (rank tolerance + eigenvalue band), rhs = smallest PBH singular value
    (holds by floating point when rhs > lhs); none when the exact test decided."""
    if cond.holds is not True or cond.data.get("sigma_min") is None:
        return None, None
    if cond.data.get("rigor") == "symbolic":
        return None, None
    return cond.data["rank_band"], cond.data["sigma_min"]


@claims.claim(
    "cond.stabilizable",
    ref=f"{T1} 1(a); {T2} 1(a) (first half)",
    statement="(A, B) is stabilizable: rank [A - lambda I, B] = n for every eigenvalue "
              "lambda of A with Re(lambda) >= 0 (PBH test).")
def cond_stabilizable(ws):
    cond = conditions.stabilizable(ws.model.A, ws.model.B, ws.tol)
    lhs, rhs = _pbh_margin(cond)
    return _single("cond.stabilizable", cond, ws,
                   "PBH: smallest singular value of [A - lambda I, B] at each eigenvalue with "
                   "Re >= -band against the rank band; a possibly lost mode (on either side "
                   "of the axis) settled in exact arithmetic on the stored data",
                   "the model (A, B)", lhs, rhs)


@claims.claim(
    "cond.detectable",
    ref=f"{T2} 1(a) (second half); a hypothesis of Theorem 2 only (Theorem 1 has C = I)",
    statement="(C, A) is detectable: rank [A - lambda I; C] = n for every eigenvalue lambda "
              "of A with Re(lambda) >= 0 (PBH test). Assumed by Theorem 2 only.")
def cond_detectable(ws):
    cond = conditions.detectable(ws.model.A, ws.model.C, ws.tol)
    lhs, rhs = _pbh_margin(cond)
    return _single("cond.detectable", cond, ws,
                   "PBH: smallest singular value of [A - lambda I; C] at each eigenvalue with "
                   "Re >= -band against the rank band; a possibly lost mode (on either side "
                   "of the axis) settled in exact arithmetic on the stored data",
                   "the model (A, C)", lhs, rhs)


@claims.claim(
    "cond.closed_lhp",
    ref=f"{T1} 1(b); {T2} 1(b)",
    statement="All eigenvalues of A are in the closed left half plane.")
def cond_closed_lhp(ws):
    cond = conditions.closed_lhp(ws.model.A, ws.tol)
    lhs = rhs = None
    if cond.holds is True and cond.data.get("rigor") != "symbolic":
        lhs, rhs = cond.data["max_real_part"], -cond.data["band"]
    return _single("cond.closed_lhp", cond, ws,
                   "eigenvalues of A against the error band (c n eps)^(1/n) ||A|| of a "
                   "possibly defective eigenvalue, on both sides of the axis; inside the band "
                   "the exact characteristic polynomial of the stored A, factored over Q "
                   "(axis roots by Sturm sequences, the others by rigorous root isolation)",
                   "the model A", lhs, rhs, margin_kind="absolute")


@claims.claim(
    "cond.min_phase_left_invertible",
    ref=f"{T2} 1(c); a hypothesis of Theorem 2 only (and of the existence of Q_rho in "
        "(arespecial3))",
    statement="(A, E, C, 0) is minimum phase (every invariant zero has Re < 0) and left "
              "invertible (the system matrix [[A - sI, E], [C, 0]] has normal rank n + w). "
              "Assumed by Theorem 2 only.")
def cond_min_phase(ws):
    m = ws.model
    cond = conditions.min_phase_left_invertible(m.A, m.E, m.C, ws.tol)
    zeros = cond.data.get("zeros") or []
    lhs = rhs = None
    if cond.holds is True and zeros and cond.data.get("rigor") != "symbolic":
        lhs, rhs = max(z[0] for z in zeros), -cond.data["band"]
    return _single("cond.min_phase_left_invertible", cond, ws,
                   "invariant zeros: orthogonal reduction of the Rosenbrock pencil to a "
                   "square regular pencil (Emami-Naeini-Van Dooren), generalized eigenvalues; "
                   "normal rank at random complex s; a zero within the band of the axis or a "
                   "possibly deficient rank settled on the exact zero polynomial (gcd of the "
                   "maximal minors)", "the model (A, E, C)", lhs, rhs,
                   margin_kind="absolute")


@claims.claim(
    "cond.spanning_tree",
    ref=f"{T1} 1(c); {T2} 1(d)",
    statement="The graph describing the communication topology contains a directed "
              "spanning tree.")
def cond_spanning_tree(ws):
    conds = [conditions.spanning_tree(g) for g in ws.graphs]
    cases = [_case(c, graph=g.name) for c, g in zip(conds, ws.graphs)]
    failing = [c for c in cases if c.verdict is not Verdict.HOLDS]
    details = {}
    if not cases:
        verdict, reason = Verdict.INCONCLUSIVE, "the selection has no graph"
    elif failing:
        verdict = Verdict.NOT_APPLICABLE
        others = len(cases) - len(failing)
        details["a_hurwitz"] = conditions.is_hurwitz(ws.model.A, ws.tol)
        fail = "fails" if len(failing) == 1 else "fail"
        hold = "holds" if others == 1 else "hold"
        reason = (failing[0].extra["reason"] + (f" ({len(failing)} of {len(cases)} graphs "
                  f"{fail}; {others} {hold})" if len(cases) > 1 else ""))
    else:
        verdict = Verdict.HOLDS
        reason = "every graph has a directed spanning tree: " + "; ".join(
            c.reason for c in conds)
    return Result(claims.REGISTRY["cond.spanning_tree"], verdict, Rigor.SYMBOLIC, reason,
                  coverage=f"{len(cases)} graph(s)",
                  method="strongly connected components: exactly one source component",
                  tolerance=_tolerance(ws), cases=cases, proof_scope=claims.STATEMENT,
                  details=details)


def no_spanning_tree_consequence(a_hurwitz):
    """What a graph without a directed spanning tree means for agents whose A is Hurwitz
    (``a_hurwitz`` True), is not (False), or is not known to be (None).

    Without a spanning tree the graph has two source components that hear nobody outside. In
    each, the v-weighted average of the states (v: the left null vector of its Laplacian
    block) follows x' = A x + E w whatever the protocol (every input of the paper's form is
    built from zeta-hat, whose v-weighted sum over the component is 0), so the H2 norm
    between the two components does not shrink as rho grows. Without disturbance the states
    tend to 0 exactly when A is Hurwitz (and the loop's other modes are stable), a
    synchronization of sorts; with A not Hurwitz they do not converge (a mode of A
    on L-bar's null vector, nec.spanning_tree))."""
    if a_hurwitz is True:
        return ("the theorems do not apply; A is Hurwitz, so without disturbance the states "
                "may still converge (to 0, where the loop is stable), but the disturbances of "
                "parts of the graph that hear nobody outside are not attenuated as rho grows: "
                "no H2 almost synchronization")
    if a_hurwitz is False:
        return ("the theorems do not apply, and, A not being Hurwitz, no protocol "
                "synchronizes these agents (nec.spanning_tree)")
    return ("the theorems do not apply, and unless A is Hurwitz (not decided here) no "
            "protocol synchronizes these agents (nec.spanning_tree)")


@claims.claim(
    "cond.imE_in_imB",
    ref=f"{T1} 1(d) (eqtc); {T2} 1(e)",
    statement="im E is contained in im B, i.e. E = B X with X = B^+ E.")
def cond_imE_in_imB(ws):
    cond = conditions.im_E_in_im_B(ws.model.B, ws.model.E, ws.tol)
    lhs, rhs = cond.data["max_column_residual"], cond.data["bound"]
    return _single("cond.imE_in_imB", cond, ws,
                   "X = B^+ E (pseudo-inverse); each column residual of B X = E (unit columns) "
                   "against its rounding",
                   "the model (B, E)", lhs, rhs if cond.holds else None)
