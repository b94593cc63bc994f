"""Edge inputs that once ended in exit 4 or a traceback (issue 21): unwritable output paths,
design targets that overflow, model entries float64 cannot carry through the Riccati solve,
Ctrl-C, duplicate rho, the API's error names, the CSV's node count and the families'
directions."""

import os

import control
import numpy as np
import networkx as nx
import pytest

import verify
from verify import api, cli
from verify.core.errors import InputError
from verify.systems.graph import Graph
from verify.systems.graph_families import builtin_graph
from verify.systems.model import AgentModel

PAPER = {"name": "p", "A": [[0, 1, 0], [0, 0, 1], [0, 0, 0]], "B": [[0], [0], [1]],
         "C": [[1, 0, 0]], "E": [[0], [0], [1]]}
FAST = ["--graph", "paper-N3", "--rho", "4", "--claims", "cond.stabilizable"]
LINUX = pytest.mark.skipif(not os.path.isdir("/proc/self") or not os.path.isdir("/sys/kernel"),
                           reason="needs Linux /proc and /sys")


def run_main(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_line(err, start):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(start), err
    assert "Traceback" not in err
    return lines[0]


# ----------------------------------------------------------------------------- output paths


@LINUX
@pytest.mark.parametrize("target", ["/proc/nope", "/sys/nope/x", "/proc/self/nope/deeper"])
def test_report_out_unwritable_is_refused_before_any_work(target, no_work, capsys):
    code, _, err = run_main(["report", *FAST, "--out", target], capsys)
    assert code == 2
    one_line(err, f"error: --out: cannot write to {target!r} (")


def test_report_out_under_a_regular_file(tmp_path, no_work, capsys):
    plain = tmp_path / "plain"
    plain.write_text("x")
    code, _, err = run_main(["report", *FAST, "--out", str(plain / "r")], capsys)
    assert code == 2
    line = one_line(err, f"error: --out: cannot write to {str(plain / 'r')!r} (")
    assert "not a directory" in line and plain.read_text() == "x"


@LINUX
@pytest.mark.parametrize("flag", ["--out", "--db"])
def test_sweep_paths_unwritable_are_refused_before_any_task(tmp_path, flag, no_work, capsys):
    args = {"--out": "/proc/nope", "--db": str(tmp_path / "s.sqlite")}
    args[flag] = "/sys/nope/x" if flag == "--db" else "/proc/nope"
    code, _, err = run_main(["sweep", "--families", "path", "--N", "4", "--rho", "4",
                             "--db", args["--db"], "--out", args["--out"]], capsys)
    assert code == 2
    one_line(err, f"error: {flag}: cannot write to {args[flag]!r} (")
    assert list(tmp_path.iterdir()) == []


@LINUX
def test_make_report_names_the_parameter(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the run started before out was checked")

    monkeypatch.setattr(api, "run", boom)
    for target in ("/proc/nope", "/sys/nope/x"):
        with pytest.raises(InputError) as exc:
            verify.make_report(out=target)
        assert exc.value.field == "out"
        assert str(exc.value).startswith(f"out: cannot write to {target!r} (")


def test_an_interrupted_sweep_folder_leaves_no_staging_folder(tmp_path, monkeypatch):
    from verify.report import sweep_report

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_report, "h2_figures", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sweep_report.write_sweep_dir(tmp_path / "out", [], [])
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- design targets


@pytest.mark.parametrize("gamma", ["1e-300", "5e-324"])
def test_design_target_that_overflows_is_answered(gamma, capsys):
    code, out, err = run_main(["design", "--gamma", gamma, "--graph", "paper-N3",
                               "--protocol", "full"], capsys)
    assert code == 0, err
    assert "internal error" not in out + err and err == ""
    assert f"H2 >= G = {float(gamma):g} at every grid point up to the cap rho = 1e+08" in out


def test_design_result_of_an_overflowing_target_is_infinite_not_an_error():
    d = verify.design_for_target(1e-300, graphs=["paper-N3"], protocols=("full",))
    for r in d.results:
        assert r.rho_true is None and r.rho_corrected == np.inf
        assert any("not evaluated" in n for n in r.notes)
    assert d.to_dict()["results"][0]["rho_corrected"] == "inf"


# ----------------------------------------------------------------------------- model range


@pytest.mark.parametrize("key, value, words", [
    ("A", 1e300, "entries up to 1e+300 exceed"),
    ("B", -1e17, "entries up to 1e+17 exceed"),
    ("E", 1e-200, "nonzero entries down to 1e-200"),
    ("C", 5e-324, "nonzero entries down to 4.94066e-324")])
def test_model_entries_float64_cannot_carry_are_refused(key, value, words):
    data = dict(PAPER)
    data[key] = [[value if k == 0 else x for k, x in enumerate(row)] for row in data[key]]
    with pytest.raises(InputError) as exc:
        AgentModel.from_dict(data)
    assert exc.value.field == f"model.{key}" and words in str(exc.value)
    assert "row 1, column 1" in str(exc.value)


def test_model_entries_at_the_limits_are_accepted():
    from verify.systems.model_range import ENTRY_MAX, ENTRY_MIN

    data = dict(PAPER, A=[[0, ENTRY_MAX, 0], [0, 0, -ENTRY_MIN], [0, 0, 0]])
    assert AgentModel.from_dict(data).A[0, 1] == ENTRY_MAX


def test_model_file_with_a_huge_entry_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "big.toml"
    path.write_text('name = "big"\nA = [[0, 1e300, 0], [0, 0, 1], [0, 0, 0]]\n'
                    'B = [[0], [0], [1]]\nC = [[1, 0, 0]]\nE = [[0], [0], [1]]\n')
    code, out, err = run_main(["run", "--model", str(path), "--graph", "paper-N3", "--rho",
                               "4"], capsys)
    assert code == 2 and out == ""
    one_line(err, f"error: --model {path}: A: entries up to 1e+300 exceed")


def test_statespace_with_a_huge_entry_is_refused():
    ss = control.ss([[0, 1e300], [0, 0]], [[0], [1]], [[1, 0]], 0)
    with pytest.raises(InputError, match="exceed"):
        verify.load_model(ss)


@pytest.mark.parametrize("key", ["A", "E"])
def test_a_model_at_the_upper_limit_runs_without_internal_error(key):
    """Inside the range the claims may be inconclusive (the unit weight is near the rounding),
    never an internal error, and no numpy warning reaches the table (E = 4.5e15 overflowed
    the Monte Carlo's block exponential)."""
    import warnings

    from verify.systems.model_range import ENTRY_MAX

    data = dict(PAPER, A=[[0, ENTRY_MAX, 0], [0, 0, 1], [0, 0, 0]]) if key == "A" else dict(
        PAPER, E=[[0], [0], [ENTRY_MAX]])
    model = AgentModel.from_dict(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = verify.run(model=model, graphs=["paper-N3"], rho=[4],
                         claims="are.P,thm1.sync,thm1.hurwitz_T2,stoch.rms_equals_h2")
    assert run.exit_code != 4
    assert not any("internal error" in r.reason for r in run.results)


# ----------------------------------------------------------------------------- Ctrl-C


def _interrupt(*a, **k):
    raise KeyboardInterrupt


BASELINE = os.path.join(os.path.dirname(__file__), "baselines", "ci.json")


@pytest.mark.parametrize("argv, target", [
    (["run", *FAST], "verify.claims.run_claims"),
    (["run", *FAST, "--json", "{tmp}/r.json"], "verify.claims.run_claims"),
    (["report", *FAST, "--out", "{tmp}/rep", "--gamma", "none"], "verify.api.build_content"),
    (["report", *FAST, "--out", "{tmp}/rep"], "verify.claims.run_claims"),
    (["norms", "--graph", "paper-N3", "--rho", "4", "--json", "{tmp}/n.json"],
     "verify.claims.records.norms_record"),
    (["design", "--gamma", "0.1", "--graph", "paper-N3", "--json", "{tmp}/d.json"],
     "verify.design.design"),
    (["reproduce", "--baseline", BASELINE, "--json", "{tmp}/r.json"],
     "verify.report.reproduce.reproduce"),
    (["sweep", "--db", "{tmp}/s.sqlite", "--families", "path", "--N", "4", "--rho", "4",
      "--out", "{tmp}/sw"], "verify.sweep.run_task"),
    (["list"], "verify.claims.select"),
])
def test_ctrl_c_is_one_line_and_exit_130(argv, target, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(target, _interrupt)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, _, err = run_main(argv, capsys)
    assert code == 130
    one_line(err, "interrupted")
    # nothing half-written: no output file, no staging folder or temporary file
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left in ([], ["s.sqlite"]), left


@pytest.mark.skipif(os.name != "posix", reason="needs SIGINT")
def test_sigint_during_a_real_run_is_one_line_and_exit_130(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    target = tmp_path / "r.json"
    proc = subprocess.Popen([sys.executable, "-m", "verify", "run", "--graph", "paper-N20",
                             "--json", str(target)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        proc.stdout.readline()  # the table's header: the claims are running
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130 and err == "interrupted\n", err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(os.name != "posix", reason="needs SIGINT")
@pytest.mark.parametrize("finish, quiet", [("entry()", True), ("sys.exit(c.main())", False)])
def test_a_ctrl_c_after_the_command_finished_changes_nothing(finish, quiet):
    # the console script (entry) ignores a Ctrl-C once main has returned; the negative
    # control, main alone, lets the late interrupt print a traceback at exit
    import subprocess
    import sys

    code = ("import atexit, os, signal, sys\nimport verify.cli as c\nc.main = lambda: 0\n"
            "atexit.register(lambda: os.kill(os.getpid(), signal.SIGINT))\n"
            + ("c." if finish.startswith("entry") else "") + finish + "\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0
    assert ("KeyboardInterrupt" not in done.stderr) is quiet, done.stderr


# ----------------------------------------------------------------------------- duplicate rho


@pytest.mark.parametrize("argv", [["run", "--graph", "paper-N3", "--rho", "4,4"],
                                  ["norms", "--rho", "4,10,4.0"],
                                  ["design", "--gamma", "1", "--rho", "4,4"],
                                  ["sweep", "--db", "{tmp}/s.sqlite", "--rho", "10,1e1"]])
def test_duplicate_rho_is_refused(argv, tmp_path, capsys, no_claims):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, _, err = run_main(argv, capsys)
    assert code == 2
    assert "twice" in one_line(err, "error: --rho: ")
    assert list(tmp_path.iterdir()) == []


def test_duplicate_rho_in_the_api_names_the_parameter():
    with pytest.raises(InputError) as exc:
        verify.selection(rho=[4, 4.0])
    assert exc.value.field == "rho" and "twice" in str(exc.value)


# ----------------------------------------------------------------------------- API names


@pytest.mark.parametrize("call, field", [
    (lambda: verify.selection(rho="abc"), "rho"),
    (lambda: verify.selection(rho=[-1]), "rho"),
    (lambda: verify.selection(delta="zero"), "delta"),
    (lambda: verify.selection(graphs=["paper-N3", "paper-N3"]), "graphs"),
    (lambda: verify.selection(graphs=["no-such-graph"]), "graphs"),
    (lambda: verify.run(graphs=["missing.csv"]), "graphs"),
    (lambda: verify.run(rho="nan"), "rho"),
    (lambda: verify.compute_norms(delta=-1.0), "delta"),
    (lambda: verify.design_for_target(-1), "gamma"),
    (lambda: verify.design_for_target("x", graphs=["paper-N3"]), "gamma"),
    (lambda: verify.make_report(out=""), "out"),
    (lambda: verify.run_sweep(db="x.sqlite", workers=0), "workers"),
    (lambda: verify.run_sweep(db="x.sqlite", N="4,x"), "N"),
    (lambda: verify.run_sweep(db="x.sqlite", families="tree"), "families"),
    (lambda: verify.run_sweep(db="x.sqlite", rho="-2"), "rho"),
    (lambda: verify.reproduce_baseline("/nonexistent/b.json"), "baseline"),
])
def test_api_errors_name_the_parameter_not_the_flag(call, field, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError) as exc:
        call()
    assert exc.value.field == field and str(exc.value).startswith(f"{field}: "), str(exc.value)
    assert "--" not in exc.value.field
    assert not (tmp_path / "x.sqlite").exists()


def test_cli_errors_name_the_flag(capsys):
    code, _, err = run_main(["run", "--graph", "no-such-graph"], capsys)
    assert code == 2
    one_line(err, "error: --graph: unknown graph 'no-such-graph'")
    code, _, err = run_main(["run", "--model", "no-such-model"], capsys)
    assert code == 2
    one_line(err, "error: --model: unknown model 'no-such-model'")


def test_cli_errors_in_a_file_name_the_flag_and_the_path(tmp_path, capsys):
    model, graph = tmp_path / "m.json", tmp_path / "g.csv"
    model.write_text('{"A": [[0, 1], [0, 0]], "B": [[0], [1]], "C": [[1, 0]]}')
    graph.write_text("1 2\n")
    for command in (["run"], ["sweep", "--db", str(tmp_path / "s.sqlite")]):
        code, _, err = run_main(command + ["--model", str(model)], capsys)
        assert code == 2
        one_line(err, f"error: --model {model}: E: required key missing")
    code, _, err = run_main(["norms", "--graph", str(graph), "--rho", "4"], capsys)
    assert code == 2
    one_line(err, f"error: --graph {graph}: line 1: expected 'i,j[,weight]'")
    # the Python interface keeps naming the file and its key, under the parameter's name
    with pytest.raises(InputError) as exc:
        verify.load_model(str(model))
    assert exc.value.field == f"model file {model}: E"


# ----------------------------------------------------------------------------- m and exports


def test_m_on_a_one_input_statespace_says_what_to_do():
    ss = control.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    with pytest.raises(InputError) as exc:
        verify.load_model(ss, m=3)
    text = str(exc.value)
    assert exc.value.field == "m" and "<= 0" not in text
    assert "1 input" in text and "m=None" in text


def test_model_graph_and_result_types_are_exported():
    from verify.systems.model import AgentModel as M

    assert verify.AgentModel is M and verify.Graph is Graph
    for name in ("AgentModel", "Graph", "RunResult", "NormsResult", "DesignReport",
                 "ReportResult", "ReproduceResult", "SweepResult", "Selection"):
        assert name in verify.__all__ and name in dir(verify)
        assert getattr(verify, name) is getattr(api, name)


# ----------------------------------------------------------------------------- graphs


def test_csv_with_isolated_nodes_takes_n_from_the_comment(tmp_path):
    path = tmp_path / "g.csv"
    path.write_text("# N = 5\n1,2\n2,3\n")
    g = verify.load_graph(str(path))
    assert g.N == 5  # nodes 4 and 5 hear no one and are heard by no one
    path.write_text("1,2\n2,3\n")
    assert verify.load_graph(str(path)).N == 3  # without it: the largest node id
    path.write_text("1,4\n")
    assert verify.load_graph(str(path)).N == 4  # nodes 2 and 3 isolated, N still 4
    path.write_text("# N = 3\n1,4\n")
    with pytest.raises(InputError, match="line 2"):
        verify.load_graph(str(path))


def _edges(spec):
    """(i, j) with a_ij > 0, 1-based: agent i hears agent j."""
    A = np.asarray(builtin_graph(spec).adjacency())
    return sorted((int(i) + 1, int(j) + 1) for i, j in zip(*np.nonzero(A)))


def test_family_edge_directions_are_as_the_readme_says():
    assert _edges("path:4") == [(2, 1), (3, 2), (4, 3)]
    assert _edges("ring:4") == [(1, 4), (2, 1), (3, 2), (4, 3)]
    assert _edges("star:4") == [(2, 1), (3, 1), (4, 1)]


def test_the_api_names_its_parameters_for_protocols_networkx_and_unknown_keywords():
    G = nx.DiGraph()
    G.add_edge(1, 2, weight=-1)
    with pytest.raises(InputError) as exc:
        verify.compute_norms(protocols=["x"])
    assert exc.value.field == "protocols"
    with pytest.raises(InputError) as exc:
        verify.run(graphs=[G])
    assert exc.value.field == "graphs" and str(exc.value).startswith("graphs: networkx edge")
    with pytest.raises(TypeError, match="did you mean 'graphs'"):
        verify.run(graph=["ring:3"])
    with pytest.raises(InputError, match="a dict of matrices, a tuple"):
        verify.load_model(42)
