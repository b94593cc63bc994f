"""The closed loops out (verify.loops): python-control's own H2 norm of the exported loop
against the toolkit's certified norm, the pair and network outputs against each other, the
export files read back, and the bad parameters."""

import json
import os

import control
import numpy as np
import pytest
import scipy.io

import verify
from verify import loops
from verify.core.errors import InputError

CASES = [("paper-N3", "full"), ("paper-N3", "partial"), ("random:12:1", "full"),
         ("random:12:1", "partial")]


def _toolkit(graph, protocol, rho=4.0, delta=0.0004):
    res = verify.compute_norms(verify.selection(graphs=[graph], rho=[rho], delta=delta),
                               protocols=[protocol])
    (record,) = res.records
    return record


@pytest.mark.parametrize("graph,protocol", CASES)
def test_python_control_h2_equals_verify_norms(graph, protocol):
    sys = verify.closed_loop("paper", graph, protocol, rho=4.0, delta=0.0004)
    assert isinstance(sys, control.StateSpace)
    record = _toolkit(graph, protocol)
    h2 = control.norm(sys, 2)
    assert abs(h2 - record["h2_xbar"]) <= 1e-8 * record["h2_xbar"]
    # and the pair of the largest pairwise norm, through the pair output
    i, j = record["h2_pairwise_argmax"]
    pair = verify.closed_loop("paper", graph, protocol, rho=4.0, delta=0.0004,
                              output=f"pair:{i},{j}")
    assert abs(control.norm(pair, 2) - record["h2_pairwise_max"]) <= \
        1e-8 * record["h2_pairwise_max"]


def test_pair_output_equals_the_network_realization():
    # two realizations of w -> x_1 - x_3: the proof's coordinates and the N-agent network
    # (a different state space: states x, chi of every agent), at a few frequencies
    pair = loops.loop_matrices("paper", "paper-N3", "partial", 4.0, 0.0004, "pair:1,3")
    net = loops.loop_matrices("paper", "paper-N3", "partial", 4.0, 0.0004, "agents")
    n = 3
    D = np.zeros((n, net.C.shape[0]))
    D[:, 0:n], D[:, 2 * n:3 * n] = np.eye(n), -np.eye(n)
    for s in (0.3j, 1.0 + 2j, 7j):
        g1 = pair.C @ np.linalg.solve(s * np.eye(pair.A.shape[0]) - pair.A, pair.B)
        g2 = D @ net.C @ np.linalg.solve(s * np.eye(net.A.shape[0]) - net.A, net.B)
        assert np.abs(g1 - g2).max() <= 1e-9 * max(1.0, np.abs(g1).max())
    assert net.states[:2] == ["x_1_1", "x_1_2"] and "x-hat_3_3" in net.states


def test_wrong_delta_changes_the_norm():
    # negative control: the comparison above is not vacuous, another delta moves the norm
    a = control.norm(verify.closed_loop("paper", "paper-N3", "partial", 4.0, 0.0004), 2)
    b = control.norm(verify.closed_loop("paper", "paper-N3", "partial", 4.0, 0.002), 2)
    assert abs(a - b) > 1e-3 * a


def test_auto_delta_is_the_claims_choice():
    lm = loops.loop_matrices("paper", "paper-N3", "partial", 4.0)
    assert lm.info["delta_how"].startswith("auto: delta_max/2")
    assert 0 < lm.info["delta"] < 0.00623


@pytest.mark.parametrize("kwargs,field", [
    ({"output": "pair:1,1"}, "output"), ({"output": "pair:0,2"}, "output"),
    ({"output": "states"}, "output"), ({"protocol": "both"}, "protocol"),
    ({"rho": -1.0}, "rho"), ({"rho": True}, "rho"), ({"rho": float("nan")}, "rho"),
    ({"protocol": "partial", "delta": 0.01}, "delta"),
    ({"protocol": "partial", "delta": -1.0}, "delta"),
    ({"graph": "random:4000:1"}, "graph"),
])
def test_bad_parameters_name_the_parameter(kwargs, field):
    args = {"model": "paper", "graph": "paper-N3", "protocol": "full", "rho": 4.0}
    args.update(kwargs)
    with pytest.raises(InputError) as err:
        loops.loop_matrices(**args)
    assert str(err.value).startswith(field + ":")


@pytest.mark.parametrize("fmt", loops.EXPORT_FORMATS)
def test_export_reads_back(tmp_path, fmt):
    lm = loops.loop_matrices("paper", "paper-N3", "full", 4.0)
    path = loops.export_loop(lm, tmp_path / f"loop.{fmt}")
    if fmt == "mat":
        data = scipy.io.loadmat(path)
        A, info = data["A"], json.loads(str(data["info"][0]))
    elif fmt == "npz":
        data = np.load(path)
        A, info = data["A"], json.loads(str(data["info"]))
        assert list(data["states"]) == lm.states
    else:
        with open(path) as fh:
            data = json.load(fh)
        A, info = np.array(data["A"]), data["info"]
        assert data["schema"] == "verify.loop/1" and data["outputs"] == lm.outputs
    assert np.array_equal(A, lm.A)
    assert info["rho"] == 4.0 and info["graph"] == "paper-N3"
    assert os.listdir(tmp_path) == [f"loop.{fmt}"]       # no temporary left behind


def test_export_refuses_bad_paths(tmp_path):
    lm = loops.loop_matrices("paper", "paper-N3", "full", 4.0)
    with pytest.raises(InputError, match="^out:.*.mat, .npz or .json"):
        loops.export_loop(lm, tmp_path / "loop.txt")
    with pytest.raises(InputError, match="^out: cannot write"):
        loops.export_loop(lm, "/proc/nope/loop.mat")
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="^out: cannot write"):
        loops.export_loop(lm, tmp_path / "file" / "loop.npz")


# ---------------------------------------------------------------------------------------------
# the command line: verify export and verify simulate

def _cli(*argv):
    import io

    from verify import cli

    out = io.StringIO()
    return cli.main(list(argv), out=out), out.getvalue()


def test_export_command_writes_the_loop_python_control_reads(tmp_path):
    path = tmp_path / "loop.npz"
    code, text = _cli("export", "--graph", "random:6:1", "--protocol", "partial", "--rho", "4",
                      "--delta", "0.0004", "--out", str(path))
    assert code == 0 and "45 states" in text
    data = np.load(path)
    sys = control.ss(data["A"], data["B"], data["C"], data["D"])
    record = _toolkit("random:6:1", "partial")
    assert abs(control.norm(sys, 2) - record["h2_xbar"]) <= 1e-8 * record["h2_xbar"]


@pytest.mark.parametrize("argv,flag", [
    (["--out", "/proc/nope/x.mat"], "--out"), (["--out", "x.txt"], "--out"),
    (["--rho", "4,5", "--out", "x.json"], "--rho"),
    (["--output", "pair:1,9", "--out", "x.json"], "--output"),
    (["--protocol", "partial", "--delta", "0.01", "--out", "x.json"], "--delta"),
])
def test_export_command_refuses_with_the_flag(tmp_path, monkeypatch, capsys, argv, flag):
    monkeypatch.chdir(tmp_path)
    code, _ = _cli("export", *argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith(f"error: {flag}:")
    assert list(tmp_path.iterdir()) == []


def test_simulate_command_on_a_user_model(tmp_path):
    model = tmp_path / "osc.toml"
    model.write_text('name = "damped-osc"\nA = [[0.0, 1.0, 0.0], [-2.0, -0.5, 1.0], '
                     '[0.0, 0.0, -1.0]]\nB = [[0.0], [0.0], [1.0]]\nC = [[1.0, 0.0, 0.0]]\n'
                     'E = [[0.0], [0.0], [1.0]]\n')
    out = tmp_path / "sim"
    code, text = _cli("simulate", "--model", str(model), "--graph", "ring:4", "--graph",
                      "nospan:5:1", "--rho", "2,8", "--out", str(out))
    assert code == 0
    assert "skipped nospan:5:1: no directed spanning tree" in text
    doc = json.loads((out / "simulate.json").read_text())
    assert doc["schema"] == "verify.simulate/1" and doc["model"] == "damped-osc"
    (fig,) = doc["figures"]
    assert (out / fig["files"]["png"]).stat().st_size > 10_000
    assert [row["rho"] for row in fig["data"]["noise"]] == [2.0, 8.0]
    # the RMS of one long path is near the H2 norm (the stationary RMS), not equal to it
    for row in fig["data"]["noise"]:
        assert 0.5 < row["rms_xbar"] / row["h2_xbar"] < 2.0
    assert "![example-ring_4]" in (out / "simulate.md").read_text()


def test_simulate_command_checks_its_folder_first(tmp_path, capsys):
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "mine.txt").write_text("not verify's")
    code, _ = _cli("simulate", "--graph", "paper-N3", "--out", str(busy))
    assert code == 2 and capsys.readouterr().err.startswith("error: --out:")
    assert [p.name for p in busy.iterdir()] == ["mine.txt"]


def test_export_names_one_graph_and_notes_a_missing_spanning_tree(tmp_path, capsys):
    code, text = _cli("export", "--graph", "nospan:5:1", "--out", str(tmp_path / "l.npz"))
    assert code == 0 and "note: graph nospan:5:1 has no directed spanning tree" in text
    from verify.report import readable_mode

    # the mode a report's files get (mkstemp's would be private)
    assert (tmp_path / "l.npz").stat().st_mode & 0o777 == readable_mode()
    code, _ = _cli("export", "--graph", "ring:4", "--graph", "ring:5", "--out",
                   str(tmp_path / "m.npz"))
    assert code == 2 and "expected one graph, got 2" in capsys.readouterr().err
    assert not (tmp_path / "m.npz").exists()
    # negative control: a graph with a spanning tree has no such note
    code, text = _cli("export", "--graph", "ring:4", "--out", str(tmp_path / "r.npz"))
    assert code == 0 and "note:" not in text


def test_simulate_says_which_rho_it_leaves_out(tmp_path):
    code, text = _cli("simulate", "--model", "double-integrator", "--graph", "ring:4",
                      "--rho", "2,3,4,5", "--out", str(tmp_path / "s"))
    assert code == 0 and "not drawn: 3" in text
    doc = json.loads((tmp_path / "s" / "simulate.json").read_text())
    assert "not drawn: 3" in doc["notes"][0]


def test_simulate_on_the_papers_model_uses_the_selections_rho_and_delta(tmp_path):
    # the paper's model with --rho (and --delta): the user's cases, not the paper's example
    # in its name
    code, _ = _cli("simulate", "--model", "paper", "--graph", "paper-N3", "--rho", "2,3",
                   "--delta", "0.001", "--out", str(tmp_path / "s"))
    assert code == 0
    (fig,) = json.loads((tmp_path / "s" / "simulate.json").read_text())["figures"]
    assert [(r["rho"], r["delta"]) for r in fig["data"]["noise"]] == [(2.0, 0.001),
                                                                      (3.0, 0.001)]
    assert not fig["title"].startswith("Figure 2")
    # negative control: the default selection is the paper's example, named as such
    code, _ = _cli("simulate", "--graph", "paper-N3", "--out", str(tmp_path / "p"))
    assert code == 0
    (fig,) = json.loads((tmp_path / "p" / "simulate.json").read_text())["figures"]
    assert [(r["rho"], r["delta"]) for r in fig["data"]["noise"]] == [
        (4.0, 0.0004), (6.0, 0.0004), (10.0, 0.0004)]
    assert fig["title"].startswith("Figure 2 (Case I")


def test_simulate_says_which_rho_have_no_q_rho(tmp_path):
    # a non-minimum-phase agent (zero at s = 2): Q_rho exists at rho = 1, not at rho = 10;
    # the note must say that, not blame the three-rho limit
    model = tmp_path / "nmp.toml"
    model.write_text('name = "nmp"\nA = [[0, 1, 0], [0, 0, 1], [0, 0, 0]]\n'
                     'B = [[0], [0], [1]]\nE = [[0], [0], [1]]\nC = [[-2, 0, 1]]\n')
    code, text = _cli("simulate", "--model", str(model), "--graph", "ring:3", "--rho", "1,10",
                      "--out", str(tmp_path / "s"))
    assert code == 0
    assert "no Q_rho at rho = 10" in text and "at most three rho" not in text
    code, _ = _cli("export", "--model", str(model), "--graph", "ring:3", "--protocol",
                   "partial", "--rho", "10", "--out", str(tmp_path / "l.json"))
    assert code == 2 and not (tmp_path / "l.json").exists()
