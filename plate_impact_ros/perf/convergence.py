"""Convergence in the time step: observed order, Richardson reference, error of each run.

The measuring instrument of issue 21 ("solver generation 2"): for one problem and one set of
settings overrides (the method under test), solve at a ladder of steps ``h_k = h_0 / r^k``
(``h_0`` the nominal step of the base settings, ``r`` = ``ratio``, by default 2), collect
the key outputs and compare them with a reference extrapolated from the finest runs.

The ladder uses the fixed step setting ``dt = h_k`` (``SolverSettings.dt``): level 0 is then
the base settings' own run (the fixed step equal to the automatic one gives the same step
grid, so ``dt = min(dt_max, T_(M-1)/steps_per_period) / r^k`` is ``steps_per_period x r^k``
with ``dt_max / r^k``), and the ladder is not bounded by the range of ``steps_per_period``
([10, 1000]). ``max_steps`` is raised with the refinement (it is a safety limit only).

Quantities (``QUANTITIES``), each a float, NaN where a run does not have it:

* ``force_03``: the nondimensional force at t = 0.3 (``t_force``), a sample landed there by
  ``solve(..., pressure_times=(0.3,))``, not interpolated;
* ``peak_stress``: the peak of ``sigma_max`` [Pa] by the vertex of the parabola through the
  largest sample and its two neighbours (``peak_estimate``): the sampled maximum has its
  own O(h^2) error from where the samples fall, which this removes to leading order;
* ``peak_stress_sampled``: the largest sample of ``sigma_max`` (``Solution.peak``);
* ``peak_stress_dense``: the peak between the samples too (``Solution.peak_stress``: the
  quintic Hermite interpolant of ``a, a', a''``), for steps too long for the parabola;
* ``t0``: the lasting separation time ``t0_separation`` (NaN without ventilation);
* ``stop_time``: the physical stop.

and per run the regime sequence (the ``(from, to)`` pairs of ``switches``), its agreement with
the finest run's, the steps, the evaluations and the wall time.

Order and reference (``richardson_table``): from each triple of consecutive levels the
observed order ``p = log(|q_k - q_(k+1)| / |q_(k+1) - q_(k+2)|) / log r`` (NaN where the
differences change sign or vanish: no asymptotic range); from each consecutive pair the
Richardson extrapolation with the method's formal order ``order``
``q_(k+1) + (q_(k+1) - q_k) / (r^order - 1)``. The reference is the extrapolation from the
two finest runs, its uncertainty the absolute difference between the two finest
extrapolations (an estimate of the neglected higher-order term, valid in the asymptotic
range: the observed orders say whether the ladder is in it). Where the ladder is not in an
asymptotic range (orders NaN or scattered, e.g. a chaotic regime sequence) the ``spread`` of
the three finest runs (max - min) is the honest bound of what is known. The relative error
of a run is ``(q - q_ref) / |q_ref|``.

The method is selected by the settings overrides only (``normalise_overrides``: field names
of ``SolverSettings`` or their parameter names ``solver.NAME``), so a future setting such as
``solver.integrator`` plugs in without a change here. Another method's runs can be measured
against this reference with ``ConvergenceResult.errors_against``.

Nothing here prints; ``progress`` (optional) receives each finished run.
"""

from dataclasses import dataclass, field, fields
import math
import time

import numpy as np

from plate_impact_ros.perf.markdown import fmt as _fmt, table as _table, yes_no
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.checks import nominal_step
from plate_impact_ros.solver.nondim import SETTINGS_NAMES

QUANTITIES = ('force_03', 'peak_stress', 'peak_stress_sampled', 'peak_stress_dense', 't0',
              'stop_time')
LABELS = {'force_03': 'F(0.3)', 'peak_stress': 'peak sigma_max Pa (parabola)',
          'peak_stress_sampled': 'peak sigma_max Pa (sampled)',
          'peak_stress_dense': 'peak sigma_max Pa (between samples)', 't0': 't0',
          'stop_time': 'stop'}
T_FORCE = 0.3
#: the order of each integrator for the extrapolation: etd4's 3, its global order uniform in
#: the step (docs/integrator2.md section 3; 4 only where omega h << 1)
ORDERS = {'etd4': 3.0}
LANDED_TOLERANCE = 1e-12  # a landed sample is at t_force to round-off


def normalise_overrides(overrides):
    """Return ``{SolverSettings field: value}`` from field names or ``solver.NAME`` names.

    Raises ``ValueError`` for a name that is not a field of ``SolverSettings`` (a setting the
    solver does not have must not be ignored silently: the run would measure another method).
    """
    names = {f.name for f in fields(SolverSettings)}
    by_parameter = {parameter: name for name, parameter in SETTINGS_NAMES.items()}
    out = {}
    for key, value in dict(overrides or {}).items():
        name = by_parameter.get(key, key[len('solver.'):] if key.startswith('solver.') else key)
        if name not in names:
            raise ValueError(f'{key!r} is not a solver setting (SolverSettings has: '
                             f'{", ".join(sorted(names))})')
        out[name] = value
    return out


def peak_estimate(t, values):
    """Return ``(peak, t_peak)`` of ``|values|``: the vertex of the parabola through the max.

    The parabola through the largest sample and its neighbours (non-uniform spacing allowed);
    the sampled maximum where the largest sample is at an end or the three samples are not
    concave around it.
    """
    t = np.asarray(t, dtype=float)
    y = np.abs(np.asarray(values, dtype=float))
    if y.size == 0:
        return math.nan, math.nan
    i = int(np.argmax(y))
    if i == 0 or i == y.size - 1:
        return float(y[i]), float(t[i])
    t0, t1, t2 = t[i - 1:i + 2]
    y0, y1, y2 = y[i - 1:i + 2]
    # Newton form on t1, t0, t2 with s = t - t1: y = y1 + b s + a s^2
    d01 = (y1 - y0) / (t1 - t0)
    d12 = (y2 - y1) / (t2 - t1)
    a = (d12 - d01) / (t2 - t0)
    if not a < 0.0:
        return float(y1), float(t1)
    b = d01 + a * (t1 - t0)  # slope at t1
    s = -b / (2.0 * a)
    if not (t0 - t1) <= s <= (t2 - t1):
        return float(y1), float(t1)
    return float(y1 + b * s + a * s * s), float(t1 + s)


def observed_order(coarse, middle, fine, ratio=2.0):
    """Return the order ``log(|q_c - q_m| / |q_m - q_f|) / log(ratio)`` of one triple.

    NaN where the two differences have opposite signs or one vanishes (no monotone
    asymptotic convergence to measure) or a value is not finite.
    """
    first, second = coarse - middle, middle - fine
    if not (math.isfinite(first) and math.isfinite(second)) or first * second <= 0.0:
        return math.nan
    return math.log(first / second) / math.log(ratio)


def richardson(coarse, fine, ratio=2.0, order=2.0):
    """Return the Richardson extrapolation ``q_f + (q_f - q_c) / (ratio^order - 1)``."""
    return fine + (fine - coarse) / (ratio ** order - 1.0)


def richardson_table(values, ratio=2.0, order=2.0):
    """Return ``(orders, extrapolations, reference, uncertainty)`` of a ladder of values.

    ``values[k]`` at step ``h_0 / ratio^k``. ``orders[k]`` from levels k, k+1, k+2;
    ``extrapolations[k]`` from levels k, k+1; the reference is the last extrapolation (NaN
    with fewer than 2 levels) and its uncertainty the absolute difference of the last two
    (NaN with fewer than 3 levels).
    """
    q = [float(v) for v in values]
    orders = [observed_order(q[k], q[k + 1], q[k + 2], ratio) for k in range(len(q) - 2)]
    extrapolations = [richardson(q[k], q[k + 1], ratio, order) for k in range(len(q) - 1)]
    reference = extrapolations[-1] if extrapolations else math.nan
    uncertainty = (abs(extrapolations[-1] - extrapolations[-2])
                   if len(extrapolations) >= 2 else math.nan)
    return orders, extrapolations, reference, uncertainty


def relative_error(value, reference):
    """Return ``(value - reference) / |reference|`` (NaN where undefined)."""
    if not (math.isfinite(value) and math.isfinite(reference)) or reference == 0.0:
        return math.nan
    return (value - reference) / abs(reference)


@dataclass
class Run:
    """One solve of the ladder: its step, cost and quantities."""

    level: int
    step: float
    settings: dict
    steps: int
    evaluations: int
    wall: float
    values: dict
    stop_reason: str
    sequence: tuple
    switch_times: tuple
    message: str = ''


def measure(solution, t_force=T_FORCE):
    """Return the ``QUANTITIES`` of one solution (see the module docstring)."""
    t = np.asarray(solution.t)
    landed = np.flatnonzero(np.abs(t - t_force) <= LANDED_TOLERANCE)
    force = float(solution.force[landed[0]]) if landed.size else math.nan
    sampled = solution.peak('sigma_max')[0]
    fitted = peak_estimate(t, solution.sigma_max)[0]
    t0 = getattr(solution, 't0_separation', math.nan)
    t0 = float(t0) if t0 is not None else math.nan
    return {'force_03': force, 'peak_stress': fitted, 'peak_stress_sampled': float(sampled),
            'peak_stress_dense': solution.peak_stress()[0], 't0': t0,
            'stop_time': float(solution.stop_time)}


def ladder_settings(problem, overrides, levels, ratio=2.0, start=0):
    """Return ``[(level, step, settings dict)]``: fixed steps ``h_0 / ratio^k``.

    ``h_0`` is the nominal step of ``SolverSettings(**overrides)`` for ``problem``, fixed
    (``dt``) at every level and refined by ``SolverSettings.step_refinement``: ``max_steps``
    grows with the refinement so that no level is refused by it, and the contact's sweep
    bound (``contact_sweep``, a step bound too) shrinks with it.
    """
    base = normalise_overrides(overrides)
    h0 = nominal_step(problem, SolverSettings(**base))
    fixed = SolverSettings(**dict(base, dt=h0))
    out = []
    for level in range(start, start + levels):
        values = dict(base, dt=h0)
        values.update(fixed.step_refinement(ratio ** level))
        out.append((level, values['dt'], values))
    return out


@dataclass
class ConvergenceResult:
    """The ladder, the observed orders, the reference and each run's relative error.

    ``orders[name][k]``: order from levels k, k+1, k+2; ``extrapolations[name][k]``: from
    levels k, k+1; ``reference[name]``, ``uncertainty[name]`` (absolute),
    ``spread[name]``: max - min of the three finest runs;
    ``errors[name][k]``: relative error of run k against the reference;
    ``same_sequence[k]``: run k has the finest run's regime sequence;
    ``switch_deviation[k]``: largest |switch time - finest run's| where the sequences agree.
    """

    problem: object
    overrides: dict
    ratio: float
    order: float
    t_force: float
    runs: list
    orders: dict = field(default_factory=dict)
    extrapolations: dict = field(default_factory=dict)
    reference: dict = field(default_factory=dict)
    uncertainty: dict = field(default_factory=dict)
    spread: dict = field(default_factory=dict)
    errors: dict = field(default_factory=dict)
    same_sequence: list = field(default_factory=list)
    switch_deviation: list = field(default_factory=list)

    def values(self, name):
        """Return the ladder of one quantity (one value per run)."""
        return [run.values[name] for run in self.runs]

    def relative_uncertainty(self, name):
        """Return the reference's uncertainty relative to |reference|."""
        ref = self.reference[name]
        if not math.isfinite(ref) or ref == 0.0:
            return math.nan
        return self.uncertainty[name] / abs(ref)

    def errors_against(self, reference):
        """Return ``{name: [relative error of each run]}`` against another reference dict.

        For the runs of another method measured against a common reference (issue 21).
        """
        return {name: [relative_error(run.values[name], reference.get(name, math.nan))
                       for run in self.runs] for name in QUANTITIES}

    def run_at(self, level):
        """Return the run of a ladder level (``None`` if the ladder does not have it)."""
        for run in self.runs:
            if run.level == level:
                return run
        return None


def analyse(result):
    """Fill the orders, extrapolations, reference, errors and sequences of a result."""
    for name in QUANTITIES:
        orders, extrapolations, ref, unc = richardson_table(result.values(name), result.ratio,
                                                            result.order)
        result.orders[name] = orders
        result.extrapolations[name] = extrapolations
        result.reference[name] = ref
        result.uncertainty[name] = unc
        finest = [v for v in result.values(name)[-3:] if math.isfinite(v)]
        result.spread[name] = max(finest) - min(finest) if len(finest) == 3 else math.nan
        result.errors[name] = [relative_error(v, ref) for v in result.values(name)]
    finest = result.runs[-1] if result.runs else None
    result.same_sequence = [run.sequence == finest.sequence for run in result.runs]
    result.switch_deviation = [
        max((abs(a - b) for a, b in zip(run.switch_times, finest.switch_times)), default=0.0)
        if same else math.nan for run, same in zip(result.runs, result.same_sequence)]
    return result


def solve_run(problem, level, step, values, t_force=T_FORCE):
    """Solve one ladder level; return its ``Run``."""
    settings = SolverSettings(**values)
    clock = time.perf_counter()
    solution = solve(problem, settings, pressure_times=(t_force,))
    wall = time.perf_counter() - clock
    switches = list(getattr(solution, 'switches', []) or [])
    return Run(level=level, step=step, settings=dict(values), steps=int(solution.steps),
               evaluations=int(getattr(solution, 'evaluations', 0) or 0), wall=wall,
               values=measure(solution, t_force), stop_reason=solution.stop_reason,
               sequence=tuple((s['from'], s['to']) for s in switches),
               switch_times=tuple(float(s['t']) for s in switches),
               message=solution.message)


def run_convergence(problem=None, overrides=None, levels=5, ratio=2.0, order=None, start=0,
                    t_force=T_FORCE, progress=None, ladder=ladder_settings):
    """Solve a ladder of steps and return its ``ConvergenceResult``.

    The wall time of the first run includes the kernels' compilation or cache load unless
    ``solver.kernel.warm_up()`` was called before (the CLI does).

    Parameters
    ----------
    problem : ImpactProblem, optional
        The impact (default: the paper's steel plate, ``ImpactProblem()``).
    overrides : dict, optional
        ``SolverSettings`` overrides, field names or ``solver.NAME``: the case (``modes``,
        ``ventilation``) and the method; the step is set by the ladder.
    levels : int
        Number of runs (>= 3 for an order, >= 3 for an uncertainty of the reference).
    ratio : float
        Step ratio between consecutive levels (> 1).
    order : float, optional
        Order of the method, used by the Richardson extrapolation (default: ``ORDERS`` of
        the settings' integrator).
    start : int
        First level (0: the base settings' own step).
    t_force : float
        Time of the force sample (landed).
    progress : callable, optional
        Called with each ``Run`` when it is done.
    ladder : callable
        ``ladder(problem, overrides, levels, ratio, start)`` returns ``[(level, step,
        settings dict)]``; default ``ladder_settings`` (fixed steps h_0 / ratio^k). Another
        ladder (e.g. the tolerance of an error-controlled integrator divided by
        ``ratio^order`` per level) keeps the analysis, which assumes the error falls by
        ``ratio^order`` from one level to the next.
    """
    if levels < 2:
        raise ValueError(f'levels = {levels}: at least 2 are needed for an extrapolation')
    if not ratio > 1.0:
        raise ValueError(f'ratio = {ratio}: must be > 1')
    problem = problem or ImpactProblem()
    if order is None:
        order = ORDERS[SolverSettings(**normalise_overrides(overrides)).integrator]
    runs = []
    for level, step, values in ladder(problem, overrides, levels, ratio, start):
        run = solve_run(problem, level, step, values, t_force)
        runs.append(run)
        if progress is not None:
            progress(run)
    result = ConvergenceResult(problem=problem, overrides=dict(overrides or {}), ratio=ratio,
                               order=order, t_force=t_force, runs=runs)
    return analyse(result)


def error_indicator(result, name):
    """Return the absolute error indicator of a reference.

    Its ``uncertainty`` where the finest observed order is within a factor 2 of the formal
    order (an asymptotic range), else the ``spread`` of the three finest runs (the ladder
    does not extrapolate; the finest runs' scatter is what is known).
    """
    orders = result.orders[name]
    last = orders[-1] if orders else math.nan
    if math.isfinite(last) and result.order / 2.0 <= last <= 2.0 * result.order:
        return result.uncertainty[name]
    return result.spread[name]


def agreement(first, second):
    """Return ``{name: (relative difference, relative bound)}`` of two results' references.

    For "both methods converge to the same answer" (issue 21): the difference of the two
    references relative to the first's magnitude, and the bound it should stay within, the
    sum of their ``error_indicator`` relative to the same magnitude. NaN where a quantity
    is missing.
    """
    out = {}
    for name in QUANTITIES:
        a, b = first.reference[name], second.reference[name]
        scale = abs(a)
        if not (math.isfinite(a) and math.isfinite(b)) or scale == 0.0:
            out[name] = (math.nan, math.nan)
            continue
        bound = error_indicator(first, name) + error_indicator(second, name)
        out[name] = ((b - a) / scale, bound / scale)
    return out


def _value_spec(name, extra=0):
    """Format of a quantity's value (``extra`` more digits for the reference)."""
    return f'.{7 + extra}e' if name.startswith('peak') else f'.{8 + extra}f'


def runs_table(result, quantities=QUANTITIES):
    """Markdown table: one row per run, each quantity and its relative error."""
    header = ['level', 'dt', 'steps', 'evaluations', 'wall ms']
    for name in quantities:
        header += [LABELS[name], 'rel. err.']
    header += ['switches', 'same sequence', 'max switch dev.', 'stop reason']
    rows = []
    for k, run in enumerate(result.runs):
        row = [run.level, _fmt(run.step, '.4e'), run.steps, run.evaluations,
               _fmt(run.wall * 1e3, '.0f')]
        for name in quantities:
            row += [_fmt(run.values[name], _value_spec(name)),
                    _fmt(result.errors[name][k], '+.2e')]
        row += [len(run.sequence), yes_no(result.same_sequence[k]),
                _fmt(result.switch_deviation[k], '.1e'), run.stop_reason]
        rows.append(row)
    return _table(header, rows)


def reference_table(result, quantities=QUANTITIES):
    """Markdown table: observed orders, the reference and its uncertainty per quantity."""
    levels = [run.level for run in result.runs]
    triples = [f'{levels[k]}-{levels[k + 2]}' for k in range(len(levels) - 2)]
    header = ['quantity'] + [f'order {t}' for t in triples] + [
        f'reference (order {result.order:g})', 'uncertainty', 'rel. uncertainty',
        'rel. spread (finest 3)']
    rows = []
    for name in quantities:
        rows.append([LABELS[name]] + [_fmt(p, '.2f') for p in result.orders[name]] + [
            _fmt(result.reference[name], _value_spec(name, extra=1)),
            _fmt(result.uncertainty[name], '.1e'),
            _fmt(result.relative_uncertainty(name), '.1e'),
            _fmt(relative_error(result.reference[name] + result.spread[name],
                                result.reference[name]), '.1e')])
    return _table(header, rows)
