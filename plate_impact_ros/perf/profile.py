"""cProfile of one ``solve`` call: the functions where the time goes, as text.

cProfile adds a fixed cost to every Python call, so it overstates the many short calls of the
step logic against the compiled runs; the shares by compiled function come from a sampling
profiler (``perf`` with ``perf.jit_map``: ``docs/performance.md``, "Where the time goes now",
and ``docs/integrator2.md`` section 5).
"""

import cProfile
import io
import pstats

from plate_impact_ros.solver import ImpactProblem, kernel, solve, SolverSettings


def profile_solve(values=None, limit=20, sort='tottime'):
    """Profile ``solve`` for the parameters ``values`` (``parameters.py`` names).

    Parameters
    ----------
    values : dict, optional
        Resolved parameters (default: the paper's steel plate, M = 10, ventilated).
    limit : int
        Number of functions listed.
    sort : str
        ``pstats`` sort key (``'tottime'`` own time, ``'cumulative'`` with callees).

    Returns
    -------
    (Solution, str)
        The solution and the ``pstats`` table.
    """
    values = values or {}
    problem = ImpactProblem.from_parameters(values)
    settings = SolverSettings.from_parameters(values)
    kernel.warm_up()          # numba's compilation or cache load is not the solver's time
    profiler = cProfile.Profile()
    profiler.enable()
    solution = solve(problem, settings)
    profiler.disable()
    out = io.StringIO()
    stats = pstats.Stats(profiler, stream=out)
    stats.strip_dirs().sort_stats(sort).print_stats(limit)
    return solution, out.getvalue()
