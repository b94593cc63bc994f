"""(a) of both theorems: stabilizability (and detectability, its dual) by the PBH test in
floating point with a two-sided band, the possibly lost modes settled exactly on the data as
stored. :mod:`verify.numerics.conditions` lets the exact test on the stored data decide over it.

References
----------
.. [1] M. L. J. Hautus, "Controllability and observability conditions of linear autonomous
   systems", Proc. KNAW Ser. A 72 (1969) 443-448 (the PBH rank tests).
"""

import numpy as np

from verify.core.tolerances import DEFAULT
from verify.numerics import exact_spectrum
from verify.numerics.conditions_common import (LIST_LIMIT, RANK_FACTOR, Condition, _c,
                                               _eigen_band, _fmt, _phase_normalized, _rank_tol,
                                               _roots_text, _unit_columns, _vec)
from verify.numerics.conditions_exact import (EXACT_MAX_ORDER, _exact_uncontrollable_poly,
                                              hurwitz_exact)

__all__ = ["stabilizable_float", "detectable_float", "PBH_WORDS"]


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
    words = PBH_WORDS[side]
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


PBH_WORDS = {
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
    as stored, and where its roots lie (:func:`verify.numerics.exact_spectrum.root_location`).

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


def stabilizable_float(A, B, tol=DEFAULT):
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


def detectable_float(A, C, tol=DEFAULT):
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
