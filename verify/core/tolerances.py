"""Named numerical tolerances.

Every tolerance of the toolkit lives here, is relative to the size of the data it judges, is
passed explicitly to the routines that use it, and is recorded in every result (``as_dict``).
Changing one is a change of method, never a way to make a claim pass.
"""

from dataclasses import asdict, dataclass

import numpy as np

EPS = float(np.finfo(float).eps)
#: The same for numpy's longdouble (x87 extended: a 64-bit significand on x86-64), the
#: precision of the residuals of iterative refinement (dense and structured).
EPS_EXTENDED = float(np.finfo(np.longdouble).eps)


@dataclass(frozen=True)
class Tolerances:
    """The tolerances one run uses.

    Attributes
    ----------
    riccati_residual : float
        Largest accepted residual of a Riccati equation, relative to the sum of the norms of
        its terms.
    riccati_agreement : float
        Largest accepted relative difference ||X1 - X2|| / ||X1|| between two independent
        solutions of the same Riccati equation.
    lyapunov_residual : float
        Largest accepted ||A Y + Y A' + I|| of a Lyapunov certificate (absolute: the right
        hand side is -I, so this is already relative). Any value < 1 makes the certificate a
        proof; the decay bound and the H2 error bounds degrade by the factor 1 - residual,
        at most 2 at 0.5.
    definiteness_factor : float
        A symmetric matrix S is called positive definite when its smallest eigenvalue exceeds
        ``definiteness_factor * n * eps * ||S||`` (the backward error of a symmetric eigensolver
        is a small multiple of n eps ||S||).
    h2_relative_error : float
        An H2 norm whose rigorous error bound (from the Gramian residual) is wider than this,
        relative, is refused as untrustworthy; narrower ones are reported with their bounds.
    hinf_relative_gap : float
        H-infinity bisection stops when (upper - lower) <= hinf_relative_gap * lower.
    imaginary_axis : float
        An eigenvalue of a Hamiltonian H counts as imaginary when |Re| <= imaginary_axis * ||H||.
    claim_margin : float
        A relative margin of an inequality inside this band (of the error bound) is inconclusive.
    """

    riccati_residual: float = 1e-9
    riccati_agreement: float = 1e-6
    lyapunov_residual: float = 0.5
    definiteness_factor: float = 100.0
    h2_relative_error: float = 1e-3
    hinf_relative_gap: float = 1e-6
    imaginary_axis: float = 1e-8
    claim_margin: float = 1e-6

    def as_dict(self):
        """The tolerances as a JSON-ready dict."""
        return asdict(self)


DEFAULT = Tolerances()


#: Loops of graphs with at most this many agents are solved densely (the reference path);
#: larger ones through their Kronecker structure (``verify.structured.kron``). At N = 30 a dense
#: Protocol 1 Gramian takes about 0.7 s and the structured one 0.02 s; both are checked
#: against each other in the tests wherever both run.
DENSE_MAX_N = 30
