"""Many impacts at once: a parameter grid solved across processes, one table of peak loads.

Python API::

    from plate_impact_ros import batch
    axes = {'impact.angle_deg': batch.parse_axis('impact.angle_deg', '5:10:6'),
            'impact.vertical_speed': [4.0, 6.0]}
    rows = batch.run_sweep({'solver.modes': 3}, axes, jobs=2)
    batch.write_csv(rows, open('loads.csv', 'w'))

Each grid point is one independent ``solver.solve`` of the base parameters (defaults of
``parameters.py`` updated by ``base``) with the point's values; every point is resolved and
checked (``parameters.resolve``, ``ImpactProblem``, the step check) before anything is solved,
so a bad point fails the whole sweep at once with the parameter's name and range. Rows come
back in grid order whatever the order in which the workers finish. Workers are ``spawn``-ed
processes (no fork of a process that may hold threads) with one BLAS thread each.
"""

from concurrent.futures import as_completed, ProcessPoolExecutor
import contextlib
import csv
import itertools
import math
import multiprocessing
import os
import sys
import time

from plate_impact_ros import parameters
from plate_impact_ros.solver import ImpactProblem, kernel, SolverSettings, solve
from plate_impact_ros.solver.checks import check_groups, nominal_step

# The CSV columns after the varied parameters, in order (SI; times from touchdown).
COLUMNS = (
    'angle_deg', 'horizontal_speed_m_per_s', 'vertical_speed_m_per_s', 'modes', 'ventilation',
    'peak_force_N_per_m', 'peak_force_time_s',
    'peak_stress_Pa', 'peak_stress_time_s', 'peak_stress_position_m', 'peak_stress_s',
    'yield_ratio', 't0_s', 't0', 'switches', 'stop_reason', 'stop_time_s', 'steps',
    'wall_time_s',
)


BLAS_THREAD_VARIABLES = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')


# varied parameters that already have a column of their own
COLUMN_OF = {'impact.angle_deg': 'angle_deg',
             'impact.horizontal_speed': 'horizontal_speed_m_per_s',
             'impact.vertical_speed': 'vertical_speed_m_per_s', 'solver.modes': 'modes',
             'solver.ventilation': 'ventilation'}


class SweepError(ValueError):
    """A bad sweep specification; the message names the option or parameter."""


def parse_axis(name, text):
    """Parse one axis: ``'a:b:n'`` (n values from a to b), ``'v1,v2,...'`` or one value.

    Parameters
    ----------
    name : str
        Parameter (or option) name, for the error message.
    text : str
        The specification.

    Returns
    -------
    list of float
    """
    text = str(text).strip()
    try:
        if ':' in text:
            parts = text.split(':')
            if len(parts) != 3:
                raise ValueError
            low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1 or not (math.isfinite(low) and math.isfinite(high)):
                raise ValueError
            if count == 1:
                return [low]
            return [low + (high - low) * i / (count - 1) for i in range(count)]
        values = [float(item) for item in text.split(',') if item.strip()]
        if not values or not all(math.isfinite(v) for v in values):
            raise ValueError
        return values
    except ValueError:
        raise SweepError(f'{name} = {text!r}: expected START:STOP:COUNT (COUNT >= 1), '
                         f'a comma-separated list of numbers, or one number') from None


def grid_points(axes):
    """Return the list of ``{name: value}`` points of the Cartesian product of ``axes``."""
    names = list(axes)
    return [dict(zip(names, combo)) for combo in itertools.product(*(axes[n] for n in names))]


def _prepare(base, point):
    """Resolve and check one point; return the flat parameter dict (raises on bad input)."""
    values = dict(base)
    values.update(point)
    values = parameters.resolve(values)
    problem = ImpactProblem.from_parameters(values)
    settings = SolverSettings.from_parameters(values)
    check_groups(problem)
    nominal_step(problem, settings)
    return values


def solution_row(solution):
    """Return the table row (dict of ``COLUMNS``) of one ``Solution``: peaks in SI units."""
    problem, settings = solution.problem, solution.settings
    scale = solution.time_scale
    force, t_force = solution.peak('force_per_span')
    stress, t_stress = solution.peak('sigma_max')
    position = math.nan
    if solution.sigma_max.size:
        position = float(solution.sigma_max_position[int(solution.sigma_max.argmax())])
    if not stress > 0.0:          # rigid plate (M = 2): no bending, no time or place of a peak
        t_stress = position = math.nan
    t0 = float(solution.t0_separation)
    return {
        'angle_deg': problem.angle_deg,
        'horizontal_speed_m_per_s': problem.horizontal_speed,
        'vertical_speed_m_per_s': problem.vertical_speed,
        'modes': settings.modes,
        'ventilation': settings.ventilation,
        'peak_force_N_per_m': force,
        'peak_force_time_s': t_force * scale,
        'peak_stress_Pa': stress,
        'peak_stress_time_s': t_stress * scale,
        'peak_stress_position_m': position * problem.plate_length,
        'peak_stress_s': position,
        'yield_ratio': stress / problem.yield_stress,
        't0_s': t0 * scale,
        't0': t0,
        'switches': len(solution.switches),
        'stop_reason': solution.stop_reason,
        'stop_time_s': solution.stop_time * scale,
        'steps': solution.steps,
        'wall_time_s': solution.wall_time,
    }


def solve_point(values):
    """Solve one resolved parameter set; return its ``solution_row`` (picklable, top level)."""
    problem = ImpactProblem.from_parameters(values)
    settings = SolverSettings.from_parameters(values)
    return solution_row(solve(problem, settings))


def run_sweep(base, axes, jobs=1, progress=None):
    """Solve every point of the grid ``axes`` over ``base``; return the rows in grid order.

    Parameters
    ----------
    base : dict
        Parameter overrides common to every point (``parameters.py`` names).
    axes : dict
        ``{parameter name: list of values}``; the grid is their Cartesian product.
    jobs : int
        Worker processes (1 = in this process).
    progress : callable, optional
        Called as ``progress(done, total)`` after each finished point.

    Returns
    -------
    list of dict
        One row per point: the varied parameters without a column of their own (e.g.
        ``plate.thickness``) under their names, then ``COLUMNS``.
    """
    if jobs < 1:
        raise SweepError(f'--jobs = {jobs}: valid range is >= 1')
    points = grid_points(axes)
    prepared = []
    for point in points:
        try:
            prepared.append(_prepare(base, point))
        except ValueError as error:
            where = ', '.join(f'{k} = {v:g}' for k, v in point.items())
            raise SweepError(f'grid point ({where}): {error}') from None
    rows = [None] * len(points)
    total = len(points)
    if progress:
        progress(0, total)
    if jobs == 1 or total <= 1:
        for i, values in enumerate(prepared):
            rows[i] = solve_point(values)
            if progress:
                progress(i + 1, total)
    else:
        # compile the solver's kernels here once (or load them): the spawned workers then
        # load them from numba's disk cache instead of each compiling them (~6 s)
        kernel.warm_up()
        context = multiprocessing.get_context('spawn')
        with _single_threaded_blas(), ProcessPoolExecutor(
                max_workers=min(jobs, total), mp_context=context) as pool:
            futures = {pool.submit(solve_point, values): i for i, values in enumerate(prepared)}
            for done, future in enumerate(as_completed(futures), start=1):
                rows[futures[future]] = future.result()
                if progress:
                    progress(done, total)
    shown = [name for name in axes if name not in COLUMN_OF]    # the others are in COLUMNS
    return [dict({name: point[name] for name in shown}, **row)
            for point, row in zip(points, rows)]


@contextlib.contextmanager
def _single_threaded_blas():
    """Spawn workers with one BLAS thread each (unless the caller chose a number).

    One solve per core is the parallelism; OpenBLAS's own threads would only spin on the
    cores the other workers need (measured: +100 ms of CPU per M = 2 solve, none faster).
    """
    saved = {name: os.environ.get(name) for name in BLAS_THREAD_VARIABLES}
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, '1')
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def write_csv(rows, stream):
    """Write ``rows`` (from ``run_sweep``) as CSV with a header line."""
    if not rows:
        return
    varied = [name for name in rows[0] if name not in COLUMNS]
    writer = csv.DictWriter(stream, fieldnames=varied + list(COLUMNS), lineterminator='\n')
    writer.writeheader()
    for row in rows:
        writer.writerow({key: (repr(float(value)) if isinstance(value, float) else value)
                         for key, value in row.items()})


class ProgressBar:
    """A one-line text progress bar (``done/total``, elapsed time, estimate) on a stream."""

    def __init__(self, stream=None, width=30, label='impacts'):
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.label = label
        self.start = time.perf_counter()

    def __call__(self, done, total):
        """Redraw the bar; end the line when ``done == total``."""
        elapsed = time.perf_counter() - self.start
        filled = int(self.width * done / total) if total else self.width
        eta = elapsed / done * (total - done) if done else math.nan
        eta_text = f', {eta:.0f} s left' if done and done < total else ''
        self.stream.write(f'\r[{"#" * filled}{"." * (self.width - filled)}] {done}/{total} '
                          f'{self.label}, {elapsed:.1f} s{eta_text}')
        if done >= total:
            self.stream.write('\n')
        self.stream.flush()
