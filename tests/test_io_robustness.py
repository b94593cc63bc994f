"""Input and output robustness: non-finite numbers in JSON documents, output paths checked
before any work, exceptions outside the claims (exit 4), and the printed table (--explain,
-v, the mark of a search beyond the selection)."""

import io
import json
import math
import os
import subprocess
import sys
import threading
import time
from importlib import resources

import jsonschema
import numpy as np
import pytest

from verify import cli
from verify import report
from verify.claims import Case, Claim, Result, Rigor, Verdict
from verify.core.errors import InputError
from verify.claims.workspace import default_selection

INF, NAN = float("inf"), float("nan")


def schema(name):
    return json.loads(resources.files("verify").joinpath(f"schemas/{name}").read_text())


def fake_claim(cid="test.fake", uses=("test.dep",)):
    return Claim(cid, "Lemma 0 (fake)", "A statement that is made up for the test.", uses,
                 check=None)


def nonfinite_result():
    cases = [
        Case("paper-N3", 4.0, 0.0004, INF, 1.0, Verdict.VIOLATED,
             lhs_enclosure=[np.float64(1.0), np.float64(INF)],
             rhs_enclosure=[-INF, INF],
             extra={"reason": "lhs blew up", "ratio": np.float64(NAN),
                    "series": np.array([1.0, INF, -INF, NAN])}),
        Case("paper-N20", np.float64(6.0), None, NAN, -INF, Verdict.INCONCLUSIVE,
             extra={"bounds": (np.float32(INF), 2), "count": np.int64(3), "ok": np.bool_(True)}),
        Case(None, INF, None, None, None, Verdict.NOT_APPLICABLE),
    ]
    return Result(fake_claim(), Verdict.VIOLATED, Rigor.NUMERICAL, "lhs is infinite",
                  coverage="2 graphs", method="made up", margin=-INF,
                  tolerance={"rtol": 1e-9, "cap": INF}, cases=cases,
                  witness={"rho": INF, "matrix": np.array([[1.0, NAN], [-INF, 0.0]]),
                           "nested": [{"x": np.float64(-INF)}, (NAN,)]},
                  details={"sup": INF, "per_rho": {4.0: NAN, 1e8: -INF},
                           "searched_beyond": {"rho_max": 1e8, "why": "the sup is at infinity"},
                           "deep": {"a": [[{"b": np.array([INF])}]]}})


def walk(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from walk(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from walk(v)
    else:
        yield obj


# ----------------------------------------------------------------------------- JSON


def test_results_document_full_of_nonfinite_numbers_validates():
    doc = report.results_document([nonfinite_result()], default_selection(), ["verify", "x"])
    text = report.to_json(doc)  # used to raise ValueError: Out of range float values
    back = json.loads(text)
    jsonschema.validate(back, schema("results.schema.json"))
    leaves = list(walk(back))
    assert not any(isinstance(v, float) and not math.isfinite(v) for v in leaves)
    claim = back["claims"][0]
    assert claim["margin"] == "-inf"
    assert claim["details"]["sup"] == "inf"
    assert claim["details"]["per_rho"] == {"4.0": "nan", "100000000.0": "-inf"}
    assert claim["details"]["deep"] == {"a": [[{"b": ["inf"]}]]}
    assert claim["witness"]["matrix"] == [[1.0, "nan"], ["-inf", 0.0]]
    assert claim["witness"]["nested"] == [{"x": "-inf"}, ["nan"]]
    assert claim["tolerance"]["cap"] == "inf"
    first, second, third = claim["cases"]
    assert first["lhs"] == "inf" and first["lhs_enclosure"] == [1.0, "inf"]
    assert first["rhs_enclosure"] == ["-inf", "inf"]
    assert first["ratio"] == "nan" and first["series"] == [1.0, "inf", "-inf", "nan"]
    assert second["lhs"] is None and second["rhs"] == "-inf"  # Case.to_dict's own rule
    assert second["bounds"] == ["inf", 2] and second["count"] == 3 and second["ok"] is True
    assert third["rho"] == "inf"


def test_schema_refuses_other_strings_for_numbers():
    doc = json.loads(report.to_json(report.results_document(
        [nonfinite_result()], default_selection(), ["verify"])))
    doc["claims"][0]["cases"][0]["lhs_enclosure"] = [1.0, "infinity"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema("results.schema.json"))


def test_norms_document_with_nonfinite_numbers_validates():
    rec = {"graph": "g", "N": 3, "protocol": "full", "rho": 4.0, "delta": None,
           "delta_how": None, "P": [[1.0]], "spectral_abscissa": np.float64(-INF),
           "h2_xbar": INF, "h2_xbar_bounds": [1.0, INF], "h2_pairwise_max": np.float64(NAN),
           "h2_pairwise_argmax": [1, 2], "hinf_xbar": {"lower": 1.0, "upper": np.inf},
           "status": "ok"}
    doc = {"schema": "verify.norms/1", "provenance": report.provenance(["verify"]),
           "inputs": default_selection().inputs_dict(), "records": [rec]}
    back = json.loads(report.to_json(doc))
    jsonschema.validate(back, schema("norms.schema.json"))
    (r,) = back["records"]
    assert (r["h2_xbar"], r["h2_pairwise_max"], r["spectral_abscissa"]) == ("inf", "nan", "-inf")
    assert r["hinf_xbar"]["upper"] == "inf"


def test_to_json_still_refuses_unknown_objects():
    with pytest.raises(TypeError, match="not JSON serializable"):
        report.to_json({"x": object()})


# ----------------------------------------------------------------------------- output paths


def run_main(argv):
    out, err = io.StringIO(), io.StringIO()
    old = sys.stderr
    sys.stderr = err
    try:
        code = cli.main(argv, out=out)
    finally:
        sys.stderr = old
    return code, out.getvalue(), err.getvalue()


def one_error_line(err, field):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("command", ["run", "norms"])
def test_json_path_is_a_directory(tmp_path, command, no_work):
    for target in (str(tmp_path), str(tmp_path / "new") + os.sep):
        code, _, err = run_main([command, "--json", target])
        assert code == 2
        assert "directory" in one_error_line(err, "--json")
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("command", ["run", "norms"])
def test_json_path_under_a_regular_file(tmp_path, command, no_work):
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    for target in (plain / "out.json", plain / "deeper" / "out.json"):
        code, _, err = run_main([command, "--json", str(target)])
        assert code == 2
        assert "not a directory" in one_error_line(err, "--json")
    assert plain.read_text() == "x"


@pytest.mark.parametrize("command", ["run", "norms"])
def test_json_path_not_writable(tmp_path, command, no_work, monkeypatch):
    def refuse(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(report.tempfile, "mkstemp", refuse)
    code, _, err = run_main([command, "--json", str(tmp_path / "sub" / "out.json")])
    assert code == 2
    assert "cannot write in" in one_error_line(err, "--json") and "Permission denied" in err
    assert not (tmp_path / "sub").exists()


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_json_path_in_proc_is_refused(no_work):
    code, _, err = run_main(["run", "--json", "/proc/verify-no-such-dir/out.json"])
    assert code == 2 and "cannot write in" in one_error_line(err, "--json")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="permission bits do not bind root")
def test_json_path_in_read_only_folder(tmp_path, no_work):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        code, _, err = run_main(["norms", "--json", str(folder / "out.json")])
    finally:
        folder.chmod(0o700)
    assert code == 2 and "cannot write in" in one_error_line(err, "--json")


def test_empty_json_path_is_refused(no_work):
    code, _, err = run_main(["run", "--json", ""])
    assert code == 2
    one_error_line(err, "--json")


def test_bad_output_path_fails_before_the_default_run(tmp_path):
    """The default selection takes minutes; a bad path must fail at once, as one line."""
    for command in ("run", "norms"):
        t0 = time.time()
        proc = subprocess.run([sys.executable, "-m", "verify", command, "--json",
                               str(tmp_path)], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and time.time() - t0 < 30
        one_error_line(proc.stderr, "--json")


def test_check_output_path_accepts_stdout_new_folders_and_files(tmp_path):
    report.check_output_path("-")
    report.check_output_path(tmp_path / "a" / "b" / "out.json")
    existing = tmp_path / "old.json"
    existing.write_text("{}")
    report.check_output_path(existing)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.json"]  # probe removed
    with pytest.raises(InputError, match="^--out: "):
        report.check_output_path(tmp_path, "--out")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs mkfifo")
def test_write_atomic_writes_into_a_pipe_instead_of_replacing_it(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()), daemon=True)
    reader.start()
    report.check_output_path(fifo)
    report.write_atomic(fifo, "hello\n")
    reader.join(10)
    assert got == ["hello\n"]
    assert fifo.is_fifo()


def test_write_atomic_keeps_a_symlink(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    report.write_atomic(link, "new")
    assert link.is_symlink() and target.read_text() == "new"


# ----------------------------------------------------------------------------- exit 4


def fake_run(results):
    def run_claims(selected, ws, on_result=None):
        for r in results:
            if on_result:
                on_result(r)
        return list(results)

    return run_claims


@pytest.fixture
def fake_claims(monkeypatch):
    """Replace the claims of a run by hand-made results (returns a setter)."""
    def use(results):
        monkeypatch.setattr(cli.claims, "select", lambda patterns=None: [r.claim for r in results])
        monkeypatch.setattr(cli.claims, "run_claims", fake_run(results))

    return use


def holds(cid, reason="fine", **details):
    return Result(fake_claim(cid, ()), Verdict.HOLDS, Rigor.NUMERICAL, reason,
                  coverage="1 graph", method="by hand", margin=0.5, details=details)


def test_exception_while_writing_output_is_an_internal_error(tmp_path, fake_claims, monkeypatch):
    fake_claims([holds("test.a")])

    def broken(path, text):
        raise RuntimeError("disk\nfull")

    monkeypatch.setattr(report, "write_atomic", broken)
    code, out, err = run_main(["run", "--json", str(tmp_path / "r.json")])
    assert code == cli.EXIT_INTERNAL == 4
    lines = err.strip().splitlines()
    assert lines == ["error: internal error: RuntimeError: disk full"]
    assert "test.a" in out  # the table was printed before


def test_exception_in_a_command_is_an_internal_error(monkeypatch):
    def broken(args):
        raise KeyError("oops")

    monkeypatch.setattr(cli, "selection_from", broken)
    code, _, err = run_main(["norms"])
    assert code == 4 and err.strip().splitlines() == ["error: internal error: KeyError: 'oops'"]


def test_internal_error_in_a_subprocess_has_no_traceback(tmp_path):
    code = ("import sys; from verify import cli, report\n"
            "def boom(*a, **k): raise ZeroDivisionError('bad luck')\n"
            "cli.selection_from = boom\n"
            "sys.exit(cli.main(['run']))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 4 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == "error: internal error: ZeroDivisionError: bad luck"


# ----------------------------------------------------------------------------- the table

LONG = ("the bound fails at the largest rho of the sweep because the Gramian grows like "
        "rho squared while the paper's constant stays put; " * 6).strip()


def test_long_reasons_are_cut_with_a_hint_and_shown_by_verbose(fake_claims):
    fake_claims([holds("test.long", LONG), holds("test.short")])
    code, out, _ = run_main(["run"])
    assert code == 0
    row = next(line for line in out.splitlines() if line.startswith("test.long"))
    assert row.endswith("...") and len(row) <= report.TABLE_WIDTH
    assert "1 reason(s) cut at '...': -v prints them in full" in out
    code, out, _ = run_main(["run", "-v"])
    assert code == 0 and "cut at" not in out
    lines = out.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("test.long"))
    reason_col = len(report._row_prefix(holds("test.long")))
    block = [lines[k]] + [line for line in lines[k + 1:k + 12] if line.startswith(" " * reason_col)
                          and line.strip()]
    assert all(len(line) <= report.TABLE_WIDTH for line in block)
    assert " ".join(line[reason_col:].strip() for line in block) == LONG
    long_form = run_main(["run", "--verbose"])[1].splitlines()
    assert long_form[k:k + len(block)] == block


def test_searched_beyond_marks_the_row_and_explains_the_mark(fake_claims):
    beyond = holds("test.beyond", "holds on the selection and beyond",
                   searched_beyond={"rho_max": 1e8, "why": "the supremum is approached as "
                                    "rho -> infinity"})
    fake_claims([holds("test.plain"), beyond])
    code, out, _ = run_main(["run"])
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith("test.")}
    assert "test.beyond*" in rows and "test.plain" in rows and "test.plain*" not in rows
    notes = [line for line in out.splitlines() if line.startswith("* ")]
    assert notes == ["* searched beyond the selection's rho: up to rho = 1e+08 (test.beyond); "
                     "see --explain ID"]
    # absent, None or empty: no mark, no note
    fake_claims([holds("test.a", searched_beyond=None), holds("test.b", searched_beyond={})])
    out = run_main(["run"])[1]
    assert "*" not in out


def test_explain_prints_everything_about_a_claim(fake_claims):
    r = nonfinite_result()
    fake_claims([holds("test.dep"), r, holds("test.other")])
    code, out, _ = run_main(["run", "--explain", "test.fake", "--explain", "test.dep,test.dep"])
    assert code == 1  # violated
    text = out[out.index("== test.dep:"):]
    assert text.count("== test.dep:") == 1 and "== test.other" not in text
    block = text[text.index("== test.fake *: violated (numerical) =="):]
    for piece in ("ref:       Lemma 0 (fake)", "statement: A statement that is made up",
                  "uses:      test.dep", "reason:    lhs is infinite", "coverage:  2 graphs",
                  "method:    made up", "margin:    -inf (relative)", "rho_max = 1e+08",
                  "the sup is at infinity", "witness:   {"):
        assert piece in block, piece
    witness = block[block.index("witness:") + len("witness:"):]
    assert json.loads(witness) == json.loads(report.to_json(r.witness))


def test_explain_checks_its_ids_before_any_work(fake_claims):
    fake_claims([holds("test.a")])
    code, _, err = run_main(["run", "--explain", "nosuch.claim"])
    assert code == 2 and "no claim id matches 'nosuch.claim'" in one_error_line(err, "--explain")
    code, _, err = run_main(["run", "--explain", ","])
    assert code == 2
    one_error_line(err, "--explain")


def test_explain_refuses_a_claim_outside_the_selection():
    code, _, err = run_main(["run", "--graph", "paper-N3", "--rho", "4", "--claims",
                             "cond.spanning_tree", "--explain", "thm2.sync"])
    assert code == 2 and "not in the selection" in one_error_line(err, "--explain")


def test_compact_json_keeps_short_containers_on_one_line():
    text = report.compact_json({"a": [1, 2, 3], "b": {"c": INF}, "d": list(range(40))},
                               width=40)
    assert '"a": [1, 2, 3]' in text and '"b": {"c": "inf"}' in text
    assert json.loads(text) == {"a": [1, 2, 3], "b": {"c": "inf"}, "d": list(range(40))}
    assert len(text.splitlines()) > 40  # the long list is one item per line
    assert report.compact_json({"x": [1, NAN]}) == '{"x": [1, "nan"]}'
