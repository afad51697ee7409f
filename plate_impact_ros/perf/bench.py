"""The solver benchmark behind ``plate-impact bench``: wall time, steps, accuracy, scaling.

Every case is ``solver.solve`` on the paper's steel plate (``ImpactProblem()`` defaults)
with the settings overrides listed below, run ``repeat`` times in this process (one core);
the wall time is the median. Printed as Markdown tables:

* fixed cases: rigid (M = 2) and elastic (M = 10), ventilated and not, and M = 20
  (ventilated) to their physical stop: wall time, steps, evaluations of the right-hand side
  (``HydroModel.evaluate`` calls), time per step and per evaluation, the physical duration of
  the impact (stop time x L/U) and the real-time factor = physical duration / wall time;
* accuracy: peak force, t0 (the lasting separation time of the ventilated runs) and peak
  stress against a high-resolution run of the same case (``steps_per_period`` and
  ``dt_max`` refined by ``reference_factor``);
* a sweep of impacts over eps, U, V (``batch.run_sweep``, in this process unless ``jobs``);
* scaling: cost against the number of modes M at a fixed step, against the number of
  Chebyshev nodes N, and against the length of the impact (``t_end``: the wake grows by one
  node per step, so the cost of a step grows with the history).

``quick = True`` shortens every run (``t_end`` 0.05 or less, fewer repeats, a 4-impact
sweep) so that a test runs the whole table in a few seconds; the numbers are then only a
smoke test.
"""

from dataclasses import dataclass, field, replace
import math
import statistics
import time

import numpy as np

from plate_impact_ros import batch, parameters
from plate_impact_ros.perf.convergence import relative_error as _relative
from plate_impact_ros.perf.markdown import fmt as _fmt, table as _table
from plate_impact_ros.solver import ImpactProblem, kernel, solve, SolverSettings
from plate_impact_ros.solver.nondim import PROBLEM_NAMES, SETTINGS_NAMES


@dataclass
class Case:
    """One benchmark case: a name, ``SolverSettings`` overrides and the number of runs.

    ``problem``: ``ImpactProblem`` overrides (default: the paper's steel plate).
    """

    name: str
    settings: dict
    repeat: int = 5
    reference: bool = True
    problem: dict = field(default_factory=dict)


@dataclass
class Timing:
    """Median wall time [s] of a case and the cost counters of its (last) solution."""

    case: Case
    wall: float
    walls: list
    solution: object
    reference: object = None
    extra: dict = field(default_factory=dict)

    @property
    def steps(self):
        """Accepted steps."""
        return self.solution.steps

    @property
    def physical(self):
        """Physical duration of the impact [s]: stop time x L/U."""
        return self.solution.stop_time * self.solution.time_scale


def fixed_cases(quick=False, repeat=None):
    """Return the fixed cases (the paper's steel plate; ``quick``: to t = 0.05 only).

    The paper's free plate, the same plate held by a hull (``docs/supported_plate.md``:
    prescribed motion with free, clamped and pinned ends, clamped in free motion with a
    carrier 100 times its mass) and the bottom panel of ``config/hull_panel.yaml``, at the
    package's defaults and with its file's solver settings; the non-ventilated plate also with
    ``solver.dt_max_trailing_edge`` (``docs/integrator2.md``, the step until the first switch),
    and the ventilated plates with the frozen mass kept over five steps
    (``solver.frozen_mass_steps``, section 2 there).
    """
    runs = repeat or (3 if quick else 5)
    short = {'t_end': 0.05} if quick else {}
    panel = hull_panel()
    prescribed = {'motion': 'prescribed'}
    carrier = {'supports': 'clamped', 'carrier_mass': 1e5,
               'carrier_pitch_inertia': 1e5 * 2.5 ** 2 / 12.0}
    return [
        Case('rigid M=2 non-vent', dict(short, modes=2, ventilation=False), runs),
        Case('rigid M=2 vent', dict(short, modes=2, ventilation=True), runs),
        Case('elastic M=10 non-vent', dict(short, modes=10, ventilation=False), runs),
        Case('elastic M=10 vent', dict(short, modes=10, ventilation=True), runs),
        Case('elastic M=10 non-vent, dt_max_te 0.0029',
             dict(short, modes=10, ventilation=False, dt_max_trailing_edge=0.0029), runs),
        Case('elastic M=20 vent', dict({'t_end': 0.02} if quick else {}, modes=20,
                                       ventilation=True), 1 if not quick else runs),
        Case('elastic M=10 vent, frozen_mass_steps 5',
             dict(short, modes=10, ventilation=True, frozen_mass_steps=5), runs),
        Case('elastic M=20 vent, frozen_mass_steps 5',
             dict({'t_end': 0.02} if quick else {}, modes=20, ventilation=True,
                  frozen_mass_steps=5), 1 if not quick else runs),
        Case('free ends M=10 prescribed', dict(short, modes=10), runs, problem=prescribed),
        Case('clamped M=10 prescribed', dict(short, modes=10), runs,
             problem=dict(prescribed, supports='clamped')),
        Case('pinned M=10 prescribed', dict(short, modes=10), runs,
             problem=dict(prescribed, supports='pinned')),
        Case('clamped M=10 carrier x100', dict(short, modes=10), runs, problem=carrier),
        Case('hull panel M=10', dict({'t_end': 0.1} if quick else {}, modes=10), runs,
             problem=panel),
        Case('hull panel, its file', dict(hull_panel_settings(), **({'t_end': 0.1} if quick
                                                                    else {})), runs,
             problem=panel),
    ]


def _hull_panel_file():
    """Return the parameters of ``config/hull_panel.yaml`` as the file gives them."""
    from plate_impact_ros.share import package_file
    return parameters.read_parameters_file(package_file('config/hull_panel.yaml'))


def hull_panel():
    """Return the ``ImpactProblem`` fields of ``config/hull_panel.yaml``."""
    values = parameters.resolve({
        name: value for name, value in _hull_panel_file().items()
        if name in parameters.IMPACT_PARAMETERS and not name.startswith('solver.')})
    problem = ImpactProblem.from_parameters(values)
    return {name: getattr(problem, name) for name in PROBLEM_NAMES}


def hull_panel_settings():
    """Return the ``SolverSettings`` fields of ``config/hull_panel.yaml`` (its solver block).

    The file's ``solver.dt_max`` (``T_2/40`` of the panel) is the step the users' node takes
    for it; the case ``hull panel M=10`` solves the same problem at the package's defaults.
    """
    settings = SolverSettings.from_parameters(parameters.resolve(_hull_panel_file()))
    return {name: getattr(settings, name) for name in SETTINGS_NAMES}


def _settings(overrides):
    return SolverSettings(**overrides)


def time_solve(settings, repeat, problem=None, cpu=None):
    """Solve ``repeat`` times; return ``(median wall [s], all walls, last solution)``.

    ``cpu``, a list, receives the process CPU time [s] of each run (less sensitive than the
    wall time to other load on a shared machine).
    """
    problem = problem or ImpactProblem()
    walls, solution = [], None
    for _ in range(max(repeat, 1)):
        clock, cpu_clock = time.perf_counter(), time.process_time()
        solution = solve(problem, settings)
        walls.append(time.perf_counter() - clock)
        if cpu is not None:
            cpu.append(time.process_time() - cpu_clock)
    return statistics.median(walls), walls, solution


def reference_settings(overrides, factor):
    """Return the high-resolution settings: the step ``factor`` times shorter.

    Every step bound moves with it (``SolverSettings.step_refinement``).
    """
    base = SolverSettings(**overrides)
    return replace(base, **base.step_refinement(factor))


def run_case(case, reference_factor=2.0):
    """Time one case and, if ``case.reference``, solve its high-resolution reference once."""
    cpu = []
    problem = ImpactProblem(**case.problem)
    wall, walls, solution = time_solve(_settings(case.settings), case.repeat, problem, cpu=cpu)
    reference = None
    if case.reference and reference_factor and reference_factor > 1.0:
        reference = solve(problem, reference_settings(case.settings, reference_factor))
    return Timing(case, wall, walls, solution, reference, {'cpu': statistics.median(cpu)})


def key_outputs(solution):
    """Return ``(peak force [N/m], t0 [L/U], peak stress [Pa])`` of a solution.

    The peaks between the samples (``Solution.peak_force``, ``Solution.peak_stress``), as the
    summaries, the sweep rows and the node report them: a sampled peak would add the error of
    where the samples fall, which differs between the case and its reference.
    """
    force = solution.peak_force()[0]
    stress = solution.peak_stress()[0]
    return force, float(solution.t0_separation), stress


def fixed_table(timings):
    """Markdown table of the fixed cases: time, steps, evaluations, real-time factor."""
    rows = []
    for item in timings:
        sol = item.solution
        rows.append([
            item.case.name, len(item.walls), _fmt(item.wall * 1e3, '.2f'),
            _fmt(min(item.walls) * 1e3, '.2f'), _fmt(item.extra['cpu'] * 1e3, '.2f'),
            item.steps, sol.evaluations, sol.wake_nodes,
            _fmt(item.wall / max(item.steps, 1) * 1e6, '.1f'),
            _fmt(item.wall / max(sol.evaluations, 1) * 1e6, '.1f'),
            f'{sol.stop_reason} {sol.stop_time:.4f}', _fmt(item.physical * 1e3, '.3f'),
            _fmt(item.physical / item.wall, '.4g')])
    return _table(['case', 'runs', 'wall ms (median)', 'wall ms (min)', 'cpu ms (median)',
                   'steps', 'evaluations', 'wake nodes',
                   'us/step', 'us/evaluation', 'stop (t, L/U)', 'physical ms',
                   'real-time factor'], rows)


def accuracy_table(timings, factor):
    """Markdown table: key outputs of each case and their deviation from the reference."""
    rows = []
    for item in timings:
        force, t0, stress = key_outputs(item.solution)
        if item.reference is not None:
            r_force, r_t0, r_stress = key_outputs(item.reference)
            dev_force = _relative(force, r_force)
            dev_t0 = t0 - r_t0 if math.isfinite(t0) and math.isfinite(r_t0) else math.nan
            dev_stress = _relative(stress, r_stress)
            ref_text = f'x{factor:g} steps ({item.reference.steps})'
        else:
            dev_force = dev_t0 = dev_stress = math.nan
            ref_text = '-'
        rows.append([item.case.name, _fmt(force / 1e3, '.2f'), _fmt(dev_force, '+.2e'),
                     _fmt(t0, '.5f'), _fmt(dev_t0, '+.2e'), _fmt(stress / 1e6, '.2f'),
                     _fmt(dev_stress, '+.2e'), ref_text])
    return _table(['case', 'peak force kN/m', 'rel. dev.', 't0 (L/U)', 'abs. dev.',
                   'peak stress MPa', 'rel. dev.', 'reference'], rows)


def sweep_axes(quick=False):
    """Return the sweep grid over eps, U, V: 5 x 4 x 5 = 100 impacts (quick: 2 x 1 x 2)."""
    if quick:
        return {'impact.angle_deg': [6.0, 10.0], 'impact.horizontal_speed': [25.0],
                'impact.vertical_speed': [4.0, 8.0]}
    return {'impact.angle_deg': [5.0, 6.5, 8.0, 9.5, 11.0],
            'impact.horizontal_speed': [15.0, 20.0, 25.0, 30.0],
            'impact.vertical_speed': [3.0, 4.5, 6.0, 7.5, 9.0]}


def run_sweep_case(quick=False, modes=3, jobs=1):
    """Run the benchmark sweep; return ``(rows, wall [s])``."""
    base = {'solver.modes': modes}
    if quick:
        base.update({'solver.modes': 2, 'solver.t_end': 0.05})
    clock = time.perf_counter()
    rows = batch.run_sweep(base, sweep_axes(quick), jobs=jobs)
    return rows, time.perf_counter() - clock


def sweep_table(rows, wall, jobs):
    """Markdown table of the sweep: total and per-impact time, real-time factor, stops."""
    walls = np.array([row['wall_time_s'] for row in rows])
    physical = np.array([row['stop_time_s'] for row in rows])
    steps = np.array([row['steps'] for row in rows])
    stops = {}
    for row in rows:
        stops[row['stop_reason']] = stops.get(row['stop_reason'], 0) + 1
    stop_text = ', '.join(f'{name} {count}' for name, count in sorted(stops.items()))
    modes = rows[0]['modes'] if rows else '-'
    row = [f'sweep eps x U x V, M={modes} vent', len(rows), jobs, _fmt(wall, '.2f'),
           _fmt(float(np.median(walls)) * 1e3, '.1f'), _fmt(float(walls.max()) * 1e3, '.1f'),
           int(np.median(steps)), _fmt(float(np.median(physical / walls)), '.4g'), stop_text]
    return _table(['case', 'impacts', 'jobs', 'wall s (total)', 'ms/impact (median)',
                   'ms/impact (max)', 'steps (median)', 'real-time factor (median)',
                   'stops'], [row])


def scaling_modes(quick=False, repeat=1):
    """Cost against M at a fixed step (``dt`` = 5e-5 resolves T_29; t_end 0.05, quick 0.01)."""
    t_end = 0.01 if quick else 0.05
    modes = (2, 10, 20) if quick else (2, 4, 6, 10, 15, 20, 30)
    rows = []
    for m in modes:
        settings = SolverSettings(modes=m, ventilation=False, dt=5e-5, t_end=t_end)
        wall, _walls, sol = time_solve(settings, repeat)
        rows.append([m, sol.steps, sol.evaluations, _fmt(wall * 1e3, '.1f'),
                     _fmt(wall / sol.steps * 1e6, '.1f'),
                     _fmt(wall / sol.evaluations * 1e6, '.1f')])
    return _table([f'M (dt = 5e-5 fixed, t_end = {t_end:g}, non-vent)', 'steps',
                   'evaluations', 'wall ms', 'us/step', 'us/evaluation'], rows)


def scaling_nodes(quick=False, repeat=1):
    """Cost against the number N of Chebyshev nodes (M = 10 non-vent, t_end 0.1).

    The first row is the adaptive rule (``chebyshev_nodes = 0``, the default).
    """
    t_end = 0.02 if quick else 0.1
    nodes = (0, 16, 32, 64) if quick else (0, 16, 32, 64, 128)
    rows = []
    for n in nodes:
        settings = SolverSettings(modes=10, ventilation=False, chebyshev_nodes=n, t_end=t_end)
        wall, _walls, sol = time_solve(settings, repeat)
        rows.append([n or 'adaptive (0)', sol.steps, _fmt(wall * 1e3, '.1f'),
                     _fmt(wall / sol.evaluations * 1e6, '.1f'),
                     _fmt(sol.peak('force_per_span')[0] / 1e3, '.6f')])
    return _table([f'N Chebyshev nodes (M = 10 non-vent, t_end = {t_end:g})', 'steps',
                   'wall ms', 'us/evaluation', 'peak force kN/m'], rows)


def scaling_length(quick=False, repeat=1):
    """Cost against the length of the impact (wake history): M = 10 non-vent to t_end."""
    ends = (0.02, 0.04) if quick else (0.05, 0.1, 0.2, 0.4)
    rows, points = [], []
    for t_end in ends:
        settings = SolverSettings(modes=10, ventilation=False, t_end=t_end)
        wall, _walls, sol = time_solve(settings, repeat)
        points.append((sol.steps, wall))
        rows.append([f'{t_end:g}', sol.steps, sol.wake_nodes, _fmt(wall * 1e3, '.1f'),
                     _fmt(wall / sol.steps * 1e6, '.1f')])
    steps, walls = np.array(points, dtype=float).T
    slope = float(np.polyfit(np.log(steps), np.log(walls), 1)[0]) if len(steps) > 1 else math.nan
    table = _table(['t_end (M = 10 non-vent)', 'steps', 'wake nodes', 'wall ms', 'us/step'],
                   rows)
    return table + f'\n\nwall time ~ steps^{slope:.2f} over these runs'


def run_bench(quick=False, repeat=None, reference_factor=2.0, sweep_modes=3, jobs=1,
              out=print):
    """Run the whole benchmark and print its tables through ``out``; return the timings.

    Parameters
    ----------
    quick : bool
        Short runs (a smoke test of a few seconds).
    repeat : int, optional
        Runs per fixed case (median); default 5 (3 quick; M = 20 once unless quick).
    reference_factor : float
        Refinement of the high-resolution reference runs (<= 1: no reference).
    sweep_modes : int
        Modes of the sweep's impacts.
    jobs : int
        Worker processes for the sweep (1: this process, i.e. one core).
    out : callable
        Receives each block of text.

    Returns
    -------
    list of Timing
    """
    clock = time.perf_counter()
    warm = kernel.warm_up()
    import numba
    out(f'right-hand side: numba {numba.__version__} kernel (solver/kernel/); its '
        f'compilation or cache load took {warm:.2f} s before the timings\n')
    out('## Fixed cases (steel plate of the paper, eps = 8 deg, U = 25, V = 6 m/s, free and '
        'held by a hull; the hull panel of config/hull_panel.yaml; '
        + ('quick: short runs' if quick else 'to the physical stop') + ')\n')
    timings = [run_case(case, reference_factor) for case in fixed_cases(quick, repeat)]
    out(fixed_table(timings) + '\n')
    out(f'## Accuracy against a high-resolution run (steps per period and dt_max x '
        f'{reference_factor:g})\n')
    out(accuracy_table(timings, reference_factor) + '\n')
    out('## Sweep\n')
    rows, wall = run_sweep_case(quick, sweep_modes, jobs)
    out(sweep_table(rows, wall, jobs) + '\n')
    out('## Cost against the number of modes\n')
    out(scaling_modes(quick) + '\n')
    out('## Cost against the number of quadrature points\n')
    out(scaling_nodes(quick) + '\n')
    out('## Cost against the length of the impact (wake history)\n')
    out(scaling_length(quick) + '\n')
    out(f'total benchmark time {time.perf_counter() - clock:.1f} s')
    return timings
