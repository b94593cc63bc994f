"""Exceptions of the toolkit.

Every error the toolkit raises on purpose derives from :class:`VerifyError`, so the command
line can turn it into one line on standard error and an exit code, never a traceback.

An :class:`InputError` names its field: the lower layers name the command-line flag of what
they parse (``--rho``); the Python interface renames it to its parameter (``rho``) with
:func:`api_names`, and the command line names the flag again.
"""

import functools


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


class UnstableLoopError(UntrustworthyError):
    """The realization is proved unstable (an eigenvalue in the closed right half plane,
    certified): its H2 norm is not finite where the unstable modes reach the output."""


class NotApplicableError(VerifyError):
    """A hypothesis of the computation fails (e.g. no admissible Q_rho at the given delta)."""


class ProofLimit(VerifyError):
    """A proof in ball arithmetic cannot be completed at this precision (a matrix not proved
    invertible, eigenvalues not isolated, data that are not finite): not proved, never a
    decision either way."""


#: The Python interface's parameter for a command-line flag whose name differs (else the flag
#: without its dashes: ``--rho`` is ``rho``).
PARAMETER_OF_FLAG = {"--graph": "graphs", "--protocol": "protocols"}
#: The command-line flag of a parameter whose name differs (the command line's errors).
FLAG_OF_PARAMETER = {param: flag for flag, param in PARAMETER_OF_FLAG.items()}


def api_names(function):
    """Decorator for the Python interface: an :class:`InputError` raised inside that names a
    command-line flag (``--rho: ...``) names the function's parameter instead (``rho: ...``)."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        try:
            return function(*args, **kwargs)
        except InputError as exc:
            field = exc.field
            if not (isinstance(field, str) and field.startswith("--")):
                raise
            renamed = InputError(PARAMETER_OF_FLAG.get(field, field[2:]), exc.expected)
            raise renamed.with_traceback(exc.__traceback__) from None

    return wrapper
