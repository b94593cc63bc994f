"""BLAS threads: one by default, because the toolkit's matrices are small.

Every dense matrix here has at most a few hundred rows (an agent of order n times N - 1
agents, twice that for Protocol 2). At that size a multi-threaded BLAS gains nothing, and on a
busy machine its threads spin waiting for each other: a Monte Carlo claim measured 8 s with one
OpenBLAS thread and 51 s with two, on two cores with one other job running. So the command
line, the Python interface and the tests run with one BLAS thread unless
``VERIFY_BLAS_THREADS`` says otherwise (an integer >= 1, or ``all`` to leave the BLAS alone).
The limit is set with threadpoolctl for the duration of a call and restored afterwards.
"""

import contextlib
import functools
import os

from verify.core.errors import InputError

__all__ = ["ENV", "blas_thread_limit", "limited_blas", "with_limited_blas", "wide_blas"]

#: The environment variable that sets the number of BLAS threads.
ENV = "VERIFY_BLAS_THREADS"
#: The default: one thread (see the module docstring for why).
DEFAULT_THREADS = 1


def blas_thread_limit():
    """The number of BLAS threads to use, or None for no limit.

    Raises
    ------
    InputError
        ``VERIFY_BLAS_THREADS`` is neither an integer >= 1 nor ``all``.
    """
    text = os.environ.get(ENV, "").strip()
    if not text:
        return DEFAULT_THREADS
    if text.lower() == "all":
        return None
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise InputError(ENV, f"expected an integer >= 1 or 'all', got {text!r}")
    return value


@contextlib.contextmanager
def limited_blas():
    """Run the block with the BLAS thread limit of :func:`blas_thread_limit`."""
    limit = blas_thread_limit()
    if limit is None:
        yield
        return
    import importlib

    from threadpoolctl import threadpool_limits

    importlib.import_module("numpy")  # loads the BLAS, so that threadpoolctl can find it

    with threadpool_limits(limits=limit, user_api="blas"):
        yield


def with_limited_blas(function):
    """Decorator: the call runs under :func:`limited_blas`."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        with limited_blas():
            return function(*args, **kwargs)

    return wrapper


_CONTROLLER = []


@contextlib.contextmanager
def wide_blas():
    """Every core's BLAS thread for the block, unless ``VERIFY_BLAS_THREADS`` is set.

    For the large matrix products of the Kronecker-structured solves (``verify.structured.kron``),
    (N-1) x (N-1) with N in the hundreds or thousands: there a second thread pays (a
    1000 x 1000 product: 0.077 s on one thread, 0.039 s on two, on this 2-core machine),
    unlike the small matrices everywhere else.
    """
    if os.environ.get(ENV, "").strip():
        yield
        return
    if not _CONTROLLER:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    with _CONTROLLER[0].limit(limits=os.cpu_count() or 1, user_api="blas"):
        yield
