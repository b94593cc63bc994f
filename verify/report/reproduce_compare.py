"""How ``verify reproduce`` compares a re-run with its baseline: what is compared, and within
which tolerance (:mod:`verify.report.reproduce` re-runs; this module only compares documents).

A baseline is a ``verify.results/1`` document (``verify run --json FILE``). Its ``inputs``
(model matrices, graphs with their edges, the cases rho/delta/origin, the claim patterns
``inputs.claims`` and ``inputs.seed``; a baseline without the last two means every claim
and seed 0) are rebuilt into a :class:`~verify.claims.workspace.Selection` and run again, and the
new document is compared with the baseline.

What is compared
----------------
Exactly (categorical):
    the set of claim ids (a claim in one document only is a difference); per claim its
    ``verdict``, ``rigor``, ``proof_scope`` (where the baseline recorded it) and
    ``margin_kind``; the set of cases (matched by graph, the
    identifying keys :data:`CASE_IDENTITY_KEYS`, and rho, delta within tolerance); per case
    its ``verdict`` and the flags :data:`CASE_FLAGS`; whether a witness exists, and the
    witness's ``verdict`` and identifying keys.
Within the claim's tolerance (numbers):
    the claim's ``margin``; per case ``rho``, ``delta``, ``lhs``, ``rhs``, the enclosures
    ``lhs_enclosure`` and ``rhs_enclosure`` (they must overlap); the same fields of the
    witness.
Not compared:
    ``details`` (free-form: tail fits, crossing estimates, timings, process caches),
    ``reason``, ``coverage``, ``method`` (text with formatted numbers), the other free-form
    keys of cases and witnesses (residuals, condition numbers, timings: rounding noise,
    not results), and ``provenance`` (version and package differences are printed as notes).

Tolerances
----------
Every claim of a results document carries ``tolerance["reproduce"] = {"relative": r,
"absolute": a}``; :func:`with_reproduce_tolerance` (called by
:func:`verify.report.results_document`) records :data:`RELATIVE_FLOOR` and
:data:`ABSOLUTE_FLOOR` where the claim did not set its own. A number x, one side (lhs or
rhs) of a case or of the witness, reproduces when::

    |x_baseline - x_new| <= r_side * size + a

* ``r_side = max(r, relative width of that side's enclosure in either document)``: an
  enclosure [lo, hi] says the number is known only to (hi - lo) / max(|lo|, |hi|), and a
  recomputation may move it that far (a Monte Carlo estimate, lambda_min of an
  ill-conditioned Q_rho).
* ``size``: for a side with an enclosure (a computed quantity with a stated error), its own
  size ``max(|x|, |lo|, |hi|)`` over both documents; for a side without one, the case's
  scale ``max(|lhs|, |rhs|)``: such a side may be rounding noise next to the other (an
  error bound against the quantity it bounds, a residual against its tolerance, an
  eigenvalue mismatch against its perturbation bound), so it is compared at the size of the
  data of the inequality, not at its own.

Two enclosures reproduce when they overlap once each is widened by ``r * size + a`` (the
floor, not the enclosure's own width: that is what is compared). ``rho`` and ``delta``
(which identify a case) agree within ``r * max(|x|) + a``. The margin, (rhs - lhs) / |rhs| at
the worst case (rhs - lhs for ``margin_kind == "absolute"``), is compared within the error
the worst case's side tolerances propagate to it (:func:`margin_tolerance`).

Non-finite numbers follow :func:`verify.report.to_json`: ``"inf"``, ``"-inf"`` and ``"nan"``
(and ``null`` for a NaN lhs/rhs/margin) compare equal to themselves only; ``inf`` never
equals a finite number.

Why r = 1e-3 (:data:`RELATIVE_FLOOR`): re-running the CI profile (paper-N3) and the paper's
default run under other OpenBLAS kernels (``OPENBLAS_CORETYPE=Sandybridge``, ``Prescott``
instead of Haswell) and thread counts (1 or 2) moved no verdict, and no number by more than
5.4e-5 of its case's scale: the eigenvalue mismatch of lemma1.spectrum on paper-N20 (rounding
magnified by a defective eigenvalue, compared against a bound 1e4 times larger), then the
Lyapunov-certificate decay rates of thm1.sync / thm1.hurwitz_T2 (1.9e-5 relative) and the
Monte Carlo estimates of stoch.rms_equals_h2 (0.2 %, inside their own enclosures);
everything else by less than 1e-9. 1e-3 is 18 times the largest, and 10 times below the
1 % change a test must catch. No absolute floor: the toolkit's numbers span 1e-68 to 1e7.

"""

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

from verify.core.errors import InputError

__all__ = ["RELATIVE_FLOOR", "ABSOLUTE_FLOOR", "REPRODUCE_KEY", "DEFAULT_TOLERANCE",
           "Difference", "Tolerance", "with_reproduce_tolerance", "claim_tolerance",
           "margin_tolerance", "tolerance_slack", "compare", "provenance_notes"]

#: The key of a claim's ``tolerance`` dict holding its reproduction tolerance.
REPRODUCE_KEY = "reproduce"
#: Relative floor of every comparison: covers BLAS/LAPACK rounding differences between
#: machines (measured up to 5.4e-5 of a case's scale; see the module docstring).
RELATIVE_FLOOR = 1e-3
#: Absolute floor, in the claim's own units. The toolkit's numbers span 1e-68 (lambda_min of
#: Q_rho at rho = 1e4) to 1e7 (rho): no absolute number fits all claims, so the default
#: is 0 and the absolute part of a case comes from its scale (the larger side); a claim that
#: knows its units may record its own.
ABSOLUTE_FLOOR = 0.0
#: Case keys (besides graph) that name what a case is about; matched exactly.
CASE_IDENTITY_KEYS = ("output", "part", "quantity", "step", "matrix", "inequality",
                      "protocol", "origin")
#: Case keys that are verdicts of their own (the corrected statement); compared exactly.
CASE_FLAGS = ("corrected_holds",)
#: Case (and witness) number fields compared within tolerance.
SIDES = ("lhs", "rhs")
ENCLOSURES = {"lhs": "lhs_enclosure", "rhs": "rhs_enclosure"}
SCHEMA = "verify.results/1"
#: Digits printed for a number in a difference line.
PRINT_DIGITS = 12
#: How closely a case's (rhs - lhs) / |rhs| must give the recorded margin to be the worst
#: case (relative to max(1, |margin|): the two are the same floating-point computation).
MARGIN_MATCH = 1e-12
#: Provenance fields whose differences are printed as notes.
NOTED_PROVENANCE = ("verify", "python", "platform", "git")
_NONFINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


# ----------------------------------------------------------------------------- tolerances

@dataclass(frozen=True)
class Tolerance:
    """A claim's reproduction tolerance: ``|x - y| <= relative * size + absolute``."""

    relative: float
    absolute: float

    def to_dict(self):
        return {"relative": self.relative, "absolute": self.absolute}


DEFAULT_TOLERANCE = Tolerance(RELATIVE_FLOOR, ABSOLUTE_FLOOR)


def with_reproduce_tolerance(claim_dict):
    """The claim's JSON dict with ``tolerance["reproduce"]`` recorded.

    A tolerance the claim set itself is kept; otherwise :data:`DEFAULT_TOLERANCE`. The
    tolerance dict is copied (the Result's own dict is not changed).

    Parameters
    ----------
    claim_dict : dict
        ``Result.to_dict()``.

    Returns
    -------
    dict
        The same dict, its ``tolerance`` a new dict with the ``reproduce`` key.
    """
    tol = dict(claim_dict.get("tolerance") or {})
    if not isinstance(tol.get(REPRODUCE_KEY), Mapping):
        tol[REPRODUCE_KEY] = DEFAULT_TOLERANCE.to_dict()
    claim_dict["tolerance"] = tol
    return claim_dict


def claim_tolerance(claim_dict, where="claims[?]"):
    """The :class:`Tolerance` a baseline claim recorded (the default when it recorded none,
    as in documents written before tolerances were recorded).

    Raises
    ------
    InputError
        ``<where>.tolerance.reproduce``: not finite numbers >= 0.
    """
    tol = claim_dict.get("tolerance")
    rec = tol.get(REPRODUCE_KEY) if isinstance(tol, Mapping) else None
    if rec is None:
        return DEFAULT_TOLERANCE
    field = f"{where}.tolerance.{REPRODUCE_KEY}"
    if not isinstance(rec, Mapping):
        raise InputError(field, f"expected {{'relative': r, 'absolute': a}}, got {rec!r}")
    values = []
    for key in ("relative", "absolute"):
        v = rec.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v < 0:
            raise InputError(f"{field}.{key}", f"expected a finite number >= 0, got {v!r}")
        values.append(float(v))
    return Tolerance(*values)


# ----------------------------------------------------------------------------- numbers

def _number(v):
    """A JSON value as a float (``"inf"``/``"-inf"``/``"nan"`` strings too), or None when
    it is not a number (None, text, booleans, containers)."""
    if isinstance(v, bool) or v is None:
        return None
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str) and v in _NONFINITE:
        return _NONFINITE[v]
    return None


def _same_value(b, n, tol_abs):
    """Do two JSON values reproduce? Numbers within ``tol_abs`` (non-finite: identical),
    anything else exactly."""
    x, y = _number(b), _number(n)
    if x is None or y is None:
        return b == n and x is None and y is None
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    if math.isinf(x) or math.isinf(y):
        return x == y
    return abs(x - y) <= tol_abs


def _finite(*values):
    out = []
    for v in values:
        x = _number(v)
        if x is not None and math.isfinite(x):
            out.append(abs(x))
    return out


def _enclosure(e):
    """(lo, hi) as floats of an enclosure, or None (null, malformed)."""
    if not isinstance(e, (list, tuple)) or len(e) != 2:
        return None
    lo, hi = _number(e[0]), _number(e[1])
    return None if lo is None or hi is None else (lo, hi)


def _relative_width(e):
    """(hi - lo) / max(|lo|, |hi|) of an enclosure with finite ends, else 0."""
    e = _enclosure(e)
    if e is None or not all(math.isfinite(v) for v in e):
        return 0.0
    size = max(abs(e[0]), abs(e[1]))
    return (e[1] - e[0]) / size if size > 0 else 0.0


def _case_scale(*cases):
    """The larger finite side of the cases (0 when none)."""
    return max(_finite(*(c.get(s) for c in cases for s in SIDES)), default=0.0)


def _side_relative(tol, side, *cases):
    """r of one side: the claim's relative tolerance or the enclosure's relative width,
    whichever is larger, over both documents."""
    widths = [_relative_width(c.get(ENCLOSURES[side])) for c in cases]
    return max([tol.relative] + widths)


def _side_size(side, b, n):
    """The size a side is compared at. A side with an enclosure is a computed quantity with
    a stated error: its own size (and its enclosure's ends, so that an enclosure around 0
    still has a size). A side without one may be rounding noise next to the other side (an
    error bound, a residual, a mismatch against its bound): the case's scale, the larger
    side."""
    enclosures = [_enclosure(c.get(ENCLOSURES[side])) for c in (b, n)]
    ends = [v for e in enclosures if e is not None for v in e]
    if ends:
        return max(_finite(b.get(side), n.get(side), *ends), default=0.0)
    return max(_finite(b.get(side), n.get(side)) + [_case_scale(b, n)])


def _side_tolerance(tol, side, b, n):
    """The absolute tolerance of one side (lhs or rhs) of a baseline/new pair of cases."""
    return _side_relative(tol, side, b, n) * _side_size(side, b, n) + tol.absolute


def _floor_tolerance(tol, side, b, n):
    """The claim's tolerance at the size of one side, not widened by the enclosures."""
    return tol.relative * _side_size(side, b, n) + tol.absolute


def _enclosures_overlap(eb, en, pad):
    """Two enclosures (or two nulls) overlap once each is widened by ``pad``."""
    if eb is None and en is None:
        return True
    b, n = _enclosure(eb), _enclosure(en)
    if b is None or n is None:
        return False
    if any(math.isnan(v) for v in b + n):
        return [math.isnan(v) for v in b] == [math.isnan(v) for v in n] and all(
            _same_value(x, y, pad) for x, y in zip(b, n))
    return b[0] - pad <= n[1] + pad and n[0] - pad <= b[1] + pad


def margin_tolerance(claim_b, claim_n, tol):
    """The error of a claim's margin that its worst case's tolerances allow.

    For ``margin_kind == "relative"``, m = (rhs - lhs) / |rhs| moves by at most
    (tol_lhs + tol_rhs + |m| tol_rhs) / |rhs| when lhs and rhs move by their tolerances;
    for ``"absolute"``, m = rhs - lhs moves by tol_lhs + tol_rhs. The worst case is the
    baseline case whose sides give the recorded margin (matched in the new run by its
    identity); without one (a statement-level claim, a margin not made of two sides) the
    sides are taken as ``lhs = rhs (1 - m)`` with ``|rhs| = 1`` (relative) or of size |m|
    (absolute).

    Returns
    -------
    float
        Absolute tolerance on the margin.
    """
    m = _number(claim_b.get("margin"))
    m = 0.0 if m is None or not math.isfinite(m) else m
    kind = claim_b.get("margin_kind", "relative")
    worst = _worst_case(claim_b)
    if worst is not None:
        partner = _find_match(worst, claim_n.get("cases") or [], tol, set()) or worst
        t_l = _side_tolerance(tol, "lhs", worst, partner)
        t_r = _side_tolerance(tol, "rhs", worst, partner)
        rhs = abs(_number(worst.get("rhs")))
        if kind == "absolute" or rhs == 0:
            return t_l + t_r
        return (t_l + t_r + abs(m) * t_r) / rhs
    r = max(tol.relative, 0.0)
    if kind == "absolute":
        return 2 * (r * abs(m) + tol.absolute)
    return (2 + abs(m)) * r * max(1.0, abs(1 - m)) + tol.absolute


def _worst_case(claim):
    """The case whose finite sides give the claim's margin (the closest), or None."""
    m = _number(claim.get("margin"))
    if m is None or not math.isfinite(m):
        return None
    kind = claim.get("margin_kind", "relative")
    best, gap = None, math.inf
    for c in claim.get("cases") or []:
        lhs, rhs = _number(c.get("lhs")), _number(c.get("rhs"))
        if lhs is None or rhs is None or not (math.isfinite(lhs) and math.isfinite(rhs)):
            continue
        if c.get("verdict") == "not_applicable":
            continue
        cm = (rhs - lhs) if kind == "absolute" or rhs == 0 else (rhs - lhs) / abs(rhs)
        if abs(cm - m) < gap:
            best, gap = c, abs(cm - m)
    # the recorded margin is computed from one case's recorded sides, so it agrees to
    # rounding; a margin not made of any case's sides (a statement's, from a step) has none
    return best if best is not None and gap <= MARGIN_MATCH * max(1.0, abs(m)) else None


# ----------------------------------------------------------------------------- differences

@dataclass(frozen=True)
class Difference:
    """One way the new run differs from the baseline.

    Attributes
    ----------
    claim : str
        The claim id.
    case : dict or None
        Where: ``{"graph", "rho", "delta", "output"}`` (the keys the case has), or
        ``{"witness": True, ...}`` for the witness; None for the claim itself.
    field : str
        What differs (``verdict``, ``margin``, ``lhs``, ``rhs_enclosure``, ``claim``,
        ``case``, ...).
    baseline, new :
        The two values as recorded (``"absent"`` when one side lacks it).
    tolerance : float or str or None
        The tolerance the values were compared within; None for an exact comparison.
    """

    claim: str
    case: dict | None
    field: str
    baseline: object
    new: object
    tolerance: object = None

    def to_dict(self):
        return {"claim": self.claim, "case": self.case, "field": self.field,
                "baseline": self.baseline, "new": self.new, "tolerance": self.tolerance}

    def __str__(self):
        where = f" [{_where(self.case)}]" if self.case else ""
        tol = ("exact" if self.tolerance is None else
               _fmt(self.tolerance) if isinstance(self.tolerance, float) else
               str(self.tolerance))
        return (f"differs: {self.claim}{where} {self.field}: baseline {_fmt(self.baseline)}, "
                f"new {_fmt(self.new)} (tolerance {tol})")


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.{PRINT_DIGITS}g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, str):
        return v
    return json.dumps(v) if v is None or isinstance(v, bool) else str(v)


def _where(case):
    parts = []
    for k, v in case.items():
        if v is None:
            continue
        parts.append(f"{k}={_fmt(v) if isinstance(v, float) else v}")
    return ", ".join(parts)


def _case_label(c, witness=False):
    out = {"witness": True} if witness else {}
    for k in ("graph", "rho", "delta", "output", "part", "quantity", "step", "protocol"):
        v = c.get(k)
        if v is not None:
            out[k] = v
    return out


def _identity(c):
    """The exact part of a case's identity: graph and the identifying keys."""
    return (c.get("graph"),) + tuple(
        json.dumps(c.get(k), sort_keys=True) for k in CASE_IDENTITY_KEYS)


def _coordinates_match(b, n, tol):
    """rho and delta within the relative tolerance (or identical when not numbers)."""
    for k in ("rho", "delta"):
        size = max(_finite(b.get(k), n.get(k)), default=0.0)
        if not _same_value(b.get(k), n.get(k), tol.relative * size + tol.absolute):
            return False
    return True


def _find_match(b, candidates, tol, used):
    """The first unused candidate with the same identity and rho, delta within tolerance."""
    key = _identity(b)
    for i, n in enumerate(candidates):
        if i not in used and isinstance(n, Mapping) and _identity(n) == key \
                and _coordinates_match(b, n, tol):
            used.add(i)
            return n
    return None


def _compare_sides(cid, label, b, n, tol, out):
    """lhs, rhs within tolerance; enclosures overlapping."""
    for side in SIDES:
        t = _side_tolerance(tol, side, b, n)
        if not _same_value(b.get(side), n.get(side), t):
            out.append(Difference(cid, label, side, b.get(side), n.get(side), t))
        # widened by the floor only: an enclosure's own width is what is being compared
        enc, pad = ENCLOSURES[side], _floor_tolerance(tol, side, b, n)
        if not _enclosures_overlap(b.get(enc), n.get(enc), pad):
            out.append(Difference(cid, label, enc, b.get(enc), n.get(enc),
                                  f"overlap, each widened by {_fmt(pad)}"))


def _compare_case(cid, b, n, tol, out, witness=False):
    label = _case_label(b, witness)
    if b.get("verdict") != n.get("verdict"):
        out.append(Difference(cid, label, "verdict", b.get("verdict"), n.get("verdict")))
    for flag in CASE_FLAGS:
        if flag in b or flag in n:
            if b.get(flag, "absent") != n.get(flag, "absent"):
                out.append(Difference(cid, label, flag, b.get(flag, "absent"),
                                      n.get(flag, "absent")))
    _compare_sides(cid, label, b, n, tol, out)


def _compare_cases(cid, cb, cn, tol, out):
    used = set()
    for b in cb:
        n = _find_match(b, cn, tol, used)
        if n is None:
            out.append(Difference(cid, _case_label(b), "case", "present", "absent"))
        else:
            _compare_case(cid, b, n, tol, out)
    for i, n in enumerate(cn):
        if i not in used:
            out.append(Difference(cid, _case_label(n), "case", "absent", "present"))


def _compare_witness(cid, wb, wn, tol, out):
    if wb is None and wn is None:
        return
    if not isinstance(wb, Mapping) or not isinstance(wn, Mapping):
        out.append(Difference(cid, None, "witness", "present" if wb else None,
                              "present" if wn else None))
        return
    label = _case_label(wb, witness=True)
    if _identity(wb) != _identity(wn) or not _coordinates_match(wb, wn, tol):
        out.append(Difference(cid, label, "witness", _where(_case_label(wb)),
                              _where(_case_label(wn))))
        return
    _compare_case(cid, wb, wn, tol, out, witness=True)


def compare_claim(b, n):
    """The differences between one claim of the baseline (``b``) and of the new run (``n``),
    both ``Result.to_dict()`` documents, at the baseline's tolerance.

    Returns
    -------
    list of Difference
    """
    cid = b["id"]
    tol = claim_tolerance(b, cid)
    out = []
    for key in ("verdict", "rigor", "margin_kind"):
        if b.get(key, "relative" if key == "margin_kind" else None) != \
                n.get(key, "relative" if key == "margin_kind" else None):
            out.append(Difference(cid, None, key, b.get(key), n.get(key)))
    # a revision 1.0 baseline did not record proof_scope: nothing to compare there
    if "proof_scope" in b and b.get("proof_scope") != n.get("proof_scope"):
        out.append(Difference(cid, None, "proof_scope", b.get("proof_scope"),
                              n.get("proof_scope")))
    t_m = margin_tolerance(b, n, tol)
    if not _same_value(b.get("margin"), n.get("margin"), t_m):
        out.append(Difference(cid, None, "margin", b.get("margin"), n.get("margin"), t_m))
    _compare_cases(cid, b.get("cases") or [], n.get("cases") or [], tol, out)
    _compare_witness(cid, b.get("witness"), n.get("witness"), tol, out)
    return out


def compare(baseline, new):
    """Every difference between two ``verify.results/1`` documents.

    Parameters
    ----------
    baseline, new : dict
        Parsed documents (JSON-ready: numbers, ``"inf"``/``"nan"`` strings, null). The
        baseline's recorded tolerances are used.

    Returns
    -------
    list of Difference
        Empty when the new document reproduces the baseline. Claims in one document only
        come first, then each common claim's differences in the baseline's order.
    """
    cb = {c["id"]: c for c in baseline.get("claims", [])}
    cn = {c["id"]: c for c in new.get("claims", [])}
    out = [Difference(cid, None, "claim", "present", "absent") for cid in cb if cid not in cn]
    out += [Difference(cid, None, "claim", "absent", "present") for cid in cn if cid not in cb]
    for cid, b in cb.items():
        if cid in cn:
            out.extend(compare_claim(b, cn[cid]))
    return out


def tolerance_slack(baseline, new):
    """How much of its tolerance each compared number used: ``|x_b - x_n| / tolerance`` for
    every case side (lhs, rhs) and margin the two documents share (matched as in
    :func:`compare`). For judging tolerances (a re-run that uses most of them will flake on
    another machine), not for deciding.

    Returns
    -------
    list of (float, str)
        (used fraction, ``"claim [case] field"``), largest first; ``inf`` where a number
        with zero tolerance moved.
    """
    cn = {c["id"]: c for c in new.get("claims", [])}
    out = []
    for b in baseline.get("claims", []):
        n = cn.get(b["id"])
        if n is None:
            continue
        tol = claim_tolerance(b, b["id"])
        used = set()
        for x in b.get("cases") or []:
            y = _find_match(x, n.get("cases") or [], tol, used)
            if y is None:
                continue
            for side in SIDES:
                u, v = _number(x.get(side)), _number(y.get(side))
                if u is None or v is None or not (math.isfinite(u) and math.isfinite(v)):
                    continue
                out.append((_used(abs(u - v), _side_tolerance(tol, side, x, y)),
                            f"{b['id']} [{_where(_case_label(x))}] {side}"))
        u, v = _number(b.get("margin")), _number(n.get("margin"))
        if u is not None and v is not None and math.isfinite(u) and math.isfinite(v):
            out.append((_used(abs(u - v), margin_tolerance(b, n, tol)), f"{b['id']} margin"))
    return sorted(out, key=lambda t: -t[0])


def _used(change, tolerance):
    if tolerance > 0:
        return change / tolerance
    return 0.0 if change == 0 else math.inf


def provenance_notes(baseline, new):
    """Lines ``note: ...`` for what differs in the provenance (toolkit version, Python,
    platform, git commit, package versions): context for a difference, never one."""
    pb = baseline.get("provenance") or {}
    pn = new.get("provenance") or {}
    notes = []
    for key in NOTED_PROVENANCE:
        if pb.get(key) != pn.get(key):
            notes.append(f"note: {key} differs: baseline {_shown(pb.get(key))}, new "
                         f"{_shown(pn.get(key))}")
    kb = pb.get("packages") if isinstance(pb.get("packages"), Mapping) else {}
    kn = pn.get("packages") if isinstance(pn.get("packages"), Mapping) else {}
    for name in sorted(set(kb) | set(kn)):
        if kb.get(name) != kn.get(name):
            notes.append(f"note: package {name} differs: baseline {_shown(kb.get(name))}, "
                         f"new {_shown(kn.get(name))}")
    return notes


def _shown(value):
    """A provenance value as a note prints it: null as 'none recorded', not Python's None."""
    return "none recorded" if value is None else value
