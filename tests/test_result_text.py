"""str() of the Python interface's results is what the command prints (issue 21)."""

import io
import re

import verify
from verify import cli


def _cli(*argv):
    out = io.StringIO()
    code = cli.main(list(argv), out=out)
    return code, out.getvalue()


def _untimed(text):
    return re.sub(r"\(\d+\.\d s\)", "(T s)", text).strip().splitlines()


def test_str_of_a_run_is_the_verdict_table():
    run = verify.run(graphs=["paper-N3"], claims="cond.*", rho=[4])
    code, printed = _cli("run", "--graph", "paper-N3", "--claims", "cond.*", "--rho", "4", "-q")
    assert code == run.exit_code
    assert _untimed(str(run)) == _untimed(printed)
    assert "cond.spanning_tree" in str(run) and "<RunResult" in repr(run)


def test_str_of_norms_is_the_norms_table():
    res = verify.compute_norms(verify.selection(graphs=["paper-N3"], rho=[4], delta=0.0004),
                               protocols=["full"])
    code, printed = _cli("norms", "--graph", "paper-N3", "--rho", "4", "--delta", "0.0004",
                         "--protocol", "full", "-q")
    assert code == 0 and str(res).strip() == printed.strip()
    assert "1.87273" in str(res)      # Protocol 1's H2 on paper-N3 at rho = 4


def test_str_of_a_report_is_what_the_command_prints_after_the_table(tmp_path):
    run = verify.run(graphs=["paper-N3"], claims="cond.*", rho=[4])
    rep = verify.make_report(run, out=tmp_path / "r", gamma=[])
    assert str(rep).startswith(f"report written to {rep.out}/: results.json")
    code, printed = _cli("report", "--graph", "paper-N3", "--claims", "cond.*", "--rho", "4",
                         "--gamma", "none", "-q", "--out", str(tmp_path / "r2"))
    assert code == 0 and printed.strip().endswith(
        str(rep).replace(str(rep.out), str((tmp_path / "r2").absolute())))


def test_verbose_table_is_not_garbled():
    # a regression found by a new user: with -v the rows wrap over several lines, and the
    # table's tail was cut by a line count, repeating rows
    code, printed = _cli("run", "--graph", "paper-N3", "--claims", "cond.*", "--rho", "4",
                         "-v", "-q")
    starts = [line.split()[0] for line in printed.splitlines()
              if line.startswith("cond.")]
    assert sorted(starts) == sorted(set(starts)) and len(starts) == 6
    assert printed.count(" claims: ") == 1


def test_not_applicable_claims_are_not_counted_as_unproved():
    run = verify.run(graphs=["nospan:5:1"], claims="cond.*,thm1.sync,thm1.hurwitz_T2", rho=[4])
    line = next(x for x in str(run).splitlines() if x.startswith("proofs:"))
    assert "2 not applicable (a hypothesis fails: nothing to prove)" in line
    assert "; 0 numerical" in line
    # negative control: on a graph with a spanning tree nothing is set aside
    run = verify.run(graphs=["paper-N3"], claims="cond.*,thm1.sync", rho=[4])
    line = next(x for x in str(run).splitlines() if x.startswith("proofs:"))
    assert "not applicable" not in line


def test_the_terminal_names_the_papers_labels(capsys):
    # the necessity claims cite the protocol form (protoco1) and the Riccati equation
    # (arespecial); the terminal prints names, results.json keeps the labels
    from verify.claims.paper_names import LABELS

    run = verify.run(model="oscillator", graphs=["ring:4"], rho=[2, 8],
                     claims=["nec.closed_lhp"])
    code = cli.main(["run", "--model", "oscillator", "--graph", "ring:4", "--rho", "2,8",
                     "--claims", "nec.closed_lhp", "--explain", "nec.closed_lhp", "-v"])
    printed = " ".join(capsys.readouterr().out.split())   # the wrapping undone
    assert code == run.exit_code
    leaked = [k for k in LABELS if f"({k})" in printed]
    assert not leaked, leaked
    assert "the protocol form of Problem 1" in printed and "Theorem 1, part 1" in printed
    assert "(protoco1)" in run["nec.closed_lhp"].reason      # the recorded text, unchanged
    # the counts and graphs of the witness read as text, not as Python containers
    assert "{'" not in printed and "['" not in printed


def test_a_claims_result_prints_as_a_paragraph_not_as_a_dataclass():
    run = verify.run(model="oscillator", graphs=["ring:4"], rho=[2, 8],
                     claims=["nec.closed_lhp", "cond.stabilizable"])
    result = run["nec.closed_lhp"]
    text = str(result)
    assert text.startswith("nec.closed_lhp: holds (symbolic): witness:")
    assert "\n" not in text and "Case(" not in text and "np.float64" not in text
    assert "(protoco1)" not in text and "the protocol form of Problem 1" in text
    assert len(repr(result)) <= 170 and repr(result).startswith("<Result nec.closed_lhp")
    # the whole account is the command's --explain
    code, printed = _cli("run", "--model", "oscillator", "--graph", "ring:4", "--rho", "2,8",
                         "--claims", "nec.closed_lhp,cond.stabilizable", "--explain",
                         "nec.closed_lhp", "-q")
    assert run.explain("nec.closed_lhp") in printed


def test_the_run_names_the_hypotheses_that_fail(tmp_path):
    model = tmp_path / "b0.toml"
    model.write_text('name = "b0"\nA = [[0, 1], [0, 0]]\nB = [[0], [0]]\nE = [[0], [0]]\n'
                     'C = [[1, 0]]\n')
    code, printed = _cli("run", "--model", str(model), "--graph", "ring:3", "--rho", "4",
                         "--claims", "cond.*")
    assert code == 0       # the contract: not_applicable is not a failure of the run
    assert ("hypotheses that fail for this input: cond.stabilizable, "
            "cond.min_phase_left_invertible;") in printed
    # negative control: the paper's model fails none, and the line is absent
    code, printed = _cli("run", "--graph", "paper-N3", "--rho", "4", "--claims", "cond.*")
    assert code == 0 and "hypotheses that fail" not in printed


def test_list_and_error_lines_name_the_papers_labels(capsys):
    from verify.claims.paper_names import LABELS

    code, printed = _cli("list")
    assert code == 0 and "Theorem 1, part 1(a)" in printed
    assert not [k for k in LABELS if f"({k})" in printed]
    code, _ = _cli("export", "--graph", "ring:3", "--protocol", "partial", "--delta", "5",
                   "--rho", "4", "--out", "unused.json")
    err = capsys.readouterr().err
    assert code == 2 and "the Riccati equation of Q_rho" in err and "arespecial" not in err
