"""``verify design --gamma G``: the smallest rho meeting a target H2 norm, beside the paper's.

For each graph of the selection, protocol and output (the stacked x-bar of the proofs, and
the largest pairwise x_i - x_j that the theorems state), this module finds the smallest
rho >= 1 (the theorems' range) with the true ||T_{w .}||_H2 < G, and sets it beside

* the rho the paper's bound prescribes: Theorem 1 gives ||T||_H2 < M / rho, so
  rho_paper = M / G; Theorem 2 gives W / rho, so rho_paper = W / G;
* the rho the corrected bounds prescribe (the proofs bound a squared norm by a trace, see
  verify.bounds): M_c / sqrt(rho) and W_c / sqrt(rho), so rho_corrected = (M_c / G)^2 and
  (W_c / G)^2;

and evaluates the true H2 norm at both prescriptions: where the paper's bound fails, its rho
is too small and the design misses G ("where its bound misleads").

The search
----------
H2(rho) is not known to be monotone, so no root finder is trusted to find the *smallest*
rho. The grid ``rho_grid`` (geometric from 1, ``GRID_PER_DECADE`` points per decade, up to
``SCAN_CAP``) is scanned upward until the first point whose H2 is certainly below G (the
upper end of its rigorous Gramian error bound, verify.norms); the bracket it closes is then
refined to relative width ``RHO_REL_TOL[protocol]`` in log rho by false position in log-log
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
time scaling s = rho sigma (verify.asymptotics) beyond, as the claims do (same workspace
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

from verify import asymptotics, conditions, records, tail
from verify.errors import InputError, NotApplicableError, SolverError, VerifyError

__all__ = ["DesignResult", "H2Point", "design", "design_one", "format_table",
           "h2_against_delta", "parse_gamma", "rho_grid", "evaluate", "meets", "refine",
           "GRID_PER_DECADE", "SCAN_CAP", "EVALUATION_LIMIT", "RHO_REL_TOL", "RHO_MIN",
           "DIRECT_RHO_MAX", "DELTA_FRACTIONS", "DESIGN_DELTA_FRACTIONS", "OUTPUTS",
           "PARTIAL_MAX_N", "DESIGN_NOTE", "constants"]

#: The theorems' range: rho >= 1.
RHO_MIN = 1.0
#: Added to per_decade log10(cap) before rounding down (as verify.tail.ladder does).
GRID_ROUNDING = 1e-9
#: Points per decade of the scan grid, per protocol (see the module docstring).
GRID_PER_DECADE = {"full": 8, "partial": 2}
#: The scan stops here: beyond, the target counts as not met within the search.
SCAN_CAP = {"full": 1e8, "partial": 1e6}
#: The prescribed rho (paper, corrected) is evaluated up to here and no further: the
#: toolkit's limit of computation (verify.tail.RHO_LIMIT) for Protocol 1, the scan cap for
#: Protocol 2.
EVALUATION_LIMIT = {"full": tail.RHO_LIMIT, "partial": SCAN_CAP["partial"]}
#: The refined bracket [lo, hi] has hi / lo - 1 <= RHO_REL_TOL[protocol]: looser for
#: Protocol 2, where every new rho costs an mpmath delta_max search (seconds).
RHO_REL_TOL = {"full": 1e-3, "partial": 1e-2}
#: Refinement steps before the search is refused (bisection alone needs about 12 for a
#: bracket of one grid step at RHO_REL_TOL).
MAX_REFINE_STEPS = 60
#: The refinement evaluates at the chord's crossing moved by this fraction of the target
#: log-width, toward hi and toward lo in turn: below 1/2, so that two steps on a straight
#: log H2 leave a bracket strictly narrower than the target.
STRADDLE = 0.4
#: Evaluation points are kept this fraction of min(bracket width, target width) inside the
#: bracket (in log rho).
INSIDE = 0.05
#: Protocol 1 is computed directly up to this rho and by the exact time scaling beyond
#: (the value proofs.theorem1_h2 uses, so that both share the workspace's cache).
DIRECT_RHO_MAX = 1e6
#: Protocol 2's loops are dense 3 n (N - 1)-state systems: only up to this N (as the claims).
PARTIAL_MAX_N = 30
#: delta / delta_max of the H2-against-delta curve (the report's figure).
DELTA_FRACTIONS = (1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7,
                   0.8, 0.9, 0.95, 0.99)
#: delta / delta_max tried at the designed rho for the best delta (each costs a Riccati
#: solve and a certified Gramian of the 3 n (N - 1)-state loop; 0.5 is delta = auto,
#: already evaluated by the search).
DESIGN_DELTA_FRACTIONS = (1e-3, 1e-2, 0.1, 0.5, 0.9)
#: Where every delta is admissible (delta_max infinite), the delta grid is absolute.
DELTA_ABSOLUTE = (1e-3, 1e-2, 0.1, 0.3, 1.0, 3.0, 10.0)
OUTPUTS = ("x-bar", "pairwise")
PROTOCOLS = ("full", "partial")
_BOUND_NAMES = {"full": ("M", "M_corrected"), "partial": ("W", "W_corrected")}


def constants():
    """The module's named constants, JSON-ready (recorded in every result)."""
    return {"rho_min": RHO_MIN, "grid_per_decade": dict(GRID_PER_DECADE),
            "scan_cap": dict(SCAN_CAP), "evaluation_limit": dict(EVALUATION_LIMIT),
            "rho_rel_tol": dict(RHO_REL_TOL), "max_refine_steps": MAX_REFINE_STEPS,
            "straddle": STRADDLE, "inside": INSIDE, "direct_rho_max": DIRECT_RHO_MAX,
            "partial_max_n": PARTIAL_MAX_N,
            "design_delta_fractions": list(DESIGN_DELTA_FRACTIONS)}


# ---------------------------------------------------------------------------------------------
# input


def parse_gamma(value):
    """The target G as a finite float > 0.

    Parameters
    ----------
    value : float, int or str

    Returns
    -------
    float

    Raises
    ------
    InputError
        ``--gamma``: not a number, not finite, or <= 0.
    """
    if isinstance(value, bool):
        raise InputError("--gamma", f"expected a finite number > 0, got {value!r}")
    try:
        g = float(value.strip() if isinstance(value, str) else value)
    except (TypeError, ValueError):
        raise InputError("--gamma", f"expected a finite number > 0, got {value!r}") from None
    if not np.isfinite(g) or g <= 0:
        raise InputError("--gamma", f"expected a finite number > 0, got {value!r}")
    return g


def _check_protocols(protocols):
    protocols = (protocols,) if isinstance(protocols, str) else tuple(protocols)
    bad = [p for p in protocols if p not in PROTOCOLS]
    if bad or not protocols:
        raise InputError("--protocol", f"expected 'full' and/or 'partial', got {bad or protocols}")
    return protocols


def _check_rho(rho, field_name="rho"):
    if isinstance(rho, bool):
        raise InputError(field_name, f"expected a finite number > 0, got {rho!r}")
    try:
        r = float(rho)
    except (TypeError, ValueError):
        raise InputError(field_name, f"expected a finite number > 0, got {rho!r}") from None
    if not np.isfinite(r) or r <= 0:
        raise InputError(field_name, f"expected a finite number > 0, got {rho!r}")
    return r


# ---------------------------------------------------------------------------------------------
# one evaluation: H2 of both outputs at one (rho, delta)


@dataclass(frozen=True)
class H2Point:
    """The true H2 norms of T_{w x-bar} and of the largest pairwise T_{w (x_i - x_j)} at one
    (rho, delta), each with its rigorous enclosure [lower, upper] (verify.norms).

    For the pairwise output the enclosure is [max over pairs of the lower ends, max over
    pairs of the upper ends], which encloses the largest pairwise norm.
    """

    rho: float
    delta: float | None
    delta_how: str | None
    xbar: float
    xbar_bounds: tuple
    pairwise_max: float
    pairwise_bounds: tuple
    pairwise_argmax: tuple
    method: str

    def value(self, output):
        return self.xbar if output == "x-bar" else self.pairwise_max

    def bounds(self, output):
        return self.xbar_bounds if output == "x-bar" else self.pairwise_bounds

    def to_dict(self):
        out = asdict(self)
        for k in ("xbar_bounds", "pairwise_bounds", "pairwise_argmax"):
            out[k] = list(out[k])
        return out


def _full_h2(ws, graph, rho):
    """H2Result (or its time-scaled equivalent) of Protocol 1 at rho (module docstring)."""
    if rho <= DIRECT_RHO_MAX:
        return ws.h2("full", graph, rho), "Gramian of the sync-error realization"
    return ws.memo(("thm1.h2_scaled", graph.key, rho), lambda: asymptotics.scaled_h2(
        asymptotics.protocol1_scaled(ws.model.with_full_state(), graph, 1 / rho, ws.P().X),
        rho, ws.tol)), "Gramian of the exactly time-scaled realization (s = rho sigma)"


def _check_partial_size(ws, graph):
    if graph.N > PARTIAL_MAX_N:
        raise SolverError(f"N = {graph.N} > {PARTIAL_MAX_N}: Protocol 2's "
                          f"{3 * ws.model.n * (graph.N - 1)}-state loop is beyond the cap of "
                          "the dense checks")


def evaluate(ws, protocol, graph, rho, delta="auto"):
    """H2 of both outputs at one rho (and, for Protocol 2, delta), memoized in the workspace.

    Parameters
    ----------
    ws : Workspace
    protocol : {"full", "partial"}
    graph : Graph
    rho : float
    delta : float or "auto"
        Protocol 2 only: an explicit delta, or auto = delta_max(rho) / 2.

    Returns
    -------
    H2Point

    Raises
    ------
    VerifyError
        The workspace's numerics fail (the reason says where), or no admissible Q_rho.
    """
    def compute():
        if protocol == "full":
            h, method = _full_h2(ws, graph, rho)
            d, how = None, None
        else:
            _check_partial_size(ws, graph)
            d, how = ws.delta_for(rho, "auto") if delta == "auto" else (float(delta),
                                                                        "explicit")
            h = ws.h2("partial", graph, rho, d)
            method = "Gramian of the sync-error realization"
        return _point(ws, graph, rho, d, how, h, method)

    return ws.memo(("design.point", protocol, graph.key, float(rho), delta), compute)


def _point(ws, graph, rho, delta, how, h, method):
    """The H2Point of one H2 result: x-bar from the result, the pairs from its Gramian."""
    scale = h.residual / (1 - h.certificate.residual)
    vals, lo, hi = records.pairwise_h2(h.gramian, h.certificate.Y, scale, graph.N, ws.model.n)
    arg = max(vals, key=vals.get)
    point = H2Point(float(rho), delta, how, float(h.value), (float(h.lower), float(h.upper)),
                    vals[arg], (max(lo.values()), max(hi.values())), tuple(arg), method)
    for output in OUTPUTS:
        v, (a, b) = point.value(output), point.bounds(output)
        if not (np.isfinite(b) and a <= v <= b):
            raise SolverError(f"H2 of {output} at rho = {rho:g}: the value {v:.6g} is not "
                              f"inside its enclosure [{a:.6g}, {b:.6g}]")
    return point


def meets(point, output, gamma):
    """Does the point meet the target? True: the upper end of the enclosure is below gamma;
    False: the lower end is at or above it; None: gamma is inside the enclosure."""
    lo, hi = point.bounds(output)
    if hi < gamma:
        return True
    if lo >= gamma:
        return False
    return None


# ---------------------------------------------------------------------------------------------
# the search


def rho_grid(per_decade, cap, rho_min=RHO_MIN):
    """rho_min 10^(k / per_decade), k = 0, 1, ..., up to cap (exact powers of ten at
    k = 0 mod per_decade; with per_decade a multiple of 2 it contains the claims' ladder).

    Returns
    -------
    tuple of float

    Raises
    ------
    InputError
        cap below rho_min, or per_decade not a positive integer.
    """
    if not (isinstance(per_decade, int) and per_decade > 0):
        raise InputError("per_decade", f"expected a positive integer, got {per_decade!r}")
    if not cap >= rho_min:
        raise InputError("cap", f"expected a cap >= {rho_min:g}, got {cap!r}")
    # the guard keeps cap itself in the grid where log10 rounds k_max just below an integer
    k_max = int(np.floor(per_decade * np.log10(cap / rho_min) + GRID_ROUNDING))
    return tuple(float(rho_min * 10 ** (k / per_decade)) for k in range(k_max + 1))


@dataclass
class _Scan:
    """What the upward scan found: ``hit`` the first grid point meeting the target (None if
    none), ``below`` the grid point before it, ``last`` the last point evaluated,
    ``failure`` (rho, reason) where an evaluation failed, ``inadmissible`` (rho, reason)
    where an explicit delta admits no Q_rho > 0, ``count`` points evaluated."""

    hit: H2Point | None = None
    below: H2Point | None = None
    last: H2Point | None = None
    failure: tuple | None = None
    inadmissible: tuple | None = None
    count: int = 0
    in_band: list = field(default_factory=list)


def _scan(at, grid, output, gamma, explicit_delta=False):
    out = _Scan()
    for rho in grid:
        try:
            p = at(rho)
        except NotApplicableError as exc:
            # a fixed delta admits Q_rho > 0 only below some rho (delta_max falls with rho);
            # with delta = auto the theorem guarantees one, so its absence is a failure
            if explicit_delta:
                out.inadmissible = (rho, str(exc))
            else:
                out.failure = (rho, str(exc))
            return out
        except VerifyError as exc:
            out.failure = (rho, str(exc))
            return out
        out.count += 1
        verdict = meets(p, output, gamma)
        if verdict is None:
            out.in_band.append(rho)
        if verdict is True:
            out.hit = p
            return out
        out.below = out.last = p
    return out


def _false_position(lo, hi, output, gamma):
    """The crossing of log(H2 / gamma) by the chord in log-log coordinates (None when the
    values do not straddle gamma, e.g. inside an enclosure)."""
    a, b = np.log(lo.rho), np.log(hi.rho)
    fa, fb = np.log(lo.value(output) / gamma), np.log(hi.value(output) / gamma)
    if not (fa > 0 > fb):
        return None
    return a + (b - a) * fa / (fa - fb)


def refine(at, lo, hi, output, gamma, rel_tol=RHO_REL_TOL["full"],
           max_steps=MAX_REFINE_STEPS):
    """Shrink a bracket (``lo`` not meeting the target, ``hi`` meeting it) to
    hi.rho / lo.rho - 1 <= rel_tol.

    Each step evaluates at the chord's crossing in log-log coordinates moved by STRADDLE
    times the target width, alternately toward hi and toward lo (so that a nearly linear
    log H2 closes the bracket from both sides in two steps), kept strictly inside the
    bracket; when two steps fail to halve the bracket's log-width, the next step bisects.

    Parameters
    ----------
    at : callable rho -> H2Point
    lo, hi : H2Point
    output : {"x-bar", "pairwise"}
    gamma : float
    rel_tol : float
    max_steps : int

    Returns
    -------
    lo, hi : H2Point
        The refined bracket: meets(hi) is True, meets(lo) is not.
    steps : int

    Raises
    ------
    SolverError
        No convergence in ``max_steps`` (cannot happen with the bisection safeguard unless
        rel_tol is below the spacing of floating-point numbers).
    VerifyError
        An evaluation failed.
    """
    target = np.log1p(rel_tol)
    steps, side, width_before = 0, 1.0, [np.log(hi.rho / lo.rho)]
    while np.log(hi.rho / lo.rho) > target:
        if steps >= max_steps:
            raise SolverError(f"the rho bracket [{lo.rho:.8g}, {hi.rho:.8g}] did not shrink "
                              f"to relative width {rel_tol:g} in {max_steps} steps")
        a, b = np.log(lo.rho), np.log(hi.rho)
        x = _false_position(lo, hi, output, gamma)
        stalled = len(width_before) >= 3 and width_before[-1] > width_before[-3] / 2
        if x is None or stalled:
            x = (a + b) / 2
        else:
            x = x + side * STRADDLE * target
            side = -side
        # strictly inside, so that every step shrinks the bracket, but by less than the
        # straddle's offset, so that the clamp does not undo it
        margin = INSIDE * min(b - a, target)
        p = at(float(np.exp(min(max(x, a + margin), b - margin))))
        if meets(p, output, gamma) is True:
            hi = p
        else:
            lo = p
        steps += 1
        width_before.append(np.log(hi.rho / lo.rho))
    return lo, hi, steps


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


def _json(v):
    if isinstance(v, dict):
        return {str(k): _json(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json(x) for x in v]
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if np.isnan(v):
            return None
        return v if np.isfinite(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


def _html(v):
    import html

    return html.escape(str(v))


# ---------------------------------------------------------------------------------------------
# one design


def _failing_hypothesis(ws, graph):
    """The reason of the first failing hypothesis of the H2 claims (a spanning tree, eig(A)
    in the closed left half plane, im E in im B), or None."""
    checks = [conditions.spanning_tree(graph), conditions.closed_lhp(ws.model.A, ws.tol),
              conditions.im_E_in_im_B(ws.model.B, ws.model.E)]
    bad = [c for c in checks if c.holds is False]
    return bad[0].reason if bad else None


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
    res.rho_corrected = max(RHO_MIN, (const[cname] / gamma) ** 2)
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
# H2 against delta


def _check_delta_inputs(deltas, fractions):
    """The explicit deltas (checked) or the fractions (checked, default DELTA_FRACTIONS)."""
    if deltas is not None:
        return [_check_rho(d, "delta") for d in deltas], None
    fr = DELTA_FRACTIONS if fractions is None else tuple(fractions)
    bad = [f for f in fr if isinstance(f, bool) or not (0 < f < 1)]
    if bad or not fr:
        raise InputError("fractions", f"expected delta / delta_max in (0, 1), got {bad or fr}")
    return None, [float(f) for f in fr]


def _delta_grid(dmax, deltas, fractions):
    """(delta, fraction) pairs; fraction None where delta_max is infinite (there the grid
    is DELTA_ABSOLUTE when no delta is given)."""
    finite = np.isfinite(dmax)
    if deltas is not None:
        return [(d, d / dmax if finite else None) for d in deltas]
    if not finite:
        return [(d, None) for d in DELTA_ABSOLUTE]
    return [(f * dmax, f) for f in fractions]


def h2_against_delta(ws, graph, rho, deltas=None, fractions=None):
    """H2 of Protocol 2 against delta at a fixed rho ('H2 norm against delta at fixed rho').

    Never raises a VerifyError: what cannot be computed is a record's status.

    Parameters
    ----------
    ws : Workspace
    graph : Graph
    rho : float
    deltas : sequence of float, optional
        Explicit deltas (> 0); a delta >= delta_max gives status not_applicable.
    fractions : sequence of float in (0, 1), optional
        delta / delta_max when ``deltas`` is not given; default DELTA_FRACTIONS (where
        delta_max is infinite, the absolute grid DELTA_ABSOLUTE).

    Returns
    -------
    list of dict
        One record per delta, in the given order: ``graph``, ``rho``, ``delta``,
        ``delta_over_delta_max``, ``delta_max``, ``h2_xbar``, ``h2_xbar_bounds``,
        ``h2_pairwise_max``, ``h2_pairwise_max_bounds``, ``h2_pairwise_argmax``, ``status``
        ("ok"; "not_applicable": no Q_rho > 0 at that delta, or a hypothesis of the theorem
        fails for the graph; "failed": the numerics, delta_max(rho) included), ``reason``.
        Where delta_max(rho) is needed and cannot be had, or a hypothesis fails before any
        delta is formed, ``delta`` is None (one record per fraction).

    Raises
    ------
    InputError
        rho, a delta or a fraction out of range.
    """
    rho = _check_rho(rho)
    deltas, fractions = _check_delta_inputs(deltas, fractions)
    why = _failing_hypothesis(ws, graph)
    try:
        if why is not None:
            raise NotApplicableError(f"hypothesis fails: {why}")
        dmax, _ = ws.delta_max(rho)
    except VerifyError as exc:
        points = [(d, None) for d in deltas] if deltas is not None else [
            (None, f) for f in fractions]
        return [_unevaluated(graph, rho, d, f, exc) for d, f in points]
    return [_delta_record(ws, graph, rho, d, f, dmax) for d, f in
            _delta_grid(dmax, deltas, fractions)]


def _unevaluated(graph, rho, delta, fraction, exc):
    return {"graph": graph.name, "rho": rho, "delta": delta, "delta_over_delta_max": fraction,
            "delta_max": None, "h2_xbar": None, "h2_pairwise_max": None,
            "status": "not_applicable" if isinstance(exc, NotApplicableError) else "failed",
            "reason": str(exc)}


def _delta_record(ws, graph, rho, delta, fraction, dmax):
    rec = {"graph": graph.name, "rho": rho, "delta": float(delta),
           "delta_over_delta_max": fraction, "delta_max": _json(dmax),
           "h2_xbar": None, "h2_pairwise_max": None}
    try:
        p = evaluate(ws, "partial", graph, rho, float(delta))
    except VerifyError as exc:
        rec["status"] = "not_applicable" if isinstance(exc, NotApplicableError) else "failed"
        rec["reason"] = str(exc)
        return rec
    rec.update(h2_xbar=p.xbar, h2_xbar_bounds=list(p.xbar_bounds),
               h2_pairwise_max=p.pairwise_max, h2_pairwise_max_bounds=list(p.pairwise_bounds),
               h2_pairwise_argmax=list(p.pairwise_argmax), status="ok", reason="")
    return rec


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
    "that rho is below G ('-': not computable there, see the reason). Protocol 2: delta = "
    "auto = delta_max(rho)/2 at every rho, and the best delta of a grid of delta/delta_max "
    "at rho_true is reported beside it.")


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
    return "\n".join(lines)
