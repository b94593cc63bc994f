"""The report's figures drawn from a results document (``verify.results/1``).

:func:`bound_figures` draws, from the document alone (no computation):

- per bound claim (``thm1.h2_T3_PiBX``, ``thm1.h2_T3_B``, ``thm1.bound_M``, ``thm2.tweinf``,
  ``thm2.bound_W``) and graph, the true norm and the paper's bound against rho
  (:mod:`verify.report.figures_bounds`);
- per graph, rho ||T2^-1||_Hinf against rho with W2 marked (``thm1.W2``);
- delta_max against rho with its fit and the explicit deltas (``are.Q``)
  (:mod:`verify.report.figures_misc`).

:func:`h2_against_delta_figure` and :func:`design_figure` draw what
:mod:`verify.design` computes. Each returns :class:`verify.report.figure_files.FigureRecord`
objects (PNG and SVG written, ``data`` holding the numbers drawn).

A document missing a claim, a claim without cases, a case with a null or non-finite value:
what cannot be drawn is skipped (fewer records, a caption that says so); nothing drawn is a
number the document does not hold, except the fitted lines the document's own fits define.

Examples
--------
>>> from verify import figures                                        # doctest: +SKIP
>>> records = figures.bound_figures(json.load(open("doc.json")), "out/figures")
>>> [r.name for r in records][:2]
['thm1.h2_T3_PiBX-paper-N3', 'thm1.h2_T3_PiBX-paper-N20']
"""

from verify.report.figures_bounds import SPECS, claim_figures
from verify.report.figures_common import NameRegistry, claims_by_id
from verify.report.figures_misc import (delta_max_figure, design_figure, h2_against_delta_figure,
                                 w2_figures)

__all__ = ["bound_figures", "h2_against_delta_figure", "design_figure", "BOUND_CLAIMS"]

#: The claims drawn as bound against rho, in report order.
BOUND_CLAIMS = tuple(spec.claim for spec in SPECS)


def bound_figures(doc, outdir):
    """Every figure a results document supports.

    Parameters
    ----------
    doc : dict
        A ``verify.results/1`` document (as ``verify run --json`` writes it, or
        ``RunResult.to_dict()``).
    outdir : path-like
        The figures folder (created if missing).

    Returns
    -------
    list of FigureRecord
        In report order: the bound claims (one per claim and graph), thm1.W2 (one per
        graph), are.Q (one). Claims absent from ``doc`` or with nothing drawable give none.

    Raises
    ------
    InputError
        ``doc`` is not a mapping.
    """
    claims = claims_by_id(doc)
    names = NameRegistry()
    records = []
    for spec in SPECS:
        if spec.claim in claims:
            records += claim_figures(claims[spec.claim], spec, outdir, names)
    if "thm1.W2" in claims:
        records += w2_figures(claims["thm1.W2"], outdir, names)
    if "are.Q" in claims:
        rec = delta_max_figure(claims["are.Q"], outdir, names)
        records += [rec] if rec is not None else []
    return records
