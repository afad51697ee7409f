"""The two integrators side by side (``plate-impact bench``, issue 21): cost and accuracy.

For each case, Heun's method at its default step and the exponential integrator
(``solver.integrator = 'etd4'``, ``docs/integrator2.md``) at its default step and at
``dt_max = T_2 / 80`` are timed in this process (the median of ``repeat`` runs) and measured
against the converged solution: Heun's method at 160 and 320 steps per period extrapolated
to zero step (order 2, ``perf/convergence.py``: its uncertainty there is below 1e-6 of every
quantity used in the M = 10 cases). Measured: the force at t = 0.3 (a landed sample), the
peak bending stress between the samples (``Solution.peak_stress``), t0 and the stop time, and
whether the regime sequence is the reference's (the finer Heun run's). Where the two
reference runs differ in their regime sequence (the paper's case with M = 20) there is no
reference: the rows give the cost only.
"""

import math
import statistics

from plate_impact_ros.perf.bench import hull_panel
from plate_impact_ros.perf.convergence import measure, relative_error
from plate_impact_ros.perf.markdown import fmt, table as markdown_table, yes_no
from plate_impact_ros.solver import checks, ImpactProblem, solve, SolverSettings

T_FORCE = 0.3
QUANTITIES = ('force_03', 'peak_stress_dense', 't0', 'stop_time')
REFERENCE_STEPS = (160.0, 320.0)
REFERENCE_MAX_STEPS = 10 ** 6    # M = 20 at 320 steps per T_19: 89 000 steps to its stop


def cases(quick=False):
    """Return ``[(name, problem fields, settings overrides)]`` (quick: short runs)."""
    short = {'t_end': 0.05} if quick else {}
    return [('integrators: paper M=10 vent', {}, dict(short)),
            ('integrators: paper M=20 vent', {}, dict(short, modes=20)),
            ('integrators: paper M=10 non-vent', {}, dict(short, ventilation=False)),
            ('integrators: clamped M=10 prescribed',
             {'supports': 'clamped', 'motion': 'prescribed'}, dict(short)),
            ('integrators: hull panel M=10', hull_panel(), dict(short))]


def methods(problem, overrides):
    """Return ``[(label, settings)]``: Heun's default, etd4's default, etd4 at T_2 / 80."""
    settings = SolverSettings(integrator='etd4', **overrides)
    _name, period = checks.resolved_period(problem, settings)
    coarse = min(0.01, period / 80.0) if math.isfinite(period) else 0.01
    return [('heun', SolverSettings(integrator='heun', **overrides)), ('etd4', settings),
            (f'etd4, dt_max = T_2/80 = {coarse:.3g}',
             SolverSettings(integrator='etd4', dt_max=coarse, **overrides))]


def reference(problem, overrides):
    """Return the converged values of ``QUANTITIES`` and the regime sequence (Heun, order 2).

    Both are None unless the two reference runs have the same regime sequence: else the
    reference is not converged at these steps and its extrapolation across different
    sequences means nothing (the paper's case with M = 20 needs 640 steps per period and a
    reference from 2560, ``docs/validation.md``; its errors are in ``docs/integrator2.md``).
    """
    runs = [solve(problem, SolverSettings(integrator='heun', steps_per_period=steps,
                                          dt_max=0.01, max_steps=REFERENCE_MAX_STEPS,
                                          **overrides),
                  pressure_times=(T_FORCE,) if overrides.get('t_end', 1.0) >= T_FORCE else ())
            for steps in REFERENCE_STEPS]
    coarse, fine = (measure(run, T_FORCE) for run in runs)
    values = {name: fine[name] + (fine[name] - coarse[name]) / 3.0 for name in QUANTITIES}
    sequence = _sequence(runs[1])
    if sequence != _sequence(runs[0]):
        return None, None
    return values, sequence


def _sequence(solution):
    return [(switch['from'], switch['to']) for switch in solution.switches]


def run(quick=False, repeat=None):
    """Return the table's rows: one per case and method."""
    repeat = repeat or (2 if quick else 5)
    rows = []
    for name, fields, overrides in cases(quick):
        problem = ImpactProblem(**fields)
        values, sequence = reference(problem, overrides)
        for label, settings in methods(problem, overrides):
            walls, solution = [], None
            for _ in range(repeat):
                solution = solve(problem, settings,
                                 pressure_times=(T_FORCE,) if settings.t_end >= T_FORCE else ())
                walls.append(solution.wall_time)
            measured = measure(solution, T_FORCE)
            errors = {q: None if values is None else relative_error(measured[q], values[q])
                      for q in QUANTITIES}
            wall = statistics.median(walls)
            rows.append({'case': name, 'method': label, 'step': solution.step_nominal,
                         'steps': solution.steps, 'evaluations': solution.evaluations,
                         'wall': wall, 'physical': solution.stop_time * solution.time_scale,
                         'errors': errors,
                         'same_sequence': None if sequence is None else
                         _sequence(solution) == sequence,
                         'switches': len(solution.switches)})
    return rows


def table(rows):
    """Markdown table of ``run``'s rows."""
    header = ['case', 'method', 'step', 'steps', 'evaluations', 'wall ms (median)',
              'real-time factor', 'F(0.3) rel. err.', 'peak stress rel. err.', 't0 rel. err.',
              'stop rel. err.', 'switches (same sequence)']
    cells = []
    for row in rows:
        e = row['errors']
        cells.append([row['case'], row['method'], f"{row['step']:.3g}", row['steps'],
                      row['evaluations'], f"{row['wall'] * 1e3:.1f}",
                      f"{row['physical'] / row['wall']:.2f}", fmt(e['force_03'], '+.1e'),
                      fmt(e['peak_stress_dense'], '+.1e'), fmt(e['t0'], '+.1e'),
                      fmt(e['stop_time'], '+.1e'),
                      f"{row['switches']} ({yes_no(row['same_sequence'])})"])
    return markdown_table(header, cells)
