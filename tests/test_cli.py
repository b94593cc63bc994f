"""The command line: exit codes, one-line errors, JSON documents against their schemas,
atomic writes."""

import io
import json
import subprocess
import sys
from importlib import resources

import jsonschema
import pytest

import verify
from verify import cli

FAST = ["--graph", "paper-N3", "--rho", "4", "--delta", "0.0004"]


def run_cli(*args):
    out = io.StringIO()
    code = cli.main(list(args), out=out)
    return code, out.getvalue()


def schema(name):
    return json.loads(resources.files("verify").joinpath(f"schemas/{name}").read_text())


def test_list_names_every_claim_with_ref_and_uses():
    code, text = run_cli("list")
    assert code == 0
    assert "thm1.sync" in text and "ref:" in text and "uses:" in text


def test_run_json_validates(tmp_path):
    path = tmp_path / "out" / "results.json"
    code, text = run_cli("run", *FAST, "--claims", "thm1.sync", "--json", str(path))
    doc = json.loads(path.read_text())
    jsonschema.validate(doc, schema("results.schema.json"))
    sync = next(c for c in doc["claims"] if c["id"] == "thm1.sync")
    assert code == 0 and sync["verdict"] == "holds"
    assert sync["cases"] and all(c["lhs"] < c["rhs"] for c in sync["cases"])
    assert "thm1.sync" in text
    assert not list(path.parent.glob(".*.tmp"))  # nothing half-written left behind


def test_norms_json_to_stdout(capsys):
    code = cli.main(["norms", "--protocol", "partial", *FAST, "--json", "-"])
    doc = json.loads(capsys.readouterr().out)
    jsonschema.validate(doc, schema("norms.schema.json"))
    (rec,) = doc["records"]
    for key in ("graph", "protocol", "rho", "delta", "P", "Q", "spectral_abscissa", "h2_xbar",
                "h2_pairwise_max", "h2_pairwise_argmax"):
        assert key in rec
    assert rec["delta_how"] == "explicit" and rec["delta"] == 0.0004
    assert code == 0


def test_nospan_graph_makes_sync_not_applicable(capsys):
    code = cli.main(["run", "--graph", "nospan:5:1", "--rho", "4", "--claims", "thm1.sync",
                     "--json", "-"])
    doc = json.loads(capsys.readouterr().out)
    sync = next(c for c in doc["claims"] if c["id"] == "thm1.sync")
    assert sync["verdict"] == "not_applicable" and "spanning tree" in sync["reason"]
    assert code == 0  # not_applicable is ignored by the exit code


def test_unstable_agent_makes_sync_not_applicable(tmp_path, capsys):
    model = tmp_path / "unstable.json"
    model.write_text(json.dumps({"A": [[1.0]], "B": [[1.0]], "E": [[1.0]]}))
    code = cli.main(["run", "--model", str(model), "--graph", "paper-N3", "--rho", "4",
                     "--claims", "thm1.sync", "--json", "-"])
    sync = next(c for c in json.loads(capsys.readouterr().out)["claims"]
                if c["id"] == "thm1.sync")
    assert sync["verdict"] == "not_applicable" and "right half plane" in sync["reason"]
    assert code == 0  # a failing hypothesis is not a violation of the paper


BAD = [
    (["run", "--rho", "abc"], "--rho"),
    (["run", "--rho", "-1"], "--rho"),
    (["run", "--rho", "nan"], "--rho"),
    (["run", "--delta", "zero"], "--delta"),
    (["run", "--delta", "-0.1"], "--delta"),
    (["run", "--model", "nosuchmodel"], "model"),
    (["run", "--model", "missing.toml"], "model"),
    (["run", "--graph", "path:x"], "graph"),
    (["run", "--graph", "foo:3"], "graph"),
    (["run", "--graph", "missing.csv"], "graph"),
    (["run", "--claims", "nosuch.*"], "--claims"),
    (["run", "--claims", ""], "--claims: expected at least one pattern"),
    (["run", "--claims", " , "], "--claims: expected at least one pattern"),
    (["norms", "--claims", ""], "--claims: expected at least one pattern"),
    (["run", "--explain", "nosuch.*"], "--explain"),
    (["run", "--json", "/"], "--json"),
    (["norms", "--json", "/"], "--json"),
    (["run", "--graph", "paper-N3", "--graph", "path:3"], "--graph: the same graph"),
    (["norms", "--protocol", "half"], "usage"),
    (["frobnicate"], "usage"),
    ([], "usage"),
]


@pytest.mark.parametrize("argv,field", BAD)
def test_bad_input_one_line_exit_2(argv, field):
    proc = subprocess.run([sys.executable, "-m", "verify", *argv], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and field in lines[0]
    assert "Traceback" not in proc.stderr


def test_bad_model_file_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("A = [[0, 1], [0]]\nB = [[0], [1]]\nE = [[0], [1]]\n")
    target = tmp_path / "results.json"
    code, _ = run_cli("run", "--model", str(bad), "--json", str(target))
    assert code == 2 and not target.exists()


def test_version(capsys):
    proc = subprocess.run([sys.executable, "-m", "verify", "--version"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == f"verify {verify.__version__}"
    assert proc.stderr == ""
    code, text = run_cli("--version")
    assert code == 0 and verify.__version__ in text


def write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return str(path)


def norms_doc(capsys, *argv):
    code = cli.main(["norms", "--protocol", "full", "--rho", "4", *argv, "--json", "-"])
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    jsonschema.validate(doc, schema("norms.schema.json"))
    return code, doc


def test_two_graphs_with_the_same_file_name_are_both_computed(tmp_path, capsys):
    """a/g.csv and b/g.csv used to be refused ('each graph once'), and in one Workspace the
    second got the first's norms (cached by name)."""
    path3 = write(tmp_path / "a" / "g.csv", "2,1\n3,2\n")
    star3 = write(tmp_path / "b" / "g.csv", "2,1\n3,1\n")
    code, doc = norms_doc(capsys, "--graph", path3, "--graph", star3)
    assert code == 0
    first, second = doc["records"]
    assert [g["name"] for g in doc["inputs"]["graphs"]] == ["g", "g#2"]
    assert (first["graph"], second["graph"]) == ("g", "g#2")
    _, alone = norms_doc(capsys, "--graph", star3)
    assert second["h2_xbar"] == alone["records"][0]["h2_xbar"] != first["h2_xbar"]


def test_the_same_graph_twice_is_refused(tmp_path, capsys):
    one = write(tmp_path / "a" / "g.csv", "2,1\n3,2\n")
    two = write(tmp_path / "b" / "other.toml", "N = 3\nedges = [[3, 2], [2, 1, 1.0]]\n")
    code = cli.main(["norms", "--graph", one, "--graph", two])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith("error: --graph: the same graph was given twice")
    assert one in err[0] and two in err[0]


def test_distinct_graphs_names_and_keys():
    from verify.systems.graph import Graph

    a, b, c = (Graph.from_edges(3, e) for e in ([(2, 1), (3, 2)], [(2, 1), (3, 1)],
                                               [(2, 1), (3, 1, 2.0)]))
    from verify.api import distinct_graphs

    out = distinct_graphs([a, b, c], ["x", "y", "z"])
    assert [g.name for g in out] == ["custom", "custom#2", "custom#3"]
    assert [g.key for g in out] == [a.key, b.key, c.key]


def test_norms_without_spanning_tree_is_not_applicable(capsys):
    from verify.systems.graph_families import builtin_graph

    code, doc = norms_doc(capsys, "--graph", "nospan:5:1")
    (rec,) = doc["records"]
    unreached = builtin_graph("nospan:5:1").unreached_nodes()
    assert code == 0 and rec["status"] == "not_applicable"
    assert "no directed spanning tree" in rec["reason"]
    assert "{" + ",".join(map(str, unreached)) + "} are not reached" in rec["reason"]
    assert "Lyapunov" not in rec["reason"] and "h2_xbar" not in rec


def test_zero_weight_edge_is_no_edge_for_the_spanning_tree(tmp_path, capsys):
    broken = write(tmp_path / "z.csv", "i,j,weight\n2,1,1\n3,2,0\n")
    code, doc = norms_doc(capsys, "--graph", broken)
    (rec,) = doc["records"]
    assert rec["status"] == "not_applicable" and "{3} are not reached" in rec["reason"]
    assert doc["inputs"]["graphs"][0]["edges"] == [[2, 1, 1]]


def test_partial_norms_without_spanning_tree_table(capsys):
    code = cli.main(["norms", "--protocol", "partial", "--graph", "nospan:5:1", "--rho", "4",
                     "--delta", "0.0004"])
    text = capsys.readouterr().out
    assert code == 0 and "not_applicable: graph nospan:5:1: no directed spanning tree" in text


def test_a_users_rho_list_extended_by_the_search_is_marked(capsys):
    """The user asked for rho = 2, 5, 10; the bound claim searches the ladder up to 1e6 (and
    beyond where its tail needs it): the row is marked and the note under the table says so."""
    code, text = run_cli("run", "--graph", "path:3", "--rho", "2,5,10",
                         "--claims", "thm1.h2_T3_B", "--explain", "thm1.h2_T3_B")
    assert code == 1                                   # the T3 bound fails at large rho
    row = next(line for line in text.splitlines() if line.startswith("thm1.h2_T3_B"))
    assert row.startswith("thm1.h2_T3_B*")
    assert "searched beyond the selection's rho: up to rho = 1e+06" in text
    assert "the rate argument" in text                 # --explain prints the coverage


def test_norms_refuses_claims_it_would_ignore(capsys):
    code, _ = run_cli("norms", "--graph", "path:3", "--rho", "4", "--claims", "thm1.*")
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --claims: not used by 'verify norms'") and err.count("\n") == 1
