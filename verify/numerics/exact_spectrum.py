"""Where the roots of a rational polynomial lie relative to the imaginary axis, exactly.

The conditions of the theorems ask on which side of the imaginary axis the eigenvalues of A
(or the invariant zeros, or the uncontrollable modes) lie. Floating point cannot decide this
for a value inside its rounding band. This module decides it for the data as stored: every
float is an exact binary rational, so the characteristic polynomial of a float matrix is a
polynomial over Q, computed exactly (python-flint), and the counts of its roots with
Re > 0, Re = 0 and Re < 0 (with multiplicity) are facts about the stored input.

Method, for p in Q[s] (see :func:`root_location`):

1. Factor p over Q into irreducible factors f with multiplicities e (flint ``factor``).
2. Roots on the axis, exactly. f = s has the root 0. Otherwise a root j w (w real, nonzero)
   of f makes -j w a root too, so f and f(-s) share a root; both are irreducible, hence
   f(-s) = +-f(s). The sign - makes f odd, f(0) = 0, f = s; so f is even, f(s) = g(s^2), and
   its axis roots are exactly +-j sqrt(-u) for the negative roots u of g, counted by a Sturm
   sequence in rational arithmetic. A factor that is neither s nor even has no root on the
   axis.
3. The other roots have a nonzero real part, so rigorous complex root isolation (flint
   ``complex_roots``: acb balls, each isolating one root of a squarefree polynomial) at a
   rising working precision eventually gives each of them a ball whose real part excludes 0.
   The isolation must show exactly as many balls touching the axis as step 2 counted (a
   cross-check of the two); for an even factor the off-axis roots pair as z, -z, so half lie
   on each side (a second cross-check).

The result is exact (the counts are proved); only when the isolation would need more than
:data:`ROOT_MAX_PREC` bits is it out of reach (:func:`root_location` returns None).

References
----------
.. [1] C. Sturm, "Memoire sur la resolution des equations numeriques", 1835 (the count of
   real roots in an interval).
.. [2] F. Johansson, "Arb: efficient arbitrary-precision midpoint-radius interval
   arithmetic", IEEE Trans. Computers 66 (2017) 1281-1292 (the rigorous root isolation).
"""

import functools
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

__all__ = ["RootLocation", "ROOT_START_PREC", "ROOT_MAX_PREC", "TEXT_LIMIT", "to_fraction",
           "rational_matrix", "charpoly", "root_location", "eigenvalue_location",
           "sturm_count", "constants", "roots_text", "complex_text"]

#: Working precision (bits) of the first root isolation; doubled until every root off the
#: axis has a ball whose real part excludes 0.
ROOT_START_PREC = 64
#: The largest working precision tried: a real part smaller than about 2^-ROOT_MAX_PREC
#: relative to its root cannot be separated from 0 (the answer is then out of reach).
ROOT_MAX_PREC = 8192
#: A factor is recorded in full (its coefficients as text) only when that text has at most
#: this many characters; longer ones are summarized by degree and coefficient size.
TEXT_LIMIT = 400


def constants():
    """The module's named constants, JSON-ready (recorded in every result)."""
    return {"root_start_prec": ROOT_START_PREC, "root_max_prec": ROOT_MAX_PREC}


@dataclass(frozen=True)
class RootLocation:
    """How many roots of a polynomial lie right of, on and left of the imaginary axis.

    Attributes
    ----------
    rhp, axis, lhp : int
        Counts with multiplicity: Re > 0, Re = 0, Re < 0 (proved, not estimated).
    factors : tuple of dict
        One per irreducible factor over Q: its degree, multiplicity, whether it is even,
        its own counts, and its text (or a summary when long).
    roots : tuple of dict
        Every distinct root: ``value`` ([re, im], the midpoint of its isolating ball),
        ``multiplicity``, ``side`` ("rhp", "axis" or "lhp") and ``real_enclosure`` ([lo, hi]
        floats bounding its real part, rounded outward; [0, 0] on the axis).
    prec : int
        The working precision (bits) at which the isolation separated every root.
    """

    rhp: int
    axis: int
    lhp: int
    factors: tuple = field(default_factory=tuple)
    roots: tuple = field(default_factory=tuple)
    prec: int = 0

    @property
    def degree(self):
        return self.rhp + self.axis + self.lhp

    @property
    def hurwitz(self):
        """Every root in the open left half plane."""
        return self.rhp == 0 and self.axis == 0

    def on_side(self, side):
        """The distinct roots on one side ("rhp", "axis", "lhp"), as complex numbers."""
        return [complex(*r["value"]) for r in self.roots if r["side"] == side]

    def to_dict(self):
        return {"rhp": self.rhp, "axis": self.axis, "lhp": self.lhp, "degree": self.degree,
                "prec": self.prec, "factors": [dict(f) for f in self.factors],
                "roots": [{**r, "value": list(r["value"])} for r in self.roots]}


# ---------------------------------------------------------------------------- conversions


def to_fraction(x):
    """An exact rational from an int, float (exact binary value), Fraction, sympy Rational
    or flint fmpq."""
    if isinstance(x, (int, Fraction)):
        return Fraction(x)
    if isinstance(x, (float, np.floating)):
        if not np.isfinite(x):
            raise ValueError(f"expected a finite number, got {x!r}")
        return Fraction(float(x))
    if isinstance(x, np.integer):
        return Fraction(int(x))
    if hasattr(x, "p") and hasattr(x, "q"):  # sympy Rational, flint fmpq
        return Fraction(int(x.p), int(x.q))
    raise TypeError(f"expected an exact rational, got {type(x).__name__}")


def rational_matrix(M):
    """A float matrix as a flint ``fmpq_mat`` with the exact values of its entries."""
    from flint import fmpq, fmpq_mat

    M = np.atleast_2d(np.asarray(M, float))
    if not np.all(np.isfinite(M)):
        raise ValueError("expected a finite matrix")
    entries = []
    for x in M.ravel():
        num, den = float(x).as_integer_ratio()
        entries.append(fmpq(num, den))
    return fmpq_mat(M.shape[0], M.shape[1], entries)


def _fmpq_poly(coeffs):
    """A flint ``fmpq_poly`` from coefficients highest degree first."""
    from flint import fmpq, fmpq_poly

    fr = [to_fraction(c) for c in coeffs]
    return fmpq_poly([fmpq(c.numerator, c.denominator) for c in reversed(fr)])


def _fractions_of(poly):
    """The coefficients of a flint polynomial, highest degree first, as Fractions."""
    return [Fraction(int(c.p), int(c.q)) if hasattr(c, "q") else Fraction(int(c))
            for c in reversed(poly.coeffs())]


def _as_fmpq_poly(p):
    """Coefficients (highest degree first) or a flint polynomial as an ``fmpq_poly``."""
    if not hasattr(p, "degree"):
        return _fmpq_poly(p)
    return p if hasattr(p, "denom") else _fmpq_poly(_fractions_of(p))


def charpoly(M):
    """The characteristic polynomial det(sI - M) of a float matrix, exactly.

    Returns
    -------
    list of Fraction
        Highest degree first (monic).
    """
    return _fractions_of(rational_matrix(M).charpoly())


# --------------------------------------------------------------------------- Sturm count


def _sign_variations(values):
    signs = [v > 0 for v in values if v != 0]
    return sum(1 for a, b in zip(signs, signs[1:]) if a != b)


def sturm_count(coeffs, lo=None, hi=None):
    """The number of distinct real roots of a rational polynomial in (lo, hi], exactly.

    Sturm's theorem: with p0 = p, p1 = p', p_{k+1} = -rem(p_{k-1}, p_k), the count is
    V(lo) - V(hi), V the number of sign changes of the sequence at a point, in rational
    arithmetic (flint ``fmpq_poly``).

    Parameters
    ----------
    coeffs : sequence of rationals, or a flint polynomial
        Highest degree first; must be nonzero.
    lo, hi : rational or None
        None is -infinity (lo) or +infinity (hi).

    Returns
    -------
    int
    """
    from flint import fmpq

    p = _as_fmpq_poly(coeffs)
    if p.is_zero():
        raise ValueError("the zero polynomial has every number as a root")
    seq = [p, p.derivative()]
    while not seq[-1].is_zero() and seq[-1].degree() > 0:
        rem = seq[-2] % seq[-1]
        if rem.is_zero():
            break
        seq.append(-rem)
    seq = [q for q in seq if not q.is_zero()]

    def at(x, upper):
        if x is None:  # the sign at +-infinity: leading coefficient, parity of the degree
            vals = []
            for q in seq:
                lead = q.coeffs()[-1]
                sign = 1 if lead > 0 else -1
                if not upper and q.degree() % 2 == 1:
                    sign = -sign
                vals.append(sign)
            return _sign_variations(vals)
        xr = to_fraction(x)
        xq = fmpq(xr.numerator, xr.denominator)
        return _sign_variations([q(xq) for q in seq])

    return at(lo, upper=False) - at(hi, upper=True)


# ------------------------------------------------------------------------- root location


def _factor_text(f):
    text = str(f)
    if len(text) <= TEXT_LIMIT:
        return text
    return f"degree {f.degree()}, coefficients of up to {f.height_bits()} bits"


def _isolate(f, axis_exact, even):
    """Balls of the roots of an irreducible integer polynomial f, each side certified.

    Returns (rhp, lhp, roots, prec), or None when ROOT_MAX_PREC is not enough.
    Raises ArithmeticError when the isolation contradicts the exact axis count.
    """
    from flint import ctx

    prec = ROOT_START_PREC
    while prec <= ROOT_MAX_PREC:
        with ctx.workprec(prec):
            balls = f.complex_roots()
        if sum(m for _, m in balls) != f.degree() or any(m != 1 for _, m in balls):
            raise ArithmeticError(f"root isolation of the irreducible factor {_factor_text(f)}"
                                  " returned a multiple root")
        touching = [b for b, _ in balls if b.real.contains(0)]
        if len(touching) < axis_exact:
            raise ArithmeticError(
                f"root isolation of {_factor_text(f)} shows {len(touching)} root(s) near the "
                f"imaginary axis, fewer than the {axis_exact} the Sturm count proves")
        if len(touching) == axis_exact:
            roots, rhp, lhp = [], 0, 0
            for b, _ in balls:
                value = [float(b.real.mid()), float(b.imag.mid())]
                real = _outward(b.real)
                if b.real.contains(0):
                    side = "axis"
                    value[0], real = 0.0, [0.0, 0.0]
                elif b.real > 0:
                    side, rhp = "rhp", rhp + 1
                else:
                    side, lhp = "lhp", lhp + 1
                roots.append((value, side, real))
            if even and rhp != lhp:
                raise ArithmeticError(f"the even factor {_factor_text(f)} has {rhp} root(s) "
                                      f"with Re > 0 but {lhp} with Re < 0")
            return rhp, lhp, roots, prec
        prec *= 2
    return None


def _outward(x):
    """[lo, hi] floats with lo <= every point of the arb ball x <= hi."""
    lo = float(x.lower().mid())
    hi = float(x.upper().mid())
    lo = float(np.nextafter(lo, -np.inf))
    hi = float(np.nextafter(hi, np.inf))
    from flint import arb

    while not arb(lo) <= x:
        lo = float(np.nextafter(lo - abs(lo) * 1e-15, -np.inf))
    while not arb(hi) >= x:
        hi = float(np.nextafter(hi + abs(hi) * 1e-15, np.inf))
    return [lo, hi]


def root_location(coeffs):
    """Count the roots of a rational polynomial with Re > 0, Re = 0 and Re < 0, exactly.

    Parameters
    ----------
    coeffs : sequence of rationals, or a flint fmpq_poly / fmpz_poly
        Highest degree first (int, Fraction, float as its exact binary value, sympy
        Rational, flint fmpq). Must not be the zero polynomial.

    Returns
    -------
    RootLocation or None
        None only when a root off the axis has a real part too small to separate from 0 at
        :data:`ROOT_MAX_PREC` bits.

    Raises
    ------
    ValueError
        For the zero polynomial.
    ArithmeticError
        When the rigorous isolation contradicts the exact axis count (cannot happen unless
        a library is wrong: never a decision).

    Notes
    -----
    See the module docstring for the method and the argument behind step 2.
    """
    from flint import fmpz_poly

    p = _as_fmpq_poly(coeffs)
    if p.is_zero():
        raise ValueError("the zero polynomial has no finite set of roots")
    z = p.numer()
    _, factors = z.factor()
    totals = {"rhp": 0, "axis": 0, "lhp": 0}
    info, roots, prec_used = [], [], 0
    for f, e in factors:
        c = [int(x) for x in f.coeffs()]  # lowest degree first
        d = f.degree()
        even = d % 2 == 0 and all(x == 0 for x in c[1::2])
        if d == 1 and c[0] == 0:
            axis = 1  # f = a s: the root 0
        elif even:
            g = fmpz_poly(c[0::2])  # f(s) = g(s^2); g(0) = f(0) != 0
            axis = 2 * sturm_count(g, None, 0)
        else:
            axis = 0  # neither s nor even: no root on the axis (module docstring, step 2)
        isolated = _isolate(f, axis, even)
        if isolated is None:
            return None
        rhp, lhp, balls, prec = isolated
        prec_used = max(prec_used, prec)
        totals["rhp"] += e * rhp
        totals["axis"] += e * axis
        totals["lhp"] += e * lhp
        info.append({"factor": _factor_text(f), "degree": d, "multiplicity": int(e),
                     "even": even, "rhp": rhp, "axis": axis, "lhp": lhp})
        roots.extend({"value": v, "multiplicity": int(e), "side": s, "real_enclosure": r}
                     for v, s, r in balls)
    return RootLocation(totals["rhp"], totals["axis"], totals["lhp"], tuple(info),
                        tuple(roots), prec_used)


@functools.lru_cache(maxsize=128)
def _eigenvalue_location(shape, data):
    A = np.frombuffer(data, dtype=float).reshape(shape)
    poly = rational_matrix(A).charpoly()
    return _fractions_of(poly), root_location(poly)


def eigenvalue_location(A):
    """The exact characteristic polynomial of a float matrix and its :func:`root_location`.

    Parameters
    ----------
    A : array_like, shape (n, n)

    Returns
    -------
    (list of Fraction, RootLocation or None)
        The polynomial highest degree first; the location of its roots (the eigenvalues of
        A as stored, with algebraic multiplicity).
    """
    A = np.ascontiguousarray(np.asarray(A, float))
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"expected a square matrix, got shape {A.shape}")
    poly, loc = _eigenvalue_location(A.shape, A.tobytes())
    return list(poly), loc


def complex_text(z):
    """A complex number for a reason: real when its imaginary part is exactly zero."""
    z = complex(z)
    return f"{z.real:.6g}" if z.imag == 0 else f"{z:.6g}"


def roots_text(loc, side, limit=20):
    """The distinct roots of one side of a RootLocation for a reason, with multiplicities,
    at most ``limit`` of them."""
    parts = []
    for r in loc.roots:
        if r["side"] == side:
            mult = f" (multiplicity {r['multiplicity']})" if r["multiplicity"] > 1 else ""
            parts.append(f"{complex_text(complex(*r['value']))}{mult}")
    more = f", ... ({len(parts) - limit} more)" if len(parts) > limit else ""
    return ", ".join(parts[:limit]) + more
