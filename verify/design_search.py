"""The numerics under ``verify design``: the true H2 norm at one rho (and delta), the scan of a
geometric rho grid, the refinement of a bracket by false position in log-log coordinates, and
the H2 norm against delta at fixed rho. :mod:`verify.design` builds the design table on them;
its docstring explains the search and why nothing between grid points is proved.

References
----------
.. [1] R. P. Brent, "Algorithms for Minimization without Derivatives", Prentice-Hall,
   1973, chapter 4 (a zero finder that interpolates, safeguarded by bisection).
"""

from dataclasses import asdict, dataclass, field

import numpy as np

from verify.numerics import conditions
from verify.claims import records, tail, workspace
from verify.core.errors import InputError, NotApplicableError, SolverError, VerifyError

__all__ = ["H2Point", "h2_against_delta", "parse_gamma", "rho_grid", "evaluate", "meets",
           "refine", "GRID_PER_DECADE", "SCAN_CAP", "EVALUATION_LIMIT", "RHO_REL_TOL",
           "RHO_MIN", "DIRECT_RHO_MAX", "DELTA_FRACTIONS", "DESIGN_DELTA_FRACTIONS", "OUTPUTS",
           "PARTIAL_MAX_N", "PROTOCOLS", "constants"]

#: The theorems' range: rho >= 1.
RHO_MIN = 1.0
#: Added to per_decade log10(cap) before rounding down (as verify.claims.tail.ladder does).
GRID_ROUNDING = 1e-9
#: Points per decade of the scan grid, per protocol (see the module docstring).
GRID_PER_DECADE = {"full": 8, "partial": 2}
#: The scan stops here: beyond, the target counts as not met within the search.
SCAN_CAP = {"full": 1e8, "partial": 1e6}
#: The prescribed rho (paper, corrected) is evaluated up to here and no further: the
#: toolkit's limit of computation (verify.claims.tail.RHO_LIMIT) for Protocol 1, the scan cap for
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
#: (``Workspace.h2_protocol1``, shared with the claims).
DIRECT_RHO_MAX = workspace.DIRECT_RHO_MAX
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
    (rho, delta), each with its rigorous enclosure [lower, upper] (verify.numerics.norms).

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
    method = ("Gramian of the sync-error realization" if rho <= DIRECT_RHO_MAX else
              "Gramian of the exactly time-scaled realization (s = rho sigma)")
    return ws.h2_protocol1(graph, rho), method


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
    arg, value, _, _, max_lo, max_hi = records.pairwise_max(h, graph.N, ws.model.n)
    point = H2Point(float(rho), delta, how, float(h.value), (float(h.lower), float(h.upper)),
                    value, (max_lo, max_hi), tuple(arg), method)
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


def _failing_hypothesis(ws, graph):
    """The reason of the first failing hypothesis of the H2 claims (a spanning tree, eig(A)
    in the closed left half plane, im E in im B), or None."""
    checks = [conditions.spanning_tree(graph), conditions.closed_lhp(ws.model.A, ws.tol),
              conditions.im_E_in_im_B(ws.model.B, ws.model.E)]
    bad = [c for c in checks if c.holds is False]
    return bad[0].reason if bad else None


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
