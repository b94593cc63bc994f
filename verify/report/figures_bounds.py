"""The bound-versus-rho figures: for each bound claim of Theorems 1 and 2 and each graph, the
true norm and the paper's bound against the coupling gain rho, on log-log axes.

What a reader sees: the computed norm (markers and line, error bars from the case
enclosures), the paper's bound (black line), the corrected bound where the claim has one
(dotted), the cases where the paper's bound fails (red x), and from the claim's tail
analysis (``details.tail``, see :mod:`verify.claims.tail`) the fitted decay rates, the predicted
crossing rho (dashed red line, the region beyond shaded) and, when the crossing lies beyond
the evaluated rho, both fitted lines extrapolated to it (dashed, "extrapolated").

Only numbers the results document holds are drawn; a case whose rho or value is missing,
NaN, infinite or not positive is left out and counted in the caption.

References
----------
The paper (``seed/000_c12401b4e874e078.txt``): the proof of Theorem 1 (``mainthm2``), where
T2 = sI - (I kron A - rho L-bar kron I), T3 = sI - I kron (A - rho BB'P) and
M = ||P^-1|| ||Pi|| (||Pi|| ||X||^2 + W2 ||B'P|| ||BX||); the proof of Theorem 2
(``mainthm4``), with (tweinf) ||T_{w e-bar}||_Hinf <= ||L-bar|| ||Pi|| / rho and W.
"""

import math
import textwrap

import numpy as np

from verify.report.figure_files import save_figure
from verify.report.figures_bounds_data import (CROSSING_TEXT_SIDE, EXTRAPOLATE_PAST_CROSSING,
                                               LINE_POINTS, SPECS, X_MARGIN, _TITLE_WIDTH,
                                               BoundSpec, _anchor, bound_coefficient,
                                               collect_panels, crossing_of, decided_exponent,
                                               fit_of)
from verify.report.figures_common import (STYLE, enclosure_note, figure, first_sentence, fmt,
                                          freeze_layout, log_scale, marker_decades, num,
                                          positive, rate_label)

__all__ = ["BoundSpec", "SPECS", "claim_figures"]


# ----------------------------------------------------------------------------- drawing

def _series_style(index):
    colour = STYLE["true"] if index == 0 else STYLE["true_alt"]
    marker = ("o", "s", "^", "D", "v")[index % 5]
    return colour, marker


def _draw_series(ax, s, index, widths):
    """The true values of one series: markers, line, error bars from the enclosures."""
    colour, marker = _series_style(index)
    rho, lhs = np.array(s.rho), np.array(s.lhs)
    lo, hi = np.array(s.lhs_lower), np.array(s.lhs_upper)
    # a proved enclosure is of the exact quantity; the float value drawn can sit a rounding
    # outside it (Protocol 2's float Q_rho), so the bar is clipped at the marker, not dropped
    ok = np.isfinite(lo) & np.isfinite(hi) & (lo > 0) & (lo <= hi)
    yerr = np.where(ok, [np.maximum(lhs - lo, 0.0), np.maximum(hi - lhs, 0.0)], 0.0)
    widths.extend(np.log10(hi[ok] / lo[ok]))
    label = "true value" + (f" ({s.label})" if s.label else "")
    ax.errorbar(rho, lhs, yerr=yerr, fmt=marker + ("-" if len(rho) > 1 else ""), color=colour,
                ms=STYLE["marker_size"], lw=1.3, elinewidth=1.0, capsize=2, label=label,
                zorder=3)


def _merged(order, key, lower=None, upper=None):
    """(rho, value, lower, upper) of a quantity that does not depend on the series' delta
    (the bounds): the first series' points, then the rho only later series have."""
    seen = {}
    for s in order:
        lo = getattr(s, lower) if lower else [math.nan] * len(s.rho)
        hi = getattr(s, upper) if upper else [math.nan] * len(s.rho)
        for r, v, a, b in zip(s.rho, getattr(s, key), lo, hi):
            if positive(v) and r not in seen:
                seen[r] = (v, a, b)
    rho = sorted(seen)
    return (np.array(rho), *(np.array([seen[r][k] for r in rho]) for k in range(3)))


def _draw_bounds(ax, order, spec, widths, bound_label):
    rho, rhs, rlo, rhi = _merged(order, "rhs", "rhs_lower", "rhs_upper")
    if rho.size:
        rok = np.isfinite(rlo) & np.isfinite(rhi) & (rlo <= rhs) & (rhs <= rhi) & (rlo > 0)
        widths.extend(np.log10(rhi[rok] / rlo[rok]))
        # a single rho draws no line: mark the bound with a horizontal tick instead
        ax.errorbar(rho, rhs, yerr=np.where(rok, [rhs - rlo, rhi - rhs], 0.0),
                    fmt="-" if rho.size > 1 else "_", ms=16, mew=1.6,
                    color=STYLE["bound"], lw=1.6, elinewidth=1.0, capsize=0, label=bound_label,
                    zorder=2)
    rho, cor, _, _ = _merged(order, "corrected")
    if spec.corrected and rho.size:
        ax.plot(rho, cor, ":" if rho.size > 1 else "_", ms=16, mew=2.0,
                color=STYLE["corrected"], lw=2.0, label=spec.corrected_label, zorder=2)


def _mark_verdicts(ax, panel):
    """Red x on violated cases, open diamonds on inconclusive ones (drawn once each)."""
    counts = {}
    for verdict, marker, colour, what in (
            ("violated", "x", STYLE["violated"], "paper's bound violated"),
            ("inconclusive", "D", STYLE["inconclusive"], "inconclusive case")):
        pts = [(r, v) for s in panel.series.values() for r, v, d in zip(s.rho, s.lhs, s.verdict)
               if d == verdict]
        counts[verdict] = len(pts)
        if pts:
            r, v = zip(*pts)
            ax.plot(r, v, marker, ls="none", ms=9 if marker == "x" else 7, mew=2.0,
                    color=colour, mfc="none", label=f"{what} ({len(pts)})", zorder=4)
    return counts


def _draw_tail(ax, panel, x_end):
    """The fit, the extrapolation, the crossing; returns what was drawn (for data, caption)."""
    out = {"crossing_rho": None, "fit": None, "bound_coefficient": None, "extrapolated": None}
    tail = panel.tail
    fit = fit_of(tail)
    if tail is None:
        return out
    b = num(tail.get("bound_exponent"))
    C = bound_coefficient(panel, b)
    out["bound_exponent"] = b if math.isfinite(b) else None
    out["bound_coefficient"] = C
    last = panel.grid_rho_max()
    if fit is not None:
        c, a, (w0, w1) = fit
        out["fit"] = {"coefficient": c, "exponent": a, "window": [w0, w1]}
        if positive(w0) and positive(w1) and w1 > w0:
            r = np.geomspace(w0, w1, LINE_POINTS)
            ax.plot(r, c * r ** -a, "-", color=STYLE["true"], lw=7, alpha=0.22,
                    solid_capstyle="butt",
                    label=f"fit on rho in [{fmt(w0, 3)}, {fmt(w1, 3)}]: true ~ "
                          + rate_label(c, a), zorder=1)
    crossing = crossing_of(tail)
    anchor = _anchor(panel, fit)
    k = decided_exponent(tail, fit)
    if crossing is not None and anchor is not None and k is not None and crossing > last:
        (r0, v0), r = anchor, np.geomspace(anchor[0], x_end, LINE_POINTS)
        line = v0 * (r / r0) ** -k
        ext = {"rho": r.tolist(), "true_fit": line.tolist(), "exponent": k, "anchor": [r0, v0]}
        ax.plot(r, line, "--", color=STYLE["true"], lw=1.4,
                label=rf"true norm $\propto\rho^{{-{k:.3g}}}$ from the last case, extrapolated",
                zorder=2)
        if C is not None:
            ext["bound"] = (C * r ** -b).tolist()
            ax.plot(r, C * r ** -b, "--", color=STYLE["bound"], lw=1.4,
                    label="paper's bound, extrapolated", zorder=2)
        out["extrapolated"] = ext
    if crossing is not None:
        out["crossing_rho"] = crossing
        first = first_violated_rho(panel)
        out["first_violated_rho"] = first
        label = (f"bound fails from rho ~ {fmt(crossing, 3)} (fitted rates)" if first is None
                 or first >= crossing else f"fitted rates cross near rho ~ {fmt(crossing, 3)}"
                 f" (violated already at rho = {fmt(first, 3)}, evaluated)")
        ax.axvline(crossing, color=STYLE["violated"], ls="--", lw=1.3, label=label, zorder=1)
        ax.axvspan(crossing, x_end * X_MARGIN ** 2, color=STYLE["violated"], alpha=0.07, lw=0,
                   zorder=0)
    return out


def first_violated_rho(panel):
    """The smallest evaluated rho where the paper's bound is violated, or None. The fitted
    crossing comes from the last decade of the ladder; a violation evaluated before it is
    what the reader must see first."""
    bad = [r for s in panel.series.values() for r, d in zip(s.rho, s.verdict)
           if d == "violated" and r is not None and math.isfinite(r)]
    return min(bad) if bad else None


def _crossing_text(ax, crossing, first=None):
    """'bound fails from rho ~ X' at the top of the crossing line, on the side with room
    (or, when a case before it is already violated, where the violation was evaluated)."""
    lo, hi = (math.log10(v) for v in ax.get_xlim())
    right_of_line = (math.log10(crossing) - lo) / (hi - lo) < CROSSING_TEXT_SIDE
    what = (f"bound fails from rho ~ {fmt(crossing, 3)}" if first is None or first >= crossing
            else f"violated from rho = {fmt(first, 3)} (evaluated); fits cross ~ "
                 f"{fmt(crossing, 3)}")
    ax.text(crossing, 0.985, f" {what} "
            + ("\u2192 " if right_of_line else ""),
            transform=ax.get_xaxis_transform(), ha="left" if right_of_line else "right",
            va="top", fontsize=8.5, color=STYLE["violated"], fontweight="bold")


#: Legend order: what the reader looks for first.
_LEGEND_ORDER = ("true value", "paper:", "corrected", "paper's bound violated", "inconclusive",
                 "fit on", "true norm", "paper's bound,", "bound fails")


def _legend(ax):
    """The legend under the axes (it never hides a curve), entries in a fixed order."""
    handles, labels = ax.get_legend_handles_labels()

    def rank(label):
        return next((i for i, p in enumerate(_LEGEND_ORDER) if label.startswith(p)),
                    len(_LEGEND_ORDER))

    order = sorted(range(len(labels)), key=lambda i: (rank(labels[i]), i))
    ax.legend([handles[i] for i in order], [labels[i] for i in order], loc="upper center",
              bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=7.5, frameon=False)


def _tail_text(ax, panel, claim):
    tail = panel.tail or {}
    limit = num(tail.get("limit_ratio"))
    lines = []
    if claim.get("verdict") == "holds":
        worst = panel.largest_ratio()
        if worst is not None:
            lines.append(f"largest value / bound here: {fmt(worst[0], 3)} at rho = "
                         f"{fmt(worst[1], 3)}")
        lines.append(f"claim holds on every graph, margin {fmt(num(claim.get('margin')), 3)}")
    if tail.get("kind") == "ratio_constant" and math.isfinite(limit):
        lines.append(f"value / bound -> {fmt(limit, 3)} as rho -> inf")
    if tail.get("verdict_hint") == "inconclusive":
        lines.append("tail inconclusive: no case evaluated\npast the predicted crossing")
    if lines:
        ax.text(0.98, 0.90, "\n".join(lines), transform=ax.transAxes, ha="right", va="top",
                fontsize=8, bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})


def draw_panel(ax, panel, spec, claim):
    """Draw one output; returns the numbers drawn and the enclosure widths (decades)."""
    widths = []
    order = sorted(panel.series.values(), key=lambda s: (-len(s.rho), s.label))
    b = num((panel.tail or {}).get("bound_exponent"))
    C = bound_coefficient(panel, b)
    bound_label = spec.bound + (f" = {rate_label(C, b)}" if C is not None else "")
    for i, s in enumerate(order):
        _draw_series(ax, s, i, widths)
    _draw_bounds(ax, order, spec, widths, bound_label)
    counts = _mark_verdicts(ax, panel)
    x_lo, x_end = min(panel.all_rho()), max(panel.all_rho())
    crossing = crossing_of(panel.tail)
    if crossing is not None and crossing > panel.grid_rho_max() and fit_of(panel.tail):
        x_end = max(x_end, crossing * EXTRAPOLATE_PAST_CROSSING)
    elif crossing is not None:
        x_end = max(x_end, crossing)
    tail = _draw_tail(ax, panel, x_end)
    _tail_text(ax, panel, claim)
    log_scale(ax)
    ax.margins(y=0.08)
    ax.set_xlim(min(x_lo, crossing or x_lo) / X_MARGIN, x_end * X_MARGIN)
    if tail["crossing_rho"] is not None:
        _crossing_text(ax, tail["crossing_rho"], tail.get("first_violated_rho"))
    ax.set_xlabel(r"$\rho$ (coupling gain, dimensionless)")
    ax.set_ylabel(spec.ylabel[panel.kind])
    ax.grid(True, which="major", alpha=0.3)
    _legend(ax)
    data = {"series": {s.label: s.to_dict() for s in order}, "counts": counts,
            "undrawn": len(panel.undrawn), **tail}
    return data, widths


# ----------------------------------------------------------------------------- captions

def _pairs_text(panel):
    if not panel.pairs:
        return ""
    names = ", ".join(f"x_{i} - x_{j}" for i, j in panel.pairs)
    return f" (the largest pair at each rho: {names})"


def _panel_caption(panel, spec, data, two):
    rho = panel.all_rho()
    n = sum(len(s.rho) for s in panel.series.values())
    head = (f"{'Panel ' + panel.kind + ': ' if two else ''}{spec.quantity[panel.kind]}"
            f"{_pairs_text(panel)} at {n} case(s), rho = {fmt(min(rho), 3)} .. "
            f"{fmt(max(rho), 3)}")
    if len(panel.series) > 1:
        head += " (one series per delta: " + ", ".join(panel.series) + ")"
    parts = [head + "."]
    k = data["counts"].get("violated", 0)
    parts.append(f"The paper's bound fails at {k} of them (red x)." if k else
                 "The paper's bound holds at every drawn case.")
    fit = data.get("fit")
    if fit:
        parts.append(f"Fitted over rho = {fmt(fit['window'][0], 3)} .. "
                     f"{fmt(fit['window'][1], 3)}: value ~ {fmt(fit['coefficient'])} "
                     f"rho^-{fit['exponent']:.3f}; the bound decays like rho^-"
                     f"{fmt(data.get('bound_exponent'), 3)}.")
    if data.get("crossing_rho"):
        parts.append(f"The tail's rates cross at rho ~ {fmt(data['crossing_rho'], 3)} "
                     "(dashed red line): beyond it (shaded) they predict the bound fails.")
    if data.get("extrapolated"):
        parts.append("The crossing lies beyond the sweep: the true norm (from the last "
                     f"ladder case at the tail's rate rho^-{data['extrapolated']['exponent']:.3g}"
                     ") and the bound are extrapolated to it (dashed): a prediction, not "
                     "computed values.")
    tail = panel.tail or {}
    if tail.get("verdict_hint") == "inconclusive":
        why = first_sentence(str(tail.get("argument", "")).split("; ")[-1]).rstrip(".")
        parts.append(f"The tail is inconclusive: {why}.")
    if data["undrawn"]:
        parts.append(f"{data['undrawn']} case(s) without a drawable rho or value are not "
                     "shown.")
    return " ".join(parts)


def _caption(claim, graph, spec, panels, datas, widths, visible):
    two = len(panels) > 1
    lead = (f"{claim['id']} ({claim.get('ref', '')}) on graph {graph}: the computed value "
            "(markers and solid line) against the paper's bound (black line)"
            + (", and the corrected bound (dotted green)" if spec.corrected else "")
            + "; both axes logarithmic, rho the coupling gain (dimensionless).")
    if spec.corrected == "squared":
        lead += (" The corrected statement bounds the squared norm; its square root is drawn "
                 "against the norm.")
    body = [_panel_caption(p, spec, d, two) for p, d in zip(panels, datas)]
    verdict = (f"Verdict {claim.get('verdict')}: {first_sentence(claim.get('reason'))}"
               f" (margin {fmt(num(claim.get('margin')), 3)}).")
    return " ".join(x for x in [lead, *body, enclosure_note(widths, visible),
                                 _proof_note(claim, graph), verdict] if x)


def _proof_note(claim, graph):
    """How many of the graph's cases are decided with proof (issue 11)."""
    mine = [c for c in claim.get("cases", []) if c.get("graph") == graph]
    proved = [c for c in mine if (c.get("proof") or {}).get("proved")]
    if not proved:
        return ""
    return (f"{len(proved)} of {len(mine)} cases are decided with proof: both sides enclosed "
            "in ball arithmetic, and those enclosures are their error bars.")


# ----------------------------------------------------------------------------- figures

def paper_reference(claim):
    """Where in the paper: the claim's ``ref`` up to its first ': ' (the rest restates the
    inequality, which the axis labels show)."""
    ref = " ".join(str(claim.get("ref") or "").split())
    return ref.split(": ", 1)[0] or "no reference"


def claim_figures(claim, spec, outdir, names):
    """One figure per graph of a bound claim.

    Parameters
    ----------
    claim : dict
        The claim as the results document holds it.
    spec : BoundSpec
    outdir : path-like
    names : NameRegistry

    Returns
    -------
    list of FigureRecord
        One per graph with at least one drawable case (none for a claim without cases).
    """
    records = []
    for graph, by_kind in collect_panels(claim, spec).items():
        panels = [by_kind[k] for k in spec.outputs if k in by_kind and by_kind[k].series]
        if panels:
            records.append(_graph_figure(claim, graph, spec, panels, outdir, names))
    return records


def _graph_figure(claim, graph, spec, panels, outdir, names):
    two = len(panels) > 1
    fig = figure(12.5 if two else 8.0, 5.6 if two else 5.4)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    datas, widths = [], []
    for ax, panel in zip(axes, panels):
        data, w = draw_panel(ax, panel, spec, claim)
        if two:
            ax.set_title(panel.kind, fontsize=10)
        datas.append(data)
        widths += w
    title = f"{claim['id']} ({paper_reference(claim)}) - graph {graph}"
    fig.suptitle(textwrap.fill(title, _TITLE_WIDTH), fontsize=11)
    freeze_layout(fig)  # final axes sizes: what a marker covers
    visible = min(marker_decades(ax, fig) for ax in axes)
    caption = _caption(claim, graph, spec, panels, datas, widths, visible)
    data = {"claim": claim["id"], "graph": graph, "verdict": claim.get("verdict"),
            "panels": {p.kind: d for p, d in zip(panels, datas)}}
    return save_figure(fig, outdir, names(claim["id"], graph), claim["id"], title, caption, data)
