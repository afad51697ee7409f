"""``plate-impact bench --bound``: what longer steps and event location can give (issue 21).

The paper's case (ventilated, to its stop) at the default step and at longer ones, each with
the events located as the solver locates them (halving to the nominal step over
``solver.event_refinement`` = 64) and located only to half the step (``event_refinement``
2: almost no halving, the most that any location of the events can save). Per run: the
steps, the evaluations, the regime switches and the least CPU time of ``repeat`` solves, so
that the cost of the issue's factor of ten can be read against the evaluation of today
(``docs/performance.md``, "What the factor of ten needs"). The steps, evaluations and
switches are the same on every run; the CPU times move with the machine's load.
"""

from dataclasses import dataclass

from plate_impact_ros.perf.markdown import fmt, table

#: the steps measured: a label and the settings that give it; ``T_2/n`` by
#: ``steps_per_period`` with ``dt_max`` at its largest value, so that the period sets the step
STEPS = (('dt_max 8.8e-4 (the default)', {}),
         ('dt_max 1.76e-3', {'dt_max': 1.76e-3}),
         ('T_2/80', {'dt_max': 0.01, 'steps_per_period': 80.0}),
         ('T_2/40', {'dt_max': 0.01, 'steps_per_period': 40.0}))
#: the events' resolution: the solver's (the nominal step over 64) and half the step
REFINEMENTS = (64, 2)


@dataclass
class BoundRun:
    """One run of the bound: its case, its step, and what the solve took."""

    modes: int
    label: str
    step: float             # the nominal step, L/U
    refinement: int
    steps: int
    evaluations: int
    switches: int
    stop_reason: str
    cpu: float              # the least CPU time of the timed solves, s


def bound_runs(modes=(10, 20), repeat=5, steps=STEPS, refinements=REFINEMENTS, problem=None,
               progress=None):
    """Return a ``BoundRun`` for each of ``modes``, ``steps`` and ``refinements``.

    Each case is solved once untimed (its first model and rule) and ``repeat`` times timed by
    the process's CPU clock (``bench.time_solve``). ``problem``: the impact (default the
    paper's, ``ImpactProblem()``).
    """
    from plate_impact_ros.perf.bench import time_solve
    from plate_impact_ros.solver import ImpactProblem, SolverSettings, solve
    problem = ImpactProblem() if problem is None else problem
    runs = []
    for m in modes:
        for label, values in steps:
            for refinement in refinements:
                settings = SolverSettings(modes=m, event_refinement=refinement, **values)
                solve(problem, settings)
                cpu = []
                solution = time_solve(settings, repeat, problem, cpu=cpu)[2]
                run = BoundRun(m, label, solution.step_nominal, refinement, solution.steps,
                               solution.evaluations, len(solution.switches),
                               solution.stop_reason, min(cpu))
                runs.append(run)
                if progress is not None:
                    progress(run)
    return runs


def bound_table(runs):
    """Return the Markdown table of ``bound_runs``."""
    header = ('M', 'step', 'step (L/U)', 'events to', 'steps', 'evaluations', 'switches',
              'stop', 'CPU ms (min)', 'us/evaluation')
    rows = [(run.modes, run.label, fmt(run.step, '.5g'), f'h/{run.refinement}', run.steps,
             run.evaluations, run.switches, run.stop_reason, fmt(1e3 * run.cpu, '.1f'),
             fmt(1e6 * run.cpu / run.evaluations, '.1f')) for run in runs]
    return table(header, rows)


def run_bound_bench(quick=False, repeat=None, out=print):
    """Print the bound's table: M = 10 and 20 (``quick``: M = 3, one timed solve each)."""
    from plate_impact_ros.solver import kernel
    kernel.warm_up()   # the compilation or cache load is not in the first run's CPU time
    modes = (3,) if quick else (10, 20)
    repeat = repeat or (1 if quick else 5)
    runs = bound_runs(modes=modes, repeat=repeat)
    out('## What longer steps and event location give: the paper\'s case, ventilated, to its '
        f'stop (CPU minima of {repeat} solve{"s" if repeat > 1 else ""})\n')
    out(bound_table(runs))
    return runs
