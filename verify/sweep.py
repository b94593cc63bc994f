"""``verify sweep``: the claims on graph families over N, seeds and rho, checkpointed in SQLite.

A *task* is one graph (family, N, seed) at one rho: the selected claims run on it, and the H2
norms of both protocols are recorded. Each finished task is written to the SQLite file in one
transaction (its rows and its entry in ``tasks``), so an interrupted sweep loses at most the
tasks in flight, and a new ``verify sweep`` with the same file skips what is done. Tasks run in
local worker processes (``workers``) or on a Dask distributed cluster (``scheduler``); the main
process is the only writer of the file either way, so the rows do not depend on where a task
ran.

Tables::

    tasks(task PRIMARY KEY, family, N, seed, rho, delta, status, seconds, reason)
    results(task, family, N, seed, rho, claim, verdict, lhs, rhs, seconds, reason,
            PRIMARY KEY (task, claim))

``claim`` is a claim id, or ``norms.h2_xbar.full`` / ``norms.h2_xbar.partial`` for the
recorded norms (verdict ``ok`` with lhs the H2 norm and rhs its upper bound, or
``failed`` / ``not_applicable`` with the reason).
"""

import contextlib
import json
import os
import sqlite3
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass

from verify.core.errors import InputError

__all__ = ["FAMILIES", "SweepTask", "plan", "run_task", "SweepStore", "run_sweep",
           "DEFAULT_CLAIMS"]

#: The families of ``verify sweep`` (``nospan`` is the negative control: no spanning tree).
FAMILIES = ("path", "ring", "star", "complete", "random", "nospan")
#: Families whose graphs depend on a seed.
SEEDED = ("random", "nospan")
#: The claims a sweep runs by default: the hypotheses and the synchronization claims of both
#: theorems, which have structured routes at every N (the bound claims need W2, whose dense
#: H-infinity computations stop at ``DENSE_MAX_N``).
DEFAULT_CLAIMS = "cond.spanning_tree,thm1.sync,thm2.sync"

SCHEMA = """
CREATE TABLE IF NOT EXISTS tasks (
    task TEXT PRIMARY KEY, family TEXT, N INTEGER, seed INTEGER, rho REAL, delta TEXT,
    status TEXT, seconds REAL, reason TEXT);
CREATE TABLE IF NOT EXISTS results (
    task TEXT, family TEXT, N INTEGER, seed INTEGER, rho REAL, claim TEXT, verdict TEXT,
    lhs REAL, rhs REAL, seconds REAL, reason TEXT, PRIMARY KEY (task, claim));
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
"""


@dataclass(frozen=True)
class SweepTask:
    """One graph at one rho. ``model`` is the model's name or file, as the user gave it."""

    family: str
    N: int
    seed: int | None
    rho: float
    delta: str
    model: str
    claims: str

    @property
    def graph(self):
        return f"{self.family}:{self.N}" + (f":{self.seed}" if self.seed is not None else "")

    @property
    def key(self):
        """Everything the task's rows depend on: a resumed sweep with another model, claim
        selection or delta runs its tasks anew instead of taking rows that answer another
        question."""
        return (f"{self.graph}|rho={self.rho!r}|delta={self.delta}|model={self.model}"
                f"|claims={self.claims}")


def _ints(values, field, low):
    """Distinct integers >= low, in the given order, from '1,2' or a sequence or an int."""
    if isinstance(values, str):
        items = [t.strip() for t in values.split(",") if t.strip()]
    elif isinstance(values, (int, float)):
        items = [values]
    else:
        items = list(values)
    out = []
    for v in items:
        try:
            ok = float(v) == int(float(v))
            v = int(float(v))
        except (TypeError, ValueError):
            ok = False
        if not ok or isinstance(v, bool) or v < low:
            raise InputError(field, f"expected comma-separated integers >= {low}, got "
                                    f"{values!r}")
        if v not in out:
            out.append(v)
    if not out:
        raise InputError(field, f"expected comma-separated integers >= {low}, got {values!r}")
    return out


def plan(families, Ns, seeds, rhos, delta, model, claim_patterns):
    """The tasks of a sweep, in a fixed order (family, N, seed, rho); a seed applies to the
    seeded families only; repeated values count once.

    Raises
    ------
    InputError
        An unknown family, or an N, seed or rho that is not valid.
    """
    from verify.systems.graph_families import builtin_graph

    fams = [f.strip() for f in families.split(",") if f.strip()] if isinstance(
        families, str) else list(families)
    bad = [f for f in fams if f not in FAMILIES]
    if bad or not fams:
        raise InputError("--families", f"expected a comma-separated subset of "
                                       f"{', '.join(FAMILIES)}, got {families!r}")
    fams = list(dict.fromkeys(fams))
    Ns = _ints(Ns, "--N", 2)
    seeds = _ints(seeds, "--seeds", 0)
    rhos = list(dict.fromkeys(float(r) for r in rhos))
    tasks = []
    for fam in fams:
        for N in Ns:
            for seed in (seeds if fam in SEEDED else [None]):
                first = SweepTask(fam, N, seed, 0.0, str(delta), str(model), claim_patterns)
                try:
                    builtin_graph(first.graph)
                except InputError as exc:
                    raise InputError("--N", exc.expected) from None
                for rho in rhos:
                    tasks.append(SweepTask(fam, N, seed, rho, str(delta), str(model),
                                           claim_patterns))
    return tasks


def _case_at(result, rho):
    """The case of a claim result at this rho (the worst by the claim's margin otherwise)."""
    at = [c for c in result.cases if c.rho == rho]
    cases = at or list(result.cases)
    if not cases:
        return None
    rank = {"violated": 0, "inconclusive": 1, "holds": 2, "not_applicable": 3}
    return min(cases, key=lambda c: rank.get(c.verdict.value, 4))


def _number(x):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if x == x else None


def run_task(task):
    """Run one task; never raises. Returns (task, status, seconds, reason, rows)."""
    t0 = time.time()
    try:
        rows = _task_rows(task)
        return asdict(task), "done", time.time() - t0, None, rows
    except InputError as exc:
        return asdict(task), "failed", time.time() - t0, f"error: {exc}", []
    except Exception as exc:  # noqa: BLE001 -- a task must report, never crash the sweep
        return (asdict(task), "failed", time.time() - t0,
                f"internal error: {type(exc).__name__}: {exc}", [])


def _task_rows(task):
    from verify import runs as api
    from verify.claims.records import norms_record
    from verify.core.threads import limited_blas
    from verify.claims.workspace import CaseSpec
    from verify.numerics.conditions import is_hurwitz
    from verify.report.sweep_report import HURWITZ_ROW

    with limited_blas():
        sel = api.selection(model=task.model, graphs=[task.graph], rho=[task.rho],
                            delta=task.delta, claims=task.claims)
        rows, clock = [], [time.time()]

        def timed(result):
            now = time.time()
            case = _case_at(result, task.rho)
            reason = (case.extra.get("reason") if case is not None else None) or result.reason
            if case is not None and case.verdict is not result.verdict:
                # the claim's own verdict differs (a step it uses, another rho): say why
                reason = result.reason
            rows.append({"claim": result.claim.id, "verdict": result.verdict.value,
                         "lhs": _number(case.lhs) if case is not None else None,
                         "rhs": _number(case.rhs) if case is not None else None,
                         "seconds": now - clock[0], "reason": str(reason)[:500]})
            clock[0] = now

        run = api.run(sel, on_result=timed)
        graph = sel.graphs[0]
        t0 = time.time()
        hurwitz = is_hurwitz(sel.model.A, run.workspace.tol)
        rows.append({"claim": HURWITZ_ROW, "lhs": None, "rhs": None,
                     "verdict": {True: "yes", False: "no"}.get(hurwitz, "unknown"),
                     "seconds": time.time() - t0,
                     "reason": {True: "every eigenvalue of A has Re < 0",
                                False: "A has an eigenvalue with Re >= 0"}.get(
                                    hurwitz, "not decided (see cond.closed_lhp)")})
        delta = "auto" if task.delta == "auto" else float(task.delta)
        for protocol in ("full", "partial"):
            t0 = time.time()
            rec = norms_record(run.workspace, protocol, graph, CaseSpec(task.rho, delta),
                               what=("h2", "pairwise"))
            ok = rec["status"] == "ok"
            rows.append({"claim": f"norms.h2_xbar.{protocol}", "verdict": rec["status"],
                         "lhs": rec.get("h2_xbar") if ok else None,
                         "rhs": rec.get("h2_xbar_bounds", [None, None])[1] if ok else None,
                         "seconds": time.time() - t0,
                         "reason": None if ok else str(rec.get("reason"))[:500]})
    return rows


#: The first bytes of every SQLite 3 database file.
SQLITE_MAGIC = b"SQLite format 3\x00"


def check_db(path):
    """Refuse, before any task, an existing non-empty ``--db`` that is not an SQLite file
    (SQLite itself would take a file of under 100 bytes for an empty database and overwrite
    it); a new path is created only when the sweep starts."""
    if not os.path.isfile(path) or os.path.getsize(path) == 0:
        return
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(SQLITE_MAGIC))
    except OSError as exc:
        raise InputError("--db", f"cannot read {str(path)!r}: {exc.strerror}") from None
    if head != SQLITE_MAGIC:
        raise InputError("--db", f"expected a sweep SQLite file (new or from an earlier "
                                 f"sweep), got {str(path)!r}, which is not an SQLite file")


class SweepStore:
    """The SQLite checkpoint of a sweep (the main process is its only writer)."""

    def __init__(self, path):
        self.path = path
        try:
            self.db = sqlite3.connect(path)
            self.db.executescript(SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise InputError("--db", f"expected a sweep SQLite file (new or from an earlier "
                                     f"sweep), got {path!r}: {exc}") from None

    def done(self):
        return {row[0] for row in self.db.execute(
            "SELECT task FROM tasks WHERE status = 'done'")}

    def record(self, task, status, seconds, reason, rows):
        """One task's rows and its status, in one transaction."""
        t = SweepTask(**task)
        with self.db:
            self.db.execute("DELETE FROM results WHERE task = ?", (t.key,))
            self.db.executemany(
                "INSERT INTO results VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                [(t.key, t.family, t.N, t.seed, t.rho, r["claim"], r["verdict"], r["lhs"],
                  r["rhs"], r["seconds"], r["reason"]) for r in rows])
            self.db.execute("INSERT OR REPLACE INTO tasks VALUES (?,?,?,?,?,?,?,?,?)",
                            (t.key, t.family, t.N, t.seed, t.rho, t.delta, status, seconds,
                             reason))

    def set_meta(self, **items):
        with self.db:
            self.db.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                                [(k, json.dumps(v)) for k, v in items.items()])

    def rows(self, keys=None):
        """The result rows, of the tasks ``keys`` only when given (a file may hold several
        sweeps: other models, claims or deltas)."""
        cur = self.db.execute("SELECT task, family, N, seed, rho, claim, verdict, lhs, rhs, "
                              "seconds, reason FROM results ORDER BY family, N, seed, rho, "
                              "claim")
        names = [d[0] for d in cur.description]
        rows = [dict(zip(names, r)) for r in cur.fetchall()]
        keep = set(keys) if keys is not None else None
        return [{k: v for k, v in r.items() if k != "task"} for r in rows
                if keep is None or r["task"] in keep]

    def tasks(self, keys=None):
        cur = self.db.execute("SELECT task, family, N, seed, rho, status, seconds, reason "
                              "FROM tasks ORDER BY family, N, seed, rho")
        names = [d[0] for d in cur.description]
        keep = set(keys) if keys is not None else None
        return [dict(zip(names, r)) for r in cur.fetchall()
                if keep is None or r[0] in keep]

    def close(self):
        self.db.close()


@contextlib.contextmanager
def _executor(workers, scheduler):
    """A function mapping tasks to run_task outputs, yielded as the tasks finish: in this
    process one after the other, in local worker processes, or on a Dask cluster."""
    if scheduler:
        try:
            from dask.distributed import Client
            from dask.distributed import as_completed as dask_completed
        except ImportError:
            raise InputError("--scheduler", "expected dask.distributed to be installed "
                                            "(pip install 'dask[distributed]')") from None
        try:
            client = Client(scheduler, timeout="5s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError("--scheduler", f"expected a reachable Dask scheduler address, "
                                            f"got {scheduler!r}: {exc}") from None
        try:
            yield lambda tasks: (f.result() for f in dask_completed(
                [client.submit(run_task, t, pure=False) for t in tasks]))
        finally:
            client.close()
        return
    if workers <= 1:
        yield lambda tasks: (run_task(t) for t in tasks)
        return
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        yield lambda tasks: (f.result() for f in as_completed(
            [pool.submit(run_task, t) for t in tasks]))
    except BaseException:
        # interrupted: drop the queued tasks instead of running them out
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def run_sweep(tasks, db, workers=1, scheduler=None, quiet=True, on_task=None):
    """Run the tasks not yet done in ``db``; write each as it finishes.

    Returns
    -------
    dict
        ``planned``, ``skipped`` (done before), ``ran``, ``failed`` (internal errors).
    """
    from verify.core import progress

    before = os.environ.get("VERIFY_BLAS_THREADS")
    if (workers > 1 or scheduler) and before is None:
        # local worker processes inherit the main one's one-thread BLAS through the
        # environment (each task also sets it itself, on any cluster)
        os.environ["VERIFY_BLAS_THREADS"] = "1"
    try:
        # the executor first: a bad --scheduler is refused before the file is created
        with _executor(workers, scheduler) as results:
            return _run_into(SweepStore(db), tasks, results, quiet, on_task, progress)
    finally:
        if before is None:
            os.environ.pop("VERIFY_BLAS_THREADS", None)


def _run_into(store, tasks, results, quiet, on_task, progress):
    try:
        finished = store.done()
        todo = [t for t in tasks if t.key not in finished]
        store.set_meta(planned=len(tasks), model=tasks[0].model if tasks else None,
                       claims=tasks[0].claims if tasks else None)
        failed = 0
        with progress.bar(len(todo), "sweep", show=None if not quiet else False,
                          unit="task") as bar:
            for task, status, seconds, reason, rows in results(todo):
                store.record(task, status, seconds, reason, rows)
                failed += status != "done"
                bar.advance(f"{SweepTask(**task).graph} rho={task['rho']:g}")
                if on_task:
                    on_task(task, status, rows)
        return {"planned": len(tasks), "skipped": len(tasks) - len(todo), "ran": len(todo),
                "failed": failed}
    finally:
        store.close()
