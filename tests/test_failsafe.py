"""No input a user can type makes a claim raise: every claim over a matrix of inputs where
each hypothesis of the theorems fails in turn, over inputs that meet them all, and over
hypothesis-generated small models and graphs. Each run must end with verdicts (exit 0, 1 or
3), never an internal error (exit 4) or a traceback; a failing hypothesis makes the theorem's
claims not_applicable with that reason."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from verify import claims
from verify.claims import Verdict
from verify.systems.graph import Graph
from verify.systems.graph_families import builtin_graph
from verify.systems.model import builtin_model
from verify.systems.model_io import load_model
from verify.claims.workspace import Selection, Workspace, default_cases

from conftest import make_model

DATA = Path(__file__).parent / "data" / "models"
claims.load_all()

# which theorem claims a failing hypothesis must make not_applicable
THM1_IDS = ["thm1.sync", "thm1.bound_M", "thm1.almost", "thm1"]
THM2_IDS = ["thm2.sync", "thm2.V0", "thm2.tweinf", "thm2.bound_W", "thm2.almost", "thm2"]


def run_all(model, graphs, rhos=(2.0,)):
    ws = Workspace(Selection(model, graphs, default_cases(list(rhos), None)))
    results = claims.run_claims(claims.select(None), ws)
    return {r.claim.id: r for r in results}, claims.exit_code(results)


def assert_no_internal_error(results, code):
    bad = {cid: r.reason for cid, r in results.items() if claims.is_internal_error(r)}
    assert not bad, bad
    assert code in (0, 1, 3)
    assert all(isinstance(r.verdict, Verdict) for r in results.values())


FAILING = [
    # (model file, graph, condition that fails, claims it must make not_applicable)
    ("cond_unstable.toml", "path:3", "cond.closed_lhp", THM1_IDS + THM2_IDS),
    ("cond_unstabilizable.toml", "path:3", "cond.stabilizable", THM1_IDS + THM2_IDS),
    ("cond_undetectable.toml", "path:3", "cond.detectable", THM2_IDS),
    ("cond_E_outside_B.toml", "path:3", "cond.imE_in_imB",
     ["thm1.bound_M", "thm1.almost", "thm1", "thm2.bound_W", "thm2.almost", "thm2"]),
    ("cond_nonminphase.toml", "path:3", "cond.min_phase_left_invertible", THM2_IDS),
    ("cond_not_left_invertible.toml", "path:3", "cond.min_phase_left_invertible", THM2_IDS),
]


@pytest.mark.parametrize("model_file, graph, condition, gated", FAILING,
                         ids=[f[0].split(".")[0] for f in FAILING])
def test_each_failing_hypothesis_gives_not_applicable(model_file, graph, condition, gated):
    results, code = run_all(load_model(str(DATA / model_file)), [builtin_graph(graph)])
    assert_no_internal_error(results, code)
    assert results[condition].verdict is Verdict.NOT_APPLICABLE
    for cid in gated:
        assert results[cid].verdict is Verdict.NOT_APPLICABLE, (cid, results[cid].reason)
        assert "hypothesis fails" in results[cid].reason or "a hypothesis fails" in \
            results[cid].reason, (cid, results[cid].reason)
    # the necessity claim of the failing condition still runs: it explains the condition
    nec = condition.replace("cond.", "nec.")
    assert results[nec].verdict is not Verdict.NOT_APPLICABLE


def test_no_spanning_tree():
    results, code = run_all(builtin_model("paper"), [builtin_graph("nospan:4:1")])
    assert_no_internal_error(results, code)
    assert results["cond.spanning_tree"].verdict is Verdict.NOT_APPLICABLE
    for cid in ("thm1.sync", "thm1.bound_M", "thm2.sync", "thm2.bound_W"):
        assert results[cid].verdict is Verdict.NOT_APPLICABLE, (cid, results[cid].reason)


@pytest.mark.slow   # every claim on two graphs (~50 s); the one-graph runs below stay default
def test_mixed_graphs_keep_the_good_one():
    """A selection with one graph with and one without a spanning tree: the good graph is
    still checked (the spanning tree is decided per graph)."""
    results, code = run_all(builtin_model("paper"), [builtin_graph("path:3"),
                                                     builtin_graph("nospan:4:1")])
    assert_no_internal_error(results, code)
    sync = results["thm1.sync"]
    verdicts = {c.graph: c.verdict for c in sync.cases}
    assert verdicts["nospan:4:1"] is Verdict.NOT_APPLICABLE
    assert verdicts["path:3"] is Verdict.HOLDS


SPECIAL = {
    # A Hurwitz: every condition holds trivially
    "hurwitz": ([[-1.0, 1.0], [0.0, -2.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0], [1.0]]),
    # two inputs, one output, a disturbance in im B (mimo4 is exercised in test_theorem2)
    "two-inputs": ([[0.0, 1.0], [0.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0]],
                   [[0.0], [1.0]]),
}


@pytest.mark.parametrize("model, graph", [
    # N = 2: L-bar is 1 x 1 (~50 s: the paper's agents reach the tail search)
    pytest.param("paper", "path:2", marks=pytest.mark.slow),
    ("hurwitz", "ring:3"),
    ("two-inputs", "star:3"),
])
def test_inputs_meeting_every_hypothesis_complete(model, graph):
    m = make_model(*SPECIAL[model], name=model) if model in SPECIAL else builtin_model(model)
    results, code = run_all(m, [builtin_graph(graph)])
    assert_no_internal_error(results, code)
    assert results["thm1.sync"].verdict is Verdict.HOLDS


# ------------------------------------------------------------------ generated inputs


small = st.integers(-2, 2).map(float)


@st.composite
def models(draw):
    n = draw(st.integers(1, 2))
    A = np.array(draw(st.lists(small, min_size=n * n, max_size=n * n))).reshape(n, n)
    B = np.array(draw(st.lists(small, min_size=n, max_size=n))).reshape(n, 1)
    C = np.array(draw(st.lists(small, min_size=n, max_size=n))).reshape(1, n)
    E = np.array(draw(st.lists(small, min_size=n, max_size=n))).reshape(n, 1)
    return A, B, C, E


@st.composite
def graphs(draw):
    N = draw(st.integers(2, 3))
    pairs = [(i, j) for i in range(1, N + 1) for j in range(1, N + 1) if i != j]
    chosen = draw(st.lists(st.sampled_from(pairs), unique=True, max_size=len(pairs)))
    weights = draw(st.lists(st.sampled_from([0.5, 1.0, 2.0]), min_size=len(chosen),
                            max_size=len(chosen)))
    return N, [(i, j, w) for (i, j), w in zip(chosen, weights)]


@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(models(), graphs())
def test_generated_inputs_never_raise(model, graph):
    from verify.core.errors import InputError

    A, B, C, E = model
    try:
        m = make_model(A, B, C, E, name="generated")
        g = Graph.from_edges(graph[0], graph[1], name="generated-graph") if graph[1] else \
            Graph.from_edges(graph[0], [], name="generated-graph")
    except InputError:
        return                            # refused with a clear message: fine
    results, code = run_all(m, [g])
    assert_no_internal_error(results, code)


# ------------------------------------------------------------ exceptions are never limits


@pytest.mark.parametrize("exc", [ValueError("attempt to get argmax of an empty sequence"),
                                 np.linalg.LinAlgError("SVD did not converge"),
                                 ZeroDivisionError("division by zero"),
                                 ArithmeticError("inconsistent")],
                         ids=["ValueError", "LinAlgError", "ZeroDivisionError",
                              "ArithmeticError"])
def test_a_planted_exception_inside_a_check_is_an_internal_error_exit_4(monkeypatch, capsys,
                                                                         exc):
    """A bug that raises inside a condition's check is an internal error (exit 4), whatever
    its type: it used to read 'the check could not complete' (inconclusive, exit 3)."""
    from verify import cli
    from verify.numerics import conditions

    def broken(*args, **kwargs):
        raise exc
    monkeypatch.setattr(conditions, "stabilizable", broken)
    code = cli.main(["run", "--claims", "cond.stabilizable", "-q"])
    out = capsys.readouterr().out
    assert code == 4, out
    assert f"internal error: {type(exc).__name__}" in out
    assert "could not complete" not in out


def test_a_named_limit_inside_a_check_is_inconclusive_exit_3(monkeypatch, capsys):
    from verify import cli
    from verify.numerics import conditions
    from verify.core.errors import SolverError

    def limit(*args, **kwargs):
        raise SolverError("the ordered Schur form did not converge")
    monkeypatch.setattr(conditions, "stabilizable", limit)
    code = cli.main(["run", "--claims", "cond.stabilizable", "-q"])
    out = capsys.readouterr().out
    assert code == 3, out
    assert "could not complete" in out and "internal error" not in out


def test_an_eigenvalue_float64_misses_is_witnessed_exactly():
    """nec.closed_lhp on a model whose eigenvalue at +1.1e-9 float64 computes at -1.4e-17 (it
    ended in 'ValueError: attempt to get argmax of an empty sequence'): the exact argument
    witnesses it, symbolic, and no float certificate is pretended."""
    model = load_model(str(DATA / "eigenvalue_rhp_invisible.toml"))
    assert np.linalg.eigvals(model.A).real.max() <= 0            # float64 does not see it
    ws = Workspace(Selection(model, [builtin_graph("paper-N3")], default_cases([4.0], None)))
    out = {r.claim.id: r for r in claims.run_claims(
        claims.select(["cond.closed_lhp", "nec.closed_lhp"]), ws)}
    assert out["cond.closed_lhp"].verdict is Verdict.NOT_APPLICABLE
    nec = out["nec.closed_lhp"]
    assert nec.verdict is Verdict.HOLDS and nec.rigor.value == "symbolic", nec.reason
    w = nec.details["exact_witness"]["paper-N3"]
    assert 0 < w["real_part_lower"] <= 1.1e-9 and w["eps"] <= w["real_part_lower"] / 6
    assert nec.details["epsilon_cases"] == []


def test_exact_instability_is_refused_for_a_stable_agent():
    """Negative control: a Hurwitz A (or one with only axis eigenvalues) has no exact witness."""
    from proofs.necessity_limits import exact_instability

    g = builtin_graph("paper-N3")
    assert exact_instability(np.array([[-1.0, 1.0], [0.0, -2.0]]), g) is None
    assert exact_instability(builtin_model("paper").A, g) is None
    assert exact_instability(np.array([[1e-12, 0.0], [0.0, -1.0]]), g)["eps"] > 0
