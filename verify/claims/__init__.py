"""Claims, verdicts, results, the registry, and how verdicts combine.

Every statement of the paper becomes a :class:`Claim` with a stable id, the paper's label, and
the ids of what its proof uses. A claim's check computes the true quantities on the cases of a
selection and returns a :class:`Result`. Combination is fail-closed, in the manner of
leanblueprint: a claim holds only when every case holds and everything it uses holds.
"""

import fnmatch
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

__all__ = ["Verdict", "Rigor", "Case", "Result", "Claim", "claim", "REGISTRY", "load_all",
           "select", "run_claims", "combine", "exit_code", "case_verdict", "relative_margin",
           "STATEMENT", "CASES", "rigor_label"]


class Verdict(str, Enum):
    HOLDS = "holds"
    VIOLATED = "violated"
    INCONCLUSIVE = "inconclusive"
    NOT_APPLICABLE = "not_applicable"


class Rigor(str, Enum):
    SYMBOLIC = "symbolic"
    CERTIFIED = "certified"
    NUMERICAL = "numerical"


#: What a proof covers (Result.proof_scope).
STATEMENT, CASES = "statement", "cases"


_RIGOR_ORDER = [Rigor.SYMBOLIC, Rigor.CERTIFIED, Rigor.NUMERICAL]


@dataclass
class Case:
    """One checked instance of a claim: both sides and the verdict on it."""

    graph: str | None
    rho: float | None
    delta: float | None
    lhs: float | None
    rhs: float | None
    verdict: Verdict
    lhs_enclosure: list | None = None
    rhs_enclosure: list | None = None
    extra: dict = field(default_factory=dict)

    def to_dict(self):
        out = {"graph": self.graph, "rho": self.rho, "delta": self.delta,
               "lhs": _num(self.lhs), "rhs": _num(self.rhs), "verdict": self.verdict.value,
               "lhs_enclosure": self.lhs_enclosure, "rhs_enclosure": self.rhs_enclosure}
        out.update(self.extra)
        return out


def _plain(value):
    """``value`` with numpy scalars as Python ones, in dicts, lists and tuples."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if type(value) in (list, tuple):
        return type(value)(_plain(v) for v in value)
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass
class Result:
    """The outcome of one claim on one selection."""

    claim: "Claim"
    verdict: Verdict
    rigor: Rigor
    reason: str
    coverage: str = ""
    method: str = ""
    margin: float | None = None
    margin_kind: str = "relative"
    tolerance: dict = field(default_factory=dict)
    cases: list = field(default_factory=list)
    witness: dict | None = None
    details: dict = field(default_factory=dict)
    #: For a symbolic or certified verdict: "statement" when the proof covers the claim as
    #: stated (every rho >= 1, every graph of the selection; a proved witness refutes it),
    #: "cases" when only the evaluated cases are proved. None for a numerical one.
    proof_scope: str | None = None

    def __post_init__(self):
        # a witness is read by people (the API's ``run[...].witness``): Python numbers, not
        # np.float64(...) reprs
        if self.witness is not None:
            self.witness = _plain(self.witness)

    def __str__(self):
        """One paragraph: id, verdict, rigor, margin and the whole reason (``RunResult.explain``
        and ``verify run --explain ID`` give the whole account)."""
        from verify.claims.paper_names import readable

        margin = "" if self.margin is None else f", margin {self.margin:+.3g} ({self.margin_kind})"
        return (f"{self.claim.id}: {self.verdict.value} ({rigor_label(self)}){margin}: "
                f"{readable(' '.join(str(self.reason).split()))}")

    def __repr__(self):
        # the dataclass's repr would print every case, tolerance and detail
        text = str(self)
        return f"<Result {text if len(text) <= 160 else text[:157] + '...'}>"

    def to_dict(self):
        return {
            "id": self.claim.id, "ref": self.claim.ref, "statement": self.claim.statement,
            "uses": list(self.claim.uses), "verdict": self.verdict.value,
            "rigor": self.rigor.value,
            "proof_scope": None if self.rigor is Rigor.NUMERICAL else self.proof_scope,
            "coverage": self.coverage, "method": self.method,
            "margin": _num(self.margin), "margin_kind": self.margin_kind,
            "reason": self.reason, "tolerance": self.tolerance,
            "cases": [c.to_dict() for c in self.cases], "witness": self.witness,
            "details": self.details,
        }


@dataclass(frozen=True)
class Claim:
    """A statement of the paper with its check.

    Attributes
    ----------
    id : str
        Stable id, e.g. ``"thm1.sync"``.
    ref : str
        The paper's label or equation, e.g. ``"Theorem 1 (mainthm2), part 2"``.
    statement : str
        What is claimed, in one sentence.
    uses : tuple of str
        Ids of the claims its proof uses; it holds only when they hold.
    check : callable
        ``check(workspace) -> Result``.
    """

    id: str
    ref: str
    statement: str
    uses: tuple
    check: object

    def to_dict(self):
        return {"id": self.id, "ref": self.ref, "statement": self.statement,
                "uses": list(self.uses)}


REGISTRY: dict = {}


def claim(id, ref, statement, uses=()):
    """Decorator registering ``check(workspace) -> Result`` as a claim."""

    def register(check):
        if id in REGISTRY:
            raise RuntimeError(f"claim id {id!r} registered twice")
        REGISTRY[id] = Claim(id, ref, statement, tuple(uses), check)
        return check

    return register


def order_registry(ids):
    """Put the REGISTRY in the order of ``ids`` (claims not named keep their order, after them).

    The registry's order is the order of a run's claims and so of every output; a package that
    defines claims fixes it this way rather than leaving it to the order its modules import."""
    rank = {cid: k for k, cid in enumerate(ids)}
    items = sorted(REGISTRY.items(), key=lambda item: rank.get(item[0], len(rank)))
    REGISTRY.clear()
    REGISTRY.update(items)


#: What fills the REGISTRY: loaders added by the packages that define claims (``proofs`` adds
#: its own when it is imported; the layers above import it). The registry does not know them.
LOADERS = []


def load_all():
    """Run every registered loader, so that all claims register; the REGISTRY."""
    for load in LOADERS:
        load()
    if not REGISTRY:
        raise RuntimeError("no claims are registered: import proofs (the paper's claims) first")
    return REGISTRY


def select(patterns=None):
    """The claims whose ids match any glob in ``patterns`` plus everything they use,
    in dependency order (uses first)."""
    load_all()
    if not patterns:
        wanted = list(REGISTRY)
    else:
        wanted = [cid for cid in REGISTRY if any(matches(cid, p) for p in patterns)]
    order, seen = [], set()

    def visit(cid):
        if cid in seen or cid not in REGISTRY:
            return
        seen.add(cid)
        for dep in REGISTRY[cid].uses:
            visit(dep)
        order.append(REGISTRY[cid])

    for cid in wanted:
        visit(cid)
    return order


def unknown_patterns(patterns):
    """The patterns that match no registered claim id."""
    load_all()
    return [p for p in patterns if not any(matches(c, p) for c in REGISTRY)]


def matches(claim_id, pattern):
    """A glob on claim ids; ``thm1.*`` also takes the statement ``thm1`` itself."""
    return fnmatch.fnmatchcase(claim_id, pattern) or (
        pattern.endswith(".*") and claim_id == pattern[:-2])


def combine(verdicts):
    """Combine case verdicts: violated > inconclusive > holds; not_applicable only if all are."""
    vs = [Verdict(v) for v in verdicts]
    applicable = [v for v in vs if v is not Verdict.NOT_APPLICABLE]
    if not applicable:
        return Verdict.NOT_APPLICABLE
    for v in (Verdict.VIOLATED, Verdict.INCONCLUSIVE):
        if v in applicable:
            return v
    return Verdict.HOLDS


def weakest_rigor(rigors):
    """The weakest arithmetic among several (numerical < certified < symbolic)."""
    rs = [Rigor(r) for r in rigors] or [Rigor.NUMERICAL]
    return max(rs, key=_RIGOR_ORDER.index)


def relative_margin(lhs, rhs):
    """(rhs - lhs) / |rhs| for a claim lhs < rhs; the absolute rhs - lhs where rhs == 0."""
    if rhs == 0:
        return float(rhs - lhs)
    return float((rhs - lhs) / abs(rhs))


def case_verdict(lhs, rhs, error, strict=True):
    """Verdict on lhs < rhs (or <=) when each side is known to within ``error`` (absolute).

    Holds when rhs - lhs exceeds the error (by any amount for <=), violated when lhs - rhs
    does, inconclusive in between.
    """
    gap = rhs - lhs
    if gap > error or (not strict and gap >= 0 and error == 0):
        return Verdict.HOLDS
    if -gap > error:
        return Verdict.VIOLATED
    return Verdict.INCONCLUSIVE


def _weak_use(dep, done):
    """Does this use keep a claim from holding? Violated, inconclusive and not run always do;
    not_applicable does too, except for a hypothesis (``cond.*``), whose failure the claim
    itself handles per graph or that gates it altogether: a proof step that did not apply
    to the selection is no step of this proof."""
    if dep not in done:
        return True
    v = done[dep].verdict
    return v in (Verdict.VIOLATED, Verdict.INCONCLUSIVE) or (
        v is Verdict.NOT_APPLICABLE and not dep.startswith("cond."))


def _gate(result, done):
    """A result that holds by its own cases holds only if everything it uses holds; a use
    that was not run is missing evidence, which never counts as holding."""
    if result.verdict is not Verdict.HOLDS:
        return result
    weak = [(d, done[d].verdict.value if d in done else "not run") for d in result.claim.uses
            if _weak_use(d, done)]
    if weak:
        result.verdict = Verdict.INCONCLUSIVE
        names = ", ".join(f"{d} ({v})" for d, v in weak)
        result.reason = f"its own cases hold, but it uses {names}; " + result.reason
        if result.rigor is Rigor.CERTIFIED:
            # its own cases are proved, the claim is not: "certified" would say it is
            result.rigor, result.proof_scope = Rigor.NUMERICAL, None
            result.details.setdefault("certification", {})["withdrawn"] = (
                f"its own cases are proved, but it uses {names}")
    return result


# Hypotheses decided per graph inside the claims (a selection may mix graphs with and
# without a spanning tree); every other condition is a property of the model alone.
PER_GRAPH_HYPOTHESES = ("cond.spanning_tree",)


def hypotheses_of(claim_id):
    """The ``cond.*`` ids a claim rests on, through everything it uses (transitively)."""
    load_all()
    seen, stack = set(), [claim_id]
    while stack:
        cid = stack.pop()
        for dep in REGISTRY[cid].uses if cid in REGISTRY else ():
            if dep not in seen:
                seen.add(dep)
                stack.append(dep)
    return sorted(d for d in seen if d.startswith("cond."))


def failing_hypothesis(claim_, done):
    """The first model-level hypothesis of ``claim_`` whose condition is not_applicable (it
    fails for this input), as (id, Result), or None."""
    for cid in hypotheses_of(claim_.id):
        if cid in PER_GRAPH_HYPOTHESES:
            continue
        r = done.get(cid)
        if r is not None and r.verdict is Verdict.NOT_APPLICABLE:
            return cid, r
    return None


def _not_applicable_result(claim_, cid, cond_result):
    return Result(claim_, Verdict.NOT_APPLICABLE, cond_result.rigor,
                  f"hypothesis fails: {cid}: {cond_result.reason}",
                  coverage="not evaluated: a hypothesis of the theorem fails for this input",
                  details={"failing_hypothesis": cid})


def internal_error_result(claim_, exc):
    """The inconclusive Result of a check that raised an unexpected exception: the toolkit
    failed, which is evidence neither way (exit code 4)."""
    import traceback

    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return Result(claim_, Verdict.INCONCLUSIVE, Rigor.NUMERICAL,
                  f"internal error: {type(exc).__name__}: {exc}",
                  details={"internal_error": True, "traceback": tb})


def is_internal_error(result):
    return bool(result.details.get("internal_error"))


def _checked(claim_, workspace):
    """Run one check; no exception escapes. A VerifyError is a limit of the numerics
    (inconclusive); anything else is a failure of the toolkit (internal error). The warnings
    it raises are recorded in ``details["warnings"]`` (:class:`WarningLog`)."""
    import warnings

    from verify.claims.warning_log import WarningLog

    log = WarningLog()
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = log
        result = _checked_quietly(claim_, workspace)
    if log.counts:
        result.details = {**(result.details or {}), "warnings": log.records()}
    return result


def _checked_quietly(claim_, workspace):
    from verify.core.errors import VerifyError

    try:
        result = claim_.check(workspace)
    except VerifyError as exc:
        return Result(claim_, Verdict.INCONCLUSIVE, Rigor.NUMERICAL,
                      f"the check could not complete: {exc}")
    except Exception as exc:  # noqa: BLE001 -- fail-safe by design: reported, never raised
        return internal_error_result(claim_, exc)
    if not isinstance(result, Result) or not isinstance(result.verdict, Verdict):
        return internal_error_result(claim_, TypeError(
            f"the check returned {type(result).__name__}, not a Result with a Verdict"))
    return result


def statement_result(claim_, done, statement_ids, applies=None):
    """The verdict of a statement-level claim (a theorem) from those of the claims it uses.

    Violated when one of ``statement_ids`` (what the theorem itself asserts) is violated;
    not_applicable when every claim of ``applies`` (the part that has hypotheses, default
    ``statement_ids``) is not_applicable; holds when nothing it uses is violated or
    inconclusive (a not_applicable use is a hypothesis failing for some input, named in the
    reason, not a failure); otherwise inconclusive: the statement's own checks may hold while
    a step of its proof fails, and the reason says which."""
    applies = statement_ids if applies is None else applies
    uses = [done[d] for d in claim_.uses if d in done]
    missing = [d for d in claim_.uses if d not in done]
    violated_statement = [r for r in uses if r.claim.id in statement_ids
                          and r.verdict is Verdict.VIOLATED]
    failing = [r for r in uses if r.verdict in (Verdict.VIOLATED, Verdict.INCONCLUSIVE)]
    hypotheses = [r for r in uses if r.verdict is Verdict.NOT_APPLICABLE]
    rigor = weakest_rigor([r.rigor for r in uses])
    scope = CASES if any(r.proof_scope == CASES for r in uses) else STATEMENT
    listing = {r.claim.id: r.verdict.value for r in uses}
    if violated_statement:
        ids = ", ".join(r.claim.id for r in violated_statement)
        return Result(claim_, Verdict.VIOLATED, rigor, f"its statement fails: {ids}",
                      details={"uses": listing})
    if missing:
        return Result(claim_, Verdict.INCONCLUSIVE, rigor,
                      f"not all it uses was run: {', '.join(missing)}",
                      details={"uses": listing}, proof_scope=scope)
    applying = [r for r in uses if r.claim.id in applies]
    if hypotheses and applying and all(r.verdict is Verdict.NOT_APPLICABLE for r in applying):
        first = next((r for r in hypotheses if r.claim.id.startswith("cond.")), hypotheses[0])
        return Result(claim_, Verdict.NOT_APPLICABLE, rigor,
                      f"a hypothesis fails: {first.claim.id}: {first.reason}",
                      details={"uses": listing}, proof_scope=scope)
    if not failing:
        reason = "every claim it uses holds"
        if hypotheses:
            reason += " where its hypotheses hold (not applicable: " + ", ".join(
                r.claim.id for r in hypotheses) + ")"
        return Result(claim_, Verdict.HOLDS, rigor, reason, details={"uses": listing},
                      proof_scope=scope)
    own = [r for r in uses if r.claim.id in statement_ids]
    own_ok = all(r.verdict in (Verdict.HOLDS, Verdict.NOT_APPLICABLE) for r in own)
    steps = ", ".join(f"{r.claim.id} ({r.verdict.value})" for r in failing)
    prefix = ("its statement's own checks hold, but its proof as written does not: "
              if own_ok else "")
    return Result(claim_, Verdict.INCONCLUSIVE, rigor, prefix + steps,
                  details={"uses": listing}, proof_scope=scope)


def _exact_hypotheses(result, done):
    """A symbolic or certified verdict rests only on hypotheses decided exactly: where a
    ``cond.*`` it rests on (transitively) was decided in floating point, the verdict is
    numerical and says which hypothesis keeps it so."""
    if result.rigor is Rigor.NUMERICAL or result.claim.id.startswith("cond."):
        return result
    weak = [cid for cid in hypotheses_of(result.claim.id)
            if cid in done and done[cid].rigor is Rigor.NUMERICAL]
    if weak:
        was = result.rigor.value
        result.rigor, result.proof_scope = Rigor.NUMERICAL, None
        names = ", ".join(weak)
        result.details.setdefault("certification", {})["withdrawn"] = (
            f"{was} on its own, but it rests on {names}, decided in floating point only")
        result.reason += f" ({was} on its own; numerical because {names} is decided in " \
                         "floating point only)"
    return result


def _scoped(result):
    """Every symbolic or certified result says what its proof covers: a proved violation (a
    witness) or a hypothesis decided exactly settles the statement; a holding proof covers
    the statement only where its check said so, else only its cases (fail-closed). A
    numerical result has no scope."""
    if result.rigor is Rigor.NUMERICAL or result.verdict is Verdict.INCONCLUSIVE:
        result.proof_scope = None     # nothing is proved about an undecided claim
    elif result.proof_scope not in (STATEMENT, CASES):
        result.proof_scope = (STATEMENT if result.verdict in (Verdict.VIOLATED,
                                                              Verdict.NOT_APPLICABLE)
                              else CASES)
    return result


def rigor_label(result):
    """The rigor as the table prints it: 'certified', or 'certified (cases)' when the proof
    covers the evaluated cases only."""
    if result.rigor is not Rigor.NUMERICAL and result.proof_scope == CASES:
        return f"{result.rigor.value} (cases)"
    return result.rigor.value


def _proved_uses(result, done):
    """A proof is a proof only when everything it uses is proved (leanblueprint): a holding
    symbolic or certified result that uses a claim decided in floating point (hypotheses
    aside, see _exact_hypotheses) is numerical, and says which use keeps it so. A proved
    violation needs no proof of the steps it refutes."""
    if result.verdict is not Verdict.HOLDS or result.rigor is Rigor.NUMERICAL:
        return result
    weak = [d for d in result.claim.uses if not d.startswith("cond.") and d in done
            and done[d].rigor is Rigor.NUMERICAL]
    if weak:
        was = result.rigor.value
        result.rigor, result.proof_scope = Rigor.NUMERICAL, None
        names = ", ".join(weak)
        result.details.setdefault("certification", {})["withdrawn"] = (
            f"{was} on its own, but it uses {names}, decided in floating point only")
        result.reason += f" ({was} on its own; numerical because it uses {names}, decided in " \
                         "floating point only)"
    return result


def run_claims(claims, workspace, on_result=None, gate_hypotheses=True):
    """Run claims in order (uses first). No exception escapes: a VerifyError becomes
    inconclusive, any other exception inconclusive with ``internal error: ...`` (exit 4).
    A claim whose model-level hypothesis (a ``cond.*`` it rests on) is not_applicable is not
    run: it is not_applicable with that reason. The results so far are visible to later
    checks as ``workspace.results``.

    ``gate_hypotheses=False`` runs every check regardless (for tests of the decision
    functions outside the theorem's hypotheses)."""
    done = {}
    workspace.results = done
    for c in claims:
        failing = failing_hypothesis(c, done) if gate_hypotheses else None
        if failing is not None:
            result = _scoped(_not_applicable_result(c, *failing))
        else:
            result = _scoped(_proved_uses(_exact_hypotheses(
                _gate(_checked(c, workspace), done), done), done))
        done[c.id] = result
        if on_result:
            on_result(result)
    return list(done.values())


def exit_code(results):
    """0 all hold (not_applicable ignored), 1 any violated, 3 otherwise inconclusive,
    4 the toolkit failed on at least one claim (it wins: the run is incomplete)."""
    if any(is_internal_error(r) for r in results):
        return 4
    verdicts = {r.verdict for r in results}
    if Verdict.VIOLATED in verdicts:
        return 1
    if Verdict.INCONCLUSIVE in verdicts:
        return 3
    return 0


def summarize_cases(claim_, cases, rigor, method, coverage, tol, holds_reason,
                    margin_kind="relative", witness_of=None, details=None):
    """A Result from cases: verdict by combination, margin at the worst applicable case,
    the witness at the worst violated case, and a reason naming what decided it."""
    verdict = combine([c.verdict for c in cases]) if cases else Verdict.INCONCLUSIVE
    applicable = [c for c in cases if c.verdict is not Verdict.NOT_APPLICABLE
                  and c.lhs is not None and c.rhs is not None]
    margin, worst = None, None
    if applicable:
        worst = min(applicable, key=lambda c: relative_margin(c.lhs, c.rhs)
                    if margin_kind == "relative" else c.rhs - c.lhs)
        margin = (relative_margin(worst.lhs, worst.rhs) if margin_kind == "relative"
                  else float(worst.rhs - worst.lhs))
    witness = None
    if verdict is Verdict.VIOLATED:
        bad = [c for c in cases if c.verdict is Verdict.VIOLATED]
        # the worst by margin among the violated cases that have both sides; a violation
        # without two sides (a positive limit, an unstable certificate) is its own witness
        sided = [c for c in bad if c.lhs is not None and c.rhs is not None]
        w = min(sided, key=lambda c: relative_margin(c.lhs, c.rhs)) if sided else bad[0]
        witness = witness_of(w) if witness_of else w.to_dict()
        reason = _first_reason(bad, "violated", worst=w)
    elif verdict is Verdict.INCONCLUSIVE:
        reason = _first_reason([c for c in cases if c.verdict is Verdict.INCONCLUSIVE],
                               "inconclusive") if cases else "no case could be checked"
    elif verdict is Verdict.NOT_APPLICABLE:
        reason = _first_reason(cases, "not applicable")
    else:
        reason = holds_reason
        left_out = [c for c in cases if c.verdict is Verdict.NOT_APPLICABLE]
        if left_out:
            # holding where the hypotheses hold; say where they do not
            reason = (f"{reason}; not applicable on {len(left_out)} case(s), first at "
                      f"{_where(left_out[0])}: {left_out[0].extra.get('reason', '')}")
    return Result(claim_, verdict, rigor, reason, coverage=coverage, method=method,
                  margin=margin, margin_kind=margin_kind, tolerance=tol.as_dict(),
                  cases=cases, witness=witness, details=details or {})


def _where(case):
    parts = []
    for k in ("graph", "rho", "delta"):
        v = getattr(case, k)
        if v is not None:
            parts.append(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}")
    return ", ".join(parts)


def _first_reason(cases, word, worst=None):
    """'3 case(s) violated; worst at graph=..., rho=...: why' (the first case when no worst)."""
    case = worst or cases[0]
    label = "worst" if worst is not None else "first"
    why = case.extra.get("reason", "")
    head = f"{len(cases)} case(s) {word}; {label} at {_where(case)}"
    return f"{head}: {why}" if why else head


def _num(x):
    if x is None:
        return None
    x = float(x)
    if np.isnan(x):
        return None
    if np.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x
