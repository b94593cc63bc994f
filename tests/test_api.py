"""The Python interface, driven as a notebook would drive it (no command line): a
python-control model and a networkx graph in, results, a rich display, a report folder and a
design table out; and the same numbers as the built-in model gives."""

import json
from importlib import resources

import control
import jsonschema
import networkx as nx
import numpy as np
import pytest

import verify
from verify.core.errors import InputError

TRIPLE_INTEGRATOR = control.ss([[0, 1, 0], [0, 0, 1], [0, 0, 0]], [[0], [0], [1]],
                               [[1, 0, 0]], 0, name="triple")
CASE_I = nx.DiGraph([(1, 2), (2, 3)], name="case-I")  # edge (j, i): agent i hears j


@pytest.fixture(scope="module")
def notebook_run():
    return verify.run(model=TRIPLE_INTEGRATOR, graphs=[CASE_I], rho=[4, 10], delta=0.0004,
                      claims="are.*,thm1.sync,thm1.bound_M,cond.*")


def test_inputs_from_python_control_and_networkx():
    model = verify.load_model(TRIPLE_INTEGRATOR)
    paper = verify.load_model("paper")
    for key in "ABCE":
        assert np.array_equal(getattr(model, key), getattr(paper, key))
    graph = verify.load_graph(CASE_I)
    assert graph.key == verify.load_graph("paper-N3").key
    with pytest.raises(InputError, match="m:"):
        verify.load_model(TRIPLE_INTEGRATOR, m=1)  # one input cannot be split into u and w
    with pytest.raises(InputError, match="claims"):
        verify.selection(claims="no.such.claim")


def test_run_gives_results_documents_and_a_rich_display(notebook_run):
    run = notebook_run
    assert len(run) == len(run.verdicts) > 5
    assert run["thm1.sync"].verdict.value == "holds"
    assert run.exit_code in (0, 1, 3)
    doc = run.to_dict()
    assert json.loads(json.dumps(doc, allow_nan=False)) == doc  # plain Python types
    schema = json.loads(resources.files("verify").joinpath(
        "schemas/results.schema.json").read_text())
    jsonschema.validate(json.loads(run.to_json()), schema)
    assert doc["inputs"]["graphs"][0]["name"] == "case-I"
    assert [c["id"] for c in doc["claims"]] == list(run.verdicts)
    page = run._repr_html_()
    assert "<table" in page and "thm1.bound_M" in page and "data:image/png;base64," in page
    with pytest.raises(KeyError):
        run["not.a.claim"]


def test_same_numbers_as_the_builtin_model(notebook_run):
    builtin = verify.run(model="paper", graphs=["paper-N3"], rho=[4, 10], delta=0.0004,
                         claims="thm1.bound_M")
    ours = {(c.graph and "g", c.rho, c.extra.get("output")): c.lhs
            for c in notebook_run["thm1.bound_M"].cases if c.lhs is not None}
    theirs = {(c.graph and "g", c.rho, c.extra.get("output")): c.lhs
              for c in builtin["thm1.bound_M"].cases if c.lhs is not None}
    assert ours.keys() == theirs.keys()
    for k in ours:
        assert ours[k] == pytest.approx(theirs[k], rel=1e-12)


def test_norms_design_and_report_from_the_same_session(notebook_run, tmp_path):
    norms = verify.compute_norms(model=TRIPLE_INTEGRATOR, graphs=[CASE_I], rho=[4.0],
                                 delta=0.0004)
    full = [r for r in norms if r["protocol"] == "full"][0]
    # the H2 norm, a second way: python-control's h2norm on the sync-error realization
    ws = notebook_run.workspace
    loop = ws.loop("full", ws.selection.graphs[0], 4.0)
    real = loop.sync_error
    assert full["h2_xbar"] == pytest.approx(
        control.norm(control.ss(real.A, real.B, real.C, 0), p=2), rel=1e-8)
    assert "<table" in norms._repr_html_()

    design = verify.design_for_target(1.0, workspace=ws, protocols=("full",))
    assert design.results and "rho" in design.table()

    rep = verify.make_report(notebook_run, out=tmp_path / "report", gamma=[1.0])
    for name in ("results.json", "report.md", "report.html", "claims.tex"):
        assert (tmp_path / "report" / name).is_file()
    assert list((tmp_path / "report" / "figures").glob("*.png"))
    assert list((tmp_path / "report" / "figures").glob("*.svg"))
    assert rep.exit_code == notebook_run.exit_code
    assert "Verification report" in rep._repr_html_()
    assert json.loads((tmp_path / "report" / "results.json").read_text())["claims"] == \
        json.loads(notebook_run.to_json())["claims"]


def test_reproduce_from_python_gives_differences_not_exit_codes(tmp_path, notebook_run):
    doc = notebook_run.to_dict()
    same = verify.reproduce_baseline(doc)
    assert same.reproduces and same.exit_code == 0 and same.differences == []
    assert "reproduces" in same._repr_html_() and json.dumps(same.to_dict())
    changed = json.loads(json.dumps(doc))
    case = next(c for c in changed["claims"] if c["id"] == "thm1.bound_M")["cases"][0]
    case["lhs"] *= 1.01
    diff = verify.reproduce_baseline(changed)
    assert diff.exit_code == 1 and [d.field for d in diff.differences] == ["lhs"]
    bad = tmp_path / "bad.json"
    bad.write_text("not json")
    with pytest.raises(InputError):
        verify.reproduce_baseline(bad)


def test_models_as_dicts_and_tuples_of_arrays():
    # issue 21: numpy arrays and dicts accepted as models, the same model as from a file
    import numpy as np

    import verify

    paper = verify.load_model("paper")
    as_dict = verify.load_model({"A": np.asarray(paper.A), "B": paper.B, "C": paper.C,
                                 "E": paper.E, "name": "mine"})
    as_tuple = verify.load_model((paper.A, paper.B, paper.C, paper.E))
    for m in (as_dict, as_tuple):
        assert all(np.array_equal(getattr(m, k), getattr(paper, k)) for k in "ABCE")
    assert as_dict.name == "mine"
    res = verify.compute_norms(model=as_tuple, graphs=["paper-N3"], rho=[4.0],
                               delta=0.0004, protocols=["full"])
    assert abs(res.records[0]["h2_xbar"] - 1.8727313037912) < 1e-9
    # negative controls: a missing E, a short tuple
    with pytest.raises(InputError, match="E"):
        verify.load_model({"A": paper.A, "B": paper.B})
    with pytest.raises(InputError, match="^model: expected a tuple"):
        verify.load_model((paper.A, paper.B))


def test_the_papers_delta_is_the_default_on_the_papers_model_only():
    from verify.claims.workspace import PAPER_DELTA, PAPER_RHO

    def paper_cases(sel):
        return [(c.rho, c.delta) for c in sel.cases if c.origin == "paper"]

    assert paper_cases(verify.selection(graphs=["paper-N3"])) == [
        (r, PAPER_DELTA) for r in PAPER_RHO]
    # another model: the paper's rho, at delta = auto (0.0004 is the paper's choice for its
    # triple integrator)
    other = verify.selection(model="double-integrator", graphs=["ring:4"])
    assert paper_cases(other) == [(r, "auto") for r in PAPER_RHO]
    # an explicit delta is the user's on every model
    given = verify.selection(model="double-integrator", graphs=["ring:4"], delta=0.001)
    assert {d for _, d in paper_cases(given)} == {0.001}


def test_the_sweeps_default_delta_follows_the_model(tmp_path):
    from verify import sweep as _sweep

    seen = []
    real = _sweep.plan

    def recorded(*args, **kwargs):
        tasks = real(*args, **kwargs)
        seen.extend(t.delta for t in tasks)
        return []

    import unittest.mock as mock

    with mock.patch.object(_sweep, "plan", recorded):
        verify.run_sweep(db=str(tmp_path / "a.sqlite"), families="path", N="4", rho="4")
        verify.run_sweep(db=str(tmp_path / "b.sqlite"), families="path", N="4", rho="4",
                         model="double-integrator")
    assert seen == ["0.0004", "auto"]
