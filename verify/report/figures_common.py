"""What the figure modules share: reading numbers out of a results document, file names,
styles and the small drawing helpers.

A results document (``verify.results/1``) writes non-finite numbers as strings (``"inf"``,
``"-inf"``, ``"nan"``) and NaN sides of a case as ``null`` (see :func:`verify.report.to_json`).
Everything here reads a value with :func:`num`, which maps those to ``float`` and anything
that is not a number to NaN, so a figure never draws a number the document does not hold: a
NaN or non-positive value on a log axis is left out (and the caption says how many were).
"""

import math
import re
from collections.abc import Mapping

import numpy as np
from matplotlib.ticker import LogFormatter

from verify.core.errors import InputError
from verify.report.figure_files import PNG_DPI, new_figure

__all__ = ["figure", "freeze_layout", "log_scale", "num", "positive", "claims_by_id",
           "NameRegistry", "safe_name", "fmt", "STYLE", "rate_label", "math_number",
           "marker_decades", "enclosure_note", "first_sentence"]

#: Colours and line styles every figure uses for the same thing.
STYLE = {
    "true": "#1f5fa8",        # the computed (true) quantity
    "true_alt": "#6a3d9a",    # a second series of the true quantity (another delta)
    "bound": "#222222",       # the paper's bound
    "corrected": "#1a7f37",   # the corrected bound
    "violated": "#cf222e",    # where the paper's bound fails
    "inconclusive": "#9a6700",
    "marker_size": 5.0,       # points (matplotlib markersize)
}

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def figure(width, height):
    """A new figure at the PNG resolution: the layout pass and the PNG then share
    matplotlib's text-metrics cache (mathtext is parsed once per resolution)."""
    return new_figure(width, height, dpi=PNG_DPI)


def freeze_layout(fig):
    """Run the constrained layout once and keep it: saving PNG and SVG then reuses the axes
    positions instead of laying the figure out again for each file."""
    fig.draw_without_rendering()
    fig.set_layout_engine("none")


#: Ticks between decades in this range are labelled as plain numbers (4, 0.6), outside it as
#: 4\u00d710\u2075.
PLAIN_TICK_RANGE = (1e-3, 1e4)

_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076"
                                             "\u2077\u2078\u2079")


class _UnicodeLogFormatter(LogFormatter):
    """Log-axis tick labels as plain text with Unicode superscripts (10\u2075, 2\u00d710\u00b9):
    they read like matplotlib's mathtext labels but need no mathtext parse, which is most of
    the drawing time of a figure with many log axes."""

    def _num_to_string(self, x, vmin, vmax):
        exponent = math.floor(math.log10(x) + 1e-9)
        coeff = x / 10.0 ** exponent
        power = "10" + str(exponent).translate(_SUPERSCRIPT)
        if abs(coeff - 1) < 1e-9:
            return power
        if PLAIN_TICK_RANGE[0] <= x < PLAIN_TICK_RANGE[1] or abs(coeff - round(coeff)) > 1e-6:
            return f"{x:g}"
        return f"{round(coeff)}\u00d7{power}"


def log_scale(ax, x=True, y=True):
    """Logarithmic axes with :class:`_UnicodeLogFormatter` labels."""
    for on, axis, setter in ((x, ax.xaxis, ax.set_xscale), (y, ax.yaxis, ax.set_yscale)):
        if on:
            setter("log")
            axis.set_major_formatter(_UnicodeLogFormatter(labelOnlyBase=False))
            axis.set_minor_formatter(_UnicodeLogFormatter(labelOnlyBase=False))


def num(x):
    """A document value as a float.

    Parameters
    ----------
    x : object
        A number, ``None``, or one of the strings ``"inf"``, ``"-inf"``, ``"nan"``.

    Returns
    -------
    float
        ``x`` as a float; ``inf``/``-inf`` for the strings; NaN for ``None``, ``"nan"``,
        booleans and anything else (never a guessed number).
    """
    if x is None or isinstance(x, bool):
        return math.nan
    if isinstance(x, (int, float, np.integer, np.floating)):
        return float(x)
    if isinstance(x, str):
        s = x.strip().lower()
        if s in ("inf", "+inf"):
            return math.inf
        if s == "-inf":
            return -math.inf
    return math.nan


def positive(x):
    """True when ``x`` (already a float) can be drawn on a log axis: finite and > 0."""
    return math.isfinite(x) and x > 0


def claims_by_id(doc):
    """The claims of a results document by id (the first of a repeated id).

    Raises
    ------
    InputError
        ``doc`` is not a mapping (not a results document).
    """
    if not isinstance(doc, Mapping):
        raise InputError("results", f"expected a verify.results/1 document (a dict), got "
                                    f"{type(doc).__name__}")
    out = {}
    claims = doc.get("claims")
    for c in claims if isinstance(claims, list) else []:
        if isinstance(c, Mapping) and isinstance(c.get("id"), str):
            out.setdefault(c["id"], c)
    return out


def safe_name(text):
    """``text`` with every run of characters other than letters, digits, ``.``, ``_`` and
    ``-`` replaced by ``_`` (a graph named ``my graph/2`` gives ``my_graph_2``)."""
    out = _UNSAFE.sub("_", str(text)).strip("._")
    return out or "unnamed"


class NameRegistry:
    """Hands out file stems unique within one report (``-2``, ``-3`` appended on a clash,
    e.g. two graphs whose names differ only in characters :func:`safe_name` replaces)."""

    def __init__(self):
        self._used = set()

    def __call__(self, *parts):
        base = "-".join(safe_name(p) for p in parts)
        name, k = base, 2
        while name.lower() in self._used:  # case-insensitive file systems
            name, k = f"{base}-{k}", k + 1
        self._used.add(name.lower())
        return name


def fmt(x, digits=4):
    """A float for a label: ``3.36e+03`` style, ``inf``/``nan`` spelled out."""
    if x is None or not isinstance(x, (int, float)) or math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def math_number(x, digits=4):
    """A float in mathtext: ``0.9102``, ``1.541\\times10^{4}``."""
    if not math.isfinite(x):
        return r"\infty" if x > 0 else (r"-\infty" if x < 0 else "nan")
    if x == 0 or 1e-3 <= abs(x) < 1e4:
        return f"{x:.{digits}g}"
    e = math.floor(math.log10(abs(x)))
    return rf"{x / 10 ** e:.{digits}g}\times10^{{{e}}}"


def rate_label(coefficient, exponent):
    """``c rho^-a`` in mathtext (an integer exponent, as the paper's bounds have, without
    decimals; a fitted one to three decimals)."""
    a = f"{exponent:g}" if float(exponent).is_integer() else f"{exponent:.3f}"
    return rf"${math_number(coefficient)}\,\rho^{{-{a}}}$"


def marker_decades(ax, fig, marker_pt=None):
    """How many decades of the (log) y axis one marker covers, from the drawn axis height:
    an interval narrower than this is hidden under its marker."""
    marker_pt = STYLE["marker_size"] if marker_pt is None else marker_pt
    lo, hi = ax.get_ylim()
    if not (lo > 0 and hi > lo):
        return math.nan
    height_pt = ax.get_position().height * fig.get_figheight() * 72.0
    return math.log10(hi / lo) * marker_pt / height_pt


def enclosure_note(widths_decades, visible_decades):
    """The caption's sentence on the error bars, from their widths in decades (log10 hi/lo)
    and what a marker covers."""
    w = [x for x in widths_decades if math.isfinite(x)]
    if not w:
        return "The cases carry no enclosures."
    largest_rel = 10 ** max(w) - 1
    if math.isfinite(visible_decades) and max(w) < visible_decades:
        return (f"Error bars (the enclosures of the computed values) are drawn but smaller "
                f"than the markers: the widest is {fmt(largest_rel, 2)} relative.")
    return (f"Error bars are the enclosures of the computed values (the widest "
            f"{fmt(largest_rel, 2)} relative).")


def first_sentence(text, limit=240):
    """The first sentence of a reason (cut at ``limit`` characters)."""
    text = " ".join(str(text or "").split())
    cut = text.find(". ")
    text = text if cut < 0 else text[:cut + 1]
    return text if len(text) <= limit else text[:limit - 3] + "..."
