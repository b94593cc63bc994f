r"""Tests of ``verify reproduce`` (verify.report.reproduce) and of the shipped baselines.

The baselines in tests/baselines/ are written by the real toolkit. Regenerate both, from
the repository root, after any change of a claim (ids, cases, verdicts or numbers)::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 verify run --graph paper-N3 --rho 4,10 \
        --delta 0.0004 --json tests/baselines/ci.json \
        --claims 'cond.*,nec.*,lemma1*,are.*,stoch.*,example.*,thm1*,thm2.sync,thm2.V0'
    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 verify run --json tests/baselines/paper-default.json

(both exit 1: the paper has violated claims; that is what the baselines record). The thread
settings are not needed for correctness (the tolerances cover thread and kernel
differences) but make the runs 2-3 times faster on a loaded machine.

The CI profile leaves out thm2.tweinf, thm2.bound_W, thm2.almost and the statement thm2:
their rho ladders need delta_max in mpmath at every rung (about 20 s each); everything else
of the paper-N3 profile re-runs in about 10 s. paper-default.json is checked by a test
marked ``slow``, which runs only when asked for (``python -m pytest -m slow
tests/test_reproduce.py``).
"""

import copy
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from verify.report import reproduce as R
from verify.report import reproduce_compare as RC
from verify.core.errors import InputError

BASELINES = Path(__file__).parent / "baselines"
CI = BASELINES / "ci.json"
PAPER_DEFAULT = BASELINES / "paper-default.json"
#: The change of a value that a reproduction must catch (relative).
REAL_CHANGE = 0.01
#: Single-threaded BLAS for the re-run subprocess (see the module docstring).
ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def load(path):
    return json.loads(Path(path).read_text(encoding="utf-8"))


def write(tmp_path, doc, name="baseline.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def ci_baseline():
    return load(CI)


@pytest.fixture(scope="module")
def ci_rerun(tmp_path_factory):
    """Re-run ci.json once through reproduce.main (a subprocess with one BLAS thread):
    (exit code, stdout, stderr, the new document)."""
    new = tmp_path_factory.mktemp("rerun") / "new.json"
    code = ("import sys; from verify.report.reproduce import main; "
            "sys.exit(main(sys.argv[1], sys.stdout, sys.stderr, new_json=sys.argv[2]))")
    env = {**os.environ, **ONE_THREAD}
    proc = subprocess.run([sys.executable, "-c", code, str(CI), str(new)], env=env,
                          capture_output=True, text=True, timeout=600)
    return proc.returncode, proc.stdout, proc.stderr, (load(new) if new.exists() else None)


# ---------------------------------------------------------------------------- synthetic

def case(lhs=1.0, rhs=2.0, verdict="holds", graph="g", rho=4.0, delta=None, le=None, re=None,
         **extra):
    return {"graph": graph, "rho": rho, "delta": delta, "lhs": lhs, "rhs": rhs,
            "verdict": verdict, "lhs_enclosure": le, "rhs_enclosure": re, **extra}


def claim(cid="x.y", cases=None, verdict="holds", margin=None, kind="relative", witness=None,
          tolerance=None):
    cases = [case()] if cases is None else cases
    if margin is None and cases:
        margin = min((c["rhs"] - c["lhs"]) / abs(c["rhs"]) for c in cases)
    return {"id": cid, "ref": "-", "statement": "-", "uses": [], "verdict": verdict,
            "rigor": "numerical", "coverage": "", "method": "", "margin": margin,
            "margin_kind": kind, "reason": "r",
            "tolerance": {"reproduce": {"relative": R.RELATIVE_FLOOR, "absolute": 0.0}}
            if tolerance is None else tolerance,
            "cases": cases, "witness": witness, "details": {}}


def doc(*claims_):
    return {"schema": R.SCHEMA, "provenance": {"verify": "0.1.0", "packages": {"numpy": "2"}},
            "inputs": {}, "claims": list(claims_)}


def diffs(a, b):
    return R.compare(doc(a), doc(b))


# ---------------------------------------------------------------------------- the CI baseline

def test_ci_baseline_reproduces(ci_rerun, ci_baseline):
    rc, out, err, new = ci_rerun
    assert rc == 0, f"stdout:\n{out}\nstderr:\n{err[-2000:]}"
    assert "reproduces the baseline" in out
    assert not [line for line in out.splitlines() if line.startswith("differs:")]
    # the re-run ran what the baseline recorded, claim for claim
    assert [c["id"] for c in new["claims"]] == [c["id"] for c in ci_baseline["claims"]]


def test_ci_baseline_records_its_inputs_and_tolerances(ci_baseline):
    inputs = ci_baseline["inputs"]
    assert [g["name"] for g in inputs["graphs"]] == ["paper-N3"]
    assert inputs["claims"] and inputs["seed"] == 0
    for c in ci_baseline["claims"]:
        rec = c["tolerance"]["reproduce"]
        assert 0 < rec["relative"] <= REAL_CHANGE / 10 and rec["absolute"] >= 0


def test_ci_rerun_matches_at_a_fraction_of_the_tolerance(ci_rerun, ci_baseline):
    """The numbers of an honest re-run sit well inside their tolerances: a tolerance that
    only just passes would flake on another machine."""
    new = ci_rerun[3]
    slack = R.tolerance_slack(ci_baseline, new)
    assert slack and max(s for s, _ in slack) < 0.5, max(slack)


def _tight_cases(doc_):
    """(claim id, case index, side) of the first case of each claim with a tight side: the
    larger side (the one that sets the case's scale; the other may be an error bound next
    to it), finite, non-zero, and a 1 % change of it exceeds twice its tolerance."""
    out = []
    for c in doc_["claims"]:
        tol = R.claim_tolerance(c)
        for i, cs in enumerate(c["cases"]):
            sides = [(abs(RC._number(cs[s])), s) for s in R.SIDES if RC._number(cs[s]) is not None
                     and math.isfinite(RC._number(cs[s]))]
            if not sides or max(sides)[0] == 0:
                continue
            size, side = max(sides)
            if RC._side_tolerance(tol, side, cs, cs) < REAL_CHANGE * size / 2:
                out.append((c["id"], i, side))
                break
    return out


def _one_percent_case(doc_, cid="thm1.bound_M", side="lhs"):
    """(cid, case index, side) of the headline number: the first case of thm1.bound_M
    whose H2 norm (lhs, against M / rho) a 1 % change moves at least five times past its
    tolerance (the floor is 1e-3 relative: a 1 % change is ten times it)."""
    c = next(c for c in doc_["claims"] if c["id"] == cid)
    tol = R.claim_tolerance(c)
    for i, cs in enumerate(c["cases"]):
        value = RC._number(cs[side])
        if value and math.isfinite(value) and \
                RC._side_tolerance(tol, side, cs, cs) <= REAL_CHANGE * abs(value) / 5:
            return cid, i, side
    raise AssertionError(f"no case of {cid} with a tight {side}")


def _perturbed(doc_, cid, i, side, factor):
    changed = copy.deepcopy(doc_)
    cs = next(c for c in changed["claims"] if c["id"] == cid)["cases"][i]
    cs[side] *= factor
    return changed, cs


def test_a_changed_claim_verdict_is_named(ci_baseline):
    changed = copy.deepcopy(ci_baseline)
    target = next(c for c in changed["claims"] if c["verdict"] == "holds")
    target["verdict"] = "violated"
    found = R.compare(changed, ci_baseline)
    assert [(d.claim, d.field) for d in found] == [(target["id"], "verdict")]
    assert "violated" in str(found[0]) and "holds" in str(found[0])


def test_a_case_value_changed_by_one_percent_is_named(ci_baseline):
    cid, i, side = _one_percent_case(ci_baseline)
    changed, cs = _perturbed(ci_baseline, cid, i, side, 1 + REAL_CHANGE)
    found = R.compare(changed, ci_baseline)
    assert found and {d.claim for d in found} == {cid}
    named = [d for d in found if d.field == side]
    assert len(named) == 1 and named[0].case["graph"] == cs["graph"]
    assert named[0].case["rho"] == cs["rho"]
    line = str(named[0])
    assert line.startswith(f"differs: {cid} [graph={cs['graph']}") and f" {side}: " in line


def test_a_one_percent_change_is_caught_in_every_claim_with_numbers(ci_baseline):
    tight = _tight_cases(ci_baseline)
    assert {"thm1.bound_M", "thm1.h2_T3_B", "are.P"} <= {t[0] for t in tight}
    for cid, i, side in tight:
        changed, _ = _perturbed(ci_baseline, cid, i, side, 1 + REAL_CHANGE)
        found = R.compare(changed, ci_baseline)
        assert {d.claim for d in found} == {cid} and side in {d.field for d in found}, cid


def test_a_value_changed_within_its_tolerance_reproduces(ci_baseline):
    cid, i, side = _one_percent_case(ci_baseline)
    c = next(c for c in ci_baseline["claims"] if c["id"] == cid)
    tol = RC._side_tolerance(R.claim_tolerance(c), side, c["cases"][i], c["cases"][i])
    value = RC._number(c["cases"][i][side])
    changed, _ = _perturbed(ci_baseline, cid, i, side, 1 + tol / abs(value) / 10)
    assert R.compare(changed, ci_baseline) == []


def test_a_claim_removed_or_added_is_a_difference(ci_baseline):
    fewer = copy.deepcopy(ci_baseline)
    removed = fewer["claims"].pop(len(fewer["claims"]) // 2)
    gone = R.compare(ci_baseline, fewer)
    assert [(d.claim, d.field, d.baseline, d.new) for d in gone] == [
        (removed["id"], "claim", "present", "absent")]
    added = R.compare(fewer, ci_baseline)
    assert [(d.claim, d.field, d.baseline, d.new) for d in added] == [
        (removed["id"], "claim", "absent", "present")]


def test_main_exits_1_naming_the_difference(tmp_path, monkeypatch, ci_baseline):
    """End to end through main (reading, checking, rebuilding the selection, comparing,
    printing) with the re-run replaced by the baseline itself: the re-run is checked by
    test_ci_baseline_reproduces."""
    monkeypatch.setattr(R, "rerun", lambda selection, command=(), on_result=None:
                        copy.deepcopy(ci_baseline))
    changed = copy.deepcopy(ci_baseline)
    target = next(c for c in changed["claims"] if c["verdict"] == "violated")
    target["verdict"] = "holds"
    changed["provenance"]["packages"]["numpy"] = "0.0-other"
    out, err = io.StringIO(), io.StringIO()
    assert R.main(write(tmp_path, changed), out, err) == 1
    lines = out.getvalue().splitlines()
    assert [ln for ln in lines if ln.startswith("differs:")] == [
        f"differs: {target['id']} verdict: baseline holds, new violated (tolerance exact)"]
    # a package version is a note, not a difference
    assert any(ln.startswith("note: package numpy differs") for ln in lines)
    assert lines[-1].startswith("reproduce:") and "1 difference(s)" in lines[-1]
    out = io.StringIO()
    assert R.main(write(tmp_path, ci_baseline, "same.json"), out, io.StringIO(),
                  quiet=True) == 0
    assert out.getvalue() == ""


# ---------------------------------------------------------------------------- bad input

def _main_error(path_or_doc, tmp_path):
    path = path_or_doc if not isinstance(path_or_doc, dict) else write(tmp_path, path_or_doc)
    out, err = io.StringIO(), io.StringIO()
    rc = R.main(path, out, err)
    lines = err.getvalue().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("error: "), lines
    assert out.getvalue() == ""
    return lines[0]


def test_bad_baseline_files_exit_2_with_one_line(tmp_path, ci_baseline):
    assert "--baseline" in _main_error(tmp_path / "missing.json", tmp_path)
    assert "directory" in _main_error(tmp_path, tmp_path)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    assert "not JSON" in _main_error(bad, tmp_path)
    wrong = copy.deepcopy(ci_baseline)
    wrong["schema"] = "verify.norms/1"
    assert "error: schema: expected 'verify.results/1'" in _main_error(wrong, tmp_path)
    assert "error: --baseline: expected a JSON object" in _main_error(
        write(tmp_path, [1, 2], "list.json"), tmp_path)
    err = io.StringIO()
    assert R.main(CI, io.StringIO(), err, new_json=tmp_path) == 2  # checked before any work
    assert err.getvalue().startswith("error: --json: ") and err.getvalue().count("\n") == 1


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["inputs"].pop("model"), "inputs.model"),
    (lambda d: d["inputs"]["model"].update(A=[[1.0, "x"]]), "inputs.model.A"),
    (lambda d: d["inputs"].update(graphs=[]), "inputs.graphs"),
    (lambda d: d["inputs"]["graphs"][0].update(edges=[[1, 1, 1]]), "inputs.graphs[0].edges[0]"),
    (lambda d: d["inputs"]["cases"][0].update(rho=-1), "inputs.cases[0].rho"),
    (lambda d: d["inputs"]["cases"][0].update(delta="sometimes"), "inputs.cases[0].delta"),
    (lambda d: d["inputs"].update(claims=["nosuch.claim"]), "inputs.claims"),
    (lambda d: d["inputs"].update(seed=-3), "inputs.seed"),
    (lambda d: d.pop("claims"), "claims"),
    (lambda d: d["claims"][0].update(tolerance={"reproduce": {"relative": "big"}}),
     "claims[0].tolerance.reproduce.relative"),
])
def test_malformed_inputs_exit_2_naming_the_field(tmp_path, ci_baseline, edit, field):
    bad = copy.deepcopy(ci_baseline)
    edit(bad)
    assert _main_error(bad, tmp_path).startswith(f"error: {field}: ")


def test_selection_round_trips_through_inputs():
    from verify.claims.workspace import default_selection

    sel = default_selection()
    sel.claim_patterns, sel.seed = ["thm1.*"], 7
    back = R.selection_from_inputs(json.loads(json.dumps(sel.inputs_dict())))
    assert back.inputs_dict() == sel.inputs_dict()
    assert [g.key for g in back.graphs] == [g.key for g in sel.graphs]


def test_inputs_without_claims_seed_or_cases_mean_all_claims_seed_0():
    from verify.claims.workspace import default_selection

    inputs = default_selection().inputs_dict()
    for key in ("claims", "seed", "cases"):
        inputs.pop(key)
    inputs["rho"], inputs["delta"] = [4.0, 10.0], 0.0004
    sel = R.selection_from_inputs(inputs)
    assert sel.claim_patterns == [] and sel.seed == 0
    assert [(c.rho, c.delta) for c in sel.cases] == [(4.0, 0.0004), (10.0, 0.0004)]
    inputs["delta"] = [0.0004, "auto"]
    with pytest.raises(InputError, match="inputs.cases"):
        R.selection_from_inputs(inputs)


# ---------------------------------------------------------------------------- comparison rules

def test_enclosures_overlapping_reproduce_and_disjoint_ones_differ():
    base = claim(cases=[case(lhs=1.0, le=[0.9, 1.1])])
    assert diffs(base, claim(cases=[case(lhs=1.0, le=[1.05, 1.2])])) == []
    found = diffs(base, claim(cases=[case(lhs=1.0, le=[1.2, 1.3])]))
    assert [d.field for d in found] == ["lhs_enclosure"]
    assert [d.field for d in diffs(base, claim(cases=[case(lhs=1.0, le=None)]))] == [
        "lhs_enclosure"]


def test_an_enclosure_widens_the_tolerance_of_its_value():
    # known to 10 % only: a 5 % move is within what the numbers themselves say
    wide = claim(cases=[case(lhs=1.0, le=[0.95, 1.05])])
    assert diffs(wide, claim(cases=[case(lhs=1.04, le=[0.99, 1.09])])) == []
    tight = claim(cases=[case(lhs=1.0)])
    loose = claim(cases=[case(lhs=1.04)])
    assert sorted(d.field for d in diffs(tight, loose)) == ["lhs", "margin"]


@pytest.mark.parametrize("b, n, same", [
    ("inf", "inf", True), ("-inf", "-inf", True), ("nan", "nan", True), (None, None, True),
    ("inf", "-inf", False), ("inf", 1e308, False), ("nan", 1.0, False), (None, 1.0, False),
    ("nan", None, False), (1.0, 1.0 + 1e-9, True), (1.0, 1.0 + REAL_CHANGE, False),
])
def test_non_finite_values_compare_as_themselves(b, n, same):
    base = claim(cases=[case(rhs=b, lhs=0.5)], margin=0.5)
    new = claim(cases=[case(rhs=n, lhs=0.5)], margin=0.5)
    found = [d.field for d in diffs(base, new)]
    assert (found == []) is same and set(found) <= {"rhs"}


def test_non_finite_enclosure_ends_and_margins():
    base = claim(cases=[case(rhs="inf", re=[1.0, "inf"])], margin="inf")
    assert diffs(base, copy.deepcopy(base)) == []
    other = claim(cases=[case(rhs="inf", re=[1.0, 2.0])], margin="inf")
    assert diffs(base, other) == []  # [1, inf] and [1, 2] overlap
    assert [d.field for d in diffs(base, claim(cases=[case(rhs="inf", re=[3.0, 4.0])],
                                               margin="-inf"))] == ["margin"]
    nan = claim(cases=[case(le=["nan", "nan"])])
    assert diffs(nan, copy.deepcopy(nan)) == []
    assert [d.field for d in diffs(nan, claim(cases=[case(le=[0.5, 1.5])]))] == [
        "lhs_enclosure"]


def test_a_side_near_zero_is_compared_at_the_size_of_the_case():
    # an error bound of 1e-13 against a quantity of 1: rounding may double the bound
    base = claim(cases=[case(lhs=1e-13, rhs=1.0)])
    assert diffs(base, claim(cases=[case(lhs=2e-13, rhs=1.0)])) == []
    # but a 1 % change of the quantity itself is caught
    assert "rhs" in [d.field for d in diffs(base, claim(cases=[case(lhs=1e-13, rhs=1.01)]))]
    # tiny numbers are not compared in absolute units: 1 % of 1e-22 is caught
    tiny = claim(cases=[case(lhs=1e-55, rhs=3.7e-22)])
    assert "rhs" in [d.field for d in diffs(tiny, claim(cases=[case(lhs=1e-55, rhs=3.737e-22)]))]


def test_margin_is_compared_within_the_error_its_sides_propagate():
    base = claim(cases=[case(lhs=0.999, rhs=1.0)])  # margin 1e-3, lhs ~ rhs
    # both sides known to r: the margin to about 2 r (absolute), whatever its own size
    t = R.margin_tolerance(base, base, R.claim_tolerance(base))
    assert t == pytest.approx(2 * R.RELATIVE_FLOOR, rel=0.01)
    moved = claim(cases=[case(lhs=0.999, rhs=1.0)], margin=1e-3 + t / 10)
    assert diffs(base, moved) == []
    off = claim(cases=[case(lhs=0.999, rhs=1.0)], margin=1e-3 + 10 * t)
    assert [d.field for d in diffs(base, off)] == ["margin"]
    absolute = claim(cases=[case(lhs=-2e-6, rhs=0.0)], margin=2e-6, kind="absolute")
    assert diffs(absolute, copy.deepcopy(absolute)) == []
    shifted = claim(cases=[case(lhs=-2e-6, rhs=0.0)], margin=2e-6 * (1 + REAL_CHANGE),
                    kind="absolute")
    assert [d.field for d in diffs(absolute, shifted)] == ["margin"]


def test_case_sets_are_matched_by_identity_not_position():
    a = case(graph="g", rho=4.0, output="x-bar")
    b = case(graph="g", rho=4.0, output="pair", lhs=1.5)
    assert diffs(claim(cases=[a, b]), claim(cases=[b, a])) == []
    found = diffs(claim(cases=[a, b]), claim(cases=[a, case(graph="g", rho=6.0,
                                                             output="pair", lhs=1.5)]))
    assert sorted((d.field, d.baseline, d.new) for d in found) == [
        ("case", "absent", "present"), ("case", "present", "absent")]


def test_case_verdicts_flags_rigor_and_witness_are_exact():
    base = claim(cases=[case(corrected_holds=True)], verdict="violated",
                 witness=case(verdict="violated", lhs=3.0, rhs=2.0))
    for edit, field in [
            (lambda c: c["cases"][0].update(verdict="inconclusive"), "verdict"),
            (lambda c: c["cases"][0].update(corrected_holds=False), "corrected_holds"),
            (lambda c: c.update(rigor="certified"), "rigor"),
            (lambda c: c["witness"].update(lhs=3.0 * (1 + REAL_CHANGE)), "lhs"),
            (lambda c: c["witness"].update(rho=10.0), "witness"),
            (lambda c: c.update(witness=None), "witness")]:
        new = copy.deepcopy(base)
        edit(new)
        assert [d.field for d in diffs(base, new)] == [field], field


def test_results_document_records_reproduce_tolerances_without_touching_results():
    from verify import claims, report
    from verify.claims import Case, Result, Rigor, Verdict
    from verify.claims.workspace import default_selection

    c = claims.Claim("x.y", "-", "-", (), None)
    own = {"reproduce": {"relative": 0.05, "absolute": 1e-9}}
    results = [Result(c, Verdict.HOLDS, Rigor.NUMERICAL, "r", tolerance={"claim_margin": 1e-6},
                      cases=[Case("g", 1.0, None, 1.0, 2.0, Verdict.HOLDS)]),
               Result(c, Verdict.HOLDS, Rigor.NUMERICAL, "r", tolerance=dict(own))]
    d = report.results_document(results, default_selection(), ["verify"])
    assert d["claims"][0]["tolerance"] == {"claim_margin": 1e-6,
                                           "reproduce": R.DEFAULT_TOLERANCE.to_dict()}
    assert d["claims"][1]["tolerance"] == own
    assert results[0].tolerance == {"claim_margin": 1e-6}
    assert R.claim_tolerance(d["claims"][1]) == R.Tolerance(0.05, 1e-9)


def test_a_claims_own_looser_tolerance_is_used():
    loose = {"reproduce": {"relative": 0.05, "absolute": 0.0}}
    base = claim(cases=[case(lhs=1.0)], tolerance=loose)
    assert diffs(base, claim(cases=[case(lhs=1.02)], tolerance=loose)) == []


# ---------------------------------------------------------------------------- the paper run

@pytest.mark.slow
def test_paper_default_baseline_reproduces():
    """The paper's default run (about 1 minute with one BLAS thread, 4 on a loaded
    machine with two): deselected by default (pyproject: -m 'not slow')."""
    out, err = io.StringIO(), io.StringIO()
    rc = R.main(PAPER_DEFAULT, out, err)
    assert rc == 0, out.getvalue()


def test_shipped_baselines_by_name():
    # issue 21: `verify reproduce --baseline ci` in any install (package data verify.baselines,
    # or tests/baselines/ of a source checkout in editable mode)
    import json
    from pathlib import Path

    from verify.report import reproduce as rep

    here = Path(__file__).parent / "baselines"
    for name in rep.SHIPPED:
        assert rep.load_baseline(name) == json.loads((here / f"{name}.json").read_text())
    with pytest.raises(InputError, match="shipped baseline's name"):
        rep.load_baseline("cii")


def test_every_package_is_installed():
    # pyproject lists the packages by hand (for the package-dir of verify.baselines): a new
    # subpackage missing from the list would be left out of a wheel
    import tomllib
    from pathlib import Path

    import setuptools

    root = Path(__file__).resolve().parents[1]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {p for p in setuptools.find_packages(root, include=["verify*", "proofs*"])}
    assert found <= listed and listed - found == {"verify.baselines"}


def test_a_provenance_null_is_named_not_printed_as_none():
    from verify.report.reproduce_compare import provenance_notes

    notes = provenance_notes({"provenance": {"git": "abc", "packages": {"numpy": "2.0"}}},
                             {"provenance": {"git": None, "packages": {}}})
    assert "note: git differs: baseline abc, new none recorded" in notes
    assert "note: package numpy differs: baseline 2.0, new none recorded" in notes
    assert not any("None" in n for n in notes)
