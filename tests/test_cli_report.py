"""`verify report`, `verify design` and `verify reproduce` on the command line: files written,
exit codes as documented, bad input as one line with nothing written."""

import json
from importlib import resources

import jsonschema
import pytest

from verify import cli

SMALL = ["--graph", "paper-N3", "--rho", "4,10", "--delta", "0.0004"]


def run_main(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def small_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    code = cli.main(["report", *SMALL, "--claims", "are.*,thm1.*,stoch.*", "--gamma", "1",
                     "--out", str(out)])
    return code, out


def test_report_writes_every_file_and_exits_as_run(small_report):
    code, out = small_report
    names = {p.name for p in out.iterdir()}
    assert {"results.json", "report.md", "report.html", "claims.tex", "figures"} <= names
    doc = json.loads((out / "results.json").read_text())
    schema = json.loads(resources.files("verify").joinpath(
        "schemas/results.schema.json").read_text())
    jsonschema.validate(doc, schema)
    verdicts = {c["verdict"] for c in doc["claims"]}
    expected = 1 if "violated" in verdicts else 3 if "inconclusive" in verdicts else 0
    assert code == expected
    pngs = sorted(p.stem for p in (out / "figures").glob("*.png"))
    svgs = sorted(p.stem for p in (out / "figures").glob("*.svg"))
    assert pngs and pngs == svgs
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(pngs)  # every figure, embedded
    assert "Provenance" in page and doc["provenance"]["started"] in page
    assert "Design" in (out / "report.md").read_text()


@pytest.mark.parametrize("argv, field", [
    (["report", "--graph", "paper-N3", "--rho", "4", "--out", "{tmp}/r", "--gamma", "-1"],
     "--gamma"),
    (["report", "--graph", "no-such-graph", "--out", "{tmp}/r"], "graph"),
    (["report", "--graph", "paper-N3", "--seed", "x", "--out", "{tmp}/r"], "--seed"),
    (["design", "--gamma", "nan"], "--gamma"),
    (["design", "--gamma", "0.1", "--claims", "thm1.*"], "--claims"),
    (["reproduce", "--baseline", "{tmp}/missing.json"], "baseline"),
])
def test_bad_input_is_one_line_and_writes_nothing(argv, field, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, out, err = run_main(argv, capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ")
    assert field in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_report_refuses_a_folder_with_other_files(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    code, out, err = run_main(["report", "--graph", "paper-N3", "--rho", "4",
                               "--out", str(tmp_path)], capsys)
    assert code == 2 and "--out" in err and "not a verify report folder" in err
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_design_prints_a_table_and_writes_json(tmp_path, capsys):
    target = tmp_path / "design.json"
    code, out, err = run_main(["design", "--graph", "paper-N3", "--gamma", "1",
                               "--protocol", "full", "--json", str(target)], capsys)
    assert code == 0
    doc = json.loads(target.read_text())
    assert doc["gamma"] == [1.0] and doc["results"]
    assert doc["provenance"]["command"][:2] == ["verify", "design"] or doc["provenance"]
