"""What the bound-against-rho figures show, read from a results document: the claims drawn
(:data:`SPECS`), each graph's series of true values, bounds and enclosures (:class:`Panel`),
and the fitted or structural rates and crossings of the tail. The drawing is in
:mod:`verify.report.figures_bounds`.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from verify.report.figures_common import num, positive

__all__ = ["BoundSpec", "SPECS", "Series", "Panel", "collect_panels"]


#: The paper's bounds are C / rho^b evaluated in float64; C is recovered from every case to a
#: few ulps, so a spread larger than this means the bound is not of that form (then it is
#: not extrapolated).
BOUND_FORM_RTOL = 1e-9
#: How far past the predicted crossing an extrapolation runs (a factor in rho).
EXTRAPOLATE_PAST_CROSSING = 3.0
#: A crossing left of this fraction of the x axis is labelled on its right, else on its left.
CROSSING_TEXT_SIDE = 0.6
#: Points of a drawn fit or extrapolation line.
LINE_POINTS = 60
#: Margin of the x axis beyond the outermost drawn rho (a factor).
X_MARGIN = 1.6
_TITLE_WIDTH = 100


@dataclass(frozen=True)
class BoundSpec:
    """How one bound claim is drawn.

    Attributes
    ----------
    claim : str
        Claim id.
    outputs : tuple of str
        Output kinds, one panel each: ``x-bar``/``pair`` for the final bounds, ``network``
        (T3) or ``e-bar`` (tweinf) for a single output; ``details.tail`` is keyed
        ``"<graph> / <kind>"``.
    ylabel : dict
        Kind -> axis label (mathtext).
    quantity : dict
        Kind -> the quantity in words (captions).
    bound : str
        The paper's bound (mathtext, legend).
    corrected : str or None
        ``"bound"``: the cases' ``corrected_bound`` bounds the norm; ``"squared"``: the cases'
        ``corrected_bound_squared`` bounds the squared norm and its square root is drawn.
    corrected_label : str
    """

    claim: str
    outputs: tuple
    ylabel: dict
    quantity: dict
    bound: str
    corrected: str | None = None
    corrected_label: str = ""


_XBAR_P1 = r"$\|T_{w\bar{x}}\|_{H_2}$ (stacked $\bar{x}$)"
_PAIR = r"$\max_{i,j}\,\|T_{w(x_i - x_j)}\|_{H_2}$ (largest pair)"
_SQRT_NOTE = " (square root of the bound on the squared norm)"

SPECS = (
    BoundSpec("thm1.h2_T3_PiBX", ("network",),
              {"network": r"$\|T_3^{-1}(\Pi\otimes BX)\|_{H_2}$ (the norm, not squared)"},
              {"network": "||T3^-1 (Pi kron BX)||_H2"},
              r"paper: $\|\Pi\|^2\|X\|^2\|P^{-1}\|\,/\,\rho$", "squared",
              r"corrected: $\sqrt{(N-1)\|\Pi\|^2\|X\|^2\,\mathrm{tr}(P^{-1})/\rho}$"
              + _SQRT_NOTE),
    BoundSpec("thm1.h2_T3_B", ("network",),
              {"network": r"$\|T_3^{-1}(I\otimes B)\|_{H_2}$ (the norm, not squared)"},
              {"network": "||T3^-1 (I kron B)||_H2"},
              r"paper: $\|P^{-1}\|\,/\,\rho$", "squared",
              r"corrected: $\sqrt{(N-1)\,\mathrm{tr}(P^{-1})/\rho}$" + _SQRT_NOTE),
    BoundSpec("thm1.bound_M", ("x-bar", "pair"),
              {"x-bar": _XBAR_P1, "pair": _PAIR},
              {"x-bar": "||T_{w x-bar}||_H2 of Protocol 1",
               "pair": "the largest pairwise ||T_{w(x_i - x_j)}||_H2 of Protocol 1"},
              r"paper: $\mathbf{M}/\rho$", "bound", r"corrected: $M_c/\sqrt{\rho}$"),
    BoundSpec("thm2.tweinf", ("e-bar",),
              {"e-bar": r"$\|T_{w\bar{e}}\|_{H_\infty}$"},
              {"e-bar": "||T_{w e-bar}||_Hinf of Protocol 2"},
              r"paper: $\|\bar{L}\|\,\|\Pi\|\,/\,\rho$"),
    BoundSpec("thm2.bound_W", ("x-bar", "pair"),
              {"x-bar": _XBAR_P1, "pair": _PAIR},
              {"x-bar": "||T_{w x-bar}||_H2 of Protocol 2",
               "pair": "the largest pairwise ||T_{w(x_i - x_j)}||_H2 of Protocol 2"},
              r"paper: $\mathbf{W}/\rho$", "bound", r"corrected: $W_c/\sqrt{\rho}$"),
)


# ----------------------------------------------------------------------------- reading

@dataclass
class Series:
    """The drawable cases of one (graph, output, delta choice), sorted by rho."""

    label: str
    rho: list = field(default_factory=list)
    lhs: list = field(default_factory=list)
    rhs: list = field(default_factory=list)
    lhs_lower: list = field(default_factory=list)
    lhs_upper: list = field(default_factory=list)
    rhs_lower: list = field(default_factory=list)
    rhs_upper: list = field(default_factory=list)
    corrected: list = field(default_factory=list)
    verdict: list = field(default_factory=list)
    origin: list = field(default_factory=list)

    def add(self, case, spec):
        lo, hi = _enclosure(case.get("lhs_enclosure"))
        rlo, rhi = _enclosure(case.get("rhs_enclosure"))
        self.rho.append(num(case.get("rho")))
        self.lhs.append(num(case.get("lhs")))
        self.rhs.append(num(case.get("rhs")))
        self.lhs_lower.append(lo)
        self.lhs_upper.append(hi)
        self.rhs_lower.append(rlo)
        self.rhs_upper.append(rhi)
        self.corrected.append(_corrected(case, spec))
        self.verdict.append(str(case.get("verdict")))
        self.origin.append(case.get("origin"))

    def sort(self):
        order = np.argsort(self.rho, kind="stable")
        for name in ("rho", "lhs", "rhs", "lhs_lower", "lhs_upper", "rhs_lower", "rhs_upper",
                     "corrected", "verdict", "origin"):
            values = getattr(self, name)
            setattr(self, name, [values[i] for i in order])

    def to_dict(self):
        return {k: list(getattr(self, k)) for k in
                ("rho", "lhs", "rhs", "lhs_lower", "lhs_upper", "rhs_lower", "rhs_upper",
                 "corrected", "verdict")}


@dataclass
class Panel:
    """One output of one graph: its series, the tail analysis and what could not be drawn."""

    kind: str
    graph: str = ""
    series: dict = field(default_factory=dict)
    tail: dict | None = None
    undrawn: list = field(default_factory=list)
    pairs: list = field(default_factory=list)

    def all_rho(self):
        return [r for s in self.series.values() for r in s.rho]

    def largest_ratio(self):
        """(lhs / rhs, rho) at the drawn case where the value comes closest to the bound."""
        pts = [(v / h, r) for s in self.series.values() for r, v, h in zip(s.rho, s.lhs, s.rhs)
               if positive(h)]
        return max(pts) if pts else None

    def grid_rho_max(self):
        """The largest rho of the sweep and search (not a tail witness past the crossing)."""
        rs = [r for s in self.series.values() for r, o in zip(s.rho, s.origin) if o != "tail"]
        return max(rs) if rs else max(self.all_rho())


def _enclosure(pair):
    if isinstance(pair, (list, tuple)) and len(pair) == 2:
        return num(pair[0]), num(pair[1])
    return math.nan, math.nan


def _corrected(case, spec):
    if spec.corrected == "bound":
        return num(case.get("corrected_bound"))
    if spec.corrected == "squared":
        v = num(case.get("corrected_bound_squared"))
        return math.sqrt(v) if math.isfinite(v) and v >= 0 else (math.inf if v == math.inf
                                                                else math.nan)
    return math.nan


def output_kind(case, spec):
    """The panel a case belongs to, or None (an output this figure does not know)."""
    if len(spec.outputs) == 1:
        return spec.outputs[0]
    out = case.get("output")
    if isinstance(out, str):
        for kind in spec.outputs:
            if out.startswith(kind):
                return kind
    return None


def delta_label(case):
    """``'delta = auto'``, ``'delta = 0.0004'``, or ``''`` (Protocol 1: no delta)."""
    spec = case.get("delta_spec")
    if spec == "auto":
        return "delta = auto"
    v = num(spec) if spec is not None else num(case.get("delta"))
    return "" if math.isnan(v) else f"delta = {v:g}"


def tail_entry(claim, graph, kind, spec):
    """``details.tail["<graph> / <kind>"]`` (for a single-output claim: the one entry of the
    graph whatever its kind is called), or None."""
    details = claim.get("details")
    tail = details.get("tail") if isinstance(details, dict) else None
    if not isinstance(tail, dict):
        return None
    entry = tail.get(f"{graph} / {kind}")
    if entry is None and len(spec.outputs) == 1:
        mine = [v for k, v in tail.items() if isinstance(k, str) and k.startswith(f"{graph} / ")
                and "/" not in k[len(graph) + 3:]]
        entry = mine[0] if len(mine) == 1 else None
    return entry if isinstance(entry, dict) else None


def collect_panels(claim, spec):
    """{graph: {kind: Panel}} in the order the cases name them."""
    graphs = {}
    for case in claim.get("cases") or []:
        if not isinstance(case, dict) or not isinstance(case.get("graph"), str):
            continue
        kind = output_kind(case, spec)
        if kind is None:
            continue
        panel = graphs.setdefault(case["graph"], {}).setdefault(kind, Panel(kind, case["graph"]))
        if not (positive(num(case.get("rho"))) and positive(num(case.get("lhs")))):
            panel.undrawn.append(case)
            continue
        label = delta_label(case)
        panel.series.setdefault(label, Series(label)).add(case, spec)
        pair = case.get("pair")
        if isinstance(pair, list) and len(pair) == 2 and pair not in panel.pairs:
            panel.pairs.append(pair)
    for graph, panels in graphs.items():
        for kind, panel in panels.items():
            for s in panel.series.values():
                s.sort()
            panel.tail = tail_entry(claim, graph, kind, spec)
    return graphs


# ----------------------------------------------------------------------------- fits

def fit_of(tail):
    """(coefficient, exponent, window) of ``tail.lhs_fit`` (value ~ c rho^-a), or None."""
    fit = tail.get("lhs_fit") if isinstance(tail, dict) else None
    if not isinstance(fit, dict):
        return None
    c, a = num(fit.get("coefficient")), num(fit.get("exponent"))
    w = fit.get("window")
    window = (num(w[0]), num(w[1])) if isinstance(w, list) and len(w) == 2 else (math.nan,) * 2
    if not (positive(c) and math.isfinite(a)):
        return None
    return c, a, window


def bound_coefficient(panel, exponent):
    """C with rhs = C rho^-b on every drawable case (to ``BOUND_FORM_RTOL``), else None."""
    if not math.isfinite(exponent):
        return None
    cs = [h * r ** exponent for s in panel.series.values() for r, h in zip(s.rho, s.rhs)
          if positive(h)]
    if not cs:
        return None
    lo, hi = min(cs), max(cs)
    return float(np.median(cs)) if hi - lo <= BOUND_FORM_RTOL * hi else None


def decided_exponent(tail, fit):
    """The decay exponent the tail decision used: bound exponent minus the ratio's growth
    (the structural exponent when the ladder confirmed it, else the fitted one), or the
    fitted exponent when the document gives no growth; None without either."""
    b, g = num(tail.get("bound_exponent")), num(tail.get("growth"))
    if math.isfinite(b) and math.isfinite(g):
        return b - g
    return fit[1] if fit is not None else None


def _anchor(panel, fit):
    """(rho, value) the tail decision extrapolates from: the case at the top of the fitted
    window (the ladder's last point), else the largest rho of the sweep and search."""
    top = fit[2][1] if fit is not None else math.nan
    main_first = sorted(panel.series.values(), key=lambda s: -len(s.rho))  # delta = auto
    pts = [(r, v) for s in main_first for r, v, o in zip(s.rho, s.lhs, s.origin) if o != "tail"]
    at_top = [p for p in pts if p[0] == top]
    if at_top:
        return at_top[0]
    return max(pts) if pts else None


def crossing_of(tail):
    x = num(tail.get("crossing_rho")) if isinstance(tail, dict) else math.nan
    return x if positive(x) else None
