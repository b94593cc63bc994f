"""The solvability conditions of Theorems 1 and 2, each with its reason.

Theorem 1 (full state): (a) (A, B) stabilizable, (b) eig(A) in the closed left half plane,
(c) a directed spanning tree, (d) im E in im B. Theorem 2 (partial state): (a) (A, B)
stabilizable and (C, A) detectable, (b) eig(A) closed left half plane, (c) (A, E, C, 0)
minimum phase and left invertible, (d) a directed spanning tree, (e) im E in im B.

Every function returns a :class:`Condition`: ``holds`` is True or False when the evidence
decides it, and None when it cannot be decided (the reason says which quantity sits where).
Every decision uses a two-sided band: a computed quantity decides by floating point only when
it lies outside its rounding band on either side (an eigenvalue or zero whose real part is
more than the band from the axis, a singular value above the rank band); a quantity inside
the band is settled in exact rational arithmetic on the data as given (python-flint, sympy):
float entries are exact binary rationals, so the exact answer is the answer for the input as
stored, and the condition then records ``data["rigor"] = "symbolic"``. Only when the model is
too large for the exact test (the ``EXACT_*`` constants) is the answer None; a float guess
inside a band is never reported as a decision. Which side of the axis the roots of an exact
polynomial lie on is decided by :func:`verify.numerics.exact_spectrum.root_location` (factoring
over Q, Sturm sequences for the roots on the axis, rigorous root isolation for the others).

Rank decisions use singular values against a tolerance relative to the size of the data;
eigenvalue and zero decisions use a band that accounts for the sensitivity of a multiple
eigenvalue.

The exact arithmetic of the fallbacks (matrices as exact rationals, the uncontrollable part
and the zero polynomial over Q, the Routh test :func:`hurwitz_exact`, and their size limits
``EXACT_MAX_ORDER``, ``EXACT_MAX_MINORS``) is in :mod:`verify.numerics.conditions_exact`, and the
computation of the invariant zeros from the system pencil (:func:`invariant_zeros`) in
:mod:`verify.numerics.conditions_zeros`; every name listed in ``__all__`` is importable from here.

References
----------
.. [1] M. L. J. Hautus, "Controllability and observability conditions of linear autonomous
   systems", Proc. KNAW Ser. A 72 (1969) 443-448 (the PBH rank tests).
.. [2] H. H. Rosenbrock, "State-space and Multivariable Theory", Nelson, 1970 (the system
   matrix and its invariant zeros).
.. [3] A. Emami-Naeini, P. Van Dooren, "Computation of zeros of linear multivariable
   systems", Automatica 18 (1982) 415-430 (the orthogonal reduction of the system pencil).
"""

import functools

import numpy as np

from verify.core.tolerances import DEFAULT, EPS
from verify.numerics import exact_spectrum
from verify.numerics.conditions_common import (  # noqa: F401 -- re-exported for proofs/
    EXACT_SPECTRUM_MAX_ORDER, LIST_LIMIT, RANK_FACTOR, RESIDUAL_FACTOR, Condition, _c, _eigen_band,
    _fmt, _rank_tol, _roots_text, _unit_columns)
from verify.numerics.conditions_exact import (EXACT_IMAGE_MAX_ROWS, EXACT_MAX_MINORS,
                                              EXACT_MAX_ORDER, _exact_matrix, exact_closed_lhp,
                                              exact_image_decision, exact_min_phase, exact_pbh,
                                              hurwitz_exact)
from verify.numerics.conditions_pbh import PBH_WORDS, detectable_float, stabilizable_float
from verify.numerics.conditions_zeros import (INFINITE_EIG_FACTOR, NORMAL_RANK_SAMPLES,
                                              NORMAL_RANK_SEED, invariant_zeros,
                                              min_phase_left_invertible_float)

__all__ = ["Condition", "closed_lhp", "spanning_tree", "stabilizable", "detectable",
           "min_phase_left_invertible", "im_E_in_im_B", "invariant_zeros", "hurwitz_exact",
           "is_hurwitz",
           "RANK_FACTOR", "RESIDUAL_FACTOR", "INFINITE_EIG_FACTOR", "NORMAL_RANK_SAMPLES",
           "NORMAL_RANK_SEED", "EXACT_MAX_ORDER", "EXACT_MAX_MINORS", "EXACT_IMAGE_MAX_ROWS",
           "EXACT_SPECTRUM_MAX_ORDER", "constants"]

# Re-exported from verify.numerics.conditions_exact: proofs.necessity and proofs.necessity_limits
# use it through this module.
__all__ += ["_exact_matrix"]

def constants():
    """The module's named tolerance constants, JSON-ready (recorded in every result)."""
    return {"rank_factor": RANK_FACTOR, "residual_factor": RESIDUAL_FACTOR,
            "infinite_eig_factor": INFINITE_EIG_FACTOR,
            "normal_rank_samples": NORMAL_RANK_SAMPLES, "normal_rank_seed": NORMAL_RANK_SEED,
            "exact_max_order": EXACT_MAX_ORDER, "exact_max_minors": EXACT_MAX_MINORS,
            "exact_image_max_rows": EXACT_IMAGE_MAX_ROWS,
            "exact_spectrum_max_order": EXACT_SPECTRUM_MAX_ORDER,
            **exact_spectrum.constants(), "list_limit": LIST_LIMIT}


# ----------------------------------------------------------------------- (b) closed LHP


def _closed_lhp_float(A, tol=DEFAULT):
    """(b): every eigenvalue of A has Re <= 0, decided on both sides of the axis.

    An eigenvalue of multiplicity k of a matrix perturbed by eps ||A|| moves by up to
    (eps ||A||)^(1/k); with k <= n the band is (c n eps ||A||)^(1/n). A computed eigenvalue
    with Re > band proves an eigenvalue in the open right half plane (fails); every computed
    real part < -band proves the open left half plane (holds). Otherwise some eigenvalue lies
    within the band of the axis on one side or the other, and floating point cannot tell:
    the eigenvalues of A as stored are then located exactly
    (:func:`verify.numerics.exact_spectrum.eigenvalue_location`: the characteristic polynomial over
    Q, factored, its roots counted right of, on and left of the axis) when
    n <= ``EXACT_SPECTRUM_MAX_ORDER``; else the answer is None.

    Parameters
    ----------
    A : array_like, shape (n, n)
    tol : Tolerances
        Uses ``definiteness_factor`` (the constant c).

    Returns
    -------
    Condition
        ``data`` holds the eigenvalues and the band; after the exact test also ``n_rhp``,
        ``n_axis``, ``n_lhp`` (counts with multiplicity, proved) and ``exact`` (the
        irreducible factors and the located roots).
    """
    A = np.asarray(A, float)
    n = A.shape[0]
    eigs = np.linalg.eigvals(A)
    band = _eigen_band(A, tol)
    worst = eigs[np.argmax(eigs.real)]
    letters = {"thm1": "(b)", "thm2": "(b)"}
    data = {"eigenvalues": [_c(z) for z in eigs], "band": band,
            "max_real_part": float(worst.real), "rigor": "numerical",
            "exact_spectrum_max_order": EXACT_SPECTRUM_MAX_ORDER}
    if worst.real > band:
        return Condition("closed_lhp", False,
                         f"A has the eigenvalue {complex(worst):.6g} in the open right half plane",
                         letters, data)
    if worst.real < -band:
        return Condition("closed_lhp", True,
                         f"largest real part of eig(A) is {worst.real:.3g} < -{band:.1e} (the "
                         "band)", letters, data)
    count = int(np.sum(np.abs(eigs.real) <= band))
    near = (f"{count} computed eigenvalue(s) within the error band {band:.1e} of the axis "
            f"(the largest real part {worst.real:.3g}, at {_fmt(worst)})")
    if n > EXACT_SPECTRUM_MAX_ORDER:
        return Condition("closed_lhp", None,
                         f"{near}: undecidable in float64, and n = {n} > "
                         f"{EXACT_SPECTRUM_MAX_ORDER} is too large for the exact test",
                         letters, data)
    _, loc = exact_spectrum.eigenvalue_location(A)
    if loc is None:
        return Condition("closed_lhp", None,
                         f"{near}: the exact test could not separate a real part from 0 at "
                         f"{exact_spectrum.ROOT_MAX_PREC} bits", letters, data)
    if loc.degree != n:  # cannot happen: charpoly(A) has degree n
        raise ArithmeticError(f"exact characteristic polynomial of degree {loc.degree} != {n}")
    data.update({"rigor": "symbolic", "n_rhp": loc.rhp, "n_axis": loc.axis, "n_lhp": loc.lhp,
                 "exact": loc.to_dict(),
                 "method": "eigenvalues in float64; within the band, the exact characteristic "
                           "polynomial factored over Q, axis roots by Sturm sequences, the "
                           "others by rigorous root isolation (python-flint)"})
    if loc.rhp:
        return Condition("closed_lhp", False,
                         f"{near}; exactly, A as stored has {loc.rhp} eigenvalue(s) in the open "
                         f"right half plane ({_roots_text(loc, 'rhp')})", letters, data)
    on_axis = f" ({_roots_text(loc, 'axis')})" if loc.axis else ""
    return Condition("closed_lhp", True,
                     f"{near}; exactly, no eigenvalue of A lies in the open right half plane: "
                     f"{loc.axis} on the imaginary axis{on_axis}, {loc.lhp} in the open left "
                     "half plane", letters, data)


# ------------------------------------------------------------------ (c)/(d) spanning tree


def spanning_tree(graph):
    """(c) of Theorem 1, (d) of Theorem 2: the graph has a directed spanning tree.

    Decided exactly (strongly connected components of the edge structure, no rounding).

    Parameters
    ----------
    graph : Graph

    Returns
    -------
    Condition
        ``data`` holds the source components and the nodes not reached from the first one.
    """
    letters = {"thm1": "(c)", "thm2": "(d)"}
    sources, unreached = graph.source_components(), graph.unreached_nodes()
    data = {"graph": graph.name, "N": graph.N, "source_component_count": len(sources),
            "source_components": [c[:LIST_LIMIT] for c in sources[:LIST_LIMIT]],
            "unreached_count": len(unreached), "unreached_nodes": unreached[:LIST_LIMIT],
            "rigor": "symbolic"}
    if graph.has_spanning_tree():
        return Condition("spanning_tree", True,
                         f"{graph.name}: roots {graph.roots()}", letters, data)
    return Condition("spanning_tree", False,
                     f"{graph.name}: {graph.spanning_tree_reason()}",
                     letters, data)


# ----------------------------------------------------------------------- (d)/(e) im E in im B


def _im_E_in_im_B_float(B, E, tol=DEFAULT):
    """(d) of Theorem 1, (e) of Theorem 2: im E is contained in im B.

    X = B^+ E is the minimum-norm solution of B X = E when im E is in im B. The decision
    uses units where every column of B and of E has norm 1 (which changes neither im B nor
    whether a column of E lies in it): each column residual of the least-squares solve
    (pseudo-inverse with relative cutoff ``RANK_FACTOR * size * eps``) is compared with its
    rounding, ``RESIDUAL_FACTOR * size * eps * (||B_u|| ||X_u|| + 1)``.

    Parameters
    ----------
    B : array_like, shape (n, m)
    E : array_like, shape (n, w)
    tol : Tolerances
        Unused; kept for a uniform signature.

    Returns
    -------
    Condition
        ``data = {"X": B^+ E, "residual": ||B X - E||_F / ||E||_F, "column_residuals":
        relative residual of each column of E, "outside": the part of E outside im B, ...}``;
        a failing reason names the columns of E with a part outside im B and its size.
    """
    B, E = np.asarray(B, float), np.asarray(E, float)
    size = max(B.shape[0], B.shape[1], E.shape[1])
    Bu, Eu = _unit_columns(B, 1.0), _unit_columns(E, 1.0)
    Xu = np.linalg.pinv(Bu, rcond=RANK_FACTOR * size * EPS) @ Eu
    columns = np.linalg.norm(Eu - Bu @ Xu, axis=0)  # relative to each column of E
    bound = float(RESIDUAL_FACTOR * size * EPS * (np.linalg.norm(Bu, 2) * np.linalg.norm(Xu, 2)
                                                  + 1.0))
    e_cols = np.linalg.norm(E, axis=0)
    outside = (Eu - Bu @ Xu) * e_cols
    X = np.linalg.pinv(B) @ E
    e_norm = float(np.linalg.norm(E))
    letters = {"thm1": "(d)", "thm2": "(e)"}
    data = {"X": X.tolist(), "residual": float(np.linalg.norm(B @ X - E)) / e_norm
            if e_norm else 0.0, "max_column_residual": float(columns.max(initial=0.0)),
            "bound": bound, "column_residuals": columns.tolist(), "outside": outside.tolist(),
            "residual_factor": RESIDUAL_FACTOR, "rigor": "numerical"}
    worst = float(columns.max(initial=0.0))
    if worst <= bound:
        return Condition("im_E_in_im_B", True,
                         f"E = B X with X = B^+ E: largest relative column residual "
                         f"{worst:.1e} <= {bound:.1e}", letters, data)
    bad = [int(k) + 1 for k in np.flatnonzero(columns > bound)]
    return Condition("im_E_in_im_B", False,
                     f"im E is not in im B: column(s) {bad} of E have a part outside im B "
                     f"(relative residual column norms "
                     f"{', '.join(f'{columns[k - 1]:.3g}' for k in bad)}; norm of the part "
                     f"outside {np.linalg.norm(outside):.3g})", letters, data)


# ------------------------------------------------------- decided on the stored values
# Every condition is decided exactly on the data as stored where the size allows (the float
# entries are exact binary rationals): the float64 test runs too, and where the two differ
# the reason says both and the exact answer decides (rigor symbolic). Above the exact size
# limits the float64 test decides alone (rigor numerical; None inside its rounding band).


def _decided_exactly(cond, exact, hint=""):
    """``cond`` (the float64 test, with its own exact fallback inside the band) as the exact
    test ``exact`` = (holds, reason, data) decides it; unchanged when ``exact`` is None."""
    if exact is None:
        return cond
    holds, text, extra = exact
    data = {**cond.data, **extra, "rigor": "symbolic",
            "float64": {"holds": cond.holds, "reason": cond.reason,
                        "rigor": cond.data.get("rigor", "numerical")}}
    if cond.data.get("rigor") == "symbolic" and cond.holds == holds:
        return Condition(cond.name, holds, cond.reason, cond.letters, data)
    if cond.holds is None or cond.holds == holds:
        reason = f"{text} (float64: {cond.reason})"
    else:
        said = "holds" if cond.holds else "fails"
        reason = (f"{text}; float64 alone says it {said} ({cond.reason}); the exact answer on "
                  f"the stored values decides{hint}")
    return Condition(cond.name, holds, reason, cond.letters, data)


def _array_key(*arrays):
    return tuple((a.shape, a.tobytes()) for a in
                 (np.ascontiguousarray(np.asarray(x, float)) for x in arrays))


@functools.lru_cache(maxsize=256)
def _cached(name, key, tol):
    arrays = [np.frombuffer(data, float).reshape(shape) for shape, data in key]
    return _DECIDERS[name](*arrays, tol)


def closed_lhp(A, tol=DEFAULT):
    """(b): every eigenvalue of A has Re <= 0, decided exactly on the stored A for
    n <= ``EXACT_SPECTRUM_MAX_ORDER`` (float64 beside it, :func:`_closed_lhp_float`)."""
    return _cached("closed_lhp", _array_key(A), tol)


def is_hurwitz(A, tol=DEFAULT):
    """Whether every eigenvalue of A has Re < 0, from the decision of :func:`closed_lhp`:
    True, False, or None when that decision is undecided or leaves the axis undecided.

    An eigenvalue in the open right half plane is False; otherwise the exact counts decide
    where closed_lhp used them (no root on the axis), and the float64 test where it did not
    (every computed real part below minus the error band)."""
    cond = closed_lhp(A, tol)
    if cond.holds is not True:
        return cond.holds
    data = cond.data
    if "n_axis" in data:
        return data["n_axis"] == 0
    return bool(data["max_real_part"] < -data["band"]) or None


def stabilizable(A, B, tol=DEFAULT):
    """(a): (A, B) stabilizable, decided exactly on the stored data for n + m <=
    ``EXACT_MAX_ORDER`` (the PBH test in float64 beside it, :func:`_stabilizable_float`).

    Returns
    -------
    Condition
        A failing reason names the uncontrollable mode (lambda and the left eigenvector q).
    """
    return _cached("stabilizable", _array_key(A, B), tol)


def detectable(A, C, tol=DEFAULT):
    """(a) of Theorem 2: (C, A) detectable, decided exactly for n + p <= ``EXACT_MAX_ORDER``
    (:func:`_detectable_float` beside it)."""
    return _cached("detectable", _array_key(A, C), tol)


def min_phase_left_invertible(A, E, C, tol=DEFAULT):
    """(c) of Theorem 2: (A, E, C, 0) minimum phase and left invertible, decided exactly on
    the zero polynomial within ``EXACT_MAX_ORDER`` and ``EXACT_MAX_MINORS``
    (:func:`_min_phase_left_invertible_float` beside it)."""
    return _cached("min_phase_left_invertible", _array_key(A, E, C), tol)


def im_E_in_im_B(B, E, tol=DEFAULT):
    """(d)/(e): im E in im B, decided exactly (ranks over Q) for at most
    ``EXACT_IMAGE_MAX_ROWS`` rows (:func:`_im_E_in_im_B_float` beside it); ``data["X"]`` is
    B^+ E in float64."""
    return _cached("im_E_in_im_B", _array_key(B, E), tol)


_GIVE_EXACTLY = ("; if that is rounding, give the data exactly (entries exact in binary "
                 "floating point)")

_DECIDERS = {
    "closed_lhp": lambda A, tol: _decided_exactly(
        _closed_lhp_float(A, tol), exact_closed_lhp(A, EXACT_SPECTRUM_MAX_ORDER), _GIVE_EXACTLY),
    "stabilizable": lambda A, B, tol: _decided_exactly(
        stabilizable_float(A, B, tol), exact_pbh(A, B, "left", PBH_WORDS["left"]),
        _GIVE_EXACTLY),
    "detectable": lambda A, C, tol: _decided_exactly(
        detectable_float(A, C, tol), exact_pbh(A, C, "right", PBH_WORDS["right"]),
        _GIVE_EXACTLY),
    "min_phase_left_invertible": lambda A, E, C, tol: _decided_exactly(
        min_phase_left_invertible_float(A, E, C, tol), exact_min_phase(A, E, C),
        _GIVE_EXACTLY),
    "im_E_in_im_B": lambda B, E, tol: _decided_exactly(
        _im_E_in_im_B_float(B, E, tol), exact_image_decision(B, E),
        "; if that is rounding, give E exactly (entries exact in binary floating point, "
        "e.g. E = B X with X formed exactly)"),
}
