"""``verify simulate``: the Figures 2-3 panels for the user's own model and graphs.

For each graph of the selection with N <= 30 and a directed spanning tree, Protocol 2 in
closed loop (``verify.report.figures_paper``, the SDE discretized exactly by Van Loan's
block exponential, as for the paper's figures): the agents' states merging without
disturbance, the synchronization error decaying, the pair with the largest pairwise H2 norm
under unit white noise, and the running RMS of ||x-bar|| against the H2 norm. At the
selection's rho (at most three: the smallest, the middle and the largest) and delta (as
given, or delta_max(rho) / 2 for "auto"); on the paper's model, the paper's cases.

The folder written holds the figures (PNG, SVG), ``simulate.json`` (every figure's data:
seeds, horizons, RMS and H2 values) and ``simulate.md`` (titles and captions). It is staged
beside its place and renamed into it, like a report folder.
"""

from dataclasses import dataclass, field
from pathlib import Path

from verify.claims.workspace import Workspace

__all__ = ["SimulationResult", "simulate"]


@dataclass
class SimulationResult:
    """What ``simulate`` wrote: the folder, one record per figure, and the graphs skipped."""

    out: Path
    figures: list
    skipped: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def __str__(self):
        lines = [f"{len(self.figures)} figure(s) in {self.out}"]
        for rec in self.figures:
            lines.append(f"  {rec.files['png'].name}: {rec.title}")
            for row in rec.data.get("noise", []):
                lines.append(f"    rho = {row['rho']:g}, delta = {row['delta']:.4g}: RMS of "
                             f"||x-bar|| {row['rms_xbar']:.4g} vs H2 {row['h2_xbar']:.4g}")
        lines += [f"  skipped {name}: {why}" for name, why in self.skipped]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _skipped(ws, figures, cases):
    from proofs.conditions import no_spanning_tree_consequence
    from verify.numerics.conditions import is_hurwitz, spanning_tree
    from verify.report.figures_paper import FIGURE_MAX_N, example_name

    drawn = {rec.name for rec in figures}
    out = []
    for g in ws.graphs:
        if example_name(g) in drawn:
            continue
        if not cases:
            why = "no rho of the selection admits a Q_rho (no case to simulate)"
        elif g.N > FIGURE_MAX_N:
            why = f"N = {g.N} > {FIGURE_MAX_N} (the panels draw every agent)"
        elif spanning_tree(g).holds is False:
            why = ("no directed spanning tree: "
                   + no_spanning_tree_consequence(is_hurwitz(ws.model.A, ws.tol)))
        else:
            why = "a loop could not be built or its norms not certified (see verify run)"
        out.append((g.name, why))
    return out


def simulate(sel, out):
    """Simulate Protocol 2 on the selection's model and graphs; write the folder ``out``.

    Parameters
    ----------
    sel : Selection
    out : path-like
        The folder: new, empty, or one verify wrote before (replaced as a whole).

    Returns
    -------
    SimulationResult

    Raises
    ------
    InputError
        ``out`` cannot be written (checked before any work).
    """
    from verify.report import to_json
    from verify.report.figures_paper import example_cases, paper_figures
    from verify.report.report_folder import check_report_dir, staged, swap_folder

    check_report_dir(out)
    ws = Workspace(sel)
    with staged(out) as stage:
        figures = paper_figures(ws, stage, seed=sel.seed)
        cases = example_cases(ws)       # the cases paper_figures drew
        skipped = _skipped(ws, figures, cases)
        notes = _notes(ws, cases)
        (stage / "simulate.json").write_text(to_json({
            "schema": "verify.simulate/1", "model": ws.model.name,
            "figures": [{"name": r.name, "title": r.title, "caption": r.caption,
                         "files": {k: p.name for k, p in r.files.items()},
                         "data": r.data} for r in figures],
            "skipped": [{"graph": g, "reason": why} for g, why in skipped],
            "notes": notes}), encoding="utf-8")
        (stage / "simulate.md").write_text(_markdown(ws, figures, skipped), encoding="utf-8")
        target = swap_folder(stage, out, "verify simulate")
    for rec in figures:
        rec.files.update({k: target / p.name for k, p in rec.files.items()})
    return SimulationResult(target, figures, skipped, notes)


def _notes(ws, cases):
    """What the selection asked for and the panels do not draw: rho without a Q_rho at the
    delta asked for, and rho beyond the three drawn."""
    from verify.report.figures_paper import admitted_cases, paper_example

    if paper_example(ws):
        return []
    asked = sorted({c.rho for c in ws.selection.cases if c.origin == "user"})
    admitted = {r for r, _ in admitted_cases(ws)}
    drawn = sorted({r for r, _ in cases})
    notes = []
    no_q = [r for r in asked if r not in admitted]
    if no_q:
        notes.append(f"no Q_rho at rho = {_listed(no_q)} (at the delta asked for, or auto): "
                     "nothing to simulate there (verify run says why)")
    beyond = [r for r in asked if r in admitted and r not in drawn]
    if beyond:
        notes.append(f"at most three rho are drawn (the smallest, the middle, the largest, of "
                     f"those with a Q_rho): {_listed(drawn)}; not drawn: {_listed(beyond)}")
    return notes


def _listed(values):
    return ", ".join(f"{v:g}" for v in values)


def _markdown(ws, figures, skipped):
    lines = [f"# Protocol 2 simulated on model {ws.model.name}", ""]
    for rec in figures:
        lines += [f"## {rec.title}", "", f"![{rec.name}]({rec.files['png'].name})", "",
                  rec.caption, ""]
    for name, why in skipped:
        lines += [f"- graph {name} not simulated: {why}"]
    return "\n".join(lines) + "\n"
