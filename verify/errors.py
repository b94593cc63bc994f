"""The toolkit's exceptions, where users import them from (``from verify.errors import
InputError``): the public name of :mod:`verify.core.errors`, where they are defined."""

from verify.core.errors import (InputError, NotApplicableError, ProofLimit, SolverError,
                                UntrustworthyError, VerifyError)

__all__ = ["VerifyError", "InputError", "SolverError", "UntrustworthyError",
           "NotApplicableError", "ProofLimit"]
