"""An exact obstruction to (arespecial3) from a zero of (A, E, C, 0) in the closed right half
plane.

(arespecial3) is ``Q A' + A Q + E E' - delta^-2 Q C'C Q + rho^2 Q^2 = 0``. If Q > 0 solves it,
X = Q^-1 > 0 solves ``A'X + X A + X E E' X - delta^-2 C'C + rho^2 I = 0``. Let z be a zero of
the system matrix with Re z >= 0 and (x, u) a vector of its kernel, ``A x + E u = z x`` and
``C x = 0``, x != 0. Taking x^* (.) x of the equation for X, with v = E'X x:

    2 Re(z) x^*X x + |v - u|^2 + rho^2 |x|^2 = |u|^2,

so |u|^2 >= rho^2 |x|^2. Hence for every rho with rho^2 > |u|^2 / |x|^2 and every delta > 0,
(arespecial3) has no positive definite solution: no grid of delta is involved. The zero, its
kernel and the ratio are computed exactly over Q (or Q(i)) from the stored values; only zeros
whose real and imaginary parts are rational are used (the roots of the exact zero polynomial's
linear and quadratic factors). A system that is not left invertible has a kernel at every z;
z = 0 is tried.
"""

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from verify.numerics.conditions_exact import EXACT_MAX_ORDER, _exact_matrix, _exact_zero_poly

__all__ = ["ZeroObstruction", "riccati_zero_obstruction"]


@dataclass(frozen=True)
class ZeroObstruction:
    """A zero z (Re z >= 0) with kernel vector (x, u) of the system matrix.

    ``rho_squared_bound`` is |u|^2 / |x|^2 (exact): for rho^2 above it no delta > 0 admits a
    positive definite solution of (arespecial3)."""

    zero: str
    x: tuple
    u: tuple
    rho_squared_bound: Fraction
    left_invertible: bool

    @property
    def rho_bound(self):
        """sqrt(rho_squared_bound), rounded up to the next float (the argument needs rho above)."""
        value = float(np.sqrt(float(self.rho_squared_bound)))
        return float(np.nextafter(value, np.inf))

    def covers(self, rho):
        """Whether the argument excludes every delta at this rho (rho^2 > |u|^2 / |x|^2)."""
        return Fraction(rho) ** 2 > self.rho_squared_bound

    def to_dict(self):
        return {"zero": self.zero, "x": list(self.x), "u": list(self.u),
                "rho_squared_bound": str(self.rho_squared_bound),
                "rho_bound": self.rho_bound, "left_invertible": self.left_invertible}

    def text(self):
        where = (f"the zero z = {self.zero}" if self.left_invertible else
                 f"z = {self.zero} (not left invertible: the system matrix has a kernel at "
                 "every z)")
        return (f"exactly, at {where} the system matrix has the kernel vector x = "
                f"({', '.join(self.x)}), u = ({', '.join(self.u)}) with C x = 0; if Q > 0 "
                f"solved (arespecial3), X = Q^-1 would give 2 Re(z) x'X x + |E'X x - u|^2 + "
                f"rho^2 |x|^2 = |u|^2, impossible for rho^2 > |u|^2/|x|^2 = "
                f"{self.rho_squared_bound} (rho > {self.rho_bound:.6g}) whatever delta > 0")


def _candidate_zeros(poly, sympy, s):
    """Zeros with Re >= 0 and rational real and imaginary parts, from the exact polynomial."""
    if not poly:
        return [sympy.Integer(0)]
    P = sympy.Poly([sympy.Rational(c.numerator, c.denominator) for c in poly], s)
    found = []
    for factor, _ in P.factor_list()[1]:
        if factor.degree() > 2:
            continue
        for root in sympy.roots(factor, s):
            re, im = sympy.re(root), sympy.im(root)
            if re.is_Rational and im.is_Rational and re >= 0:
                found.append(sympy.nsimplify(root))
    return sorted(found, key=lambda z: (sympy.re(z), sympy.im(z)), reverse=True)


def _norm2(vector, sympy):
    return sum((sympy.Abs(c) ** 2 for c in vector), sympy.Integer(0)).expand()


def riccati_zero_obstruction(A, E, C):
    """The best exact obstruction of the module docstring, or None.

    Parameters
    ----------
    A : (n, n) array_like
    E : (n, w) array_like
    C : (p, n) array_like
        The agent as stored; every float is an exact binary rational.

    Returns
    -------
    ZeroObstruction or None
        The kernel vector with the smallest |u|^2 / |x|^2 over the candidate zeros and the
        kernel basis; None when the system is too large for the exact zero polynomial, has no
        candidate zero, or no kernel vector with x != 0.
    """
    import sympy

    A, E, C = (np.asarray(X, float) for X in (A, E, C))
    n, w = A.shape[0], E.shape[1]
    if n + w > EXACT_MAX_ORDER:
        return None
    # p < w: never left invertible (the exact zero polynomial is not computed then)
    poly = [] if C.shape[0] < w else _exact_zero_poly(A, E, C)
    if poly is None:
        return None
    s = sympy.Symbol("s")
    Ax, Ex, Cx = _exact_matrix(A), _exact_matrix(E), _exact_matrix(C)
    best = None
    for z in _candidate_zeros(poly, sympy, s):
        R = sympy.Matrix.vstack(sympy.Matrix.hstack(Ax - z * sympy.eye(n), Ex),
                                sympy.Matrix.hstack(Cx, sympy.zeros(C.shape[0], w)))
        for k in R.nullspace():
            x, u = k[:n, 0], k[n:, 0]
            x_norm = _norm2(x, sympy)
            if x_norm == 0:
                continue
            if (R * k).norm() != 0:  # cannot happen: sympy's kernel is exact
                raise ArithmeticError("the exact kernel of the system matrix is not a kernel")
            ratio = sympy.nsimplify(_norm2(u, sympy) / x_norm)
            if not ratio.is_Rational:
                continue
            value = Fraction(int(ratio.p), int(ratio.q))
            if best is None or value < best.rho_squared_bound:
                best = ZeroObstruction(str(z), tuple(str(c) for c in x),
                                       tuple(str(c) for c in u), value, bool(poly))
    return best
