"""What every figure of a report shares: the Agg backend, the record that describes a figure,
and writing it as PNG and SVG through temporary files renamed into place.

A figure module builds a matplotlib ``Figure`` and calls :func:`save_figure`, which returns a
:class:`FigureRecord` that the report writers (Markdown, HTML, LaTeX) read: where the files
are, which section of the report the figure belongs to (a claim id such as ``thm1.bound_M``, or
``example`` for the paper's Figures 2 and 3), its title and a caption that says what it shows.
"""

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

from verify.report import replace_atomically
from verify.claims.paper_names import readable

matplotlib.use("Agg")  # figures are files: never ask for a display

__all__ = ["FigureRecord", "save_figure", "FORMATS", "new_figure"]

#: The formats every figure is written in (PNG for the HTML and Markdown, SVG for print).
FORMATS = ("png", "svg")
#: Resolution of the PNG files (readable on a phone, sharp in print).
PNG_DPI = 150


@dataclass
class FigureRecord:
    """One figure of a report.

    Attributes
    ----------
    name : str
        File stem, unique in the report (``bound_M-paper-N3``); the files are
        ``figures/<name>.png`` and ``figures/<name>.svg``.
    section : str
        Where the report shows it: a claim id (``thm1.bound_M``) or a topic (``example``).
    title : str
        One line.
    caption : str
        What the figure shows and how to read it (axes, marks, what decides the claim).
    files : dict
        Format -> path of the written file.
    data : dict
        The numbers drawn (so a reader can check the picture against the results).
    """

    name: str
    section: str
    title: str
    caption: str
    files: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)

    def to_dict(self):
        return {"name": self.name, "section": self.section, "title": self.title,
                "caption": self.caption,
                "files": {k: str(v) for k, v in self.files.items()}}


def new_figure(width=7.0, height=4.5, **kwargs):
    """A matplotlib Figure not registered with pyplot (no global state, no leaks in loops)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained", **kwargs)


def save_figure(fig, outdir, name, section, title, caption, data=None):
    """Write ``fig`` as ``outdir/<name>.png`` and ``.svg`` (each to a temporary name in the same
    folder, then renamed, so a reader never sees half a file) and describe it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    outdir : path-like
        The figures folder (created if missing).
    name, section, title, caption : str
        See :class:`FigureRecord`.
    data : dict, optional
        The numbers drawn.

    Returns
    -------
    FigureRecord
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    _name_the_labels(fig)
    title, caption = readable(title, short=True), readable(caption)
    files = {}
    for fmt in FORMATS:
        target = outdir / f"{name}.{fmt}"
        replace_atomically(target, lambda tmp, fmt=fmt: fig.savefig(
            tmp, format=fmt, dpi=PNG_DPI, metadata=_metadata(fmt)))
        files[fmt] = target
    return FigureRecord(name, section, title, caption, files, dict(data or {}))


def _name_the_labels(fig):
    """Every text drawn in ``fig`` (titles, axis labels, legends, notes) with the paper's
    labels and citation keys as names, as the report's prose has them: many are built from
    a claim's reference (``Theorem 1 (mainthm2)``)."""
    from matplotlib.text import Text

    for text in fig.findobj(Text):
        shown = text.get_text()
        named = readable(shown, short=True)  # a figure has less room than the prose
        if named != shown:
            text.set_text(named)


def _metadata(fmt):
    # No creation dates in the files: the same run gives the same bytes (SVG) where it can.
    if fmt == "svg":
        return {"Date": None}
    if fmt == "png":
        return {"Software": None}
    return None
