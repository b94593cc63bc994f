"""Results documents (``verify.results/1``), the printed table, and atomic writes."""

import datetime
import json
import math
import os
import platform
import sys
import tempfile
import textwrap
from collections.abc import Mapping
from enum import Enum
from importlib import metadata
from pathlib import Path

from verify.core.version import __version__
from verify.claims import rigor_label
from verify.core.commit import source_commit
from verify.core.errors import InputError
from verify.claims.paper_names import readable

RESULTS_SCHEMA = "verify.results/1"
#: The revision of the results document within verify.results/1: 1.1 adds each claim's
#: ``proof_scope`` (documents without it are revision 1.0; ``verify reproduce`` reads both).
RESULTS_REVISION = "1.1"
PACKAGES = ("numpy", "scipy", "sympy", "cvxpy", "clarabel", "casadi", "matplotlib",
            "python-flint", "mpmath", "networkx", "tqdm", "control", "slycot")


def check_output_path(path, flag="--json"):
    """Refuse, before any work, an output path that cannot be written.

    ``-`` (standard output) always passes. Otherwise the path must not be a directory (nor
    end in a path separator), the nearest existing folder on its way must be a directory
    (not a regular file), and a file must be creatable there (probed with a temporary file
    that is removed at once). Folders that do not exist yet are created when writing.

    Raises
    ------
    InputError
        ``<flag>: ...`` saying what is wrong with the path.
    """
    text = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
    if text == "-":
        return
    if not text.strip():
        raise InputError(flag, "expected a file path or '-', got ''")
    try:
        _check_output_file(text, flag)
    except OSError as exc:  # a name too long for the file system, a loop of links, ...
        raise InputError(flag, f"cannot write to {shown_path(text)!r} "
                         f"({exc.strerror or type(exc).__name__})") from None


def shown_path(text, limit=80):
    """A path as an error line shows it: cut to ``limit`` characters."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _check_output_file(text, flag):
    p = Path(text)
    if p.is_dir() or text.endswith(("/", os.sep)):
        raise InputError(flag, f"expected a file path, got the directory {text!r}")
    if p.exists() and not p.is_file():
        if not os.access(p, os.W_OK):
            raise InputError(flag, f"cannot write to {text!r} (permission denied)")
        return  # a device or a pipe (e.g. /dev/null): written directly
    probe_folder(p, text, flag)


def probe_folder(path, text, flag):
    """Refuse ``path`` when no file can be created where it would go: the nearest existing
    folder on its way is a regular file, or a temporary file cannot be made in it (``/proc``,
    ``/sys``, a read-only mount, missing permissions). The probe is removed at once.

    Raises
    ------
    InputError
        ``<flag>: cannot write to '<path>' (<why>)``.
    """
    folder = nearest_existing_folder(path)
    if not folder.is_dir():
        raise InputError(flag, f"cannot write to {text!r} ({str(folder)!r} is not a "
                         "directory)")
    try:
        # the probe has the shape of the temporary name the output is written under (see
        # write_atomic and staging_dir): a name that fits the file system but whose
        # temporary does not is refused here, before the work, not after it
        fd, probe = tempfile.mkstemp(prefix=f".{Path(path).name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise InputError(flag, f"cannot write to {shown_path(text)!r} (cannot write in "
                         f"{shown_path(str(folder))!r}: {exc.strerror or type(exc).__name__})"
                         ) from None
    os.close(fd)
    Path(probe).unlink(missing_ok=True)


def readable_mode():
    """The mode a plain ``open(path, "w")`` would give (0o666 less the umask): mkstemp makes
    its files private (0o600), which a report meant to be shared must not keep."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def nearest_existing_folder(path):
    """The nearest existing ancestor of ``path`` (the folder a new file or folder at ``path``
    would be created in, once the missing folders on the way are made)."""
    folder = Path(path).absolute().parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


def write_atomic(path, text):
    """Write text to path through a temporary file in the same folder and a rename, so that a
    reader never sees a half-written file. ``-`` writes to standard output; an existing
    device or pipe (``/dev/null``) is written directly; a symbolic link is written through
    (its target is replaced, the link stays)."""
    if str(path) == "-":
        sys.stdout.write(text)
        if not text.endswith("\n"):
            sys.stdout.write("\n")
        return
    path = Path(path)
    if path.is_symlink():
        path = path.resolve()
    if path.exists() and not path.is_file() and not path.is_dir():
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    replace_atomically(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def replace_atomically(path, write):
    """Fill ``path`` by ``write(tmp)`` on a temporary file beside it, then rename it into
    place with the mode a plain ``open`` would give, so that a reader never sees half a file.

    The temporary is named ``.<name>.<random>.tmp``, the shape :func:`probe_folder` tries
    before the work. On any failure, Ctrl-C included, the temporary is removed and ``path``
    is left as it was.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, readable_mode())   # mkstemp makes it private; an output is not
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


#: How :func:`to_json` writes a float that is not finite (JSON has no such numbers).
NONFINITE = {"inf": "inf", "-inf": "-inf", "nan": "nan"}


def to_json(document):
    """The document as JSON text (indented, ending in a newline).

    Non-finite numbers, anywhere in the document (nested dicts and lists, numpy scalars and
    arrays, objects with ``to_dict()``), follow one rule: ``+inf`` becomes the string
    ``"inf"``, ``-inf`` the string ``"-inf"`` and NaN the string ``"nan"``. (Fields that
    ``Case``/``Result.to_dict`` already convert keep their conversion: there lhs, rhs and
    margin are ``"inf"``/``"-inf"``, and ``null`` for NaN.) The JSON Schema files accept
    these strings for the number fields that may carry them. numpy scalars become Python
    numbers, arrays nested lists, tuples lists, enums their value; dictionary keys that are
    not strings become strings (``str(key)``, numbers as JSON writes them).
    """
    return json.dumps(jsonable(document), indent=2, allow_nan=False) + "\n"


def _float(x):
    if math.isfinite(x):
        return x
    if math.isnan(x):
        return NONFINITE["nan"]
    return NONFINITE["inf"] if x > 0 else NONFINITE["-inf"]


def _key(k):
    if isinstance(k, str):
        return k
    k = jsonable(k)
    if isinstance(k, bool) or k is None:
        return json.dumps(k)
    if isinstance(k, (int, float)):
        return json.dumps(k) if not isinstance(k, float) or math.isfinite(k) else _float(k)
    return k if isinstance(k, str) else str(k)


def jsonable(obj, _depth=0):
    """A copy of obj made of dict, list, str, int, finite float, bool and None (see
    :func:`to_json` for the rules)."""
    import numpy as np

    if _depth > 200:
        raise ValueError("document nested more than 200 levels deep (a cycle?)")
    d = _depth + 1
    if obj is None or isinstance(obj, (str, bool)):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return _float(float(obj))
    if isinstance(obj, Mapping):
        return {_key(k): jsonable(v, d) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, d) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), d)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return _float(float(obj))
    if isinstance(obj, Enum):
        return jsonable(obj.value, d)
    if hasattr(obj, "to_dict"):
        return jsonable(obj.to_dict(), d)
    if hasattr(obj, "value"):
        return jsonable(obj.value, d)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def provenance(command, seed=0, started=None):
    packages = {}
    for name in PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {"verify": __version__, "python": platform.python_version(),
            "packages": packages, "platform": platform.platform(), "git": source_commit(),
            "seed": seed, "started": started or _now(), "command": list(command),
            "machine": f"{platform.machine()}, {os.cpu_count()} CPU(s)", "blas": _blas()}


def _blas():
    """The BLAS numpy runs on (its rounding is part of what a number depends on)."""
    import numpy as np

    try:
        info = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        return f"{info.get('name', '?')} {info.get('version', '')}".strip()
    except Exception:  # noqa: BLE001 - older numpy: the provenance says it does not know
        return None


def _now():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def results_document(results, selection, command, started=None):
    """The ``verify.results/1`` document of a run. Each claim records in its ``tolerance``
    the key ``reproduce`` (``{"relative", "absolute"}``: what ``verify reproduce`` compares
    its numbers within; see :mod:`verify.report.reproduce`) unless the claim set its own."""
    from verify.report.reproduce_compare import with_reproduce_tolerance

    return {"schema": RESULTS_SCHEMA, "schema_revision": RESULTS_REVISION,
            "provenance": provenance(command, selection.seed, started),
            "inputs": selection.inputs_dict(),
            "claims": [with_reproduce_tolerance(r.to_dict()) for r in results]}


def _fmt_margin(result):
    m = result.margin
    if m is None:
        return "-"
    return f"{m:+.3g}" + ("" if result.margin_kind == "relative" else " abs")


#: Width of the printed table (the reason column takes what the other columns leave).
TABLE_WIDTH = 150
#: The mark after a claim id whose check evaluated rho outside the selection.
BEYOND_MARK = "*"
_ID_WIDTH = 34
#: "certified (cases)": a proof of the evaluated cases only (claims.rigor_label).
_RIGOR_WIDTH = 17


def searched_beyond(result):
    """``result.details["searched_beyond"]`` when the check evaluated rho outside the
    selection (a dict such as ``{"rho_max": 1e8, "why": "..."}``), else None."""
    details = getattr(result, "details", None)
    value = details.get("searched_beyond") if isinstance(details, Mapping) else None
    if value is None or value is False or value == {}:
        return None
    return value if isinstance(value, Mapping) else {"why": str(value)}


def _row_prefix(result):
    mark = BEYOND_MARK if searched_beyond(result) else ""
    return (f"{result.claim.id + mark:<{_ID_WIDTH}} {result.verdict.value:<15} "
            f"{rigor_label(result):<{_RIGOR_WIDTH}} {_fmt_margin(result):>12}  ")


def one_line(text):
    """The text on one line: every run of whitespace (newlines included) one space."""
    return " ".join(str(text).split())


def shown(text):
    """Text as a person reads it in the terminal: on one line, the paper's labels and
    citation keys as names (:func:`verify.claims.paper_names.readable`; ``results.json``
    keeps the labels)."""
    return readable(one_line(text))


def reason_cut(result, width=TABLE_WIDTH):
    """True when :func:`format_row` cuts the reason (and ends it in ``...``)."""
    return len(shown(result.reason)) > max(width - len(_row_prefix(result)), 30)


def format_row(result, width=TABLE_WIDTH, verbose=False):
    """One table row: id (marked ``*`` when it searched beyond the selection's rho),
    verdict, rigor, margin and the reason, cut at ``...`` to fit ``width``, or with
    ``verbose`` in full, wrapped under the reason column."""
    reason = shown(result.reason)
    row = _row_prefix(result)
    room = max(width - len(row), 30)
    if verbose:
        lines = textwrap.wrap(reason, room, break_long_words=True, break_on_hyphens=False)
        return row + ("\n" + " " * len(row)).join(lines or [""])
    if len(reason) > room:
        reason = reason[:room - 3] + "..."
    return row + reason


def table_header():
    return (f"{'claim':<{_ID_WIDTH}} {'verdict':<15} {'rigor':<{_RIGOR_WIDTH}} {'margin':>12}  "
            "reason\n" + "-" * 117)


def _fmt_value(v):
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, (int, float)) or type(v).__module__ == "numpy":
        try:
            return f"{float(v):.6g}"
        except (TypeError, ValueError):
            pass
    return str(v)


def table_notes(results, width=TABLE_WIDTH, verbose=False):
    """The lines printed under the table: what the ``*`` mark means (when a claim has it)
    and how to read reasons that were cut."""
    notes = []
    beyond = [(r.claim.id, searched_beyond(r)) for r in results if searched_beyond(r)]
    if beyond:
        tops = [b.get("rho_max") for _, b in beyond if b.get("rho_max") is not None]
        numeric = [t for t in tops if isinstance(t, (int, float)) and not isinstance(t, bool)]
        top = max(numeric) if numeric else (tops[0] if tops else None)
        upto = f": up to rho = {_fmt_value(top)}" if top is not None else ""
        ids = ", ".join(cid for cid, _ in beyond)
        notes.append(f"{BEYOND_MARK} searched beyond the selection's rho{upto} ({ids}); "
                     "see --explain ID")
    if not verbose:
        cut = [r.claim.id for r in results if reason_cut(r, width)]
        if cut:
            notes.append(f"{len(cut)} reason(s) cut at '...': -v prints them in full, "
                         "--explain ID prints one claim in detail")
    return notes


def compact_json(obj, indent=2, width=100, _level=0):
    """Pretty-printed JSON that keeps a container on one line when it fits in ``width``
    (numbers as :func:`to_json` writes them)."""
    obj = jsonable(obj) if _level == 0 else obj
    flat = json.dumps(obj, allow_nan=False)
    pad = " " * (indent * _level)
    if not isinstance(obj, (dict, list)) or not obj or len(pad) + len(flat) <= width:
        return flat
    inner = " " * (indent * (_level + 1))
    if isinstance(obj, dict):
        items = [f"{inner}{json.dumps(k)}: "
                 f"{compact_json(v, indent, width, _level + 1).lstrip()}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    items = [inner + compact_json(v, indent, width, _level + 1).lstrip() for v in obj]
    return "[\n" + ",\n".join(items) + "\n" + pad + "]"


def explain(result, width=100):
    """The full account of one result for ``verify run --explain``: the claim (reference,
    statement, uses) and the result (verdict, full reason, coverage, method, margin, the
    search beyond the selection, witness as compact JSON)."""
    c = result.claim
    wrap = lambda label, text: textwrap.fill(  # noqa: E731
        shown(text) or "-", width, initial_indent=f"  {label:<11}",
        subsequent_indent=" " * 13, break_long_words=True, break_on_hyphens=False)
    mark = f" {BEYOND_MARK}" if searched_beyond(result) else ""
    lines = [f"== {c.id}{mark}: {result.verdict.value} ({rigor_label(result)}) ==",
             wrap("ref:", c.ref), wrap("statement:", c.statement),
             wrap("uses:", ", ".join(c.uses) if c.uses else "-"),
             wrap("reason:", result.reason), wrap("coverage:", result.coverage),
             wrap("method:", result.method),
             wrap("margin:", "-" if result.margin is None else
                  f"{_fmt_value(result.margin)} ({result.margin_kind})")]
    beyond = searched_beyond(result)
    if beyond:
        lines.append(wrap("beyond:", "searched beyond the selection's rho: " + "; ".join(
            f"{k} = {_fmt_value(v)}" for k, v in beyond.items())))
    proof = certification_line(result)
    if proof:
        lines.append(wrap("proof:", proof))
    scope = scope_line(result)
    if scope:
        lines.append(wrap("scope:", scope))
    if result.witness is None:
        lines.append("  witness:   null")
    else:
        body = compact_json(result.witness, width=width - 13).splitlines()
        lines.append("  witness:   " + body[0])
        lines += [" " * 13 + line for line in body[1:]]
    return "\n".join(lines)


def scope_line(result):
    """What the proof of a symbolic or certified result covers, and what is left, or None
    for a numerical one."""
    if result.rigor.value == "numerical":
        return None
    if result.proof_scope == "statement":
        return "the proof covers the claim as stated"
    info = result.details.get("certification") if result.details else None
    arg = info.get("argument") if isinstance(info, Mapping) else None
    left = (arg.get("reason") if isinstance(arg, Mapping) and arg.get("reason") else
            result.details.get("not_proved") if result.details else None)
    return ("only the evaluated cases are proved; left: " +
            (left or "no argument covers what the cases do not reach"))


def certification_line(result):
    """One line on the proof in ball arithmetic (details.certification), or None when the
    claim has none: what was proved, or the first case not proved and why."""
    info = result.details.get("certification") if result.details else None
    if not info:
        return None
    head = (f"{info['proved_cases']} of {info['cases']} case(s) proved in ball arithmetic"
            if "proved_cases" in info else "proved in ball arithmetic")
    arg = info.get("argument")
    if arg:
        text = arg.get("reason") or arg.get("uniqueness", "")
        head += "; " + text + ("" if arg.get("proved") or "not proved" in text
                               else " (not proved)")
    if info.get("withdrawn"):
        head += "; not certified: " + info["withdrawn"]
    miss = info.get("first_not_proved")
    if miss:
        where = ", ".join(f"{k}={miss[k]}" for k in ("graph", "rho") if miss.get(k) is not None)
        head += f"; first not proved{' at ' + where if where else ''}: {miss['reason']}"
    return head


def rigor_counts(results):
    """'proofs: 2 symbolic, 9 certified (ball arithmetic); 25 numerical' over the results."""
    counts, idle = {}, 0
    for r in results:
        if r.rigor.value == "numerical" and r.verdict.value == "not_applicable":
            idle += 1          # nothing was computed, so nothing is left unproved
            continue
        counts[r.rigor.value] = counts.get(r.rigor.value, 0) + 1
    cases = sum(1 for r in results if r.rigor.value != "numerical" and r.proof_scope == "cases")
    scope = (f" ({cases} of these for the evaluated cases only, marked '(cases)')" if cases
             else "")
    return (f"proofs: {counts.get('symbolic', 0)} symbolic, {counts.get('certified', 0)} "
            f"certified (ball arithmetic){scope}; {counts.get('numerical', 0)} numerical "
            "(--explain ID: what could not be proved)"
            + (f"; {idle} not applicable (a hypothesis fails: nothing to prove)" if idle
               else ""))


def verdict_counts(results):
    counts = {}
    for r in results:
        counts[r.verdict.value] = counts.get(r.verdict.value, 0) + 1
    return ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
