"""The exact root location of verify.numerics.exact_spectrum: known polynomials, independent checks
against sympy (numerical roots far from the axis, Sturm counts, exact characteristic
polynomials), real parts far below float64, and the limit where it gives up."""

from fractions import Fraction

import numpy as np
import pytest
import sympy

from verify.numerics import exact_spectrum as ex

S = sympy.Symbol("s")


def coeffs(expr):
    """The coefficients of a sympy polynomial expression in s, highest first, as Fractions."""
    return [Fraction(int(c.p), int(c.q)) for c in sympy.Poly(sympy.expand(expr), S).all_coeffs()]


def counts(loc):
    return loc.rhp, loc.axis, loc.lhp


KNOWN = {
    # expression: (rhp, axis, lhp)
    "(s**2 + 1)*(s - 2)*(s + 3)": (1, 2, 1),
    "s**3": (0, 3, 0),  # the triple integrator
    "s*(s**2 + 4)**2*(s + 1)": (0, 5, 1),
    "s**2 - 2": (1, 0, 1),  # even, no root on the axis (u = 2 > 0)
    "s**4 + 1": (2, 0, 2),  # even, g = u^2 + 1 has no real root
    "s**4 - 1": (1, 2, 1),
    "(s**2 + 1)*(s**2 + 2)*(s**2 + s + 1)": (0, 4, 2),
    "s**4 + 3*s**2 + 2": (0, 4, 0),  # even, both roots of g negative
    "s**4 - s**2 + 1": (2, 0, 2),  # even, g has complex roots
    "s**3 - s**2 + s - 1": (1, 2, 0),  # (s - 1)(s^2 + 1), not factored on input
    "(2*s + 1)**3*(s - Rational(1, 3))": (1, 0, 3),
    "7": (0, 0, 0),
}


@pytest.mark.parametrize("expr", sorted(KNOWN))
def test_root_location_of_known_polynomials(expr):
    loc = ex.root_location(coeffs(sympy.sympify(expr, locals={"s": S})))
    assert counts(loc) == KNOWN[expr], loc.to_dict()
    assert loc.degree == len(coeffs(sympy.sympify(expr, locals={"s": S}))) - 1
    for r in loc.roots:  # every located root is a root, on the side it is said to be
        z = complex(*r["value"])
        assert {"rhp": z.real > 0, "axis": z.real == 0, "lhp": z.real < 0}[r["side"]]


def test_axis_roots_reported_with_their_values():
    loc = ex.root_location(coeffs((S**2 + 1) * (S - 2) * (S + 3)))
    assert sorted(loc.on_side("axis"), key=lambda z: z.imag) == pytest.approx([-1j, 1j])
    assert loc.on_side("rhp") == pytest.approx([2.0]) and loc.on_side("lhp") == [-3.0]
    assert {f["factor"]: f["even"] for f in loc.factors}["x^2 + 1"] is True


def test_root_location_against_sympy_nroots_on_random_polynomials():
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(120):
        degree = int(rng.integers(1, 9))
        c = [int(x) for x in rng.integers(-9, 10, size=degree + 1)]
        if c[0] == 0:
            c[0] = 1
        roots = sympy.Poly(c, S).nroots(n=30)
        re = [float(sympy.re(r)) for r in roots]
        if min(abs(x) for x in re) < 1e-3:  # only polynomials with no root near the axis
            continue
        loc = ex.root_location(c)
        assert counts(loc) == (sum(x > 0 for x in re), 0, sum(x < 0 for x in re)), c
        checked += 1
    assert checked > 80


def test_root_location_on_random_polynomials_with_axis_roots():
    rng = np.random.default_rng(5)
    for _ in range(30):
        w = [int(x) for x in rng.integers(1, 5, size=int(rng.integers(1, 3)))]
        off = [int(x) for x in rng.integers(-4, 5, size=int(rng.integers(1, 4))) if x != 0]
        expr = sympy.Mul(*[S**2 + k**2 for k in w]) * sympy.Mul(*[S - a for a in off])
        loc = ex.root_location(coeffs(expr))
        assert counts(loc) == (sum(a > 0 for a in off), 2 * len(w), sum(a < 0 for a in off))


def test_sturm_count_against_sympy():
    rng = np.random.default_rng(17)
    for _ in range(80):
        c = [int(x) for x in rng.integers(-6, 7, size=int(rng.integers(2, 8)))]
        if c[0] == 0:
            c[0] = 2
        poly = sympy.Poly(c, S)
        lo, hi = sorted(Fraction(int(x), 2) for x in rng.integers(-9, 10, size=2))
        if lo == hi or poly.eval(sympy.Rational(lo)) == 0 or poly.eval(sympy.Rational(hi)) == 0:
            continue
        sqf = sympy.Poly(sympy.sqf_part(poly.as_expr()), S)  # Sturm counts distinct roots
        assert ex.sturm_count(c, lo, hi) == sqf.count_roots(sympy.Rational(lo),
                                                            sympy.Rational(hi))
        assert ex.sturm_count(c) == sqf.count_roots()
        if poly.eval(0) != 0:
            assert ex.sturm_count(c, None, 0) == sqf.count_roots(-sympy.oo, 0)


def test_real_parts_far_below_float64_are_located():
    # (s - 2^-200)(s + 1): a root 6e-61 right of the axis.
    eps = Fraction(1, 2**200)
    loc = ex.root_location([1, 1 - eps, -eps])
    assert counts(loc) == (1, 0, 1)
    # A complex pair with real part +-2^-300 (relative to |z| = 1): needs a raised precision.
    for sign, expected in ((1, (2, 0, 0)), (-1, (0, 0, 2))):
        a = sign * Fraction(1, 2**300)
        loc = ex.root_location([1, -2 * a, a * a + 1])
        assert counts(loc) == expected and loc.prec > ex.ROOT_START_PREC
    # Negative control: exactly on the axis, the same pair is counted there, not off it.
    assert counts(ex.root_location([1, 0, 1])) == (0, 2, 0)


def test_out_of_reach_returns_none():
    a = Fraction(1, 2**(4 * ex.ROOT_MAX_PREC))  # Re = 2^-32768 at |z| = 1
    assert ex.root_location([1, -2 * a, a * a + 1]) is None


def test_zero_polynomial_is_refused():
    with pytest.raises(ValueError):
        ex.root_location([0, 0])
    with pytest.raises(ValueError):
        ex.sturm_count([0])


def test_exact_charpoly_against_sympy():
    rng = np.random.default_rng(2)
    A = rng.standard_normal((4, 4))
    ours = ex.charpoly(A)
    exact = sympy.Matrix(4, 4, [sympy.Rational(float(x)) for x in A.ravel()])
    theirs = [Fraction(int(c.p), int(c.q)) for c in exact.charpoly(S).all_coeffs()]
    assert ours == theirs
    poly, loc = ex.eigenvalue_location(A)
    assert poly == theirs
    eigs = np.linalg.eigvals(A)  # well separated from the axis: float64 agrees
    assert min(abs(eigs.real)) > 1e-6
    assert counts(loc) == (int(np.sum(eigs.real > 0)), 0, int(np.sum(eigs.real < 0)))


def test_to_fraction_is_exact():
    assert ex.to_fraction(0.1) == Fraction(3602879701896397, 36028797018963968)
    assert ex.to_fraction(sympy.Rational(2, 3)) == Fraction(2, 3)
    assert ex.to_fraction(np.float64(1e-9)) == Fraction(1e-9)
    with pytest.raises(ValueError):
        ex.to_fraction(float("nan"))
