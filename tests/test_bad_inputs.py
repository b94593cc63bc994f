"""The bad-input harness: every subcommand fed bad numbers, non-finite values, empty and
malformed fields, wrong shapes, missing or unreadable files, bad TOML/JSON/CSV, unwritable
output paths, duplicates and unknown names. Each must end in exit 2 with exactly one line
``error: ...`` on standard error naming the field or flag, no traceback, nothing written, and
no computation started (run in-process through verify.cli.main, so the file stays fast)."""

import json
import os

import pytest

from verify import cli

MODEL = ('name = "m"\nA = [[0, 1, 0], [0, 0, 1], [0, 0, 0]]\nB = [[0], [0], [1]]\n'
         'C = [[1, 0, 0]]\nE = [[0], [0], [1]]\n')

#: Input files the cases refer to as {in}/NAME (written before each case).
FILES = {
    "nan.toml": MODEL.replace("[0, 0, 1], [0, 0, 0]]", "[0, 0, nan], [0, 0, 0]]"),
    "inf.toml": MODEL.replace("[[0], [0], [1]]\nC", "[[0], [0], [inf]]\nC"),
    "huge.toml": MODEL.replace("[[0, 1, 0]", "[[0, 1e300, 0]"),
    "tiny.toml": MODEL.replace("[[0, 1, 0]", "[[0, 1, 1e-200]"),
    "syntax.toml": MODEL.replace("B = [[0], [0], [1]]", "B = [[0], [0], [1]"),
    "no-E.toml": MODEL.replace("E = [[0], [0], [1]]\n", ""),
    "B-rows.toml": MODEL.replace("B = [[0], [0], [1]]", "B = [[0], [1]]"),
    "A-nonsquare.toml": MODEL.replace("[[0, 1, 0], [0, 0, 1], [0, 0, 0]]",
                                      "[[0, 1, 0], [0, 0, 1]]"),
    "A-ragged.toml": MODEL.replace("[0, 0, 0]]", "[0, 0]]"),
    "A-string.toml": MODEL.replace("[[0, 1, 0]", '[["x", 1, 0]'),
    "A-empty.toml": MODEL.replace("[[0, 1, 0], [0, 0, 1], [0, 0, 0]]", "[]"),
    "A-1d.toml": MODEL.replace("[[0, 1, 0], [0, 0, 1], [0, 0, 0]]", "[0, 1, 0]"),
    "A-bool.toml": MODEL.replace("[[0, 1, 0]", "[[true, 1, 0]"),
    "extra-key.toml": MODEL + "F = [[1]]\n",
    "name-empty.toml": MODEL.replace('name = "m"', 'name = ""'),
    "model.json": '{"A": [[0, 1], [0, 0]], "B": [[0], [1]],',
    "model.txt": "A = 1\n",
    "empty.toml": "",
    "good.toml": MODEL,
    "good.csv": "2,1\n3,2\n",
    "self-loop.csv": "1,2\n2,2\n",
    "negative.csv": "1,2,-1\n2,3\n",
    "node-zero.csv": "0,1\n1,2\n",
    "out-of-range.csv": "# N = 3\n1,2\n2,5\n",
    "semicolon.csv": "1;2\n2;3\n",
    "weight-nan.csv": "1,2,nan\n",
    "weight-huge.csv": "2,1,1e300\n3,2,1\n",
    "weight-tiny.csv": "2,1,1e-200\n3,2,1\n",
    "weight-huge.toml": "N = 3\nedges = [[2, 1, 1e20], [3, 2]]\n",
    "adjacency-huge.json": '{"N": 2, "adjacency": [[0, 0], [1e17, 0]]}',
    "duplicate-edge.csv": "1,2\n1,2\n",
    "empty.csv": "",
    "two-counts.csv": "# N = 3\n# N = 4\n1,2\n",
    "no-N.toml": "edges = [[2, 1]]\n",
    "edge-beyond-N.toml": "N = 3\nedges = [[2, 1], [4, 3]]\n",
    "adjacency-nonsquare.json": '{"adjacency": [[0, 1], [1, 0], [0, 0]]}',
    "adjacency-diagonal.json": '{"adjacency": [[1, 1], [1, 0]]}',
    "graph-syntax.toml": "N = 3\nedges = [[2, 1]\n",
    "not-json.json": "{not json",
    "array.json": "[1, 2, 3]",
    "wrong-schema.json": json.dumps({"schema": "something/else", "claims": []}),
    "plain": "x",
}

# (argv, the field or flag the error line must name); {in}: the input folder, {out}: a
# folder for outputs (must stay empty), {dir}: an existing folder holding a stranger's file
CASES = [
    # numbers: --rho
    (["run", "--rho", ""], "--rho"),
    (["run", "--rho", "abc"], "--rho"),
    (["run", "--rho", "nan"], "--rho"),
    (["run", "--rho", "inf"], "--rho"),
    (["run", "--rho", "-1"], "--rho"),
    (["run", "--rho", "0"], "--rho"),
    (["run", "--rho", "1e300"], "--rho"),
    (["run", "--rho", "4,,10"], "--rho"),
    (["run", "--rho", "4,4"], "--rho"),
    (["norms", "--rho", "10,1e1"], "--rho"),
    (["report", "--rho", "-4", "--out", "{out}/r"], "--rho"),
    # --delta
    (["run", "--delta", "zero"], "--delta"),
    (["run", "--delta", "-0.1"], "--delta"),
    (["run", "--delta", "nan"], "--delta"),
    (["norms", "--delta", "inf"], "--delta"),
    (["norms", "--delta", "0"], "--delta"),
    (["design", "--gamma", "1", "--delta", "1e-300"], "--delta"),
    # --seed, --claims, --explain, --what
    (["run", "--seed", "x"], "--seed"),
    (["run", "--seed", "-1"], "--seed"),
    (["run", "--seed", "1.5"], "--seed"),
    (["run", "--claims", "nosuch.*"], "--claims"),
    (["run", "--claims", " , "], "--claims"),
    (["norms", "--claims", "thm1.*"], "--claims"),
    (["run", "--explain", "nosuch.*"], "--explain"),
    (["norms", "--what", "bogus"], "--what"),
    (["norms", "--what", ""], "--what"),
    (["norms", "--what", "h2,h2"], "--what"),
    (["design", "--gamma", "0.1,0.1"], "--gamma"),
    # --gamma
    (["design", "--gamma", "0"], "--gamma"),
    (["design", "--gamma", "-1"], "--gamma"),
    (["design", "--gamma", "nan"], "--gamma"),
    (["design", "--gamma", "inf"], "--gamma"),
    (["design", "--gamma", ""], "--gamma"),
    (["design", "--gamma", "1,,2"], "--gamma"),
    (["report", "--gamma", "abc", "--out", "{out}/r"], "--gamma"),
    # models: names, files, shapes, entries
    (["run", "--model", ""], "--model"),
    (["run", "--model", "nosuchmodel"], "--model"),
    (["run", "--model", "{in}/missing.toml"], "--model"),
    (["run", "--model", "{in}"], "--model"),
    (["run", "--model", "{in}/nan.toml"], "--model {in}/"),
    (["run", "--model", "{in}/inf.toml"], "--model {in}/"),
    (["run", "--model", "{in}/huge.toml"], "--model {in}/"),
    (["norms", "--model", "{in}/tiny.toml"], "--model {in}/"),
    (["run", "--model", "{in}/syntax.toml"], "--model {in}/"),
    (["run", "--model", "{in}/no-E.toml"], "--model {in}/"),
    (["run", "--model", "{in}/B-rows.toml"], "--model {in}/"),
    (["design", "--gamma", "1", "--model", "{in}/A-nonsquare.toml"], "--model {in}/"),
    (["run", "--model", "{in}/A-ragged.toml"], "--model {in}/"),
    (["run", "--model", "{in}/A-string.toml"], "--model {in}/"),
    (["run", "--model", "{in}/A-empty.toml"], "--model {in}/"),
    (["run", "--model", "{in}/A-1d.toml"], "--model {in}/"),
    (["run", "--model", "{in}/A-bool.toml"], "--model {in}/"),
    (["run", "--model", "{in}/extra-key.toml"], "--model {in}/"),
    (["run", "--model", "{in}/name-empty.toml"], "--model {in}/"),
    (["run", "--model", "{in}/model.json"], "--model {in}/"),
    (["run", "--model", "{in}/model.txt"], "--model"),
    (["run", "--model", "{in}/empty.toml"], "--model {in}/"),
    (["sweep", "--db", "{out}/s.sqlite", "--model", "{in}/huge.toml"], "--model {in}/"),
    # graphs: names, families, files
    (["run", "--graph", ""], "--graph"),
    (["run", "--graph", "foo"], "--graph"),
    (["run", "--graph", "paper-N4"], "--graph"),
    (["run", "--graph", "path:x"], "--graph"),
    (["run", "--graph", "path:1"], "--graph"),
    (["run", "--graph", "ring:-3"], "--graph"),
    (["run", "--graph", "random:5"], "--graph"),
    (["norms", "--graph", "complete:100000"], "--graph"),
    (["run", "--graph", "paper-N3", "--graph", "path:3"], "--graph"),
    (["run", "--graph", "{in}/missing.csv"], "--graph"),
    (["run", "--graph", "{in}/self-loop.csv"], "--graph {in}/self-loop.csv: line 2"),
    (["run", "--graph", "{in}/negative.csv"], "--graph {in}/negative.csv: line 1"),
    (["run", "--graph", "{in}/node-zero.csv"], "--graph {in}/node-zero.csv: line 1"),
    (["run", "--graph", "{in}/out-of-range.csv"], "--graph {in}/out-of-range.csv: line 3"),
    (["run", "--graph", "{in}/semicolon.csv"], "--graph {in}/semicolon.csv: line 1"),
    (["run", "--graph", "{in}/weight-nan.csv"], "--graph {in}/weight-nan.csv: line 1"),
    (["run", "--graph", "{in}/weight-huge.csv"], "--graph {in}/weight-huge.csv: line 1"),
    (["run", "--graph", "{in}/weight-tiny.csv"], "--graph {in}/weight-tiny.csv: line 1"),
    (["norms", "--graph", "{in}/weight-huge.toml"], "--graph {in}/weight-huge.toml: edges[0]"),
    (["run", "--graph", "{in}/adjacency-huge.json"],
     "--graph {in}/adjacency-huge.json: adjacency"),
    (["run", "--graph", "{in}/duplicate-edge.csv"], "--graph {in}/duplicate-edge.csv: line"),
    (["run", "--graph", "{in}/empty.csv"], "--graph {in}/empty.csv: edges"),
    (["run", "--graph", "{in}/two-counts.csv"], "--graph {in}/two-counts.csv: line 2"),
    (["run", "--graph", "{in}/no-N.toml"], "--graph {in}/no-N.toml: N"),
    (["run", "--graph", "{in}/edge-beyond-N.toml"], "--graph {in}/edge-beyond-N.toml: edges"),
    (["run", "--graph", "{in}/adjacency-nonsquare.json"],
     "--graph {in}/adjacency-nonsquare.json: adjacency"),
    (["run", "--graph", "{in}/adjacency-diagonal.json"],
     "--graph {in}/adjacency-diagonal.json: adjacency"),
    (["norms", "--graph", "{in}/graph-syntax.toml"],
     "--graph {in}/graph-syntax.toml: malformed TOML"),
    # names too long for the file system (ENAMETOOLONG): refused, not an OSError; a name
    # that fits but whose temporary (".NAME.xxxxxxxx.tmp") would not, refused before the work
    (["run", "--claims", "cond.*", "--json", "{out}/" + "z" * 250], "--json"),
    (["report", "--claims", "cond.*", "--out", "{out}/" + "z" * 250], "--out"),
    (["sweep", "--N", "5", "--db", "{out}/" + "z" * 250], "--db"),
    (["run", "--json", "{out}/" + "y" * 300 + ".json"], "--json"),
    (["report", "--out", "{out}/" + "y" * 300], "--out"),
    (["simulate", "--out", "{out}/" + "y" * 300], "--out"),
    (["sweep", "--db", "{out}/" + "y" * 300], "--db"),
    (["run", "--model", "{in}/" + "y" * 300 + ".toml"], "--model"),
    (["run", "--graph", "{in}/" + "y" * 300 + ".csv"], "--graph"),
    (["reproduce", "--baseline", "{in}/" + "y" * 300 + ".json"], "--baseline"),
    # output paths
    (["run", "--model", "{in}/good.toml", "--json", "{in}/good.toml"], "--json"),
    (["norms", "--graph", "{in}/good.csv", "--json", "{in}/good.csv"], "--json"),
    (["report", "--model", "{in}/good.toml", "--out", "{in}"], "--out"),
    (["export", "--graph", "{in}/good.csv", "--out", "{in}/good.csv"], "--out"),
    (["run", "--json", "{out}"], "--json"),
    (["run", "--json", ""], "--json"),
    (["run", "--json", "{in}/plain/r.json"], "--json"),
    (["norms", "--json", "/proc/nope/n.json"], "--json"),
    (["design", "--gamma", "1", "--json", "/sys/nope/d.json"], "--json"),
    (["report", "--out", "/proc/nope"], "--out"),
    (["report", "--out", "/sys/nope/x"], "--out"),
    (["report", "--out", "{in}/plain/r"], "--out"),
    (["report", "--out", "{in}/plain"], "--out"),
    (["report", "--out", "{dir}"], "--out"),
    (["report", "--out", ""], "--out"),
    (["sweep", "--db", "/proc/nope.sqlite"], "--db"),
    (["sweep", "--db", "-"], "--db"),
    (["sweep", "--db", "{out}"], "--db"),
    (["sweep", "--db", "{out}/s.sqlite", "--out", "/proc/nope"], "--out"),
    (["reproduce", "--baseline", "{in}/wrong-schema.json", "--json", "/proc/nope/r.json"],
     "--json"),
    # reproduce: baselines
    (["reproduce", "--baseline", "{in}/missing.json"], "baseline"),
    (["reproduce", "--baseline", "{in}/not-json.json"], "baseline"),
    (["reproduce", "--baseline", "{in}/array.json"], "baseline"),
    (["reproduce", "--baseline", "{in}"], "baseline"),
    (["reproduce", "--baseline", "{in}/wrong-schema.json"], "schema"),
    # sweep's own flags
    (["sweep", "--db", "{out}/s.sqlite", "--families", "tree"], "--families"),
    (["sweep", "--db", "{out}/s.sqlite", "--N", "4,x"], "--N"),
    (["sweep", "--db", "{out}/s.sqlite", "--N", "1"], "--N"),
    (["sweep", "--db", "{out}/s.sqlite", "--seeds", "-1"], "--seeds"),
    (["sweep", "--db", "{out}/s.sqlite", "--rho", "-2"], "--rho"),
    (["sweep", "--db", "{out}/s.sqlite", "--rho", "4,4"], "--rho"),
    (["sweep", "--db", "{out}/s.sqlite", "--delta", "nan"], "--delta"),
    (["sweep", "--db", "{out}/s.sqlite", "--workers", "0"], "--workers"),
    (["sweep", "--db", "{out}/s.sqlite", "--workers", "x"], "--workers"),
    (["sweep", "--db", "{out}/s.sqlite", "--claims", "nothing.*"], "--claims"),
    (["sweep", "--db", "{in}/plain"], "--db"),
    # simulate and export
    (["simulate"], "--out"),
    (["simulate", "--out", "/proc/nope"], "--out"),
    (["simulate", "--out", "{dir}"], "--out"),
    (["simulate", "--rho", "4,4", "--out", "{out}/s"], "--rho"),
    (["simulate", "--claims", "thm1.*", "--out", "{out}/s"], "--claims"),
    (["export"], "--out"),
    (["export", "--out", "{out}/loop.txt"], "--out"),
    (["export", "--out", "/proc/nope/loop.mat"], "--out"),
    (["export", "--rho", "4,10", "--out", "{out}/l.mat"], "--rho"),
    (["export", "--rho", "-4", "--out", "{out}/l.mat"], "--rho"),
    (["export", "--delta", "nan", "--out", "{out}/l.mat"], "--delta"),
    (["export", "--output", "pair:2,2", "--out", "{out}/l.mat"], "--output"),
    (["export", "--graph", "foo", "--out", "{out}/l.mat"], "--graph"),
    (["export", "--protocol", "partial", "--delta", "0.5", "--out", "{out}/l.npz"], "--delta"),
    # usage
    (["norms", "--protocol", "half"], "--protocol"),
    (["design", "--gamma", "1", "--protocol", "both"], "--protocol"),
    (["design"], "--gamma"),
    (["report"], "--out"),
    (["sweep"], "--db"),
    (["reproduce"], "--baseline"),
    (["list", "extra"], "usage"),
    (["frobnicate"], "usage"),
    ([], "usage"),
]

ENV_CASES = [
    ({"VERIFY_CERTIFY": "2"}, ["run", "--graph", "paper-N3"], "VERIFY_CERTIFY"),
    ({"VERIFY_BLAS_THREADS": "x"}, ["norms", "--graph", "paper-N3"], "VERIFY_BLAS_THREADS"),
]


def test_every_broken_file_differs_from_the_good_one():
    # the good files are inputs that an output path must not replace
    good = {"good.toml", "good.csv"}
    assert FILES["good.toml"] == MODEL
    assert all(text != MODEL for name, text in FILES.items() if name not in good)


def _tree(folder):
    """Every path under folder with its content (so that an overwritten file shows too)."""
    return sorted((str(p.relative_to(folder)), p.read_bytes() if p.is_file() else None)
                  for p in folder.rglob("*"))


def _check(argv, field, tmp_path, capsys):
    inputs, outputs, stranger = tmp_path / "in", tmp_path / "out", tmp_path / "dir"
    for folder in (inputs, outputs, stranger):
        folder.mkdir()
    for name, text in FILES.items():
        (inputs / name).write_text(text)
    (stranger / "notes.txt").write_text("mine")
    before = _tree(tmp_path)
    argv = [a.replace("{in}", str(inputs)).replace("{out}", str(outputs))
            .replace("{dir}", str(stranger)) for a in argv]
    code = cli.main(argv)
    captured = capsys.readouterr()
    err = captured.err
    lines = err.splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    field = field.replace("{in}", str(inputs))
    assert field in lines[0], (field, lines[0])
    assert "Traceback" not in err and "internal error" not in err
    assert _tree(tmp_path) == before  # nothing written, not even a temporary file


@pytest.mark.parametrize("argv, field", CASES, ids=[" ".join(a)[:60] or "empty"
                                                    for a, _ in CASES])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(argv, field, tmp_path, capsys,
                                                         no_claims):
    if any(a.startswith(("/proc", "/sys")) for a in argv) and not (
            os.path.isdir("/proc/self") and os.path.isdir("/sys/kernel")):
        pytest.skip("needs Linux /proc and /sys")
    _check(argv, field, tmp_path, capsys)


@pytest.mark.parametrize("env, argv, field", ENV_CASES)
def test_bad_environment_is_one_line_exit_2(env, argv, field, tmp_path, capsys, no_claims,
                                            monkeypatch):
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    _check(argv, field, tmp_path, capsys)


def test_the_harness_is_wide():
    commands = {a[0] for a, _ in CASES if a}
    assert commands >= {"run", "norms", "report", "design", "reproduce", "sweep", "list"}
    assert len(CASES) + len(ENV_CASES) >= 60
