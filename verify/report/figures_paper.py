"""The paper's Figures 2 and 3, regenerated (their image files are missing from the source).

The Numerical example runs Protocol 2 on the triple integrator with rho = 4, 6, 10 and
delta = 0.0004, on Case I (N = 3, graph ``paper-N3``, Figure 2) and Case II (N = 20,
``paper-N20``, Figure 3), and shows (i) exact state synchronization without disturbance at
rho = 4 and (ii) H2 almost synchronization under white noise of unit intensity on every agent
at rho = 4, 6, 10. For every graph of the selection with N <= ``FIGURE_MAX_N`` this module
draws one figure with four panels:

(a) x_i1(t), every agent, no disturbance, rho = 4, from seeded random initial states (the
    N-agent loop, protocol states at 0), over the first STATES_WINDOW_DECAY decay times: the
    agents' first states merge;
(b) ||x-bar(t)|| of the same run, logarithmic: the synchronization error decays to 0;
(c) x_i1 - x_j1 under noise for the pair (i, j) with the largest pairwise H2 norm, at each rho,
    driven by one Brownian path (verify.numerics.simulate.shared_noise_trajectory): the same
    disturbance at every rho, so the shrinking amplitude is rho's doing;
(d) ||x-bar(t)|| of the noisy runs at each rho with the H2 norm ||T_{w x-bar}||_H2 as a
    dashed line (the RMS level E||x-bar||^2 = H2^2 of stoch.rms_equals_h2).

Horizons come from the slowest decay rate a of the sync-error loop (a ~ 0.5 here): SYNC_DECAY
/ a without disturbance, NOISE_DECAY / a under noise; the RMS of each noisy trajectory (after
BURN_IN_DECAY / a) is recorded beside the H2 norm in ``FigureRecord.data``. Every path is an
exact discretization (no step error on the stiff high-gain loop).
"""

import re

import numpy as np

from verify.numerics import simulate
from verify.numerics.conditions import spanning_tree
from verify.core.errors import VerifyError
from verify.report.figure_files import new_figure, save_figure
from verify.systems.protocols import pairwise_selector
from verify.claims.records import pairwise_h2, pairwise_max
from verify.claims.workspace import PAPER_DELTA, PAPER_RHO

__all__ = ["paper_figures", "example_cases", "example_name", "is_paper_model", "paper_example",
           "FIGURE_MAX_N"]

#: Figures are drawn for graphs with at most this many agents (the dense loops and a legible
#: picture).
FIGURE_MAX_N = 30
#: Horizons in units of the slowest decay time 1 / a of the sync-error loop.
SYNC_DECAY = 12.0
NOISE_DECAY = 40.0
BURN_IN_DECAY = 5.0
#: Samples per trajectory (exact steps; the noisy paths need a fine grid to look like noise).
SYNC_STEPS = 600
NOISE_STEPS = 4000
#: Standard deviation of the random initial agent states x_i(0) (protocol states start at 0).
INITIAL_SCALE = 1.0
#: Panel (a) shows the first STATES_WINDOW_DECAY decay times (where the states merge).
STATES_WINDOW_DECAY = 3.0
#: Legends list every agent up to this N (beyond, a colour bar says which is which).
LEGEND_MAX_N = 6
#: Tick spacing of the agents' colour bar.
COLORBAR_TICK_STEP = 5
#: The agents' colour ramp stops at this fraction of viridis (the light end is unreadable).
AGENT_RAMP_TOP = 0.9
#: Opacity of the noisy traces behind their running RMS, and head room for panel (d)'s legend.
TRACE_ALPHA = 0.45
LEGEND_HEADROOM = 1.45
SECTION = "example"
PAPER_FIGURES = {"paper-N3": ("Figure 2", "Case I"), "paper-N20": ("Figure 3", "Case II")}


def is_paper_model(model):
    """True when the model is the paper's triple integrator (by content)."""
    from verify.systems.model import is_builtin

    return is_builtin(model, "paper")


def _paper_label(graph):
    """('Figure 2', 'Case I') when the graph is one of the paper's (by content), else None."""
    from verify.systems.graph_families import builtin_graph

    for name, label in PAPER_FIGURES.items():
        if graph.key == builtin_graph(name).key:
            return label
    return None


def paper_example(ws):
    """True when the selection is the paper's example: its model, and its cases as the
    default selection has them (rho = 4, 6, 10 at delta = 0.0004; no --rho, no --delta)."""
    if not is_paper_model(ws.model):
        return False
    cases = ws.selection.cases
    paper = sorted(c.rho for c in cases if c.origin == "paper")
    return (not any(c.origin == "user" for c in cases) and paper == sorted(PAPER_RHO)
            and all(c.delta == PAPER_DELTA for c in cases if c.origin == "paper"))


def example_cases(ws):
    """[(rho, delta)] of the example: the paper's (4, 6, 10 at 0.0004) for the paper's example
    (:func:`paper_example`); otherwise the selection's own cases (the rho given with --rho,
    else the paper's rho),
    each delta as given or, for "auto", delta_max(rho) / 2, at most three (the smallest, the
    middle and the largest rho). A case whose delta admits no Q_rho is left out (the claims
    report it); when that leaves none, the same rho at delta = auto."""
    if paper_example(ws):
        return [(r, PAPER_DELTA) for r in PAPER_RHO]
    out = admitted_cases(ws)
    return [out[0], out[len(out) // 2], out[-1]] if len(out) > 3 else out


def admitted_cases(ws):
    """[(rho, delta)] of the selection's own cases (as :func:`example_cases` chooses them)
    that admit a Q_rho, before at most three are picked."""
    chosen = ([c for c in ws.selection.cases if c.origin == "user"]
              or [c for c in ws.selection.cases if c.origin == "paper"])
    return _resolved(ws, chosen, lambda c: c.delta) or _resolved(ws, chosen, lambda c: "auto")


def _resolved(ws, cases, spec_of):
    out = []
    for c in sorted(cases, key=lambda c: c.rho):
        try:
            delta, _ = ws.delta_for(c.rho, spec_of(c))
            ws.Q(c.rho, delta)
        except VerifyError:
            continue
        if (c.rho, delta) not in out:
            out.append((c.rho, delta))
    return out


def _safe_name(text):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text)


def example_name(graph):
    """The file stem of a graph's example figure."""
    return "example-" + _safe_name(graph.name)


# ---------------------------------------------------------------------------------------------
# the runs


def _sync_run(ws, graph, rho, delta, rng):
    """The N-agent loop without disturbance from random agent states: (t, x (T, N, n), x-bar
    norm, horizon, decay rate)."""
    loop = ws.loop("partial", graph, rho, delta)
    a = simulate.slowest_decay_rate(loop.proof.A)
    horizon = SYNC_DECAY / a
    net = loop.network
    x0 = np.zeros(net.order)
    x0[:graph.N * loop.n] = INITIAL_SCALE * rng.standard_normal(graph.N * loop.n)
    t, x = simulate.deterministic_trajectory(net.A, x0, horizon / SYNC_STEPS, SYNC_STEPS)
    agents = x[:, :graph.N * loop.n].reshape(len(t), graph.N, loop.n)
    xbar = np.linalg.norm(x @ net.C.T, axis=1)
    return {"t": t, "agents": agents, "xbar_norm": xbar, "horizon": horizon, "decay_rate": a,
            "step": horizon / SYNC_STEPS, "x0_agents": agents[0].tolist()}


def _noise_run(ws, graph, rho, delta, horizon, seed, pair):
    """The sync-error loop (proof's coordinates) from rest under unit white noise: (t, ||x-bar||,
    x_i1 - x_j1, RMS after the burn-in, H2 norms)."""
    loop = ws.loop("partial", graph, rho, delta)
    h2 = ws.h2("partial", graph, rho, delta)
    red = loop.proof
    step = horizon / NOISE_STEPS
    t, x, _ = simulate.shared_noise_trajectory(red.A, red.B, np.zeros(red.order), step,
                                               NOISE_STEPS, seed)
    xbar = x @ red.C.T
    S = pairwise_selector(*pair, loop.N, loop.n)
    diff = xbar @ S.T
    keep = t >= BURN_IN_DECAY * horizon / NOISE_DECAY
    scale = h2.residual / (1 - h2.certificate.residual)
    vals, _, _ = pairwise_h2(h2.gramian, h2.certificate.Y, scale, loop.N, loop.n)
    return {"t": t, "xbar_norm": np.linalg.norm(xbar, axis=1), "pair_first": diff[:, 0],
            "rho": rho, "delta": delta, "step": step, "h2_xbar": h2.value,
            "h2_pair": vals[pair],
            "rms_xbar": float(np.sqrt(np.mean(np.sum(xbar[keep] ** 2, axis=1)))),
            "rms_pair": float(np.sqrt(np.mean(np.sum(diff[keep] ** 2, axis=1))))}


def _worst_pair(ws, graph, rho, delta):
    loop = ws.loop("partial", graph, rho, delta)
    h2 = ws.h2("partial", graph, rho, delta)
    return pairwise_max(h2, loop.N, loop.n)[0]


# ---------------------------------------------------------------------------------------------
# drawing


def _colors(count, cmap="viridis"):
    from matplotlib import colormaps

    ramp = colormaps[cmap]
    return [ramp(v) for v in np.linspace(0.0, AGENT_RAMP_TOP, max(count, 1))]


def _panel_states(ax, run, rho, N):
    # the merging happens in the first decay times; later the common motion (for the triple
    # integrator a parabola) dwarfs the differences, which panel (b) shows on a log scale
    keep = run["t"] <= STATES_WINDOW_DECAY / run["decay_rate"]
    colors = _colors(N)
    for i, c in enumerate(colors):
        label = f"agent {i + 1}" if N <= LEGEND_MAX_N else None
        ax.plot(run["t"][keep], run["agents"][keep, i, 0], color=c, lw=1.2, label=label)
    ax.set(xlabel="time t [s]", ylabel=r"first state $x_{i,1}(t)$ [-]",
           title=f"(a) agents' states, no disturbance, rho = {rho:g}")
    if N <= LEGEND_MAX_N:
        ax.legend(fontsize=8, loc="best")
    else:
        _agent_colorbar(ax, N)
    ax.grid(alpha=0.3)


def _agent_colorbar(ax, N):
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    ramp = colormaps["viridis"]
    # agent i has colour ramp(AGENT_RAMP_TOP (i - 1) / (N - 1)): the same map on 1..N
    mappable = ScalarMappable(Normalize(1, 1 + (N - 1) / AGENT_RAMP_TOP), ramp)
    bar = ax.figure.colorbar(mappable, ax=ax, pad=0.01, fraction=0.04)
    bar.set_label(f"agent i (1..{N})")
    bar.ax.set_ylim(1, N)
    bar.set_ticks(sorted({1, N} | set(range(COLORBAR_TICK_STEP, N, COLORBAR_TICK_STEP))))


def _panel_sync_error(ax, run, rho):
    ax.semilogy(run["t"], np.maximum(run["xbar_norm"], np.finfo(float).tiny), color="k", lw=1.2,
                label="||x-bar(t)||")
    ax.set(xlabel="time t [s]", ylabel="||x-bar(t)|| [-] (log scale)",
           title=f"(b) synchronization error, no disturbance, rho = {rho:g}")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3, which="both")


def _panel_pair(ax, runs, pair):
    colors = _colors(len(runs), "plasma")
    for run, c in zip(runs, colors):
        ax.plot(run["t"], run["pair_first"], color=c, lw=0.8, label=f"rho = {run['rho']:g}")
    i, j = pair
    ax.set(xlabel="time t [s]", ylabel=rf"$x_{{{i},1}}(t) - x_{{{j},1}}(t)$ [-]",
           title=f"(c) pair ({i}, {j}) under unit white noise, one noise path for every rho")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)


def _running_rms(t, y):
    """sqrt of the running mean of y^2 (trapezoid rule), t > 0."""
    area = np.concatenate([[0.0], np.cumsum((y[1:] ** 2 + y[:-1] ** 2) / 2 * np.diff(t))])
    out = np.full_like(y, np.nan)
    out[1:] = np.sqrt(area[1:] / t[1:])
    return out


def _panel_noise(ax, runs):
    from matplotlib.lines import Line2D

    colors = _colors(len(runs), "plasma")
    handles = []
    for run, c in zip(runs, colors):
        ax.plot(run["t"], run["xbar_norm"], color=c, lw=0.5, alpha=TRACE_ALPHA)
        ax.plot(run["t"], _running_rms(run["t"], run["xbar_norm"]), color=c, lw=2.2)
        ax.axhline(run["h2_xbar"], color=c, ls="--", lw=1.4)
        handles.append(Line2D([], [], color=c, lw=2.2,
                              label=f"rho = {run['rho']:g}: H2 norm {run['h2_xbar']:.3g}, "
                                    f"RMS {run['rms_xbar']:.3g}"))
    grey = "0.35"
    handles += [Line2D([], [], color=grey, lw=0.5, label="||x-bar(t)||"),
                Line2D([], [], color=grey, lw=2.2, label="running RMS from t = 0"),
                Line2D([], [], color=grey, lw=1.4, ls="--", label="||T_wx-bar||_H2")]
    top = max(float(np.max(r["xbar_norm"])) for r in runs)
    ax.set_ylim(0, LEGEND_HEADROOM * top)
    ax.set(xlabel="time t [s]", ylabel="||x-bar(t)|| [-]",
           title="(d) ||x-bar(t)|| under unit white noise: RMS vs H2 norm")
    ax.legend(handles=handles, fontsize=7.5, loc="upper right", ncol=2)
    ax.grid(alpha=0.3)


def _title(graph, label, N):
    if label:
        return (f"{label[0]} ({label[1]}, N = {N}): Protocol 2 synchronizes without "
                "disturbance; under white noise the error shrinks as rho grows")
    return (f"Example on graph {graph.name} (N = {N}): Protocol 2 with and without white "
            "noise")


def _caption(graph, cases, sync, runs, pair, seed):
    rhos = ", ".join(f"{r:g}" for r, _ in cases)
    rows = "; ".join(f"rho = {r['rho']:g}: RMS {r['rms_xbar']:.3g} vs H2 {r['h2_xbar']:.3g}"
                     for r in runs)
    deltas = {d for _, d in cases}
    delta = (f"delta = {cases[0][1]:g}" if len(deltas) == 1 else "delta = " + ", ".join(
        f"{d:.4g} at rho = {r:g}" for r, d in cases))
    return (f"Protocol 2 on graph {graph.name} (N = {graph.N}), {delta}. "
            f"(a), (b): no disturbance, rho = {cases[0][0]:g}, random agent states (seed "
            f"{seed}), horizon {sync['horizon']:.3g} s ({SYNC_DECAY:g} slowest decay times; "
            f"(a) shows the first {STATES_WINDOW_DECAY:g}); "
            f"||x-bar|| decays from {sync['xbar_norm'][0]:.3g} to {sync['xbar_norm'][-1]:.2g}. "
            f"(c), (d): from rest under unit-intensity white noise on every agent, one "
            f"Brownian path for rho = {rhos}, horizon {runs[0]['t'][-1]:.3g} s; (c) the pair "
            f"({pair[0]}, {pair[1]}) with the largest pairwise H2 norm, (d) ||x-bar(t)|| with "
            f"the H2 norm dashed (the stationary RMS). Trajectory RMS after "
            f"{BURN_IN_DECAY:g} decay times: {rows}. x-bar = (x_i - x_N), i < N.")


def _figure(graph, label, cases, sync, runs, pair):
    fig = new_figure(width=12.0, height=8.0)
    axes = fig.subplots(2, 2)
    _panel_states(axes[0, 0], sync, cases[0][0], graph.N)
    _panel_sync_error(axes[0, 1], sync, cases[0][0])
    _panel_pair(axes[1, 0], runs, pair)
    _panel_noise(axes[1, 1], runs)
    fig.suptitle(_title(graph, label, graph.N), fontsize=12)
    return fig


def _data(sync, runs, pair, seed, noise_seed):
    return {"seed": seed, "noise_seed": noise_seed, "pair": list(pair),
            "sync": {"horizon": sync["horizon"], "step": sync["step"],
                     "decay_rate": sync["decay_rate"],
                     "final_xbar_norm": float(sync["xbar_norm"][-1]),
                     "initial_xbar_norm": float(sync["xbar_norm"][0])},
            "noise": [{k: r[k] for k in ("rho", "delta", "step", "h2_xbar", "h2_pair",
                                         "rms_xbar", "rms_pair")}
                      | {"horizon": float(r["t"][-1]), "burn_in": BURN_IN_DECAY
                         * float(r["t"][-1]) / NOISE_DECAY} for r in runs]}


def _graph_figure(ws, graph, cases, outdir, seed):
    # "Figure 2 (Case I)" only where it is the paper's figure: its model, graph and cases
    label = _paper_label(graph) if paper_example(ws) else None
    rng = np.random.default_rng(seed)
    rho0, delta0 = cases[0]
    sync = _sync_run(ws, graph, rho0, delta0, rng)
    pair = _worst_pair(ws, graph, rho0, delta0)
    horizon = NOISE_DECAY / sync["decay_rate"]
    noise_seed = int(rng.integers(np.iinfo(np.int64).max))
    runs = [_noise_run(ws, graph, r, d, horizon, noise_seed, pair) for r, d in cases]
    fig = _figure(graph, label, cases, sync, runs, pair)
    name = example_name(graph)
    title = _title(graph, label, graph.N)
    return save_figure(fig, outdir, name, SECTION, title,
                       _caption(graph, cases, sync, runs, pair, seed),
                       _data(sync, runs, pair, seed, noise_seed))


def paper_figures(ws, outdir, seed=None):
    """Regenerate the paper's Figures 2 and 3 (and the same figure on other small graphs).

    Parameters
    ----------
    ws : Workspace
    outdir : path-like
        The figures folder.
    seed : int, optional
        Seed of the initial states and the noise; default ``ws.selection.seed``.

    Returns
    -------
    list of FigureRecord
        One per graph with N <= FIGURE_MAX_N, a directed spanning tree, example cases (see
        :func:`example_cases`) and loops that could be built; section ``"example"``. A graph
        skipped for a numerical failure is recorded in no figure (the claims report the
        failure); no placeholder is drawn.
    """
    seed = ws.selection.seed if seed is None else int(seed)
    cases = example_cases(ws)
    out = []
    if not cases:
        return out
    for graph in ws.graphs:
        if graph.N > FIGURE_MAX_N or spanning_tree(graph).holds is False:
            continue
        try:
            out.append(_graph_figure(ws, graph, cases, outdir, seed))
        except VerifyError:
            continue
    return out
