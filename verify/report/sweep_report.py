"""What a sweep shows: a summary table per family and N, and the H2 norm against N and rho.

Everything is read back from the sweep's SQLite rows (``verify.sweep``), so a summary can be
made of a sweep that is still running or was interrupted: it shows what is done.
"""

from collections import defaultdict

import numpy as np

from verify.report.figure_files import new_figure, save_figure
from verify.report.report_doc import HYPOTHESIS_FAILS, hypothesis_failed

__all__ = ["summary_rows", "summary_table", "failed_rows", "h2_figures", "write_sweep_dir",
           "markdown"]

NORM_ROWS = ("norms.h2_xbar.full", "norms.h2_xbar.partial")
#: The row holding whether the model's A is Hurwitz (verdict yes, no or unknown): what a
#: graph without a spanning tree means for the agents depends on it.
HURWITZ_ROW = "model.a_hurwitz"
#: What the summary's "synchronizes" column says, for the legend under it.
SYNCHRONIZES_LEGEND = (
    "synchronizes: yes, every *.sync claim holds; no, one is violated, or the graph has no "
    "spanning tree and A is not Hurwitz; 'no H2 (A Hurwitz)', no spanning tree but A Hurwitz: "
    "without disturbance the states may still tend to 0, but rho does not attenuate the "
    "disturbance between parts that hear nobody outside; 'no?', no spanning tree and A not "
    "known to be Hurwitz; ?, not decided (a *.sync claim inconclusive or not run: see the "
    "verdicts)")
#: One color per family in every panel; the marker tells the other parameter (rho or N).
FAMILY_COLORS = {"path": "C0", "ring": "C1", "star": "C2", "complete": "C3", "random": "C4",
                 "nospan": "C5"}
MARKERS = ("o", "s", "^", "D", "v", "P")


def _shown(verdict, claim):
    """A hypothesis that fails is not_applicable in the results; the summary says so in the
    words every report uses (``report_doc.HYPOTHESIS_FAILS``)."""
    return HYPOTHESIS_FAILS if hypothesis_failed(claim, verdict) else verdict


def _synchronizes(verdicts, hurwitz=()):
    """yes when every *.sync claim holds, no when one is violated or the spanning tree fails
    (A not Hurwitz: ``hurwitz``, the verdicts of the HURWITZ_ROW, says), ? otherwise (or when
    no sync claim ran). See SYNCHRONIZES_LEGEND."""
    sync = {c: v for c, v in verdicts.items() if c.endswith(".sync")}
    if HYPOTHESIS_FAILS in verdicts.get("cond.spanning_tree", {}):
        if set(hurwitz) == {"yes"}:
            return "no H2 (A Hurwitz)"
        return "no (no spanning tree)" if set(hurwitz) == {"no"} else "no? (no spanning tree)"
    if any("violated" in v for v in sync.values()):
        return "no"
    if sync and all(set(v) == {"holds"} for v in sync.values()):
        return "yes"
    return "?"


def summary_rows(rows, patterns=None):
    """One row per (family, N): tasks, the verdict counts of the claims matching
    ``patterns`` (all when None; the file keeps every claim run, dependencies included),
    whether it synchronizes, the H2 ranges."""
    from verify.claims import matches

    wanted = [p.strip() for p in patterns.split(",") if p.strip()] if patterns else None
    groups = defaultdict(list)
    for r in rows:
        groups[(r["family"], r["N"])].append(r)
    out = []
    for (family, N), rs in sorted(groups.items()):
        verdicts = defaultdict(lambda: defaultdict(int))
        h2 = defaultdict(list)
        hurwitz = set()
        for r in rs:
            if r["claim"] == HURWITZ_ROW:
                hurwitz.add(r["verdict"])
                continue
            if r["claim"] in NORM_ROWS:
                if r["verdict"] == "ok" and r["lhs"] is not None:
                    h2[r["claim"].rsplit(".", 1)[1]].append(r["lhs"])
                else:
                    verdicts[r["claim"]][r["verdict"]] += 1
                continue
            if wanted is None or any(matches(r["claim"], p) for p in wanted):
                verdicts[r["claim"]][_shown(r["verdict"], r["claim"])] += 1
        tasks = len({(r["seed"], r["rho"]) for r in rs})
        verdicts = {c: dict(v) for c, v in sorted(verdicts.items())}
        out.append({"family": family, "N": N, "tasks": tasks, "verdicts": verdicts,
                    "synchronizes": _synchronizes(verdicts, hurwitz),
                    "h2_full": _range(h2["full"]), "h2_partial": _range(h2["partial"])})
    return out


def _range(values):
    return [float(min(values)), float(max(values))] if values else None


def _fmt_range(r):
    if r is None:
        return "-"
    return f"{r[0]:.4g}" if r[0] == r[1] else f"{r[0]:.4g}..{r[1]:.4g}"


def _fmt_verdicts(v):
    return "; ".join(f"{claim} " + ", ".join(f"{n} {verdict}" for verdict, n in
                                               sorted(counts.items()))
                     for claim, counts in v.items())


def summary_table(rows, patterns=None):
    """The summary as text lines (the command's output)."""
    lines = [f"{'family':<9} {'N':>6} {'tasks':>5}  {'synchronizes':<21} {'H2 full':>19}  "
             f"{'H2 partial':>19}  verdicts"]
    for s in summary_rows(rows, patterns):
        lines.append(f"{s['family']:<9} {s['N']:>6} {s['tasks']:>5}  {s['synchronizes']:<21} "
                     f"{_fmt_range(s['h2_full']):>19}  {_fmt_range(s['h2_partial']):>19}  "
                     f"{_fmt_verdicts(s['verdicts'])}")
    return lines + [SYNCHRONIZES_LEGEND]


def h2_figures(rows, outdir):
    """H2 against N (one line per family and rho) and against rho (per family and N), for
    both protocols; seeds are drawn as their range (the line is the median). Returns the
    FigureRecords (none when the sweep has no H2 value yet)."""
    records = []
    for x_name in ("N", "rho"):
        fig = new_figure(11.0, 4.5)
        axes = fig.subplots(1, 2)
        drawn = False
        for ax, protocol in zip(axes, ("full", "partial")):
            lines = _lines(rows, protocol, x_name)
            params = sorted({label.split(", ")[1] for label, _ in lines})
            for label, pts in lines:
                xs = sorted(pts)
                mid = [float(np.median(pts[x])) for x in xs]
                family, param = label.split(", ")
                line, = ax.plot(xs, mid, label=label, color=FAMILY_COLORS.get(family),
                                marker=MARKERS[params.index(param) % len(MARKERS)])
                lo = [min(pts[x]) for x in xs]
                hi = [max(pts[x]) for x in xs]
                if any(a != b for a, b in zip(lo, hi)):
                    ax.fill_between(xs, lo, hi, alpha=0.2, color=line.get_color())
                drawn = True
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(x_name if x_name == "N" else "rho")
            ax.set_ylabel("H2 norm of T (w to x-bar)")
            ax.set_title(f"Protocol {'1 (full state)' if protocol == 'full' else '2 (partial)'}")
            ax.grid(True, which="both", alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        if drawn:  # (a Figure not drawn on is simply dropped: it is not registered anywhere)
            records.append(save_figure(
                fig, outdir, f"sweep_h2_vs_{x_name}", "sweep",
                f"H2 norm of the sync error against {x_name}",
                f"||T_(w x-bar)||_H2 against {x_name} for every family of the sweep, both "
                "protocols (median over seeds, shaded: their range); values from the "
                "certified-Hurwitz Gramian, dense for N <= 30, structured above."))
    return records


def failed_rows(rows):
    """Lines naming every row that failed (a norm not computed, a claim internal error), with
    its reason: a sweep's numbers are only as good as what it says about the ones missing."""
    out = []
    for r in rows:
        if r["verdict"] == "failed" or str(r.get("reason") or "").startswith("internal error"):
            out.append(f"{r['family']}:{r['N']}" + (f":{r['seed']}" if r["seed"] is not None
                                                     else "")
                       + f" rho={r['rho']:g} {r['claim']}: {r['reason']}")
    return out


def _lines(rows, protocol, x_name):
    """[(label, {x: [values]})] for one panel."""
    out = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r["claim"] != f"norms.h2_xbar.{protocol}" or r["verdict"] != "ok":
            continue
        if x_name == "N":
            out[f"{r['family']}, rho={r['rho']:g}"][r["N"]].append(r["lhs"])
        else:
            out[f"{r['family']}, N={r['N']}"][r["rho"]].append(r["lhs"])
    return [(k, v) for k, v in sorted(out.items()) if v]


def markdown(rows, tasks, figures, patterns=None):
    """sweep.md: the summary, the failed tasks, the figures."""
    lines = ["# Sweep", "", f"{len(tasks)} task(s), {len(rows)} row(s).", "", "```"]
    lines += summary_table(rows, patterns) + ["```", ""]
    missing = failed_rows(rows)
    if missing:
        lines += ["## Rows that failed", ""] + [f"- {m}" for m in missing] + [""]
    failed = [t for t in tasks if t["status"] != "done"]
    if failed:
        lines += ["## Tasks that failed", ""]
        lines += [f"- `{t['task']}`: {t['reason']}" for t in failed] + [""]
    for f in figures:
        lines += [f"## {f.title}", "", f"![{f.title}](figures/{f.name}.png)", "", f.caption, ""]
    return "\n".join(lines)


def write_sweep_dir(path, rows, tasks, patterns=None):
    """Write sweep.md, sweep.json and the figures into a new folder swapped in at ``path``."""
    from verify.report import to_json
    from verify.report.report_folder import staged, swap_folder

    with staged(path) as stage:
        figdir = stage / "figures"
        figdir.mkdir()
        figures = h2_figures(rows, figdir)
        (stage / "sweep.md").write_text(markdown(rows, tasks, figures, patterns),
                                        encoding="utf-8")
        (stage / "sweep.json").write_text(to_json({"schema": "verify.sweep/1", "tasks": tasks,
                                                   "rows": rows,
                                                   "summary": summary_rows(rows, patterns)}),
                                          encoding="utf-8")
        return swap_folder(stage, path, "verify sweep")

