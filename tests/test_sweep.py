"""verify sweep: tasks, the SQLite checkpoint, resuming, and the three places a sweep runs."""

import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from verify import api, sweep
from verify.core.errors import InputError

FAMILIES = "path,random,nospan"
N = "4,35"   # 35 > DENSE_MAX_N: the structured route


def _plan(**kw):
    args = dict(families=FAMILIES, Ns=N, seeds=[1], rhos=[4.0], delta="0.0004",
                model="paper", claim_patterns=sweep.DEFAULT_CLAIMS)
    args.update(kw)
    return sweep.plan(args.pop("families"), args.pop("Ns"), args.pop("seeds"),
                      args.pop("rhos"), **args)


def _rows(db):
    store = sweep.SweepStore(db)
    try:
        return [{k: v for k, v in r.items() if k != "seconds"} for r in store.rows()]
    finally:
        store.close()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """A complete serial sweep: the rows every other way of running must reproduce."""
    db = tmp_path_factory.mktemp("sweep") / "ref.sqlite"
    counts = sweep.run_sweep(_plan(), str(db))
    assert counts == {"planned": 6, "skipped": 0, "ran": 6, "failed": 0}
    return _rows(str(db))


def test_plan_seeds_only_the_seeded_families():
    tasks = _plan(seeds=[1, 2], rhos=[4.0, 10.0])
    graphs = sorted({t.graph for t in tasks})
    assert graphs == ["nospan:35:1", "nospan:35:2", "nospan:4:1", "nospan:4:2", "path:35",
                      "path:4", "random:35:1", "random:35:2", "random:4:1", "random:4:2"]
    assert len(tasks) == 20 and len({t.key for t in tasks}) == 20


@pytest.mark.parametrize("kw,field", [({"families": "path,tree"}, "--families"),
                                      ({"Ns": "4,x"}, "--N"), ({"Ns": "1"}, "--N"),
                                      ({"Ns": [5.5]}, "--N"),
                                      ({"seeds": "-1"}, "--seeds")])
def test_plan_refuses_bad_input(kw, field):
    if "seeds" in kw:
        with pytest.raises(InputError) as e:
            sweep.plan(FAMILIES, N, kw["seeds"], [4.0], "0.0004", "paper", "thm1.sync")
    else:
        with pytest.raises(InputError) as e:
            _plan(**kw)
    assert e.value.field == field


def test_rows_say_what_synchronizes(reference):
    by = {(r["family"], r["N"], r["claim"]): r for r in reference}
    for N_ in (4, 35):
        assert by[("nospan", N_, "cond.spanning_tree")]["verdict"] == "not_applicable"
        assert by[("nospan", N_, "thm1.sync")]["verdict"] == "not_applicable"
        assert by[("nospan", N_, "norms.h2_xbar.full")]["verdict"] == "not_applicable"
        for fam in ("path", "random"):
            assert by[(fam, N_, "thm1.sync")]["verdict"] == "holds"
            assert by[(fam, N_, "thm2.sync")]["verdict"] == "holds"
            h2 = by[(fam, N_, "norms.h2_xbar.full")]
            assert h2["verdict"] == "ok" and 0 < h2["lhs"] <= h2["rhs"]
    from verify.report.sweep_report import summary_rows

    sync = {(s["family"], s["N"]): s["synchronizes"]
            for s in summary_rows(reference, sweep.DEFAULT_CLAIMS)}
    assert sync[("nospan", 35)] == "no (no spanning tree)" and sync[("path", 35)] == "yes"


def test_the_h2_rows_are_the_norms_of_the_workspace(reference):
    # the same number two ways: the sweep's row and a direct structured computation
    from verify.structured.kron import kron_loop
    from verify.structured.kron_norms import structured_h2
    from verify.systems.graph_families import builtin_graph
    from verify.systems.model import builtin_model
    from verify.numerics.riccati import solve_P_checked

    model = builtin_model("paper")
    P = solve_P_checked(model).X
    h = structured_h2(kron_loop("full", model.with_full_state(), builtin_graph("path:35"),
                                4.0, P))
    row = next(r for r in reference if r["family"] == "path" and r["N"] == 35
               and r["claim"] == "norms.h2_xbar.full")
    assert row["lhs"] == pytest.approx(h.value, rel=1e-12)


def test_plan_counts_a_repeated_value_once_and_takes_plain_numbers():
    assert len(sweep.plan("path", "5,5", "1", [4.0, 4.0], "0.0004", "paper", "x")) == 1
    assert len(sweep.plan("random", 40, 1, [4.0], "0.0004", "paper", "x")) == 1


def test_a_resumed_file_answers_only_the_question_asked(tmp_path):
    # the same graph and rho under another model or claim selection is another task, and the
    # summary shows the selection's rows only (an earlier version took the old rows)
    db = str(tmp_path / "two.sqlite")
    a = api.run_sweep(db=db, families="path", N="5", rho="4")
    b = api.run_sweep(db=db, families="path", N="5", rho="4", model="double-integrator")
    c = api.run_sweep(db=db, families="path", N="5", rho="4", claims="thm1.W2")
    assert (a.counts["ran"], b.counts["ran"], c.counts["ran"]) == (1, 1, 1)
    h2 = {next(x["lhs"] for x in r.rows if x["claim"] == "norms.h2_xbar.full") for r in (a, b)}
    assert len(h2) == 2                       # two models, two norms
    assert {x["claim"] for x in c.rows} >= {"thm1.W2"}
    assert "thm1.W2" not in {x["claim"] for x in a.rows}
    assert len(a.tasks) == len(b.tasks) == 1


def test_resume_skips_finished_tasks(tmp_path, reference):
    db = str(tmp_path / "part.sqlite")
    tasks = _plan()
    first = sweep.run_sweep(tasks[:2], db)
    before = {t["task"]: t["seconds"] for t in sweep.SweepStore(db).tasks()}
    again = sweep.run_sweep(tasks, db)
    assert first["ran"] == 2 and again == {"planned": 6, "skipped": 2, "ran": 4, "failed": 0}
    after = {t["task"]: t["seconds"] for t in sweep.SweepStore(db).tasks()}
    assert len(before) == 2 and len(after) == 6
    assert all(after[k] == v for k, v in before.items())   # not redone
    assert _rows(db) == reference


def test_a_killed_sweep_resumes(tmp_path, reference):
    db = tmp_path / "killed.sqlite"
    cmd = [sys.executable, "-m", "verify", "sweep", "--db", str(db), "--families", FAMILIES,
           "--N", N, "--rho", "4", "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    done = 0
    while time.time() < deadline and proc.poll() is None:
        if db.exists():
            try:
                with sqlite3.connect(db) as con:
                    done = con.execute("SELECT count(*) FROM tasks").fetchone()[0]
            except sqlite3.OperationalError:
                done = 0
        if done >= 2:
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    with sqlite3.connect(db) as con:
        recorded = con.execute("SELECT count(*) FROM tasks").fetchone()[0]
    assert 2 <= recorded < 6
    result = api.run_sweep(db=str(db), families=FAMILIES, N=N, rho="4")
    assert result.counts["skipped"] == recorded and result.counts["failed"] == 0
    assert _rows(str(db)) == reference


def test_local_worker_processes_give_the_same_rows(tmp_path, reference):
    db = str(tmp_path / "workers.sqlite")
    counts = sweep.run_sweep(_plan(), db, workers=2)
    assert counts["ran"] == 6 and counts["failed"] == 0
    assert _rows(db) == reference


def test_a_dask_cluster_gives_the_same_rows(tmp_path, reference):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        db = str(tmp_path / "dask.sqlite")
        result = api.run_sweep(db=db, families=FAMILIES, N=N, rho="4",
                               scheduler=cluster.scheduler_address)
    assert result.counts["ran"] == 6 and result.counts["failed"] == 0
    assert _rows(db) == reference


@pytest.mark.parametrize("args,needle", [
    (["--families", "path,tree"], "error: --families: expected a comma-separated subset"),
    (["--N", "4,x"], "error: --N: expected comma-separated integers"),
    (["--rho", "-2"], "error: --rho"),
    (["--scheduler", "tcp://127.0.0.1:9"], "error: --scheduler: expected a reachable"),
    (["--claims", "nothing.*"], "error: --claims: no claim id matches"),
])
def test_sweep_bad_input_is_one_line(tmp_path, args, needle):
    out = subprocess.run([sys.executable, "-m", "verify", "sweep", "--db",
                          str(tmp_path / "x.sqlite"), *args], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.startswith(needle) and out.stderr.count("\n") == 1, out.stderr


def test_a_bad_scheduler_leaves_no_file(tmp_path):
    db = tmp_path / "none.sqlite"
    out = subprocess.run([sys.executable, "-m", "verify", "sweep", "--db", str(db),
                          "--families", "path", "--N", "4", "--scheduler", "notanaddress"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and out.stderr.startswith("error: --scheduler:"), out.stderr
    assert not db.exists()


def test_a_file_that_is_not_a_sweep_is_refused(tmp_path):
    bad = tmp_path / "notes.sqlite"
    bad.write_text("not a database\n" * 100)
    out = subprocess.run([sys.executable, "-m", "verify", "sweep", "--db", str(bad),
                          "--families", "path", "--N", "4"], capture_output=True, text=True)
    assert out.returncode == 2 and out.stderr.startswith("error: --db:"), out.stderr
    assert bad.read_text().startswith("not a database")


def test_sweep_report_folder(tmp_path, reference):
    from verify.report.sweep_report import write_sweep_dir

    target = tmp_path / "out"
    write_sweep_dir(target, reference, [], sweep.DEFAULT_CLAIMS)
    names = sorted(p.name for p in target.rglob("*") if p.is_file())
    assert "sweep.md" in names and "sweep.json" in names and "sweep_h2_vs_N.png" in names


def test_without_a_spanning_tree_a_hurwitz_a_is_not_called_unsynchronizable(tmp_path):
    # a damped oscillator (A Hurwitz) on graphs without a spanning tree: not "no", but no H2
    # almost synchronization; the paper's triple integrator (not Hurwitz) stays "no"
    from verify.report.sweep_report import HURWITZ_ROW, summary_rows, summary_table

    model = tmp_path / "damped.toml"
    model.write_text('name = "damped"\nA = [[0, 1], [-2, -0.5]]\nB = [[0], [1]]\n'
                     'C = [[1, 0.5]]\nE = [[0], [2]]\n')
    db = str(tmp_path / "s.sqlite")
    tasks = _plan(families="nospan", Ns=[5], model=str(model)) + _plan(families="nospan",
                                                                       Ns=[5])
    sweep.run_sweep(tasks, db)
    store = sweep.SweepStore(db)
    try:
        damped = store.rows([tasks[0].key])
        paper = store.rows([tasks[1].key])
    finally:
        store.close()
    assert {r["verdict"] for r in damped if r["claim"] == HURWITZ_ROW} == {"yes"}
    assert {r["verdict"] for r in paper if r["claim"] == HURWITZ_ROW} == {"no"}
    assert [s["synchronizes"] for s in summary_rows(damped)] == ["no H2 (A Hurwitz)"]
    assert [s["synchronizes"] for s in summary_rows(paper)] == ["no (no spanning tree)"]
    # the row is a fact about the model, not a claim counted among the verdicts
    assert HURWITZ_ROW not in summary_rows(damped)[0]["verdicts"]
    # a checkpoint from before the row (no Hurwitz fact): not decided, and the legend says so
    old = [r for r in damped if r["claim"] != HURWITZ_ROW]
    assert [s["synchronizes"] for s in summary_rows(old)] == ["no? (no spanning tree)"]
    assert "'no?'" in summary_table(old)[-1]
