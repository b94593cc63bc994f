"""The figures that are not a bound against rho: W2's supremum (``thm1.W2``), delta_max
against rho (``are.Q``), the H2 norm against delta at a fixed rho, and the design chart.

References
----------
W2 (proof of Theorem 1): with epsilon = 1/rho and s = rho sigma,
rho ||T2^-1||_Hinf = ||(sigma I - A_eps)^-1||_Hinf, A_eps = epsilon (I kron A) - L-bar kron I
(:mod:`verify.claims.bounds`); W2 is its sup over 0 < epsilon <= 1, and epsilon = 0 is the limit
rho -> infinity. delta_max(rho): the admissible delta of (arespecial3) form (0, delta_max)
(:func:`verify.numerics.riccati.delta_max`).
"""

import math

import numpy as np

from verify.report.figure_files import save_figure
from verify.report.figures_common import (STYLE, figure, first_sentence, fmt, freeze_layout,
                                   log_scale, num, positive)

__all__ = ["w2_figures", "delta_max_figure", "h2_against_delta_figure", "design_figure",
           "PAPER_DELTA", "AUTO_FRACTION"]

#: The paper's delta (its Case I and II examples use delta = 0.0004 at rho = 4, 6, 10).
PAPER_DELTA = 4e-4
#: delta = auto takes this fraction of delta_max(rho) (see DESIGN.md, ``--delta auto``).
AUTO_FRACTION = 0.5
#: A fitted constant within this relative distance of sqrt(2) - 1 is labelled as such.
CLOSED_FORM_RTOL = 1e-3
#: Spread (largest / smallest - 1) of delta / (delta / delta_max) over the records above
#: which they do not share one delta_max (then it is not marked).
SAME_DELTA_MAX_RTOL = 1e-6
#: A y axis spanning more than this factor is drawn logarithmic.
LOG_Y_RATIO = 10.0


def _details(claim):
    d = claim.get("details") if isinstance(claim, dict) else None
    return d if isinstance(d, dict) else {}


# ----------------------------------------------------------------------------- W2

def _w2_samples(entry):
    """(rho, lower, upper) of the eps > 0 samples, sorted by rho, and the eps = 0 sample."""
    pts, limit = [], None
    for s in entry.get("samples") or []:
        if not isinstance(s, dict):
            continue
        eps, lo, hi = num(s.get("epsilon")), num(s.get("lower")), num(s.get("upper"))
        if not (positive(hi) and math.isfinite(eps) and eps >= 0):
            continue
        if eps == 0:
            limit = (lo, hi)
        else:
            pts.append((1 / eps, lo, hi))
    pts.sort()
    return pts, limit


def w2_figures(claim, outdir, names):
    """``rho ||T2^-1||_Hinf`` against rho per graph, with W2 (the sup) marked.

    Parameters
    ----------
    claim : dict
        ``thm1.W2`` from the results document (``details.W2[graph].samples``).
    outdir : path-like
    names : NameRegistry

    Returns
    -------
    list of FigureRecord
        One per graph with at least one finite sample.
    """
    records = []
    for graph, entry in (_details(claim).get("W2") or {}).items():
        if not isinstance(entry, dict):
            continue
        pts, limit = _w2_samples(entry)
        if pts or limit:
            records.append(_w2_figure(claim, str(graph), entry, pts, limit, outdir, names))
    return records


#: A curve whose values spread less than this (relative) is drawn as flat: its wiggles are
#: the enclosures' width, and an axis zoomed onto them would show noise as structure.
FLAT_RELATIVE_SPREAD = 1e-3
#: The half-height of the y axis of a flat curve, relative to its value.
FLAT_Y_HALF_HEIGHT = 0.1


def _flat_y(ax, values):
    """A y axis of +-10 % around a curve that is flat within its enclosures, in plain numbers
    (no 1e-6 offset), with the spread said on the axes."""
    mid = (max(values) + min(values)) / 2
    ax.set_ylim(mid * (1 - FLAT_Y_HALF_HEIGHT), mid * (1 + FLAT_Y_HALF_HEIGHT))
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)
    ax.text(0.5, 0.04, f"flat: every value within {fmt(max(values) / min(values) - 1, 2)} "
            "(relative) of the others, about the enclosures' width",
            transform=ax.transAxes, ha="center", fontsize=8.5, color="0.3")


def _certified_w2(claim, graph):
    """The graph's proved W2 enclosure (the case's ``certified_W2``), or None."""
    for case in claim.get("cases") or []:
        cert = case.get("certified_W2") if isinstance(case, dict) else None
        if case.get("graph") == graph and isinstance(cert, dict) and cert.get("proved") \
                and positive(num(cert.get("lower"))) and positive(num(cert.get("upper"))):
            return {"lower": num(cert["lower"]), "upper": num(cert["upper"]),
                    "pieces": cert.get("pieces"), "relative_gap": cert.get("relative_gap")}
    return None


def _w2_figure(claim, graph, entry, pts, limit, outdir, names):
    fig = figure(8.0, 5.0)
    ax = fig.subplots()
    rho = np.array([p[0] for p in pts])
    lo, hi = np.array([p[1] for p in pts]), np.array([p[2] for p in pts])
    if pts:
        ok = np.isfinite(lo) & (lo <= hi)
        ax.errorbar(rho, hi, yerr=np.where(ok, [hi - lo, 0 * hi], 0), fmt="o-",
                    color=STYLE["true"], ms=STYLE["marker_size"], capsize=2,
                    label=r"$\rho\,\|T_2^{-1}\|_{H_\infty}$ (upper end; bar down to the lower)")
    if limit:
        ax.axhline(limit[1], color="0.35", ls="--", lw=1.2,
                   label=rf"limit $\rho\to\infty$ ($\epsilon$ = 0): {fmt(limit[1], 5)}")
    w2, at = num(entry.get("upper")), num(entry.get("rho_at_sup"))
    marked = positive(w2)
    proved = _certified_w2(claim, graph)
    if proved:
        ax.axhspan(proved["lower"], proved["upper"], color=STYLE["corrected"], alpha=0.25,
                   lw=0, label=rf"$W_2$ proved in [{fmt(proved['lower'], 6)}, "
                               rf"{fmt(proved['upper'], 6)}] for every $\rho \geq 1$")
    if marked:
        ax.axhline(w2, color=STYLE["violated"], ls=":", lw=1.4,
                   label=rf"$W_2$ = sup = {fmt(w2, 6)}" + (
                       f" at rho = {fmt(at, 4)}" if math.isfinite(at) else " (rho -> inf)"))
        if positive(at):
            ax.plot([at], [w2], "*", ms=14, color=STYLE["violated"], zorder=5)
    log_scale(ax, y=False)
    values = [v for v in [*hi, *(limit or ()), w2] if positive(v)]
    if values and max(values) / min(values) > LOG_Y_RATIO:
        log_scale(ax, x=False)
    elif values and max(values) / min(values) - 1 < FLAT_RELATIVE_SPREAD:
        _flat_y(ax, values)
    ax.set_xlabel(r"$\rho = 1/\epsilon$ (coupling gain, dimensionless)")
    ax.set_ylabel(r"$\rho\,\|T_2^{-1}\|_{H_\infty}$ "
                  r"$=\|(\sigma I - A_\epsilon)^{-1}\|_{H_\infty}$")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    title = f"thm1.W2: W2 = sup over rho >= 1 of rho ||T2^-1||_Hinf - graph {graph}"
    fig.suptitle(title, fontsize=11)
    caption = (f"thm1.W2 on graph {graph}: rho ||T2^-1||_Hinf, T2 = sI - (I kron A - rho L-bar "
               "kron I), at the sampled rho = 1/epsilon (markers; each an H-infinity interval, "
               "the bar from its lower to its upper end), log rho axis, rho dimensionless. "
               "The dashed line is the limit rho -> infinity (epsilon = 0), so the curve "
               "covers every rho >= 1. The dotted red line and the star mark W2, the largest "
               "value found (grid plus golden-section refinement): the paper's "
               "||T2^-1||_Hinf <= W2 / rho holds with this W2. " + (
                   f"The green band is W2's enclosure proved for every rho >= 1 in ball "
                   f"arithmetic (bounded-real certificates on {proved['pieces']} piece(s) of "
                   f"epsilon in [0, 1], each proved at both ends; relative gap "
                   f"{fmt(num(proved['relative_gap']), 2)}). " if proved else
                   "W2 is a sampled sup here, not enclosed (the proof did not go through). ")
               + f"Verdict {claim.get('verdict')}: {first_sentence(claim.get('reason'))}")
    data = {"graph": graph, "rho": rho.tolist(), "lower": lo.tolist(), "upper": hi.tolist(),
            "limit": list(limit) if limit else None, "W2": w2 if marked else None,
            "rho_at_sup": at if math.isfinite(at) else None,
            "W2_proved": [proved["lower"], proved["upper"]] if proved else None}
    freeze_layout(fig)
    return save_figure(fig, outdir, names("thm1.W2", graph), "thm1.W2", title, caption, data)


# ----------------------------------------------------------------------------- delta_max

def _delta_max_points(details):
    pts = []
    raw = details.get("delta_max")
    for k, v in (raw.items() if isinstance(raw, dict) else []):
        try:
            r = float(k)
        except (TypeError, ValueError):
            continue
        d = num(v)
        pts.append((r, d))
    pts.sort()
    return pts


def _explicit_cases(claim):
    """(rho, delta, delta / delta_max) of the cases at an explicit delta (the doc's ratio)."""
    out = []
    for c in claim.get("cases") or []:
        if not isinstance(c, dict) or c.get("delta_how") != "explicit":
            continue
        r, d, q = num(c.get("rho")), num(c.get("delta")), num(c.get("delta_over_delta_max"))
        if positive(r) and positive(d):
            out.append((r, d, q, c.get("origin")))
    return sorted(out)


def delta_max_figure(claim, outdir, names):
    """delta_max against rho (log-log) with the fit and the explicit deltas marked.

    Returns
    -------
    FigureRecord or None
        None when ``details.delta_max`` holds no drawable value.
    """
    details = _details(claim)
    pts = _delta_max_points(details)
    good = [(r, d) for r, d in pts if positive(r) and positive(d)]
    if not good:
        return None
    fig = figure(8.0, 5.4)
    ax = fig.subplots()
    hp = {num(x) for x in details.get("high_precision_rho") or []}
    rho, dmax = np.array([p[0] for p in good]), np.array([p[1] for p in good])
    is_hp = np.array([r in hp for r in rho])
    ax.plot(rho, dmax, "-", color=STYLE["true"], lw=1.2, zorder=2)
    for sel, mk, lab in ((~is_hp, "o", "float64"), (is_hp, "s", "high precision (mpmath)")):
        if sel.any():
            ax.plot(rho[sel], dmax[sel], mk, color=STYLE["true"], ms=STYLE["marker_size"],
                    mfc="white" if mk == "s" else STYLE["true"],
                    label=rf"$\delta_{{max}}(\rho)$, {lab}", zorder=3)
    ax.fill_between(rho, dmax, dmax.max() * 10, color=STYLE["violated"], alpha=0.06, lw=0,
                    label=r"$\delta \geq \delta_{max}$: no $Q_\rho > 0$")
    fit = _draw_delta_fit(ax, details.get("delta_max_fit"), rho)
    explicit = _explicit_cases(claim)
    _mark_explicit(ax, explicit)
    log_scale(ax)
    ax.set_ylim(dmax.min() / 5, dmax.max() * 5)
    ax.set_xlabel(r"$\rho$ (coupling gain, dimensionless)")
    ax.set_ylabel(r"$\delta_{max}(\rho)$ (dimensionless)")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    fig.suptitle("are.Q: the largest delta admitting Q_rho > 0 in the Riccati equation of "
                 "Q_rho, against rho",
                 fontsize=11)
    undrawn = len(pts) - len(good)
    caption = _delta_caption(claim, good, fit, explicit, undrawn)
    data = {"rho": rho.tolist(), "delta_max": dmax.tolist(), "fit": fit,
            "explicit": [{"rho": r, "delta": d, "delta_over_delta_max": q}
                         for r, d, q, _ in explicit], "undrawn": undrawn}
    freeze_layout(fig)
    return save_figure(fig, outdir, names("are.Q", "delta_max"), "are.Q",
                       "are.Q: delta_max against rho", caption, data)


def _draw_delta_fit(ax, fit, rho):
    if not isinstance(fit, dict):
        return None
    c, e = num(fit.get("constant")), num(fit.get("exponent"))
    rr = fit.get("rho_range")
    if not (positive(c) and math.isfinite(e)):
        return None
    r = np.geomspace(rho.min(), rho.max(), 60)
    closed = abs(c / (math.sqrt(2) - 1) - 1) < CLOSED_FORM_RTOL
    span = (f" on rho {fmt(num(rr[0]), 3)}..{fmt(num(rr[1]), 3)}"
            if isinstance(rr, list) and len(rr) == 2 else "")
    ax.plot(r, c * r ** -e, "--", color=STYLE["corrected"], lw=1.3, zorder=1,
            label=rf"fit{span}: ${fmt(c, 5)}\,\rho^{{-{e:.4f}}}$"
                  + (r" ($\approx(\sqrt{2}-1)\,\rho^{-3}$)" if closed and abs(e - 3) < 1e-3
                     else ""))
    return {"constant": c, "exponent": e, "rho_range": rr}


def _mark_explicit(ax, explicit):
    """The explicit deltas (horizontal lines) and their rho (stars), with delta/delta_max."""
    lines = []
    for d in sorted({d for _, d, _, _ in explicit}):
        paper = any(o == "paper" for _, dd, _, o in explicit if dd == d)
        ax.axhline(d, color=STYLE["violated"], ls=":", lw=1.3,
                   label=rf"$\delta$ = {d:g}" + (" (the paper's)" if paper else " (explicit)"))
    for r, d, q, _ in explicit:
        ax.plot([r], [d], "*", color=STYLE["violated"], ms=11, zorder=4)
        ax.axvline(r, color=STYLE["violated"], ls=":", lw=0.6, alpha=0.5)
        if math.isfinite(q):
            lines.append(rf"$\rho$ = {r:g}: $\delta$ = {d:g} is {100 * q:.0f}% of "
                         r"$\delta_{max}$")
    if lines:
        ax.text(0.98, 0.97, "\n".join(lines), transform=ax.transAxes, ha="right", va="top",
                fontsize=8.5, bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})


def _delta_caption(claim, good, fit, explicit, undrawn):
    parts = [f"are.Q: delta_max(rho), the largest delta for which the Riccati equation of Q_rho "
             "has a positive "
             f"definite solution Q_rho (admissible deltas form (0, delta_max)), at "
             f"{len(good)} rho from {fmt(good[0][0], 3)} to {fmt(good[-1][0], 3)}; log-log, rho "
             "and delta dimensionless. Filled circles: float64; open squares: high precision. "
             "Above the curve (shaded) no Q_rho > 0 exists."]
    if fit:
        parts.append(f"Dashed: the fit delta_max ~ {fmt(fit['constant'], 5)} "
                     f"rho^-{fit['exponent']:.4f} from details.delta_max_fit.")
    for r, d, q, _ in explicit:
        if math.isfinite(q):
            parts.append(f"At rho = {r:g} the explicit delta = {d:g} is {100 * q:.1f}% of "
                         "delta_max.")
    if undrawn:
        parts.append(f"{undrawn} rho without a finite positive delta_max are not drawn.")
    parts.append(f"Verdict {claim.get('verdict')}: {first_sentence(claim.get('reason'))}")
    return " ".join(parts)


# ----------------------------------------------------------------------------- H2 vs delta

def _shared_delta_max(recs):
    """The records' delta_max (their ``delta_max`` key, else delta / (delta / delta_max))
    when every record agrees, else None."""
    vals = [num(r.get("delta_max")) for r in recs]
    if not vals or not all(positive(v) for v in vals):
        vals = [num(r.get("delta")) / num(r.get("delta_over_delta_max")) for r in recs
                if positive(num(r.get("delta"))) and positive(num(r.get("delta_over_delta_max")))]
    if not vals or max(vals) > (1 + SAME_DELTA_MAX_RTOL) * min(vals):
        return None
    return float(np.median(vals))


def h2_against_delta_figure(records, outdir, graph, rho, section="design", name=None,
                            paper_mark=True):
    """The H2 norms of Protocol 2 against delta at a fixed rho.

    Parameters
    ----------
    records : list of dict
        Keys ``delta``, ``delta_over_delta_max``, ``h2_xbar``, ``h2_pairwise_max``,
        ``status`` (``"ok"`` for a computed point), as :func:`verify.design.h2_against_delta`
        returns them. Values may be None or the strings "inf"/"nan".
    outdir : path-like
    graph : str
        Graph name (title, file name).
    rho : float
    section : str
        The report section (``"design"`` or ``"thm2.bound_W"``).
    name : str, optional
        File stem (default ``h2-vs-delta-<graph>-rho<rho>``, made file-safe).
    paper_mark : bool
        Mark the paper's delta = 0.0004 (only meaningful on the paper's model).

    Returns
    -------
    FigureRecord or None
        None when no record has a status "ok" and a finite positive norm.
    """
    from verify.report.figures_common import NameRegistry

    recs = [r for r in records or [] if isinstance(r, dict)]
    ok = [r for r in recs if r.get("status") == "ok"]
    dmax = _shared_delta_max(ok)
    use_ratio = dmax is not None
    xkey = "delta_over_delta_max" if use_ratio else "delta"
    series = {}
    for key in ("h2_xbar", "h2_pairwise_max"):
        pts = sorted((num(r.get(xkey)), num(r.get(key))) for r in ok)
        series[key] = [(x, y) for x, y in pts if positive(x) and positive(y)]
    if not any(series.values()):
        return None
    fig = figure(8.0, 5.0)
    ax = fig.subplots()
    labels = {"h2_xbar": r"$\|T_{w\bar{x}}\|_{H_2}$ (stacked $\bar{x}$)",
              "h2_pairwise_max": r"$\max_{i,j}\|T_{w(x_i-x_j)}\|_{H_2}$"}
    for (key, pts), mk in zip(series.items(), ("o-", "s--")):
        if pts:
            ax.plot(*zip(*pts), mk, ms=STYLE["marker_size"], label=labels[key],
                    color=STYLE["true"] if key == "h2_xbar" else STYLE["true_alt"])
    xs = [x for pts in series.values() for x, _ in pts]
    marks = _delta_marks(ax, dmax, use_ratio, min(xs), max(xs), paper_mark)
    ys = [y for pts in series.values() for _, y in pts]
    log_scale(ax, y=max(ys) / min(ys) > LOG_Y_RATIO)  # a linear axis reads better inside a decade
    ax.set_xlabel(r"$\delta/\delta_{max}(\rho)$ (dimensionless, log scale)" if use_ratio else
                  r"$\delta$ (dimensionless, log scale)")
    ax.set_ylabel(r"$H_2$ norm of Protocol 2")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    title = f"H2 norm against delta at rho = {rho:g} - graph {graph}"
    fig.suptitle(title, fontsize=11)
    skipped = len(recs) - len(ok)
    caption = (f"Protocol 2 on graph {graph} at rho = {rho:g} (dimensionless): the H2 norm from "
               "w to the stacked x-bar and the largest pairwise H2 norm against "
               + ("delta / delta_max(rho)" + (f" (delta_max = {fmt(dmax, 4)})" if dmax else "")
                  if use_ratio else "delta")
               + " (log axis). " + " ".join(marks)
               + (f" {skipped} delta(s) gave no value (status not ok) and are not drawn."
                  if skipped else ""))
    data = {"graph": graph, "rho": rho, "x": xkey, "delta_max": dmax,
            **{k: {"x": [p[0] for p in v], "h2": [p[1] for p in v]} for k, v in series.items()}}
    stem = name or NameRegistry()("h2-vs-delta", graph, f"rho{rho:g}")
    freeze_layout(fig)
    return save_figure(fig, outdir, stem, section, title, caption, data)


def _delta_marks(ax, dmax, use_ratio, lo, hi, paper_mark=True):
    out = []
    auto = AUTO_FRACTION if use_ratio else (AUTO_FRACTION * dmax if dmax else None)
    if auto is not None and lo <= auto <= hi:
        ax.axvline(auto, color=STYLE["corrected"], ls="--", lw=1.2,
                   label=r"$\delta$ = auto = $\delta_{max}/2$")
        out.append("Dashed green: delta = auto = delta_max / 2.")
    paper = PAPER_DELTA / dmax if use_ratio else PAPER_DELTA
    if paper_mark and lo <= paper <= hi:
        share = f" ({fmt(100 * PAPER_DELTA / dmax, 2)}% of delta_max)" if dmax else ""
        ax.axvline(paper, color=STYLE["violated"], ls=":", lw=1.3,
                   label=rf"$\delta$ = {PAPER_DELTA:g}, the paper's" + share.replace(
                       "delta_max", r"$\delta_{max}$"))
        out.append(f"Dotted red: the paper's delta = {PAPER_DELTA:g}{share}.")
    return out


# ----------------------------------------------------------------------------- design

_DESIGN_KEYS = (("rho_true", "o", "computed (smallest rho meeting the target)"),
                ("rho_paper", "s", "the paper's bound"),
                ("rho_corrected", "^", "the corrected bound"))


def design_figure(design_results, outdir, name="design-rho"):
    """For each design result, the three rhos (true, paper, corrected) as dots on a log axis.

    Parameters
    ----------
    design_results : list of dict
        Keys ``graph``, ``gamma`` and any of ``rho_true``, ``rho_paper``, ``rho_corrected``
        (optional ``protocol``); values may be None or "inf".
    outdir : path-like
    name : str

    Returns
    -------
    FigureRecord or None
        None when no result has a finite positive rho.
    """
    rows = [r for r in design_results or [] if isinstance(r, dict)]
    rows = [r for r in rows if any(positive(num(r.get(k))) for k, _, _ in _DESIGN_KEYS)]
    if not rows:
        return None
    fig = figure(8.0, 1.6 + 0.45 * len(rows))
    ax = fig.subplots()
    labels = [f"{r.get('graph', '?')}, gamma = {fmt(num(r.get('gamma')), 3)}"
              + (f" ({r['protocol']})" if r.get("protocol") else "") for r in rows]
    y = np.arange(len(rows))
    data, missing = {"labels": labels}, 0
    for (key, mk, lab), colour in zip(_DESIGN_KEYS, (STYLE["true"], STYLE["bound"],
                                                     STYLE["corrected"])):
        vals = np.array([num(r.get(key)) for r in rows])
        good = np.array([positive(v) for v in vals])
        missing += int((~good).sum())
        data[key] = [v if g else None for v, g in zip(vals.tolist(), good)]
        if good.any():
            ax.plot(vals[good], y[good], mk, ms=8, color=colour, mfc="none" if mk != "o" else
                    colour, mew=1.6, label=lab, ls="none")
    for yi, r in zip(y, rows):
        absent = [f"{k.removeprefix('rho_')}: "
                  + ("none" if r.get(k) is None else fmt(num(r.get(k)), 3))
                  for k, _, _ in _DESIGN_KEYS
                  if not positive(num(r.get(k)))]
        if absent:
            ax.annotate("; ".join(absent), (1.0, yi), xycoords=("axes fraction", "data"),
                        xytext=(-4, 0), textcoords="offset points", ha="right", va="center",
                        fontsize=8, color="0.35")
    ax.set_yticks(y, labels)
    ax.invert_yaxis()
    log_scale(ax, y=False)
    ax.set_xlabel(r"$\rho$ (coupling gain, dimensionless)")
    ax.grid(True, axis="x", which="major", alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.25 if len(rows) < 4 else -0.12),
              ncol=3, fontsize=8, frameon=False)
    title = "Design: the rho meeting an H2 target, computed and as the bounds prescribe"
    fig.suptitle(title, fontsize=11)
    caption = ("For each graph and H2 target gamma: the smallest rho whose computed H2 norm "
               "meets the target (filled circle), and the rho the paper's bound (square) and "
               "the corrected bound (triangle) would prescribe; log rho axis (dimensionless)."
               + (f" {missing} value(s) missing or infinite are not drawn." if missing else ""))
    freeze_layout(fig)
    return save_figure(fig, outdir, name, "design", title, caption, data)
