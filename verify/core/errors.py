"""Exceptions of the toolkit.

Every error the toolkit raises on purpose derives from :class:`VerifyError`, so the command
line can turn it into one line on standard error and an exit code, never a traceback.
"""


class VerifyError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class InputError(VerifyError, ValueError):
    """Bad user input: the message names the field and what was expected."""

    def __init__(self, field, expected):
        self.field = field
        self.expected = expected
        super().__init__(f"{field}: {expected}")


class SolverError(VerifyError, RuntimeError):
    """A numerical solve failed, or its answer failed the post-conditions it must meet."""


class UntrustworthyError(SolverError):
    """A quantity was computed, but float64 cannot vouch for it (say why in the message)."""


class NotApplicableError(VerifyError):
    """A hypothesis of the computation fails (e.g. no admissible Q_rho at the given delta)."""


class ProofLimit(VerifyError):
    """A proof in ball arithmetic cannot be completed at this precision (a matrix not proved
    invertible, eigenvalues not isolated, data that are not finite): not proved, never a
    decision either way."""
