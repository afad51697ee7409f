"""The hydroelastic impact solver of Reinhard, Korobkin & Cooker (2012): numpy, scipy, numba.

No ROS import. numba compiles the right-hand side, the steps and the free surface
(``kernel``, their one implementation; ``NUMBA_DISABLE_JIT=1`` runs it as Python); without
numba the solver refuses to run (``checks.check_settings``).

Public API (the solver contract)::

    problem = ImpactProblem.from_parameters(values)
    settings = SolverSettings.from_parameters(values)
    sol = solve(problem, settings, pressure_times=(0.20, 0.39))

``solve`` also takes ``free_surface_times``. Stop reasons: ``alpha_negative``,
``leading_edge_wetted``, ``free_surface_contact``, ``plate_exit``, ``entry_end`` (the
forward contact point stops advancing: the water entry ends), ``t_end``,
``numerical_failure`` (``Solution.message`` says why).

Modules: ``nondim`` (groups and scales), ``checks`` (input validation, warnings), ``modes``
(eqs. 24-29), ``chebyshev`` (quadrature, Hilbert transforms), ``wake`` (splines, product
integration), ``hydro`` (eqs. 13-21, 30-31), ``kernel`` (compiled evaluation and steps),
``selfsimilar`` (the closed-form start), ``integrator`` (the time stepper and regimes),
``free_surface`` (eqs. 11, 22, the elevation), ``driver`` (``solve``: the loop of steps and
passes), ``events`` (a step's size, switch and commit), ``stops`` (how a step ends the impact),
``solution``.
"""

from plate_impact_ros.solver.driver import solve
from plate_impact_ros.solver.nondim import ImpactProblem, SolverInputError, SolverSettings
from plate_impact_ros.solver.selfsimilar import self_similar, SelfSimilar
from plate_impact_ros.solver.solution import Solution

__all__ = ['ImpactProblem', 'SolverSettings', 'solve', 'Solution', 'SolverInputError',
           'self_similar', 'SelfSimilar']
