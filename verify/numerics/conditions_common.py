"""What every decision of :mod:`verify.numerics.conditions` shares: the Condition result,
the named rank and residual factors, the error band of a possibly multiple eigenvalue, the
rank tolerance, the change of units of B's columns, and the formatting of numbers and roots
for the reasons.
"""

from dataclasses import dataclass, field

import numpy as np

from verify.numerics import exact_spectrum
from verify.core.tolerances import EPS

__all__ = ["Condition", "RANK_FACTOR", "RESIDUAL_FACTOR", "LIST_LIMIT",
           "EXACT_SPECTRUM_MAX_ORDER"]

#: A matrix M has full rank when its smallest relevant singular value exceeds
#: ``RANK_FACTOR * size * eps * scale`` (the backward error of an SVD is a small multiple of
#: size * eps * ||M||; the factor leaves room for the rounding of forming M).
RANK_FACTOR = 100.0
#: im E is in im B when ||B X - E|| <= RESIDUAL_FACTOR * size * eps * (||B|| ||X|| + ||E||):
#: the rounding of a least-squares solve and of the product B X.
RESIDUAL_FACTOR = 100.0
#: Node lists recorded in a result are cut to this many entries (graphs can be huge).
LIST_LIMIT = 20
#: Exact eigenvalue location (characteristic polynomial over Q, factored, its roots located
#: relative to the axis) of A only up to this order; beyond it an eigenvalue inside the band
#: of the axis is undecidable. The exact characteristic polynomial of a float matrix of this
#: order has coefficients of a few thousand bits and takes milliseconds (python-flint).
EXACT_SPECTRUM_MAX_ORDER = 40


@dataclass(frozen=True)
class Condition:
    """Whether one condition holds, why, and the letters it has in each theorem.

    Attributes
    ----------
    name : str
    holds : bool or None
        None: undecidable within the tolerance (``reason`` says why).
    reason : str
    letters : dict
        ``{"thm1": "(a)", "thm2": "(a)"}``; None for a theorem that does not assume it.
    data : dict
        The evidence, JSON-ready (eigenvalues checked, singular values, zeros, X, ...).
    """

    name: str
    holds: bool | None
    reason: str
    letters: dict
    data: dict = field(default_factory=dict)

    def to_dict(self):
        return {"name": self.name, "holds": self.holds, "reason": self.reason,
                "letters": self.letters, "data": self.data}


# ------------------------------------------------------------------------------ helpers


def _c(z):
    """A complex number as a JSON-ready [re, im] pair."""
    z = complex(z)
    return [float(z.real), float(z.imag)]


def _fmt(z):
    """A complex number for a reason: real when its imaginary part is exactly zero."""
    z = complex(z)
    return f"{z.real:.6g}" if z.imag == 0 else f"{z:.6g}"


def _vec(v):
    """A (possibly complex) vector for a reason: real entries when it is real."""
    v = np.asarray(v)
    if np.all(v.imag == 0):
        return "[" + ", ".join(f"{x:.4g}" for x in v.real) + "]"
    return "[" + ", ".join(f"{complex(x):.3g}" for x in v) + "]"


def _phase_normalized(v):
    """v scaled to unit norm with its largest entry real and positive (a canonical form)."""
    v = np.asarray(v, complex)
    k = int(np.argmax(np.abs(v)))
    v = v * (abs(v[k]) / v[k]) / np.linalg.norm(v)
    v.real[np.abs(v.real) < EPS] = 0.0
    v.imag[np.abs(v.imag) < EPS] = 0.0
    return v


def _eigen_band(A, tol):
    """How far from the axis a computed eigenvalue of A may be while the true one is on it.

    An eigenvalue of multiplicity k of a matrix perturbed by eps ||A|| moves by up to
    (eps ||A||)^(1/k); with k <= n the band is (c n eps)^(1/n) ||A||.
    """
    n = A.shape[0]
    scale = max(np.linalg.norm(A, 2), 1.0)
    return scale * (tol.definiteness_factor * n * EPS) ** (1.0 / n)


def _rank_tol(size, scale):
    return RANK_FACTOR * size * EPS * scale


def _unit_columns(G, size):
    """G with every nonzero column scaled to 2-norm ``size``.

    A change of units of the inputs (or, transposed, of the outputs): it changes no rank of
    [A - lambda I, G], no invariant zero and no image, but keeps a badly scaled column from
    falling under a rank tolerance set by the largest one.
    """
    norms = np.linalg.norm(G, axis=0)
    safe = np.where(norms > 0, norms, 1.0)
    return G * np.where(norms > 0, size / safe, 1.0)


def _roots_text(loc, side):
    return exact_spectrum.roots_text(loc, side, LIST_LIMIT)
