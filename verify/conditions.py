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
polynomial lie on is decided by :func:`verify.exact_spectrum.root_location` (factoring over Q,
Sturm sequences for the roots on the axis, rigorous root isolation for the others).

Rank decisions use singular values against a tolerance relative to the size of the data;
eigenvalue and zero decisions use a band that accounts for the sensitivity of a multiple
eigenvalue.

The exact arithmetic of the fallbacks (matrices as exact rationals, the uncontrollable part
and the zero polynomial over Q, the Routh test :func:`hurwitz_exact`, and their size limits
``EXACT_MAX_ORDER``, ``EXACT_MAX_MINORS``) is in :mod:`verify.conditions_exact`, and the
computation of the invariant zeros from the system pencil (:func:`invariant_zeros`) in
:mod:`verify.conditions_zeros`; every name listed in ``__all__`` is importable from here.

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
from dataclasses import dataclass, field

import numpy as np

from verify import exact_spectrum
from verify.conditions_exact import (EXACT_IMAGE_MAX_ROWS, EXACT_MAX_MINORS, EXACT_MAX_ORDER,
                                     _exact_matrix, _exact_uncontrollable_poly,
                                     _exact_zero_poly, exact_closed_lhp, exact_image_decision,
                                     exact_min_phase, exact_pbh, hurwitz_exact)
from verify.conditions_zeros import (INFINITE_EIG_FACTOR, NORMAL_RANK_SAMPLES, NORMAL_RANK_SEED,
                                     invariant_zeros)
from verify.tolerances import DEFAULT, EPS

__all__ = ["Condition", "closed_lhp", "spanning_tree", "stabilizable", "detectable",
           "min_phase_left_invertible", "im_E_in_im_B", "invariant_zeros", "hurwitz_exact",
           "RANK_FACTOR", "RESIDUAL_FACTOR", "INFINITE_EIG_FACTOR", "NORMAL_RANK_SAMPLES",
           "NORMAL_RANK_SEED", "EXACT_MAX_ORDER", "EXACT_MAX_MINORS", "EXACT_IMAGE_MAX_ROWS", "EXACT_SPECTRUM_MAX_ORDER",
           "constants"]

# Re-exported from verify.conditions_exact: proofs.necessity and proofs.necessity_limits
# use it through this module.
__all__ += ["_exact_matrix"]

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


def constants():
    """The module's named tolerance constants, JSON-ready (recorded in every result)."""
    return {"rank_factor": RANK_FACTOR, "residual_factor": RESIDUAL_FACTOR,
            "infinite_eig_factor": INFINITE_EIG_FACTOR,
            "normal_rank_samples": NORMAL_RANK_SAMPLES, "normal_rank_seed": NORMAL_RANK_SEED,
            "exact_max_order": EXACT_MAX_ORDER, "exact_max_minors": EXACT_MAX_MINORS,
            "exact_image_max_rows": EXACT_IMAGE_MAX_ROWS,
            "exact_spectrum_max_order": EXACT_SPECTRUM_MAX_ORDER,
            **exact_spectrum.constants(), "list_limit": LIST_LIMIT}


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


# ----------------------------------------------------------------------- (b) closed LHP


def _closed_lhp_float(A, tol=DEFAULT):
    """(b): every eigenvalue of A has Re <= 0, decided on both sides of the axis.

    An eigenvalue of multiplicity k of a matrix perturbed by eps ||A|| moves by up to
    (eps ||A||)^(1/k); with k <= n the band is (c n eps ||A||)^(1/n). A computed eigenvalue
    with Re > band proves an eigenvalue in the open right half plane (fails); every computed
    real part < -band proves the open left half plane (holds). Otherwise some eigenvalue lies
    within the band of the axis on one side or the other, and floating point cannot tell:
    the eigenvalues of A as stored are then located exactly
    (:func:`verify.exact_spectrum.eigenvalue_location`: the characteristic polynomial over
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


def _roots_text(loc, side):
    return exact_spectrum.roots_text(loc, side, LIST_LIMIT)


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


# ------------------------------------------------------------- (a) PBH: stabilizable/detectable


def _pbh_modes(A, G, side, band, G_units=None):
    """The PBH singular values at every eigenvalue of A with Re >= -band.

    side "left": M = [A - lambda I, G] and q the left singular vector of its smallest
    singular value (q^H M ~ 0: q^H A ~ lambda q^H, q^H G ~ 0). side "right": M = [A - lambda
    I; G] and v the right singular vector (A v ~ lambda v, G v ~ 0).
    """
    n = A.shape[0]
    Gs = G if G_units is None else G_units
    modes = []
    for lam in np.linalg.eigvals(A):
        if lam.real < -band:
            continue
        shifted = A - lam * np.eye(n)
        M = np.hstack([shifted, Gs]) if side == "left" else np.vstack([shifted, Gs])
        U, sv, Vh = np.linalg.svd(M)
        vec = U[:, n - 1] if side == "left" else Vh[n - 1].conj()
        vec = _phase_normalized(vec)
        coupling = vec.conj() @ G if side == "left" else G @ vec
        modes.append({"eigenvalue": complex(lam), "sigma_min": abs(float(sv[n - 1])),
                      "vector": vec, "coupling": float(np.linalg.norm(coupling))})
    return modes


def _pbh(A, G, side, tol, name, letters):
    """The PBH test of stabilizability (side "left") or detectability (side "right").

    Two-sided: a mode counts as kept by floating point only when its eigenvalue has
    Re < -band (certainly in the open left half plane) or its PBH singular value exceeds
    the rank band ``rtol + band``: the singular value at the exact eigenvalue differs from
    the one at the computed eigenvalue by at most their distance (Weyl), which the band
    bounds. Every other mode is only possibly lost, on either side of the axis; the question
    is then settled exactly (:func:`_pbh_exact`), or undecidable when the model is too large.
    """
    A, G = np.asarray(A, float), np.asarray(G, float)
    n = A.shape[0]
    band = _eigen_band(A, tol)
    size = max(np.linalg.norm(A, 2), 1.0)
    # Columns of B (rows of C) in units where each has the size of A (see _unit_columns).
    Gs = _unit_columns(G, size) if side == "left" else _unit_columns(G.T, size).T
    scale = max(np.linalg.norm(np.hstack([A, Gs]) if side == "left" else np.vstack([A, Gs]),
                               2), 1.0)
    rtol = _rank_tol(n, scale)
    rank_band = rtol + band
    modes = _pbh_modes(A, G, side, band, Gs)
    doubtful = [m for m in modes if m["sigma_min"] <= rank_band]
    data = {"band": band, "rank_tolerance": rtol, "rank_band": rank_band,
            "rank_factor": RANK_FACTOR, "scale": scale, "rigor": "numerical",
            "modes": [{"eigenvalue": _c(m["eigenvalue"]), "sigma_min": m["sigma_min"],
                       "vector": [_c(x) for x in m["vector"]],
                       "coupling": m["coupling"]} for m in modes],
            "doubtful_modes": [_c(m["eigenvalue"]) for m in doubtful][:LIST_LIMIT]}
    data["sigma_min"] = min((m["sigma_min"] for m in modes), default=None)
    words = _PBH_WORDS[side]
    if doubtful:
        return _pbh_exact(A, G, side, doubtful, words, rtol, band, name, letters, data)
    if not modes:
        return Condition(name, True, f"every eigenvalue of A has Re < -{band:.1e}: nothing to "
                         "test", letters, data)
    worst = min(modes, key=lambda m: m["sigma_min"])
    return Condition(
        name, True,
        f"rank {words['matrix']} = n = {n} at every eigenvalue with Re >= -{band:.1e} "
        f"(smallest singular value {worst['sigma_min']:.3g} at lambda = "
        f"{_fmt(worst['eigenvalue'])} > the rank band {rank_band:.1e} = rank tolerance "
        f"{rtol:.1e} + eigenvalue band {band:.1e})", letters, data)


_PBH_WORDS = {
    "left": {"matrix": "[A - lambda I, B]", "mode": "uncontrollable", "kept": "controllable",
             "pair": "(A, B)", "vector": "left eigenvector q with q'A = lambda q'",
             "coupling": "|q'B|", "symbol": "q", "columns": "m"},
    "right": {"matrix": "[A - lambda I; C]", "mode": "unobservable", "kept": "observable",
              "pair": "(C, A)", "vector": "eigenvector v with A v = lambda v",
              "coupling": "|C v|", "symbol": "v", "columns": "p"},
}


def _mode_side(lam, band):
    if lam.real > band:
        return "Re > 0"
    return f"within {band:.1e} of the imaginary axis"


def _lost_mode_reason(mode, words, rank_band, where):
    lam = mode["eigenvalue"]
    return (f"{words['mode']} mode at lambda = {_fmt(lam)} ({where}): {words['vector']}, "
            f"{words['symbol']} = {_vec(mode['vector'])}, "
            f"{words['coupling']} = {mode['coupling']:.1e}; "
            f"smallest singular value of {words['matrix']} is {mode['sigma_min']:.1e} "
            f"<= {rank_band:.1e}")


def _pbh_exact(A, G, side, doubtful, words, rtol, band, name, letters, data):
    """Settle possibly lost modes exactly: the uncontrollable (unobservable) part of the data
    as stored, and where its roots lie (:func:`verify.exact_spectrum.root_location`).

    Stabilizable (detectable) iff that part's characteristic polynomial has every root in
    the open left half plane; the answer is None when n + columns > ``EXACT_MAX_ORDER``.
    """
    n = A.shape[0]
    rank_band = data["rank_band"]
    lead = max(doubtful, key=lambda m: m["eigenvalue"].real)
    others = f" (and {len(doubtful) - 1} more)" if len(doubtful) > 1 else ""
    near = (f"{words['mode']} to within rounding at lambda = {_fmt(lead['eigenvalue'])} "
            f"({_mode_side(lead['eigenvalue'], band)}){others}: smallest singular value of "
            f"{words['matrix']} {lead['sigma_min']:.1e} <= the rank band {rank_band:.1e} "
            f"(rank tolerance {rtol:.1e} + eigenvalue band {band:.1e})")
    cols = G.shape[1 if side == "left" else 0]
    if n + cols > EXACT_MAX_ORDER:
        return Condition(name, None, f"{near}: undecidable in float64, and n + "
                         f"{words['columns']} = {n + cols} > {EXACT_MAX_ORDER} is too large for "
                         "the exact test", letters, data)
    poly = (_exact_uncontrollable_poly(A, G) if side == "left"
            else _exact_uncontrollable_poly(A.T, G.T))
    data["exact_lost_poly"] = [str(c) for c in poly]
    loc = exact_spectrum.root_location(poly)
    if loc is None:
        return Condition(name, None, f"{near}: the exact test could not separate a real part "
                         f"from 0 at {exact_spectrum.ROOT_MAX_PREC} bits", letters, data)
    if loc.hurwitz != hurwitz_exact(poly):  # two exact methods; cannot disagree
        raise ArithmeticError("root location and Routh array disagree on the "
                              f"{words['mode']} part")
    data.update({"rigor": "symbolic", "n_rhp": loc.rhp, "n_axis": loc.axis,
                 "n_lhp": loc.lhp, "exact": loc.to_dict(),
                 "method": f"PBH in float64; the possibly {words['mode']} modes settled "
                           f"exactly (the {words['mode']} part of the data as stored, its "
                           "roots located by python-flint)"})
    degree = len(poly) - 1
    if degree == 0:
        return Condition(name, True, f"{near}; yet exactly {words['pair']} is "
                         f"{words['kept']} for the data as stored (no {words['mode']} part)",
                         letters, data)
    if loc.hurwitz:
        return Condition(name, True, f"{near}; exactly, the {degree} {words['mode']} mode(s) "
                         f"all lie in the open left half plane ({_roots_text(loc, 'lhp')})",
                         letters, data)
    bad = loc.on_side("rhp") + loc.on_side("axis")
    named = min(doubtful, key=lambda m: min(abs(m["eigenvalue"] - z) for z in bad))
    nearest = min(bad, key=lambda z: abs(named["eigenvalue"] - z))
    where = "Re > 0" if nearest.real > 0 else "on the imaginary axis"
    listed = "; ".join(f"{k}: {_roots_text(loc, key)}" for k, key in
                       (("Re > 0", "rhp"), ("on the axis", "axis")) if loc.on_side(key))
    return Condition(name, False, _lost_mode_reason(named, words, rank_band, where) +
                     f"; exactly, the {words['mode']} part (degree {degree}) has {loc.rhp} "
                     f"root(s) with Re > 0 and {loc.axis} on the imaginary axis ({listed})",
                     letters, data)


def _stabilizable_float(A, B, tol=DEFAULT):
    """(a) of both theorems: (A, B) is stabilizable (PBH test).

    rank [A - lambda I, B] = n for every eigenvalue lambda of A with Re(lambda) >= -band,
    with band the eigenvalue error band of :func:`closed_lhp`; the rank is full when the
    n-th singular value exceeds the rank band ``RANK_FACTOR * n * eps * max(||[A, B]||, 1) +
    band`` (the rank tolerance plus the possible distance of the computed eigenvalue from
    the exact one). A mode at or under the rank band, on either side of the axis, is only
    possibly uncontrollable: the question is then settled exactly (the uncontrollable part's
    characteristic polynomial and where its roots lie) when n + m <= ``EXACT_MAX_ORDER``,
    else undecidable.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    tol : Tolerances

    Returns
    -------
    Condition
        A failing reason names the uncontrollable mode: lambda and the left eigenvector q
        with q'A ~ lambda q', q'B ~ 0. ``data`` lists every mode tested with its smallest
        singular value, the rank tolerance and the band.

    References
    ----------
    Hautus (1969).
    """
    return _pbh(A, B, "left", tol, "stabilizable", {"thm1": "(a)", "thm2": "(a)"})


def _detectable_float(A, C, tol=DEFAULT):
    """(a) of Theorem 2 (not a hypothesis of Theorem 1): (C, A) is detectable (PBH test).

    The dual of :func:`stabilizable`: rank [A - lambda I; C] = n for every eigenvalue with
    Re(lambda) >= -band, with the same two-sided rank band and exact fallback (n + p <=
    ``EXACT_MAX_ORDER``). An unobservable mode with Re >= 0 is also an invariant zero of
    (A, E, C, 0) in the closed right half plane, so such a model fails (c) of Theorem 2 too.

    Parameters
    ----------
    A : array_like, shape (n, n)
    C : array_like, shape (p, n)
    tol : Tolerances

    Returns
    -------
    Condition
        A failing reason names the unobservable mode: lambda and v with A v ~ lambda v,
        C v ~ 0.

    References
    ----------
    Hautus (1969).
    """
    return _pbh(A, C, "right", tol, "detectable", {"thm1": None, "thm2": "(a)"})


# ------------------------------------------------- (c) of Theorem 2: zeros, left invertibility


def _zero_band(scale, size, count):
    """How far from the axis a computed zero may be while the true one is on it."""
    return scale * (RANK_FACTOR * size * EPS) ** (1.0 / max(count, 1))


def _min_phase_left_invertible_float(A, E, C, tol=DEFAULT):
    """(c) of Theorem 2 (not a hypothesis of Theorem 1): (A, E, C, 0) is minimum phase and
    left invertible.

    Left invertible: the system matrix R(s) = [[A - sI, E], [C, 0]] has normal rank n + w
    (full column rank; impossible when p < w). Minimum phase: every invariant zero has
    Re < 0; a zero on the imaginary axis makes the system non-minimum-phase. Two-sided: a
    computed zero with Re > band fails, all with Re < -band hold, where band = scale
    (RANK_FACTOR size eps)^(1/k), k the number of zeros (the error of a k-fold zero); a zero
    within the band on either side, or a normal rank found deficient to within the rank
    tolerance, is settled exactly on the data as stored (the zero polynomial, gcd of the
    maximal minors, and where its roots lie: :func:`verify.exact_spectrum.root_location`,
    cross-checked by the Routh array) when n + w <= ``EXACT_MAX_ORDER``, else undecidable.
    p < w is structural (never left invertible). The zeros come from
    :func:`invariant_zeros`.

    Parameters
    ----------
    A : array_like, shape (n, n)
    E : array_like, shape (n, w)
    C : array_like, shape (p, n)
    tol : Tolerances
        Unused (the rank constants of this module decide); kept for a uniform signature.

    Returns
    -------
    Condition
        A failing reason names the rank deficiency or the zero in the closed right half
        plane. ``data`` holds the zeros, their residuals, the normal rank, the band.

    References
    ----------
    Rosenbrock (1970); Emami-Naeini and Van Dooren (1982).
    """
    A, E, C = (np.asarray(X, float) for X in (A, E, C))
    n, w, p = A.shape[0], E.shape[1], C.shape[0]
    letters = {"thm1": None, "thm2": "(c)"}
    z = invariant_zeros(A, E, C)
    zeros = z["zeros"]
    band = _zero_band(z["scale"], n + max(p, w), len(zeros))
    data = {"left_invertible": z["left_invertible"], "normal_rank": z["normal_rank"],
            "normal_rank_samples": z["normal_rank_samples"], "n_plus_w": n + w,
            "reduction": z["reduction"], "reduction_steps": z["steps"],
            "zeros": [_c(x) for x in zeros], "zero_residuals": z["zero_residuals"],
            "band": band, "rank_tolerance": z["rank_tolerance"], "rank_factor": RANK_FACTOR,
            "method": "orthogonal reduction of the system pencil (Emami-Naeini-Van Dooren)",
            "rigor": "numerical"}
    if "square_pencil_zeros" in z:
        data["square_pencil_zeros"] = [_c(x) for x in z["square_pencil_zeros"]]
    if (z["normal_rank"] == n + w) != z["left_invertible"]:
        return Condition("min_phase_left_invertible", None,
                         f"the reduction and the sampled normal rank ({z['normal_rank']} of "
                         f"{n + w}) disagree on left invertibility", letters, data)
    if p < w:  # structural: the normal rank is at most n + p < n + w, whatever the entries
        data["rigor"] = "symbolic"
        return Condition("min_phase_left_invertible", False,
                         f"(A, E, C, 0) is not left invertible: the system matrix has normal "
                         f"rank {z['normal_rank']} < n + w = {n + w} (p = {p} outputs < w = {w} "
                         "disturbances)", letters, data)
    if not z["left_invertible"]:
        return _decide_deficient(A, E, C, z, letters, data)
    return _decide_zeros(A, E, C, zeros, band, letters, data)


def _decide_deficient(A, E, C, z, letters, data):
    """A normal rank found deficient in float64 (singular values at or under the rank
    tolerance at every sample) is only possibly deficient: settle it exactly (every maximal
    minor of the system matrix vanishes) when the system is small, else undecidable."""
    n, w = A.shape[0], E.shape[1]
    lost = (f"the system matrix has normal rank {z['normal_rank']} < n + w = {n + w} to within "
            f"the rank tolerance {z['rank_tolerance']:.1e}")
    return _settle_exactly(
        A, E, C, lost,
        f"(A, E, C, 0) is not left invertible: {lost}; exactly, every maximal minor of the "
        "system matrix vanishes",
        f"{lost}, yet exactly it has full column normal rank (left invertible)", letters, data)


def _settle_exactly(A, E, C, doubt, deficient, full_rank, letters, data):
    """What float64 left in doubt (``doubt`` says what), settled on the exact zero polynomial:
    undecidable when the system is too large for it, not left invertible (``deficient``) when
    every maximal minor vanishes, else minimum phase decided on its roots (``full_rank``
    prefixes that reason)."""
    name = "min_phase_left_invertible"
    poly = _exact_zero_poly(A, E, C)
    if poly is None:
        return Condition(name, None, f"{doubt}: undecidable in float64 (too large for the exact "
                         "test)", letters, data)
    data["exact_zero_poly"] = [str(c) for c in poly]
    if not poly:
        data["rigor"] = "symbolic"
        return Condition(name, False, deficient, letters, data)
    return _exact_zero_decision(poly, full_rank, letters, data)


def _exact_zero_decision(poly, near, letters, data):
    """Minimum phase from the exact zero polynomial (a nonzero one): every root Re < 0."""
    name = "min_phase_left_invertible"
    loc = exact_spectrum.root_location(poly)
    if loc is None:
        return Condition(name, None, f"{near}: the exact test could not separate a real part "
                         f"from 0 at {exact_spectrum.ROOT_MAX_PREC} bits", letters, data)
    if loc.hurwitz != hurwitz_exact(poly):  # two exact methods; cannot disagree
        raise ArithmeticError("root location and Routh array disagree on the zero polynomial")
    data.update({"rigor": "symbolic", "n_rhp": loc.rhp, "n_axis": loc.axis, "n_lhp": loc.lhp,
                 "exact": loc.to_dict()})
    if loc.degree == 0:
        return Condition(name, True, f"{near}; exactly, (A, E, C, 0) has no finite invariant "
                         "zeros", letters, data)
    if loc.hurwitz:
        return Condition(name, True, f"{near}; exactly, all {loc.degree} invariant zero(s) lie "
                         f"in the open left half plane ({_roots_text(loc, 'lhp')})", letters,
                         data)
    listed = "; ".join(f"{k}: {_roots_text(loc, key)}" for k, key in
                       (("Re > 0", "rhp"), ("on the axis", "axis")) if loc.on_side(key))
    return Condition(name, False, f"{near}; exactly, the zero polynomial has {loc.rhp} root(s) "
                     f"with Re > 0 and {loc.axis} on the imaginary axis ({listed}): not "
                     "minimum phase", letters, data)


def _decide_zeros(A, E, C, zeros, band, letters, data):
    """Minimum phase from the computed zeros, settling zeros inside the band exactly.

    Two-sided: the largest real part > band fails, every real part < -band holds; a zero
    within the band of the axis, on either side, is settled on the exact zero polynomial.
    """
    name = "min_phase_left_invertible"
    if len(zeros) == 0:
        return Condition(name, True, "left invertible (normal rank n + w = "
                         f"{data['n_plus_w']}) with no finite invariant zeros", letters, data)
    worst = zeros[np.argmax(zeros.real)]
    listed = ", ".join(_fmt(x) for x in sorted(zeros, key=lambda x: -x.real))
    if worst.real > band:
        return Condition(name, False, f"invariant zero at s = {_fmt(worst)} in the open right "
                         f"half plane (zeros: {listed}): not minimum phase", letters, data)
    if worst.real < -band:
        return Condition(name, True, f"left invertible; every invariant zero has Re < "
                         f"-{band:.1e} (zeros: {listed})", letters, data)
    near = f"invariant zero at s = {_fmt(worst)} within the band {band:.1e} of the axis"
    return _settle_exactly(
        A, E, C, near,
        f"{near}; exactly, every maximal minor of the system matrix vanishes: not left "
        "invertible for the data as stored", near, letters, data)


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
        _stabilizable_float(A, B, tol), exact_pbh(A, B, "left", _PBH_WORDS["left"]),
        _GIVE_EXACTLY),
    "detectable": lambda A, C, tol: _decided_exactly(
        _detectable_float(A, C, tol), exact_pbh(A, C, "right", _PBH_WORDS["right"]),
        _GIVE_EXACTLY),
    "min_phase_left_invertible": lambda A, E, C, tol: _decided_exactly(
        _min_phase_left_invertible_float(A, E, C, tol), exact_min_phase(A, E, C),
        _GIVE_EXACTLY),
    "im_E_in_im_B": lambda B, E, tol: _decided_exactly(
        _im_E_in_im_B_float(B, E, tol), exact_image_decision(B, E),
        "; if that is rounding, give E exactly (entries exact in binary floating point, "
        "e.g. E = B X with X formed exactly)"),
}
