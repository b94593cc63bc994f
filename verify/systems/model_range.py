"""The range of model entries float64 can carry through the Riccati solves.

The paper's Riccati equations have fixed weights: (arespecial) A'P + PA - PBB'P + I = 0 the
identity, (arespecial3) the identity scaled by delta^-2 and rho^2. Their Hamiltonians hold
A, BB', C'C and EE' beside those weights, and a backward stable solve (the ordered Schur
form, scipy's CARE solver) rounds every entry by about eps times the largest one. So:

- an entry above ``ENTRY_MAX`` = 1/eps = 2^52 (4.5e15) puts a rounding error larger than 1,
  the size of the unit weight itself, on every entry of the Hamiltonian: the equation solved
  in float64 is no longer the paper's, and no post-check could say what it was (closer to
  the limit, the loss is gradual: the post-checks report it, as inconclusive);
- a nonzero entry below ``ENTRY_MIN`` = 1e-150 has a square (BB', C'C, EE') below 1e-300,
  next to float64's smallest normal number 2.2e-308, where it underflows or loses its digits.

Such a model is refused where it is read, with the field and the entry named, rather than
run into an ``internal error`` or a claim decided on rounding. Rescaling time or the states
brings a model into the range.
"""

import numpy as np

from verify.core.errors import InputError

__all__ = ["ENTRY_MAX", "ENTRY_MIN", "check_range"]

#: The largest |entry| of A, B, C, E accepted: 1/eps of float64 (2^52, about 4.5e15).
ENTRY_MAX = 1.0 / np.finfo(np.float64).eps
#: The smallest nonzero |entry| accepted (its square stays far above float64's underflow).
ENTRY_MIN = 1e-150


def check_range(matrix, field):
    """Refuse a matrix with an entry outside [ENTRY_MIN, ENTRY_MAX] in magnitude (0 is fine).

    Raises
    ------
    InputError
        Naming the field, the extreme entry and its position, and why.
    """
    size = np.abs(matrix)
    if size.size and size.max() > ENTRY_MAX:
        i, j = np.unravel_index(np.argmax(size), size.shape)
        raise InputError(field, f"entries up to {size[i, j]:g} exceed {ENTRY_MAX:.4g} = 1/eps "
                         f"of float64 (the largest at row {i + 1}, column {j + 1}): beyond "
                         "it the Riccati solves' rounding exceeds the unit weight I of the "
                         "paper's equations (rescale time or the states)")
    tiny = (size > 0) & (size < ENTRY_MIN)
    if tiny.any():
        masked = np.where(tiny, size, np.inf)
        i, j = np.unravel_index(np.argmin(masked), size.shape)
        raise InputError(field, f"nonzero entries down to {size[i, j]:g} are below "
                         f"{ENTRY_MIN:g} (the smallest at row {i + 1}, column {j + 1}): "
                         "their squares (BB', C'C, EE' in the Riccati equations) underflow "
                         "float64 (give 0, or rescale time or the states)")
