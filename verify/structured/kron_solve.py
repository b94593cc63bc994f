"""Graph-sized quasi-triangular solves: the elementary steps of the Kronecker-structured
Lyapunov equations (``verify.structured.kron``).

After a real Schur form L-bar = U T U^T (T upper quasi-triangular: 1 x 1 and 2 x 2 diagonal
blocks, U orthogonal) and agent-sized Schur forms, every block of a structured Lyapunov
equation reduces to a sequence of equations on (N-1) x (N-1) matrices, of one of four kinds
by whether the two state types are coupled through the graph (g, h real, a, b the diagonal
entries of the agent Schur factors, real or complex):

    (a + conj(b)) Z = R                           neither coupled: a division;
    (g T + (a + conj(b)) I) Z = R                 left coupled: a quasi-triangular solve;
    Z (h T^T + (a + conj(b)) I) = R               right coupled: the same, transposed;
    (g T + a I) Z + Z (h T^T + conj(b) I) = R     both: a quasi-triangular Sylvester equation.

All are solved by recursive blocking (Jonsson and Kagstrom's splitting): halve the larger
dimension at a point that does not cut a 2 x 2 block, solve one half, fold it into the
other half's right-hand side with one matrix product, recurse. The work is in real matrix
products (a complex right-hand side is multiplied as its real and imaginary parts, never by
promoting T to complex). Blocks of at most ``BASE`` go to LAPACK: dtrsyl (which accepts the
2 x 2 blocks of a real Schur form) for real data, ztrsyl on a complex Schur form of the
block otherwise, and an LU solve for the one-sided kinds.

References
----------
.. [1] I. Jonsson, B. Kagstrom, "Recursive blocked algorithms for solving triangular systems
   - Part I: one-sided and coupled Sylvester-type matrix equations", ACM TOMS 28 (2002)
   392-415.
"""

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

from verify.core.errors import SolverError
from verify.core.threads import wide_blas

__all__ = ["left_solve", "quasi_sylvester", "elementary_solve", "real_times", "times_real_T",
           "BASE"]

#: Blocks at most this size go to LAPACK.
BASE = 128


def _split(T, h):
    """A split point near h that keeps T's 2 x 2 diagonal blocks whole."""
    return h + 1 if h < T.shape[0] and T[h, h - 1] != 0 else h


#: Products with at least this many multiply-adds use every core's BLAS thread.
WIDE = 256**3


def real_times(M, Z):
    """M @ Z for real M and real or complex Z, in real arithmetic."""
    if np.iscomplexobj(Z):
        Z = np.ascontiguousarray(Z).view(np.float64)
        return real_times(M, Z).view(np.complex128)
    if M.shape[0] * M.shape[1] * Z.shape[1] < WIDE:
        return M @ Z
    with wide_blas():
        return M @ Z


def times_real_T(Z, M):
    """Z @ M.T for real M and real or complex Z, in real arithmetic."""
    return real_times(M, np.ascontiguousarray(Z.T)).T


def left_solve(T, c, R):
    """Z solving (T + c I) Z = R, T real upper quasi-triangular, c a scalar.

    Parameters
    ----------
    T : ndarray (k, k) float
    c : float or complex
    R : ndarray (k, m), float or complex

    Returns
    -------
    Z : ndarray (k, m)
    """
    k = T.shape[0]
    if k <= BASE:
        return np.linalg.solve(T + c * np.eye(k), R)
    h = _split(T, k // 2)
    Z2 = left_solve(T[h:, h:], c, R[h:])
    Z1 = left_solve(T[:h, :h], c, R[:h] - real_times(T[:h, h:], Z2))
    return np.concatenate([Z1, Z2])


def _real_base(A, a, B, b, R):
    X, scale, info = lapack.dtrsyl(A + a * np.eye(A.shape[0]), B + b * np.eye(B.shape[0]), R,
                                   trana="N", tranb="T", isgn=1)
    if info < 0:
        raise SolverError(f"trsyl: argument {-info} is invalid")
    return X / scale if scale != 1.0 else X


#: Complex Schur forms of the base blocks, by content: every entry pair (p, q) of a loop
#: splits the same T at the same points, so the same few blocks recur (at most 64 kept:
#: 32 MB at BASE = 128).
_CSF_CACHE = {}
_CSF_CACHE_MAX = 64


def _complex_schur(A):
    key = (A.shape, A.tobytes())
    hit = _CSF_CACHE.get(key)
    if hit is None:
        if len(_CSF_CACHE) >= _CSF_CACHE_MAX:
            _CSF_CACHE.clear()
        hit = _CSF_CACHE[key] = sla.rsf2csf(A, np.eye(A.shape[0]))
    return hit


def _base_sylvester(A, a, B, b, R):
    """(A + a I) Z + Z (B + b I)^T = R on a block small enough for LAPACK."""
    m, n = R.shape
    if not (np.iscomplex(a) or np.iscomplex(b)):
        a, b = float(np.real(a)), float(np.real(b))
        if not np.iscomplexobj(R):
            return _real_base(A, a, B, b, R)
        # a real operator: its real and imaginary parts separately, in real arithmetic
        return _real_base(A, a, B, b, np.ascontiguousarray(R.real)) + 1j * _real_base(
            A, a, B, b, np.ascontiguousarray(R.imag))
    # ztrsyl needs triangular factors: a complex Schur form of each small real block.
    Ta, Qa = _complex_schur(A)
    Tb, Qb = _complex_schur(B)
    C = Qa.conj().T @ R @ Qb.conj()
    # (Ta + a) Y + Y (Tb + b)^T = C; ztrsyl takes op(B) = B^H only, and
    # (Tb + b)^T = (conj(Tb) + conj(b))^H with conj(Tb) upper triangular too.
    Y, scale, info = lapack.ztrsyl(Ta + a * np.eye(m), Tb.conj() + np.conj(b) * np.eye(n),
                                   C, trana="N", tranb="C", isgn=1)
    X = Qa @ Y @ Qb.T
    if info < 0:
        raise SolverError(f"trsyl: argument {-info} is invalid")
    # info = 1: the two sides (nearly) share an eigenvalue and LAPACK perturbed them; the
    # caller's residual bound decides whether the answer is usable.
    return X / scale if scale != 1.0 else X


def quasi_sylvester(A, a, B, b, R):
    """Z solving (A + a I) Z + Z (B + b I)^T = R, A and B real upper quasi-triangular.

    Parameters
    ----------
    A : ndarray (m, m) float
    a : float or complex
    B : ndarray (n, n) float
    b : float or complex
    R : ndarray (m, n)

    Returns
    -------
    Z : ndarray (m, n)

    Notes
    -----
    Unique when no eigenvalue of A + a I is minus one of B + b I. Not checked here: the
    callers bound the residual of the whole equation built from these solves.
    """
    m, n = R.shape
    if m <= BASE and n <= BASE:
        return _base_sylvester(A, a, B, b, R)
    if m >= n:
        h = _split(A, m // 2)
        Z2 = quasi_sylvester(A[h:, h:], a, B, b, R[h:])
        Z1 = quasi_sylvester(A[:h, :h], a, B, b, R[:h] - real_times(A[:h, h:], Z2))
        return np.concatenate([Z1, Z2])
    h = _split(B, n // 2)
    # Z (B + b)^T = [Z1 B11^T + Z2 B12^T, Z2 B22^T]: the second block column first.
    Z2 = quasi_sylvester(A, a, B[h:, h:], b, R[:, h:])
    Z1 = quasi_sylvester(A, a, B[:h, :h], b, R[:, :h] - times_real_T(Z2, B[:h, h:]))
    return np.concatenate([Z1, Z2], axis=1)


def elementary_solve(T, a, g, b, h, R):
    """Z solving (g T + a I) Z + Z (h T^T + conj(b) I) = R (one graph-sized step).

    Parameters
    ----------
    T : ndarray (k, k) float, upper quasi-triangular (the real Schur form of L-bar)
    a, b : float or complex
        Diagonal entries of the two agent-sized Schur factors.
    g, h : float
        The graph couplings of the two state types (0 when a type is not coupled).
    R : ndarray (k, k)

    Returns
    -------
    Z : ndarray (k, k)
    """
    shift = a + np.conj(b)
    if not np.iscomplexobj(R) and np.isreal(shift):
        shift = float(np.real(shift))
    if g == 0 and h == 0:
        return R / shift
    if h == 0:
        return left_solve(g * T, shift, R)
    if g == 0:
        return np.ascontiguousarray(left_solve(h * T, shift, np.ascontiguousarray(R.T)).T)
    bc = np.conj(b)
    if np.isreal(a) and np.isreal(bc) and not np.iscomplexobj(R):
        a, bc = float(np.real(a)), float(np.real(bc))
    return np.ascontiguousarray(quasi_sylvester(g * T, a, h * T, bc, R))
