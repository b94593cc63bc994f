"""verify: computational verification of the claims of the scale-free H2 almost
synchronization paper (Liu, Saberi, Stoorvogel, Nojavanzadeh).

The Python interface (:mod:`verify.api`) is available from the package itself::

    import verify
    run = verify.run(graphs=["paper-N3"], rho=[4, 10])
    verify.make_report(run, out="report")

``load_model``, ``load_graph``, ``selection``, ``run``, ``compute_norms``,
``design_for_target``, ``make_report``, ``reproduce_baseline``, ``run_sweep`` and
``closed_loop`` (a python-control ``StateSpace`` of a closed loop), the input
types ``AgentModel``, ``Graph``, ``Selection`` and the result types (``RunResult``,
``NormsResult``, ``DesignReport``, ``ReportResult``, ``ReproduceResult``, ``SweepResult``)
are imported on first use,
so that ``import verify`` stays light. (They are not called ``norms``, ``report``, ...:
those are the modules doing the work, and a package attribute cannot share a submodule's
name.)
"""

from verify.core.version import __version__

_API = ("closed_loop", "load_model", "load_graph", "selection", "run", "compute_norms",
        "design_for_target", "make_report", "reproduce_baseline", "run_sweep", "RunResult",
        "NormsResult", "DesignReport", "ReportResult", "ReproduceResult", "SweepResult",
        "AgentModel", "Graph", "Selection")
__all__ = ["__version__", *_API]


def __getattr__(name):
    if name == "closed_loop":
        from verify.loops import closed_loop

        return closed_loop
    if name in _API:
        from verify import api

        return getattr(api, name)
    raise AttributeError(f"module 'verify' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_API))
