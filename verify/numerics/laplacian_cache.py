"""The on-disk cache of the Lemma 1 matrix-tree sweeps of :mod:`verify.numerics.laplacian_sweep`.

:func:`sweep_cached` returns the complete sweeps
(:func:`~verify.numerics.laplacian_sweep.sweep_digraphs`) for N = 2..max_n, reading each record
from a JSON file in :func:`cache_dir` (``$XDG_CACHE_HOME/verify`` or ``~/.cache/verify``) when a
valid one is there, and writing the file atomically after recomputing. The file is keyed by
:func:`sweep_version` (the algorithm name, a hash of the code the sweep runs, the sympy
version), so a changed algorithm never reads an old answer. The sweep itself is in
:mod:`verify.numerics.laplacian_sweep`.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

from verify.numerics import laplacian_exact, laplacian_sweep
from verify.numerics.laplacian_sweep import _COUNT_KEYS, SWEEP_ALGORITHM, sweep_digraphs
from verify.systems import graph, graph_validation

__all__ = ["CACHE_ENV", "CACHE_SUBDIR", "DEFAULT_CACHE_ROOT", "cache_dir", "sweep_cached",
           "sweep_version"]

#: Environment variable naming the user's cache root (XDG base directory specification).
CACHE_ENV = "XDG_CACHE_HOME"
#: Subfolder of the cache root holding the toolkit's caches.
CACHE_SUBDIR = "verify"
#: Fallback cache root when ``$XDG_CACHE_HOME`` is unset.
DEFAULT_CACHE_ROOT = Path("~") / ".cache"


def cache_dir():
    """The toolkit's cache folder: ``$XDG_CACHE_HOME/verify`` or ``~/.cache/verify``.

    Returns
    -------
    pathlib.Path
    """
    root = os.environ.get(CACHE_ENV) or str(DEFAULT_CACHE_ROOT.expanduser())
    return Path(root) / CACHE_SUBDIR


def sweep_version():
    """The cache key: algorithm name, a hash of the code it runs, and the sympy version.

    The hash covers the sweep (:mod:`verify.numerics.laplacian_sweep` and the reduction of
    :mod:`verify.numerics.laplacian_exact` it uses), this module, and
    :mod:`verify.systems.graph` with :mod:`verify.systems.graph_validation` (whose spanning-tree
    test, on a Graph built through that validation, is one of the compared answers), so editing any
    of them invalidates the cache.

    Returns
    -------
    str
    """
    import sympy

    digest = hashlib.sha256()
    for module_file in (laplacian_sweep.__file__, laplacian_exact.__file__, __file__,
                        graph.__file__, graph_validation.__file__):
        digest.update(Path(module_file).read_bytes())
    return f"{SWEEP_ALGORITHM}+{digest.hexdigest()[:16]}+sympy-{sympy.__version__}"


def _valid_record(record, N):
    """Whether a cached record is a complete, self-consistent sweep of N nodes."""

    if not isinstance(record, dict) or record.get("N") != N or record.get("complete") is not True:
        return False
    counts = [record.get(key) for key in _COUNT_KEYS]
    if not all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in counts):
        return False
    if not isinstance(record.get("disagreements"), list):
        return False
    total = 1 << (N * (N - 1))
    return record["graphs"] == total and record["with_tree"] + record["without_tree"] == total


def _read_cache(path, version):
    """The cached sweeps ``{str(N): record}``, or ``({}, reason)`` when unusable."""
    if not path.exists():
        return {}, "no cache file"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        return {}, f"unreadable cache ignored ({type(exc).__name__})"
    if not isinstance(data, dict) or not isinstance(data.get("sweeps"), dict):
        return {}, "malformed cache ignored"
    if data.get("version") != version:
        return {}, "cache of another version ignored"
    return data["sweeps"], None


def _write_cache(path, version, sweeps):
    """Write the cache atomically (temporary file + rename); return an error text or None."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"version": version, "sweeps": sweeps}, indent=1),
                       encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exc:
        return f"cache not written: {exc.strerror or exc}"
    return None


def sweep_cached(max_n, directory=None):
    """Complete sweeps for N = 2..max_n, read from the cache when a valid record is there.

    Parameters
    ----------
    max_n : int
        Largest N (4 in the default run: 4,164 digraphs in all).
    directory : path-like, optional
        Cache folder (default :func:`cache_dir`).

    Returns
    -------
    records : list of dict
        One :func:`~verify.numerics.laplacian_exact.sweep_digraphs` record per N.
    info : dict
        ``path``, ``version``, ``hit`` (``{N: bool}``), ``note`` (why something was
        recomputed or not written), ``seconds``.
    """

    start = time.perf_counter()
    version = sweep_version()
    path = Path(directory if directory is not None else cache_dir())
    path = path / f"lemma1-sweep-{hashlib.sha256(version.encode()).hexdigest()[:16]}.json"
    sweeps, note = _read_cache(path, version)
    records, hits, changed = [], {}, False
    for N in range(2, max_n + 1):
        record = sweeps.get(str(N))
        hits[N] = _valid_record(record, N)
        if not hits[N]:
            if record is not None:
                note = f"invalid cached record for N={N} ignored"
            record, changed = sweep_digraphs(N), True
            sweeps[str(N)] = record
        records.append(record)
    if changed:
        note = _write_cache(path, version, sweeps) or note
    return records, {"path": str(path), "version": version, "hit": hits, "note": note,
                     "seconds": time.perf_counter() - start}
