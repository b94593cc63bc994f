"""``verify design --gamma G``: the smallest rho meeting a target H2 norm, beside the paper's.

For each graph of the selection, protocol and output (the stacked x-bar of the proofs, and
the largest pairwise x_i - x_j that the theorems state), this module finds the smallest
rho >= 1 (the theorems' range) with the true ||T_{w .}||_H2 < G, and sets it beside

* the rho the paper's bound prescribes: Theorem 1 gives ||T||_H2 < M / rho, so
  rho_paper = M / G; Theorem 2 gives W / rho, so rho_paper = W / G;
* the rho the corrected bounds prescribe (the proofs bound a squared norm by a trace, see
  verify.claims.bounds): M_c / sqrt(rho) and W_c / sqrt(rho), so rho_corrected = (M_c / G)^2 and
  (W_c / G)^2;

and evaluates the true H2 norm at both prescriptions: where the paper's bound fails, its rho
is too small and the design misses G ("where its bound misleads").

The search
----------
H2(rho) is not known to be monotone, so no root finder is trusted to find the *smallest*
rho. The grid ``rho_grid`` (geometric from 1, ``GRID_PER_DECADE`` points per decade, up to
``SCAN_CAP``) is scanned upward until the first point whose H2 is certainly below G (the
upper end of its rigorous Gramian error bound, verify.numerics.norms); the bracket it closes is
then refined to relative width ``RHO_REL_TOL[protocol]`` in log rho by false position in log-log
coordinates (H2 ~ c rho^-k makes log H2 nearly linear in log rho, so each step lands next to
the crossing), evaluated on both sides of the predicted crossing and safeguarded by
bisection whenever two steps fail to halve the bracket. The answer is the bracket's upper
end, where H2 < G is verified; H2 >= G at every grid point below it and at the bracket's
lower end. Between grid points nothing is proved: a narrow dip below G there would be
missed, and every result says so.

Protocol 2 is scanned more coarsely (``GRID_PER_DECADE["partial"]``, the toolkit's ladder
of the bound claims, so that a report that ran the claims has every grid point cached):
each rho needs delta_max(rho), which float64 decides for the paper's model only up to
rho between 30 and 100 (mpmath beyond, seconds per rho), and its loop has 3 n (N - 1)
states. Its cap is ``SCAN_CAP["partial"]``: delta_max ~ 0.41 rho^-3 for the paper's model
reaches the mpmath search's floor of 1e-20 near rho = 3.5e6, and the toolkit's Protocol 2
numbers are checked up to 1e6 (the claims' ladder), so nothing beyond is evaluated.

Protocol 1 uses the direct sync-error realization up to ``DIRECT_RHO_MAX`` and the exact
time scaling s = rho sigma (verify.claims.asymptotics) beyond, as the claims do (same workspace
cache keys, so their numbers are shared).

delta (Protocol 2)
------------------
The paper leaves delta to the designer (any delta < delta_max(rho) admits Q_rho > 0). The
design takes delta = auto = delta_max(rho) / 2 at every rho, the toolkit's default, and
reports besides the delta with the smallest H2 on the grid ``DESIGN_DELTA_FRACTIONS`` of
delta / delta_max at the designed rho (:func:`h2_against_delta`). On the paper's model the
H2 norm falls as delta falls below about 0.8 delta_max (a faster observer), so that best
delta sits at the grid's lower edge and the result says so: the infimum over delta is not
located by a grid.

References
----------
.. [1] Z. Liu, A. Saberi, A. A. Stoorvogel, D. Nojavanzadeh, "Scale-free H2 almost state
   synchronization for homogeneous networks of non-introspective agents" (Theorems 1, 2).
.. [2] R. P. Brent, "Algorithms for Minimization without Derivatives", Prentice-Hall,
   1973, chapter 4 (a zero finder that interpolates, safeguarded by bisection).
"""

from dataclasses import asdict, dataclass, field

import numpy as np

from verify.core.errors import InputError, SolverError, VerifyError
__all__ = ["DesignResult", "design", "design_one", "format_table", "DESIGN_NOTE",
           "h2_against_delta"]

from verify.design_search import (DESIGN_DELTA_FRACTIONS, EVALUATION_LIMIT, GRID_PER_DECADE,
                                  OUTPUTS, PROTOCOLS, RHO_MIN, RHO_REL_TOL, SCAN_CAP, _BOUND_NAMES,
                                  _check_protocols, _check_rho, _failing_hypothesis, _json, _scan,
                                  constants, evaluate, h2_against_delta, meets, parse_gamma,
                                  refine, rho_grid)

# ---------------------------------------------------------------------------------------------
# results


@dataclass
class DesignResult:
    """The design for one (graph, protocol, output) and target gamma.

    Attributes
    ----------
    graph, protocol, output : str
        ``output`` is "x-bar" (stacked x_i - x_N, as the proofs use it) or "pairwise" (the
        largest ||T_{w (x_i - x_j)}||_H2, as the theorems state it).
    gamma : float
    status : {"ok", "not_met", "not_applicable", "failed"}
        ok: rho_true found; not_met: H2 >= gamma up to the scan cap (``rho_reached``,
        ``h2_reached``); not_applicable: a hypothesis of the theorem fails (``reason``);
        failed: the numerics failed (``reason``; what was found before is kept).
    rho_true : float or None
        The smallest rho >= 1 found with H2 < gamma (see the module docstring for what
        "smallest" means here); ``bracket`` holds the refined [lo, hi] and H2 at lo.
    delta, delta_how : float or None, str or None
        Protocol 2: the delta at rho_true (auto = delta_max / 2).
    h2_at_rho_true, h2_at_rho_true_bounds : float, [lower, upper]
    rho_paper, h2_at_rho_paper, paper_meets_target
        rho = M / gamma (Theorem 1) or W / gamma (Theorem 2), at least 1; the true H2 there;
        True / False, or None when H2 could not be evaluated there or gamma is inside its
        enclosure (``notes`` say which).
    rho_corrected, h2_at_rho_corrected, corrected_meets_target
        The same for (M_c / gamma)^2, (W_c / gamma)^2.
    delta_best, h2_at_delta_best, delta_best_fraction
        Protocol 2: the delta of the smallest H2 on DESIGN_DELTA_FRACTIONS at rho_true.
    notes : list of str
        The method, and what each number does and does not establish.
    reason : str
        One line: the answer, or why there is none.
    tolerance : dict
        This module's constants (``design``) and the workspace's tolerances.
    """

    graph: str
    protocol: str
    output: str
    gamma: float
    status: str = "failed"
    rho_true: float | None = None
    delta: float | None = None
    delta_how: str | None = None
    h2_at_rho_true: float | None = None
    h2_at_rho_true_bounds: list | None = None
    bracket: dict | None = None
    rho_paper: float | None = None
    h2_at_rho_paper: float | None = None
    paper_meets_target: bool | None = None
    rho_corrected: float | None = None
    h2_at_rho_corrected: float | None = None
    corrected_meets_target: bool | None = None
    paper_constant: dict | None = None
    delta_best: float | None = None
    delta_best_fraction: float | None = None
    h2_at_delta_best: float | None = None
    delta_scan: list | None = None
    rho_reached: float | None = None
    h2_reached: float | None = None
    grid: dict | None = None
    evaluations: int = 0
    notes: list = field(default_factory=list)
    reason: str = ""
    tolerance: dict = field(default_factory=dict)

    @property
    def rho_paper_over_true(self):
        """rho_paper / rho_true (< 1: the paper prescribes too small a rho)."""
        if self.rho_paper is None or not self.rho_true:
            return None
        return self.rho_paper / self.rho_true

    def to_dict(self):
        """JSON-ready: non-finite floats as "inf" / "-inf" / None (NaN)."""
        out = {k: _json(v) for k, v in asdict(self).items()}
        out["rho_paper_over_true"] = _json(self.rho_paper_over_true)
        return out

    def _repr_html_(self):
        rows = "".join(f"<tr><th>{k}</th><td>{_html(v)}</td></tr>"
                       for k, v in self.to_dict().items() if k not in ("delta_scan", "notes"))
        notes = "".join(f"<li>{_html(n)}</li>" for n in self.notes)
        return f"<table>{rows}</table><ul>{notes}</ul>"


def _html(v):
    import html

    return html.escape(str(v))


# ---------------------------------------------------------------------------------------------
# one design


def _grid_note(protocol, grid, rel_tol):
    """The method note of the rho search."""
    k = GRID_PER_DECADE[protocol]
    return (f"rho_true: the first rho on the geometric grid of {k} point(s) per decade from "
            f"{RHO_MIN:g} (up to {grid[-1]:g}) where the upper end of H2's enclosure is below "
            f"G, refined by safeguarded false position in log rho to relative width "
            f"{rel_tol:g}; H2 >= G at every grid point below and at the bracket's lower end. "
            "H2 is not proved monotone in rho: a smaller rho meeting G between grid points "
            "is not excluded")


@dataclass(frozen=True)
class _Options:
    """How one design searches (see :func:`design_one`)."""

    rel_tol: float | None = None
    cap: float = np.inf
    delta: object = "auto"
    delta_fractions: tuple = DESIGN_DELTA_FRACTIONS

    def delta_for(self, protocol):
        return self.delta if protocol == "partial" else "auto"


def _search(ws, res, graph, gamma, opts):
    """Fill the rho_true part of ``res``; True when rho_true was found."""
    protocol, output = res.protocol, res.output
    grid = rho_grid(GRID_PER_DECADE[protocol], min(opts.cap, SCAN_CAP[protocol]))
    rel_tol = RHO_REL_TOL[protocol] if opts.rel_tol is None else opts.rel_tol
    res.grid = {"per_decade": GRID_PER_DECADE[protocol], "rho_min": grid[0],
                "rho_max": grid[-1], "points": len(grid), "rel_tol": rel_tol}
    res.notes.append(_grid_note(protocol, grid, rel_tol))
    delta = opts.delta_for(protocol)

    def at(rho):
        return evaluate(ws, protocol, graph, rho, delta)

    scan = _scan(at, grid, output, gamma, explicit_delta=delta != "auto")
    res.evaluations = scan.count
    if scan.in_band:
        res.notes.append("G is inside H2's enclosure at grid rho = " + ", ".join(
            f"{r:g}" for r in scan.in_band) + ": counted as not met (the target is met only "
            "where certainly met)")
    if scan.hit is None:
        _no_hit(res, scan, grid, gamma, delta)
        return False
    lo, hi, steps = (None, scan.hit, 0) if scan.below is None else refine(
        at, scan.below, scan.hit, output, gamma, rel_tol)
    res.evaluations += steps
    _set_true(res, lo, hi, output, gamma)
    return True


def _no_hit(res, scan, grid, gamma, delta):
    """status and reason when the scan found no rho meeting the target."""
    below = ""
    if scan.last is not None:
        res.rho_reached, res.h2_reached = scan.last.rho, scan.last.value(res.output)
        below = (f"; H2 >= G at every grid point below (H2 = {res.h2_reached:.6g} at rho = "
                 f"{res.rho_reached:.6g})")
    if scan.failure is not None:
        rho, why = scan.failure
        res.status = "failed"
        res.reason = f"H2 could not be computed at rho = {rho:.6g}: {why}{below}"
    elif scan.inadmissible is not None:
        rho, why = scan.inadmissible
        res.status = "not_met"
        res.reason = (f"the fixed delta = {delta:g} admits no Q_rho > 0 from rho = {rho:.6g} "
                      f"on ({why}){below}")
    else:
        res.status = "not_met"
        res.reason = (f"H2 >= G = {gamma:g} at every grid point up to the cap rho = "
                      f"{grid[-1]:g} (H2 = {res.h2_reached:.6g} there)")


def _set_true(res, lo, hi, output, gamma):
    """Record rho_true = hi.rho after checking the post-conditions of the bracket."""
    if meets(hi, output, gamma) is not True or (lo is not None and
                                                meets(lo, output, gamma) is True):
        raise SolverError(f"the rho bracket fails its post-condition at G = {gamma:g}")
    res.status = "ok"
    res.rho_true, res.delta, res.delta_how = hi.rho, hi.delta, hi.delta_how
    res.h2_at_rho_true, res.h2_at_rho_true_bounds = hi.value(output), list(hi.bounds(output))
    if lo is None:
        res.reason = (f"H2 = {hi.value(output):.6g} < G already at rho = {hi.rho:g}, the "
                      "smallest rho of the theorems")
        return
    res.bracket = {"lo": lo.rho, "hi": hi.rho, "h2_at_lo": lo.value(output),
                   "h2_at_lo_bounds": list(lo.bounds(output)),
                   "relative_width": hi.rho / lo.rho - 1}
    res.reason = (f"rho = {hi.rho:.6g}: H2 = {hi.value(output):.6g} < G, H2 = "
                  f"{lo.value(output):.6g} >= G at rho = {lo.rho:.6g}")


def _prescribed(ws, protocol, graph, output, gamma, rho, delta):
    """(H2 at rho, meets, note) for a prescribed rho; H2 None where it cannot be had."""
    if rho > EVALUATION_LIMIT[protocol]:
        return None, None, (f"rho = {rho:.4g} is beyond the evaluation limit "
                            f"{EVALUATION_LIMIT[protocol]:g} of Protocol "
                            f"{1 if protocol == 'full' else 2}: not evaluated")
    try:
        p = evaluate(ws, protocol, graph, rho, delta)
    except VerifyError as exc:
        return None, None, f"H2 at rho = {rho:.6g} could not be computed: {exc}"
    ok = meets(p, output, gamma)
    lo, hi = p.bounds(output)
    word = {True: "meets", False: "misses", None: "cannot decide (G inside the enclosure)"}[ok]
    return p.value(output), ok, (f"at rho = {rho:.6g} the true H2 is {p.value(output):.6g} "
                                 f"(enclosure [{lo:.6g}, {hi:.6g}]): {word} G = {gamma:g}")


def _bounds_part(ws, res, graph, gamma, delta):
    """rho_paper and rho_corrected with the true H2 at each."""
    protocol, output = res.protocol, res.output
    const = ws.constants(graph)
    name, cname = _BOUND_NAMES[protocol]
    thm = "Theorem 1" if protocol == "full" else "Theorem 2"
    res.paper_constant = {name: const[name], cname: const[cname]}
    res.rho_paper = max(RHO_MIN, const[name] / gamma)
    # a product, not ** 2: a tiny G (1e-300) gives rho = inf (beyond float64, so not
    # evaluated) instead of an OverflowError
    ratio = const[cname] / gamma
    res.rho_corrected = max(RHO_MIN, ratio * ratio)
    res.h2_at_rho_paper, res.paper_meets_target, note = _prescribed(
        ws, protocol, graph, output, gamma, res.rho_paper, delta)
    res.notes.append(f"paper ({thm}: H2 < {name} / rho): rho_paper = max(1, {name} / G) = "
                     f"{res.rho_paper:.6g}; {note}")
    if res.paper_meets_target is False:
        res.notes.append(f"the paper's bound misleads here: H2 >= G at its rho_paper, the "
                         f"bound {name} / rho fails at rho = {res.rho_paper:.6g}")
    res.h2_at_rho_corrected, res.corrected_meets_target, note = _prescribed(
        ws, protocol, graph, output, gamma, res.rho_corrected, delta)
    res.notes.append(f"corrected (H2 < {cname} / sqrt(rho)): rho_corrected = max(1, ({cname} "
                     f"/ G)^2) = {res.rho_corrected:.6g}; {note}")
    if res.corrected_meets_target is False:
        res.notes.append(f"FINDING: the corrected bound {cname} / sqrt(rho) fails at rho = "
                         f"{res.rho_corrected:.6g}")


def _delta_part(ws, res, graph, delta, fractions):
    """The best delta on the grid of delta / delta_max at rho_true (Protocol 2)."""
    output = res.output
    res.notes.append("delta = auto = delta_max(rho) / 2 at every rho of the search (the "
                     "toolkit's default; the paper leaves delta to the designer)"
                     if delta == "auto" else f"delta = {delta:g} (given) at every rho")
    if not fractions:
        return
    recs = h2_against_delta(ws, graph, res.rho_true, fractions=fractions)
    res.delta_scan = recs
    key = "h2_xbar" if output == "x-bar" else "h2_pairwise_max"
    good = [r for r in recs if r["status"] == "ok"]
    if not good:
        res.notes.append(f"no delta of the grid could be evaluated at rho = {res.rho_true:.6g}")
        return
    best = min(good, key=lambda r: r[key])
    res.delta_best, res.delta_best_fraction = best["delta"], best["delta_over_delta_max"]
    res.h2_at_delta_best = best[key]
    edge = len(good) > 1 and best["delta"] == min(r["delta"] for r in good)
    res.notes.append(
        f"best delta on the grid delta / delta_max = {', '.join(f'{f:g}' for f in fractions)} "
        f"at rho = {res.rho_true:.6g}: delta = {best['delta']:.6g} (fraction "
        f"{best['delta_over_delta_max']}) with H2 = {best[key]:.6g}, against "
        f"{res.h2_at_rho_true:.6g} at delta = {res.delta:.6g}" +
        ("; it is the grid's smallest delta: a smaller delta may be better still" if edge
         else "") + (f"; {len(recs) - len(good)} delta(s) failed" if len(good) < len(recs)
                     else ""))


def design_one(ws, graph, protocol, output, gamma, rel_tol=None, cap=np.inf, delta="auto",
               delta_fractions=DESIGN_DELTA_FRACTIONS):
    """The design for one (graph, protocol, output); never raises a VerifyError (a failure
    is the result's status).

    Parameters
    ----------
    ws : Workspace
    graph : Graph
    protocol : {"full", "partial"}
    output : {"x-bar", "pairwise"}
    gamma : float
        Already checked (:func:`parse_gamma`).
    rel_tol : float, optional
        Relative width of the refined rho bracket; default RHO_REL_TOL[protocol].
    cap : float
        A lower scan cap than SCAN_CAP (tests, quick looks).
    delta : "auto" or float
        Protocol 2: auto = delta_max(rho) / 2 at every rho (default), or one delta for
        every rho (never replaced: where it admits no Q_rho > 0 the search ends, not_met).
    delta_fractions : sequence of float or None
        Protocol 2: delta / delta_max tried at rho_true; empty or None skips that search.

    Returns
    -------
    DesignResult
    """
    opts = _Options(rel_tol, cap, delta, tuple(delta_fractions or ()))
    res = DesignResult(graph.name, protocol, output, float(gamma),
                       tolerance={"design": constants(), "workspace": ws.tol.as_dict()})
    why = _failing_hypothesis(ws, graph)
    if why is not None:
        res.status = "not_applicable"
        res.reason = f"hypothesis fails: {why}; the protocols need it, nothing was computed"
        return res
    try:
        found = _search(ws, res, graph, gamma, opts)
        _bounds_part(ws, res, graph, gamma, opts.delta_for(protocol))
        if found and protocol == "partial":
            _delta_part(ws, res, graph, opts.delta, opts.delta_fractions)
    except VerifyError as exc:
        res.status = "failed"
        res.reason = f"{res.reason + '; ' if res.reason else ''}{type(exc).__name__}: {exc}"
    return res


def _check_search(rel_tol, cap):
    """rel_tol None or in (0, 1); cap a number >= RHO_MIN (inf allowed)."""
    if rel_tol is not None and not (isinstance(rel_tol, (int, float))
                                    and not isinstance(rel_tol, bool) and 0 < rel_tol < 1):
        raise InputError("rel_tol", f"expected a number in (0, 1), got {rel_tol!r}")
    if isinstance(cap, bool) or not (isinstance(cap, (int, float)) and cap >= RHO_MIN):
        raise InputError("cap", f"expected a number >= {RHO_MIN:g}, got {cap!r}")


def _check_delta(delta):
    if isinstance(delta, str) and delta.strip().lower() == "auto":
        return "auto"
    return _check_rho(delta, "--delta")


def design(ws, gamma, protocols=PROTOCOLS, outputs=OUTPUTS, rel_tol=None, cap=np.inf,
           delta="auto", delta_fractions=DESIGN_DELTA_FRACTIONS):
    """``verify design --gamma G``: one DesignResult per (graph, protocol, output).

    Parameters
    ----------
    ws : Workspace
        Its selection's model and graphs (the selection's rho are not used: the search
        chooses rho).
    gamma : float or str
        The target G > 0 of the H2 norm.
    protocols : sequence of {"full", "partial"}
    outputs : sequence of {"x-bar", "pairwise"}
    rel_tol, cap, delta, delta_fractions
        See :func:`design_one`.

    Returns
    -------
    list of DesignResult
        In the order graph, protocol, output.

    Raises
    ------
    InputError
        ``--gamma`` not a finite number > 0; ``--delta`` neither "auto" nor a finite number
        > 0; ``--protocol`` or ``output`` unknown; ``rel_tol`` or ``cap`` out of range.
    """
    gamma = parse_gamma(gamma)
    delta = _check_delta(delta)
    _check_search(rel_tol, cap)
    protocols = _check_protocols(protocols)
    bad = [o for o in outputs if o not in OUTPUTS]
    if bad or not outputs:
        raise InputError("output", f"expected 'x-bar' and/or 'pairwise', got {bad or outputs}")
    return [design_one(ws, g, p, o, gamma, rel_tol, cap, delta, delta_fractions)
            for g in ws.graphs for p in protocols for o in outputs]


# ---------------------------------------------------------------------------------------------
# the table


#: How the design table is made (the CLI's table and the report's design section).
DESIGN_NOTE = (
    "rho_true: the smallest rho >= 1 found with the true H2 < G (the upper end of its "
    "rigorous enclosure): the first point of a geometric grid from 1 "
    f"({GRID_PER_DECADE['full']} per decade for Protocol 1 up to {SCAN_CAP['full']:g}, "
    f"{GRID_PER_DECADE['partial']} for Protocol 2 up to {SCAN_CAP['partial']:g}) refined to "
    f"relative width {RHO_REL_TOL['full']:g} (Protocol 1), {RHO_REL_TOL['partial']:g} "
    "(Protocol 2); H2 >= G at every grid point below (monotonicity between grid points is "
    "not proved). rho_paper = M/G (Theorem 1), W/G (Theorem 2); rho_corr = (M_c/G)^2, "
    "(W_c/G)^2 (the corrected bounds M_c/sqrt(rho), W_c/sqrt(rho)); 'meets': the true H2 at "
    "that rho is below G ('-': not computed there; the notes under the table say why). "
    "Protocol 2: delta = auto = delta_max(rho)/2 at every rho (or the --delta given); the "
    "delta column is the one at rho_true, and the best delta of a grid of delta/delta_max "
    "at rho_true is in the notes.")


def _f(v, spec=".4g"):
    if v is None:
        return "-"
    return format(v, spec)


def _yn(v):
    return {True: "yes", False: "NO", None: "-"}[v]


def format_table(results):
    """The CLI's table: one row per result, then the method and the reasons in full.

    Parameters
    ----------
    results : list of DesignResult

    Returns
    -------
    str
    """
    head = (f"{'graph':<12} {'protocol':<8} {'output':<8} {'G':>8} {'status':<14} "
            f"{'rho_true':>10} {'H2':>10} {'delta':>10} {'rho_paper':>10} {'H2':>10} "
            f"{'meets':>5} {'rho_corr':>10} {'H2':>10} {'meets':>5}")
    lines = [head, "-" * len(head)]
    for r in results:
        lines.append(
            f"{r.graph:<12} {r.protocol:<8} {r.output:<8} {r.gamma:>8.3g} {r.status:<14} "
            f"{_f(r.rho_true):>10} {_f(r.h2_at_rho_true):>10} {_f(r.delta, '.3g'):>10} "
            f"{_f(r.rho_paper):>10} {_f(r.h2_at_rho_paper):>10} {_yn(r.paper_meets_target):>5} "
            f"{_f(r.rho_corrected):>10} {_f(r.h2_at_rho_corrected):>10} "
            f"{_yn(r.corrected_meets_target):>5}")
    lines += ["", DESIGN_NOTE]
    for r in results:
        lines.append(f"{r.graph} {r.protocol} {r.output}: {r.reason}")
        lines += [f"  note: {n}" for n in r.notes]
    return "\n".join(lines)
