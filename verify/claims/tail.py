"""Deciding a claim "for every rho >= 1" past the grid, and "tends to 0" by its limit.

A finite ladder of rho values never settles a statement for every rho >= 1. What covers the
rest here is the asymptotic behaviour of both sides as epsilon = 1/rho -> 0:

* the paper's bounds are C rho^-q with C independent of rho (q = 1, or 1/2 for the corrected
  bounds), known exactly;
* the true norm behaves like c rho^-k. Where the structure of the closed loop gives k and c
  exactly (Theorem 1: ``thm1_limit``, by the exact time scaling s = rho sigma), the ladder
  must confirm the convergence of rho^k h(rho) to c; otherwise k is a least-squares slope
  over the last decade of the ladder, with an error bar (the spread of the local slopes
  there), and it counts only once it has *settled*: the local slopes of the last decade stay
  within ``EXPONENT_TOL`` of the fit.

Then the ratio lhs / rhs ~ (c / C) rho^(q - k): if q - k exceeds the error bar, the bound
must fail; its crossing is predicted and a witness is evaluated past it
(:func:`search_tail`); if q - k is below minus the error bar, the ratio decays and the grid's
verdict extends to every rho; if it is within the error bar, the ratio tends to a constant
that must be below 1 by ``RATIO_MARGIN``. A ladder that has not settled is extended until it
does, up to ``RHO_LIMIT`` (where the computation stops: beyond it the claim is inconclusive,
never holding).

"Tends to 0" (the almost-synchronization claims) is decided by :func:`decide_limit`: Aitken's
extrapolation of the last ladder points estimates the limit, twice on overlapping triples;
a limit positive beyond the difference of the two estimates, on a series already flat over
its last decade, is a plateau (violated), a limit
consistent with 0 together with a decay exponent whose error bar excludes 0 is decay (holds),
anything else is inconclusive.

References
----------
.. [1] A. C. Aitken, "On Bernoulli's numerical solution of algebraic equations", Proc. Roy.
   Soc. Edinburgh 46 (1926) 289-305 (the delta-squared extrapolation).
.. [2] P. V. Kokotovic, H. K. Khalil, J. O'Reilly, "Singular Perturbation Methods in Control",
   Academic Press, 1986 (fast and slow modes of high-gain loops).
"""

import math
import sys
from dataclasses import asdict, dataclass, field

import numpy as np

from verify.core import progress
from verify.claims import Verdict
from verify.core.errors import VerifyError

__all__ = ["PowerLaw", "TailDecision", "fit_power_law", "ladder", "extend_ladder",
           "predict", "search_tail", "decide_limit", "constants", "EXPONENT_TOL",
           "RATIO_MARGIN", "RHO_LIMIT", "WITNESS_FACTORS", "STRUCTURAL_REL_TOL",
           "LIMIT_ZERO_REL", "PLATEAU_FLATNESS"]

#: The local slopes of log h against log rho over the fit window must stay within this of
#: the fitted exponent for the rate to count as settled (and this is the exponent's error bar).
EXPONENT_TOL = 0.02
#: The fit window: the last this many decades of the ladder.
WINDOW_DECADES = 1.0
#: Points per decade of the ladder (half decades: 1, 3.16, 10, ...).
PER_DECADE = 2
#: The ladder is extended until the rate settles, at most up to this rho: a limit of the
#: computation (float64 and mpmath cost), not of the truth; beyond it nothing is claimed.
RHO_LIMIT = 1e12
#: A witness is evaluated at the predicted crossing times each of these factors, in order.
WITNESS_FACTORS = (2.0, 10.0, 100.0)
#: Where both sides decay at the same rate, the ratio's limit must be below 1 - RATIO_MARGIN.
RATIO_MARGIN = 0.05
#: rho^k h(rho) must be within this (relative) of a structural coefficient c at the top of
#: the ladder for the structural argument to be confirmed numerically.
STRUCTURAL_REL_TOL = 0.02
#: A limit estimate below this fraction of the last value (plus its error) counts as 0.
LIMIT_ZERO_REL = 0.01
#: A positive limit is read off only from a series that changed by at most this fraction of
#: its last value over the last decade (already on its plateau). No finite ladder tells a
#: very slowly varying decay (log(rho)^-a with a small a) from a plateau: such series are
#: reported violated only when flat to this 1 % per decade, inconclusive otherwise.
PLATEAU_FLATNESS = 0.01


def constants():
    """The module's named tolerances, JSON-ready (recorded in every result that uses them)."""
    return {"exponent_tol": EXPONENT_TOL, "window_decades": WINDOW_DECADES,
            "per_decade": PER_DECADE, "rho_limit": RHO_LIMIT,
            "witness_factors": list(WITNESS_FACTORS), "ratio_margin": RATIO_MARGIN,
            "structural_rel_tol": STRUCTURAL_REL_TOL, "limit_zero_rel": LIMIT_ZERO_REL,
            "plateau_flatness": PLATEAU_FLATNESS}


def ladder(rho_max, rho_min=1.0):
    """rho_min, rho_min 10^(1/2), ..., up to rho_max (half decades, exact powers of 10 where
    rho_min = 1)."""
    k_max = int(np.floor(PER_DECADE * np.log10(rho_max / rho_min) + 1e-9))
    return tuple(float(rho_min * 10 ** (k / PER_DECADE)) for k in range(k_max + 1))


def extend_ladder(rho):
    """The next rung above ``rho``."""
    return float(rho * 10 ** (1 / PER_DECADE))


@dataclass(frozen=True)
class PowerLaw:
    """value ~ coefficient * rho^-exponent over a window of the ladder.

    ``settled`` is True when every local slope in the window is within ``EXPONENT_TOL`` of the
    exponent; ``error`` is the largest such deviation (the exponent's error bar).
    """

    exponent: float
    coefficient: float
    error: float
    window: tuple
    settled: bool
    local: tuple
    points: int

    def to_dict(self):
        out = asdict(self)
        out["window"], out["local"] = list(self.window), [list(x) for x in self.local]
        return out


def fit_power_law(points, window_decades=WINDOW_DECADES):
    """Least-squares ``value ~ c rho^-k`` over the last ``window_decades`` of (rho, value).

    Parameters
    ----------
    points : iterable of (rho, value)
        Values <= 0 or non-finite are skipped.

    Returns
    -------
    PowerLaw or None
        None with fewer than three usable points in the window.
    """
    # one value per rho (the last given): a rung evaluated twice must not make a zero step
    pts = sorted({float(r): float(v) for r, v in points
                  if v is not None and np.isfinite(v) and v > 0 and np.isfinite(r) and r > 0
                  }.items())
    if len(pts) < 3:
        return None
    top = pts[-1][0]
    win = [p for p in pts if p[0] >= top / 10 ** window_decades * (1 - 1e-12)]
    if len(win) < 3:
        return None
    lr, lv = np.log([p[0] for p in win]), np.log([p[1] for p in win])
    slope, icpt = np.polyfit(lr, lv, 1)
    k = float(-slope)
    local = tuple((float(np.sqrt(a[0] * b[0])), float(-np.log(b[1] / a[1]) / np.log(b[0] / a[0])))
                  for a, b in zip(win, win[1:]))
    err = max(abs(s - k) for _, s in local)
    return PowerLaw(k, float(np.exp(icpt)), float(err), (win[0][0], top), err <= EXPONENT_TOL,
                    local, len(win))


@dataclass
class TailDecision:
    """What the asymptotic argument says about lhs(rho) < C rho^-q beyond the grid.

    kind : "ratio_grows" (the bound must fail: ``crossing_rho`` predicted), "ratio_decays",
        "ratio_constant" (``limit_ratio``), or "unsettled" (the rate did not settle).
    verdict_hint : "violated", "holds", "inconclusive": what the tail adds to the grid.
    """

    kind: str
    verdict_hint: str
    argument: str
    lhs_fit: dict | None = None
    bound_exponent: float | None = None
    growth: float | None = None
    crossing_rho: float | None = None
    limit_ratio: float | None = None
    applies_from_rho: float | None = None
    structural: dict | None = None
    witness_rho: float | None = None
    evaluated_rho: list = field(default_factory=list)

    def to_dict(self):
        return {k: v for k, v in asdict(self).items()}


def _structural_check(structural, top_rho, top_value):
    """Is rho^k h(rho) within STRUCTURAL_REL_TOL of c at the top of the ladder?"""
    k, c = structural["exponent"], structural["coefficient"]
    scaled = top_value * top_rho ** k
    rel = abs(scaled / c - 1) if c > 0 else np.inf
    return {**structural, "scaled_top": float(scaled), "relative_deviation": float(rel),
            "confirmed": bool(rel <= STRUCTURAL_REL_TOL)}


def predict(points, ratios, bound_exponent, structural=None):
    """The tail decision from the ladder's (rho, lhs) ``points`` and (rho, lhs / rhs)
    ``ratios``, for a bound C rho^-``bound_exponent``.

    ``structural`` = {"exponent": k, "coefficient": c, "argument": str} when the closed
    loop's structure gives the rate exactly; it must then be confirmed by the ladder.
    """
    fit = fit_power_law(points)
    top = max(points) if points else None
    if fit is None:
        return TailDecision("unsettled", "inconclusive", "too few points to fit a rate",
                            bound_exponent=bound_exponent)
    sdict = None
    k, err, source = fit.exponent, fit.error, "least-squares over the last decade"
    if structural is not None:
        sdict = _structural_check(structural, *top)
        if sdict["confirmed"]:
            k, err = structural["exponent"], 0.0
            source = "structural: " + structural["argument"]
        elif fit.settled:
            return TailDecision(
                "unsettled", "inconclusive",
                f"the structural rate rho^-{structural['exponent']:g} (coefficient "
                f"{structural['coefficient']:.6g}) is not confirmed by the ladder: rho^k h = "
                f"{sdict['scaled_top']:.6g} at rho = {top[0]:g}", fit.to_dict(), bound_exponent,
                structural=sdict)
    if structural is None or not sdict["confirmed"]:
        if not fit.settled:
            return TailDecision(
                "unsettled", "inconclusive",
                f"the decay rate has not settled by rho = {fit.window[1]:g} (local exponents "
                f"{min(s for _, s in fit.local):.3g}..{max(s for _, s in fit.local):.3g})",
                fit.to_dict(), bound_exponent, structural=sdict)
    growth = bound_exponent - k
    r_top = max(ratios)[1]
    base = dict(lhs_fit=fit.to_dict(), bound_exponent=bound_exponent, growth=growth,
                applies_from_rho=fit.window[0], structural=sdict)
    rate = (f"lhs ~ rho^-{k:.4g} ({source}, error {err:.2g}), bound ~ rho^-{bound_exponent:g}")
    # growth rates below the exponent's resolution are read as equal rates
    band = max(err, EXPONENT_TOL)
    if growth > band:
        crossing = crossing_rho(top[0], r_top, growth)
        return TailDecision("ratio_grows", "violated",
                            f"{rate}: the ratio grows like rho^{growth:.3g}, so the bound "
                            f"fails {_from_about(crossing)}",
                            crossing_rho=crossing, **base)
    if growth < -band:
        return TailDecision("ratio_decays", "holds",
                            f"{rate}: the ratio decays like rho^{growth:.3g} from rho = "
                            f"{fit.window[0]:g} on", **base)
    # Equal rates within the resolution: a ratio that still grows, however slowly, crosses
    # 1 eventually, so "holds" needs the rate not to grow (growth <= 0 as estimated; a
    # confirmed structural exponent equal to the bound's gives growth = 0 exactly) and the
    # ratio below 1 by a margin.
    if growth > 0:
        crossing = crossing_rho(top[0], r_top, growth) if r_top < 1 else top[0]
        return TailDecision("ratio_constant", "inconclusive",
                            f"{rate}: the rates agree within {band:g}, but the estimated ratio "
                            f"still grows like rho^{growth:.2g} (ratio {r_top:.4g} at rho = "
                            f"{top[0]:g}; it would reach 1 {_near(crossing)}): "
                            "not decided", limit_ratio=r_top, crossing_rho=crossing, **base)
    ok = r_top < 1 - RATIO_MARGIN
    return TailDecision("ratio_constant", "holds" if ok else "inconclusive",
                        f"{rate}: both decay at the same rate; the ratio tends to about "
                        f"{r_top:.4g}" + ("" if ok else f", not below 1 - {RATIO_MARGIN}"),
                        limit_ratio=r_top, **base)


def crossing_rho(rho, ratio, growth):
    """Where a ratio ``ratio`` at ``rho`` growing like rho^growth (growth > 0) reaches 1:
    rho (1 / ratio)^(1 / growth), computed in logarithms; ``inf`` when that lies beyond the
    floating-point range (a tiny growth: the power overflows a float)."""
    log_rho = math.log(rho) + math.log(1 / ratio) / growth
    return math.exp(log_rho) if log_rho < math.log(sys.float_info.max) else math.inf


_BEYOND_FLOATS = "only beyond the float range (rho > 1.8e308)"


def _from_about(rho):
    return f"from about rho = {rho:.3g}" if math.isfinite(rho) else _BEYOND_FLOATS


def _near(rho):
    return f"near rho = {rho:.3g}" if math.isfinite(rho) else _BEYOND_FLOATS


def search_tail(case_at, cases, bound_exponent, structural=None, rho_limit=RHO_LIMIT,
                witness_factors=WITNESS_FACTORS):
    """Extend the ladder until the tail is decided, then look for a witness past a predicted
    crossing.

    Parameters
    ----------
    case_at : callable rho -> Case
        The claim's case at one rho (lhs the true value, rhs the bound, verdict set); may
        raise VerifyError where the numerics fail.
    cases : list of Case
        The ladder's cases so far (one output of one graph), extended in place.
    bound_exponent : float
    structural : dict or None
        See :func:`predict`.
    witness_factors : tuple of float
        Where past the predicted crossing to look for a witness (crossing times each).

    Returns
    -------
    TailDecision
        With ``witness_rho`` set when a case past the crossing is violated, and the rho
        evaluated beyond the ladder in ``evaluated_rho``.
    """
    extra = []

    def usable():
        ok = [c for c in cases if c.lhs is not None and c.rhs and c.lhs > 0]
        return [(c.rho, c.lhs) for c in ok], [(c.rho, c.lhs / c.rhs) for c in ok]

    def evaluate(rho):
        progress.note(f"tail: rho = {rho:.3g}")
        try:
            case = case_at(rho)
        except VerifyError as exc:
            return None, str(exc)
        if case.lhs is None or not case.rhs:
            # a case the claim could not evaluate (it caught its own failure): no evidence,
            # and the ladder must not be extended from it again
            return None, case.extra.get("reason") or f"rho = {rho:.3g} could not be evaluated"
        cases.append(case)
        extra.append(rho)
        return case, None

    while True:
        pts, ratios = usable()
        decision = predict(pts, ratios, bound_exponent, structural)
        if decision.kind != "unsettled" or not pts:
            break
        nxt = extend_ladder(max(pts)[0])
        if nxt > rho_limit:
            decision.argument += f"; the ladder stops at rho = {rho_limit:g} (RHO_LIMIT)"
            break
        _, why = evaluate(nxt)
        if why is not None:
            decision.argument += f"; extending the ladder to rho = {nxt:.3g} failed: {why}"
            break
    decision.evaluated_rho = extra   # the same list: the witness search below extends it
    if decision.kind != "ratio_grows":
        return decision
    bad = [c for c in cases if c.verdict is Verdict.VIOLATED]
    if bad:
        decision.witness_rho = min(bad, key=lambda c: c.rho).rho
        return decision
    failures = []
    for f in witness_factors:
        rho = decision.crossing_rho * f
        if rho > rho_limit:
            failures.append(f"rho = {rho:.3g} is beyond RHO_LIMIT = {rho_limit:g}")
            break
        case, why = evaluate(rho)
        if case is not None and case.verdict is Verdict.VIOLATED:
            decision.witness_rho = rho
            return decision
        failures.append(why or f"rho = {rho:.3g}: {case.verdict.value}")
    decision.verdict_hint = "inconclusive"
    decision.argument += ("; no witness could be evaluated past the predicted crossing ("
                          + "; ".join(failures) + ")")
    return decision


def _aitken(h1, h2, h3):
    """The delta-squared limit of three successive terms (None when undefined)."""
    d1, d2 = h2 - h1, h3 - h2
    den = d2 - d1
    if den == 0:
        return h3 if d2 == 0 else None
    return h3 - d2 * d2 / den


def decide_limit(points):
    """Does a positive series h(rho) on a geometric ladder tend to 0 as rho grows?

    Returns
    -------
    dict
        ``verdict`` "holds" (tends to 0), "violated" (a positive limit) or "inconclusive",
        the limit estimates, the decay fit and the argument.
    """
    pts = sorted((float(r), float(v)) for r, v in points if v is not None and np.isfinite(v))
    if len(pts) < 4:
        return {"verdict": "inconclusive", "argument": "fewer than four points"}
    rungs = [r for r, _ in pts[-4:]]
    steps = [b / a for a, b in zip(rungs, rungs[1:])]
    if any(abs(q / steps[0] - 1) > 1e-9 for q in steps):
        # Aitken's extrapolation assumes equally spaced rungs of a geometric ladder: a rung
        # that could not be computed breaks it
        return {"verdict": "inconclusive", "argument": (
            "the last four points are not equally spaced rungs of the ladder (some could not "
            f"be computed): rho = {', '.join(format(r, 'g') for r in rungs)}")}
    h = [v for _, v in pts[-4:]]
    if min(h) <= 0:
        zero = all(v == 0 for v in h[-2:])
        return {"verdict": "holds" if zero else "inconclusive",
                "argument": "the series reaches exactly 0" if zero else "non-positive values"}
    a1, a2 = _aitken(*h[:3]), _aitken(*h[1:])
    fit = fit_power_law(pts)
    out = {"limit_estimates": [a1, a2], "last": h[-1], "top_rho": pts[-1][0],
           "fit": fit.to_dict() if fit else None}
    if a1 is None or a2 is None:
        out.update(verdict="inconclusive", argument="Aitken's extrapolation is undefined")
        return out
    spread = abs(a2 - a1)
    decade = [v for r, v in pts if r >= pts[-1][0] / 10 ** WINDOW_DECADES * (1 - 1e-12)]
    change = abs(decade[0] - h[-1]) / h[-1]
    out["change_over_last_decade"] = change
    # Extrapolation is fooled by logarithmic convergence (1 / log rho has stable Aitken
    # estimates far from 0): a positive limit also needs the series to be flat already.
    if a2 - spread > LIMIT_ZERO_REL * h[-1] and change <= PLATEAU_FLATNESS:
        out.update(verdict="violated", limit=a2, argument=(
            f"the series tends to a positive limit: Aitken's estimates {a1:.6g}, {a2:.6g} "
            f"(last value {h[-1]:.6g} at rho = {pts[-1][0]:g})"))
    elif (max(abs(a1), abs(a2)) <= LIMIT_ZERO_REL * h[-1] and fit is not None
          and fit.exponent - fit.error > 0):
        # both estimates near 0, not merely a spread so wide that 0 is inside it
        out.update(verdict="holds", limit=0.0, argument=(
            f"the limit estimates {a1:.3g}, {a2:.3g} are 0 within "
            f"{LIMIT_ZERO_REL * h[-1]:.2g} and the series decays "
            f"like rho^-{fit.exponent:.4g} (error bar {fit.error:.2g}, excluding 0) over "
            f"rho = {fit.window[0]:g}..{fit.window[1]:g}"))
    else:
        shown = (f"decay exponent {fit.exponent:.3g} (error bar {fit.error:.2g}) over rho = "
                 f"{fit.window[0]:g}..{fit.window[1]:g}" if fit else "no decay fit")
        out.update(verdict="inconclusive", argument=(
            f"neither a positive limit nor decay to 0 is established: Aitken's estimates "
            f"{a1:.3g}, {a2:.3g}, {shown}"))
    return out
