"""Running the report's cases through ``solver.solve``, in a pool of worker processes.

Each case is one independent, deterministic ``solve`` call; the results are collected by case
name, so the report does not depend on which worker finishes first. Workers are started with
the ``spawn`` method (no fork of a process that may hold threads, e.g. an rclpy context in a
test session).
"""

from concurrent.futures import as_completed, ProcessPoolExecutor
from dataclasses import dataclass
import inspect
import multiprocessing
import time

from plate_impact_ros.report.cases import SWITCH_WINDOW_END
from plate_impact_ros.solver import ImpactProblem, SolverSettings, solve
from plate_impact_ros.solver.checks import nominal_step


@dataclass
class Run:
    """The outcome of one case: its ``Solution``, wall time [s] and what was not available."""

    case: object
    solution: object
    wall_time: float
    unavailable: tuple = ()


def solver_accepts(keyword):
    """Return True if ``solver.solve`` takes the keyword argument ``keyword``."""
    return keyword in inspect.signature(solve).parameters


def run_case(case):
    """Solve one case; return a ``Run`` (top-level so that worker processes can import it).

    ``free_surface_times`` is passed only if the solver accepts it; otherwise the ``Run`` says
    so in ``unavailable`` (the report shows it, nothing is substituted). A sample is landed
    at the end of the paper's window (``SWITCH_WINDOW_END``, with its pressure) so that the
    window's maxima (the wetted length, which still grows there) do not depend on where the
    last sample before it falls.
    """
    values = case.values()
    problem = ImpactProblem.from_parameters(values)
    settings = SolverSettings.from_parameters(values)
    kwargs = {'pressure_times': landed_times(case, settings)}
    unavailable = []
    if case.free_surface_times:
        if solver_accepts('free_surface_times'):
            kwargs['free_surface_times'] = case.free_surface_times
        else:
            unavailable.append('solve() has no free_surface_times argument in this solver '
                               'version (free surface, Fig. 6 and eq. 11 check)')
    clock = time.perf_counter()
    solution = solve(problem, settings, **kwargs)
    return Run(case, solution, time.perf_counter() - clock, tuple(unavailable))


def landed_times(case, settings):
    """Return the output times of a case: its snapshots and the window's end (sorted)."""
    window = (SWITCH_WINDOW_END,) if SWITCH_WINDOW_END <= settings.t_end else ()
    return tuple(sorted(set(case.pressure_times) | set(window)))


def _cost(case):
    """Rough relative cost of a case, for the submission order: modes x steps^2 (the wake)."""
    values = case.values()
    problem = ImpactProblem.from_parameters(values)
    settings = SolverSettings.from_parameters(values)
    steps = settings.t_end / nominal_step(problem, settings)
    return settings.modes * steps * steps * (2.0 if settings.ventilation else 1.0)


def _describe(run):
    sol = run.solution
    return (f'{run.case.label}: {sol.stop_reason} at t = {sol.stop_time:.4f}, '
            f'{len(sol.t)} samples ({run.wall_time:.1f} s)')


def run_cases(cases, jobs=2, progress=None):
    """Solve every case, ``jobs`` at a time; return ``{case name: Run}`` in the cases' order.

    Parameters
    ----------
    cases : list of Case
        The cases (``cases.paper_cases``).
    jobs : int
        Worker processes (1 = in this process).
    progress : callable, optional
        Called with one line of text when a case starts (``jobs = 1``) or finishes.

    Returns
    -------
    dict
        ``{case.name: Run}``, ordered like ``cases``.
    """
    say = progress or (lambda text: None)
    total = len(cases)
    done = {}
    if jobs <= 1:
        for number, case in enumerate(cases, 1):
            say(f'[{number}/{total}] solving {case.label} ...')
            done[case.name] = run_case(case)
            say(f'[{number}/{total}] {_describe(done[case.name])}')
    else:
        context = multiprocessing.get_context('spawn')
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            # the most expensive first, so that the workers finish together
            order = sorted(cases, key=_cost, reverse=True)
            futures = [pool.submit(run_case, case) for case in order]
            say(f'solving {total} cases in {jobs} worker processes ...')
            try:
                for future in as_completed(futures):
                    run = future.result()
                    done[run.case.name] = run
                    say(f'[{len(done)}/{total}] {_describe(run)}')
            except BaseException:
                for future in futures:
                    future.cancel()
                raise
    return {case.name: done[case.name] for case in cases}
