"""The report's *Inputs* section: the model's matrices and every graph's edges, as recorded
in ``results.json`` (``inputs``), and a drawing of each graph with N <= ``DRAW_MAX_N``.

A reader of a report must be able to see what was verified without opening the JSON: the
matrices are printed with every digit float64 needs to round-trip (``repr``), the edges as
``i <- j (w)`` (agent i hears agent j with weight w), at most ``EDGES_SHOWN`` per graph in
the page (the rest are in ``results.json``, and the section says how many).
"""

import numpy as np

__all__ = ["graph_figures", "inputs_markdown", "inputs_html", "DRAW_MAX_N", "EDGES_SHOWN",
           "SECTION"]

DRAW_MAX_N = 50
#: Weights other than 1 are written on the edges up to this many nodes.
WEIGHTS_MAX_N = 20
#: At most this many node labels (a networkx graph's) are listed beside agent numbers.
LABELS_SHOWN = 50
EDGES_SHOWN = 400
SECTION = "inputs"


def _matrix_text(rows):
    """One line per row, entries as Python prints them (exact round-trip)."""
    return "\n".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in rows)


def _matrices(model):
    out = []
    for key in ("A", "B", "C", "E"):
        rows = model.get(key)
        if rows is not None:
            shape = f"{len(rows)} x {len(rows[0]) if rows else 0}"
            out.append((key, shape, _matrix_text(rows)))
    return out


def _edges(graph):
    edges = graph.get("edges", [])
    shown = edges[:EDGES_SHOWN]
    text = ", ".join(f"{i} <- {j}" + (f" ({w:g})" if w != 1 else "") for i, j, w in shown)
    rest = len(edges) - len(shown)
    return text, rest


def _graph_line(g):
    labels = g.get("labels")
    named = ""
    if labels:
        shown = ", ".join(f"{k} = {x}" for k, x in enumerate(labels[:LABELS_SHOWN], 1))
        more = f", ... ({len(labels) - LABELS_SHOWN} more)" if len(labels) > LABELS_SHOWN else ""
        named = f"; the agents are the graph's nodes {shown}{more}"
    return (f"graph {g.get('name')}: N = {g.get('N')}, {len(g.get('edges', []))} edge(s) "
            f"(i <- j: agent i hears agent j; a weight other than 1 in parentheses{named})")


def inputs_markdown(doc, figures=(), figure_prefix="figures"):
    """The section as Markdown lines."""
    i = doc.get("inputs", {})
    model = i.get("model", {})
    out = ["## Inputs", "", f"Model {model.get('name')}: x' = A x + B u + E w, y = C x.", ""]
    for key, shape, text in _matrices(model):
        out += [f"{key} ({shape}):", "", "```", text, "```", ""]
    drawn = {f.data.get("graph"): f for f in figures if f.section == SECTION}
    for g in i.get("graphs", []):
        text, rest = _edges(g)
        out += [_graph_line(g) + ":", "", text + (f", ... and {rest} more (all in "
                                                 "results.json)" if rest else ""), ""]
        f = drawn.get(g.get("name"))
        if f is not None:
            out += [f"![{f.title}]({figure_prefix}/{f.name}.png)", "", f"*{f.title}.*", ""]
    return out


def inputs_html(doc, figures=(), figure_html=None):
    """The section as HTML (``figure_html(record)`` renders a drawing)."""
    from html import escape

    i = doc.get("inputs", {})
    model = i.get("model", {})
    parts = ['<h2 id="inputs">Inputs</h2>',
             f"<p>Model <b>{escape(str(model.get('name')))}</b>: x' = A x + B u + E w, "
             "y = C x.</p>", '<div class="matrices">']
    for key, shape, text in _matrices(model):
        parts.append(f"<figure><figcaption>{key} ({shape})</figcaption>"
                     f"<pre>{escape(text)}</pre></figure>")
    parts.append("</div>")
    drawn = {f.data.get("graph"): f for f in figures if f.section == SECTION}
    for g in i.get("graphs", []):
        text, rest = _edges(g)
        more = f", ... and {rest} more (all in results.json)" if rest else ""
        parts.append(f"<details{' open' if len(g.get('edges', [])) <= 60 else ''}>"
                     f"<summary>{escape(_graph_line(g))}</summary>"
                     f"<p class=\"edges\">{escape(text + more)}</p></details>")
        f = drawn.get(g.get("name"))
        if f is not None and figure_html is not None:
            parts.append(figure_html(f))
    return "\n".join(parts)


def graph_figures(doc, outdir):
    """A drawing of every graph of the selection with N <= DRAW_MAX_N (nodes on a circle,
    an arrow j -> i for each a_ij > 0: the direction information flows).

    Returns
    -------
    list of FigureRecord (section ``"inputs"``)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from verify.report.figure_files import save_figure
    from verify.report.figures_paper import _safe_name

    out = []
    for k, g in enumerate(doc.get("inputs", {}).get("graphs", [])):
        N = int(g.get("N", 0))
        if not 1 < N <= DRAW_MAX_N:
            continue
        angle = np.pi / 2 - 2 * np.pi * np.arange(N) / N
        xy = np.column_stack([np.cos(angle), np.sin(angle)])
        fig, ax = plt.subplots(figsize=(4.2, 4.2))
        edges = g.get("edges", [])
        # weights written on the edges where they differ from 1 and there is room
        weighted = N <= WEIGHTS_MAX_N and any(w != 1 for *_, w in edges)
        for i, j, w in edges:
            ax.annotate("", xy=xy[i - 1], xytext=xy[j - 1],
                        arrowprops={"arrowstyle": "-|>", "color": "0.35", "lw": 0.9,
                                    "shrinkA": 9, "shrinkB": 9})
            if weighted:
                # at a third of the way from the head: the two edges of a pair i <-> j
                # keep their labels apart
                x, y = xy[i - 1] + (xy[j - 1] - xy[i - 1]) / 3
                ax.text(x, y, f"{w:g}", fontsize=7, color="#8c2d04", ha="center",
                        va="center", bbox={"boxstyle": "round,pad=0.1", "fc": "white",
                                           "ec": "none", "alpha": 0.8}, zorder=5)
        ax.scatter(xy[:, 0], xy[:, 1], s=260 if N <= 20 else 120, color="#dbe9f6",
                   edgecolor="#1f4e79", zorder=3)
        for n in range(N):
            ax.text(*xy[n], str(n + 1), ha="center", va="center", fontsize=8 if N <= 20
                    else 6, zorder=4)
        ax.set_aspect("equal")
        ax.axis("off")
        title = f"Graph {g.get('name')} (N = {N})"
        fig.tight_layout()
        out.append(save_figure(fig, outdir, f"graph-{k + 1}-{_safe_name(str(g.get('name')))}",
                               SECTION, title, f"{title}: an arrow j -> i for each edge "
                               "(agent i hears agent j)" + (", its weight a_ij written near "
                                                            "its head" if weighted else "")
                               + ".", {"graph": g.get("name"), "weights_drawn": weighted}))
        plt.close(fig)
    return out
