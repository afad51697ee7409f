"""The 12-impact grid of ``docs/validation.md``: which cases a method resolves.

The grid (``docs/validation.md``, "Solver: dry modes, self-similar start, hydrodynamics"):
eps 5, 8, 11 deg x U 15, 30 m/s x V 3, 9 m/s, the paper's steel plate otherwise, M = 10,
ventilated. The doc's test of a case is its quadrature check: the run with the adaptive
Chebyshev rule and the run with 64 fixed nodes (everything else equal) must end with the
same stop reason and the same number of regime switches; their peak force and peak stress
are compared too (the doc discusses the cases whose loads differ). The peaks are those
between the samples (``Solution.peak_stress``, ``Solution.peak_force``), as the summaries and
sweep rows report them. Here, per case:

* ``agree``: the doc's criterion (same stop reason, same switch count);
* ``physical``: the stop is not ``numerical_failure`` (two runs that fail alike agree without
  giving an answer);
* ``loads_agree``: peak stress, and peak force unless the stop is ``free_surface_contact``,
  within ``LOAD_TOLERANCE`` = 5e-4 (the 0.05 % accuracy goal of issue 21: if the quadrature
  alone moves a peak by more, that peak is not known to the goal). At a
  ``free_surface_contact`` stop the force diverges (a Wagner turning point) and its peak is
  the value extrapolated to the stop, not a converged load. The peak force compared is the
  peak away from the samples at rear folds (``checks.fold_samples``: the rear analogue of
  that turning point, where the force diverges too, ``docs/rear_fold.md``; the value the
  solution's warning and the sweep rows give, ``Solution.peak_force(folds=False)``);
  ``peak_force`` keeps the peak of all samples;
* ``resolved``: all three;
* ``episodes_agree``: the two runs' regime sequences are the same once the episodes shorter
  than ``EPISODE_STEPS`` nominal steps are dropped (``regimes_at_step``), and
  ``resolved_at_step`` is ``resolved`` with that instead of the equal switch counts. A
  phase that lasts less than two steps is one whose existence the step cannot resolve: it
  begins and ends within the stages of one or two steps, where the sign of a residual at a
  stage decides it (``docs/validation.md``, the grid under round-off);
* ``step_agree`` (only with ``half_step``): the adaptive run at half the nominal step ends
  with the same stop reason and switch count: the doc's criterion applied to the step
  instead of the quadrature (issue 21 asks for the converged run's regime sequence).

``ladder = n`` (``bench --grid --ladder n``) runs the adaptive case at 1/2, 1/4 ... 1/2^n of
its step instead (the first is the half step), to ask what the converged run is:

* ``settled``: the two finest rungs end with the same stop reason and switch count (the
  regime sequence has stopped moving with the step, as far as the ladder shows);
* ``matches_finest``: the nominal run ends as the finest rung does (stop and switches);
* ``stress_vs_finest``: the nominal run's peak stress against the finest rung's (the peak
  force diverges at a ``free_surface_contact`` stop and is a fold spike in some rear phases,
  ``docs/rear_fold.md``, so the stress is the load compared).

``run_perturbed(overrides, n)`` (``bench --grid --perturb n``) runs the grid again ``n``
times with the vertical speed scaled by ``1 + r``, ``r`` = +-1e-15 ... +-1e-10
(``PERTURBATIONS``): inputs that differ in their last bits. A verdict that is a property of
the method holds in every perturbed grid; ``perturbed_table`` counts the resolved cases of
each, how often each case is not resolved and each case's largest change of the peak stress
(``docs/validation.md``).

``run_grid(overrides)`` runs the grid with settings overrides (the method under test, e.g. a
future ``solver.integrator``; field names or ``solver.NAME``), the adaptive run as given, its
companion with ``chebyshev_nodes = 64`` and (``half_step``) the adaptive run at half the
step. Nothing here prints.
"""

import collections
from dataclasses import dataclass
import itertools

from plate_impact_ros.perf.convergence import (ladder_settings, normalise_overrides,
                                               relative_error)
from plate_impact_ros.perf.markdown import fmt as _fmt, table, yes_no
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.checks import fold_samples, nominal_step, peak_force_away

ANGLES_DEG = (5.0, 8.0, 11.0)
HORIZONTAL_SPEEDS = (15.0, 30.0)
VERTICAL_SPEEDS = (3.0, 9.0)
GRID_SETTINGS = {'modes': 10, 'ventilation': True}
FIXED_NODES = 64
LOAD_TOLERANCE = 5e-4
#: a regime phase shorter than this many nominal steps is below the step's resolution
EPISODE_STEPS = 2
#: relative slack of that comparison: a phase of exactly two steps, whose length is the
#: difference of two switch times, comes out up to a few ulps short and is kept
EPISODE_SLACK = 1e-9
#: relative changes of the vertical speed of the perturbed grids (``run_perturbed``)
PERTURBATIONS = tuple(sign * size for size in (1e-15, 2e-15, 5e-15, 1e-14, 1e-13, 1e-12,
                                               1e-11, 1e-10) for sign in (1.0, -1.0))


def grid_cases():
    """Return the 12 ``(eps deg, U, V)`` of the grid, in the doc's order."""
    return list(itertools.product(ANGLES_DEG, HORIZONTAL_SPEEDS, VERTICAL_SPEEDS))


@dataclass
class GridCase:
    """One impact of the grid: both runs' outcomes and the verdict."""

    angle_deg: float
    horizontal_speed: float
    vertical_speed: float
    stop: tuple            # (adaptive, 64 nodes) stop reasons
    stop_time: tuple
    switches: tuple        # switch counts
    peak_force: tuple      # N/m
    peak_stress: tuple     # Pa
    steps: tuple
    peak_force_away: tuple = None   # N/m, away from rear folds (peak_force(folds=False))
    fold_count: tuple = (0, 0)      # samples at rear folds (checks.fold_samples)
    half_step: tuple = None   # (stop reason, switch count) of the adaptive run at h/2
    ladder: tuple = None      # ((stop reason, switch count, peak stress Pa), ...) at h/2^k
    phases: tuple = None      # (adaptive, 64 nodes) ``regime_phases``
    step: float = None        # the nominal step (``checks.nominal_step``)

    @property
    def agree(self):
        """The doc's criterion: same stop reason and switch count with both quadratures."""
        return self.stop[0] == self.stop[1] and self.switches[0] == self.switches[1]

    @property
    def episodes_agree(self):
        """The regime sequences agree but for phases shorter than ``EPISODE_STEPS`` steps."""
        if self.phases is None:
            return None
        shortest = EPISODE_STEPS * self.step
        return (self.stop[0] == self.stop[1] and regimes_at_step(self.phases[0], shortest)
                == regimes_at_step(self.phases[1], shortest))

    @property
    def resolved_at_step(self):
        """``episodes_agree``, ``physical`` and ``loads_agree`` (``None``: no phases)."""
        if self.phases is None:
            return None
        return bool(self.episodes_agree and self.physical and self.loads_agree)

    @property
    def physical(self):
        """Neither run ended in ``numerical_failure``."""
        return 'numerical_failure' not in self.stop

    @property
    def loads_agree(self):
        """Peak stress (and peak force, but at a free-surface contact) within tolerance."""
        deviations = [self.stress_deviation]
        if self.stop[0] != 'free_surface_contact':
            deviations.append(self.force_deviation)
        return all(abs(x) <= LOAD_TOLERANCE for x in deviations)

    @property
    def resolved(self):
        """``agree``, ``physical`` and ``loads_agree``."""
        return self.agree and self.physical and self.loads_agree

    @property
    def step_agree(self):
        """Same stop reason and switch count at half the step (``None``: not run)."""
        if self.half_step is None:
            return None
        return self.half_step == (self.stop[0], self.switches[0])

    @property
    def settled(self):
        """The two finest rungs end alike (``None``: fewer than two rungs)."""
        if not self.ladder or len(self.ladder) < 2:
            return None
        return self.ladder[-1][:2] == self.ladder[-2][:2]

    @property
    def matches_finest(self):
        """The nominal adaptive run ends as the finest rung does (``None``: no ladder)."""
        if not self.ladder:
            return None
        return (self.stop[0], self.switches[0]) == self.ladder[-1][:2]

    @property
    def stress_vs_finest(self):
        """Relative deviation of the nominal run's peak stress from the finest rung's."""
        if not self.ladder:
            return None
        return relative_error(self.peak_stress[0], self.ladder[-1][2])

    @property
    def force_deviation(self):
        """Relative deviation of the peak force away from rear folds, 64 nodes to adaptive."""
        force = self.peak_force if self.peak_force_away is None else self.peak_force_away
        return relative_error(force[1], force[0])

    @property
    def stress_deviation(self):
        """Relative deviation of the peak stress, 64 nodes against adaptive."""
        return relative_error(self.peak_stress[1], self.peak_stress[0])


def regime_phases(solution):
    """Return ``((regime, t_start, t_end), ...)`` of a solution from its switches."""
    phases = []
    regime, start = 'trailing_edge', float(solution.t[0])
    for switch in solution.switches:
        phases.append((regime, start, float(switch['t'])))
        regime, start = switch['to'], float(switch['t'])
    phases.append((regime, start, float(solution.stop_time)))
    return tuple(phases)


def regimes_at_step(phases, shortest):
    """Return the sequence of regimes of the phases lasting at least ``shortest``.

    The shorter phases are dropped and equal neighbours merged: the regime sequence at the
    resolution of the step. A phase within ``EPISODE_SLACK`` of ``shortest`` is kept.
    """
    out = []
    for regime, start, end in phases:
        if end - start >= shortest * (1.0 - EPISODE_SLACK) and (not out or out[-1] != regime):
            out.append(regime)
    return tuple(out)


def run_case(angle_deg, horizontal_speed, vertical_speed, overrides=None, half_step=False,
             ladder=0, speed_scale=1.0):
    """Run one impact of the grid with both quadratures; return its ``GridCase``.

    ``half_step``: also the adaptive run at half the nominal step (a fixed ``dt``);
    ``ladder = n``: the adaptive run at 1/2 ... 1/2^n of it (the first is the half step);
    ``speed_scale``: the vertical speed solved is ``vertical_speed * speed_scale`` (the case
    keeps the nominal value).
    """
    problem = ImpactProblem(angle_deg=angle_deg, horizontal_speed=horizontal_speed,
                            vertical_speed=vertical_speed * speed_scale)
    base = dict(GRID_SETTINGS, **normalise_overrides(overrides))
    settings = SolverSettings(**base)
    solutions = [solve(problem, settings),
                 solve(problem, SolverSettings(**dict(base, chebyshev_nodes=FIXED_NODES)))]
    half = rungs = None
    count = max(ladder, 1 if half_step else 0)
    if count:
        rungs = []
        for _level, _step, values in ladder_settings(problem, base, count, start=1):
            finer = solve(problem, SolverSettings(**values))
            rungs.append((finer.stop_reason, len(finer.switches),
                          finer.peak_stress()[0]))
        half = rungs[0][:2]
        rungs = tuple(rungs) if ladder else None

    def pair(get):
        return tuple(get(s) for s in solutions)
    return GridCase(angle_deg, horizontal_speed, vertical_speed,
                    stop=pair(lambda s: s.stop_reason), stop_time=pair(lambda s: s.stop_time),
                    switches=pair(lambda s: len(s.switches)),
                    peak_force=pair(lambda s: s.peak_force()[0]),
                    peak_force_away=pair(peak_force_away),
                    fold_count=pair(lambda s: int(fold_samples(s).sum())),
                    peak_stress=pair(lambda s: s.peak_stress()[0]),
                    steps=pair(lambda s: s.steps), half_step=half, ladder=rungs,
                    phases=pair(regime_phases), step=nominal_step(problem, settings))


def run_grid(overrides=None, progress=None, half_step=True, ladder=0):
    """Run the 12 impacts; return the list of ``GridCase`` (``progress`` gets each)."""
    out = []
    for case in grid_cases():
        item = run_case(*case, overrides=overrides, half_step=half_step, ladder=ladder)
        out.append(item)
        if progress is not None:
            progress(item)
    return out


@dataclass
class PerturbedGrids:
    """The grid and its runs with perturbed inputs (``run_perturbed``)."""

    base: list             # GridCase of each case, unperturbed
    grids: list            # (r, [GridCase]) of each perturbation, the cases in base's order

    def resolved_counts(self, verdict='resolved'):
        """Return the number of cases of each perturbed grid with ``verdict`` true."""
        return [sum(bool(getattr(c, verdict)) for c in cases) for _r, cases in self.grids]

    def failures(self, verdict='resolved'):
        """Return ``Counter({(eps, U, V): grids in which the case's verdict is false})``."""
        return collections.Counter(_key(c) for _r, cases in self.grids for c in cases
                                   if not getattr(c, verdict))

    def stress_changes(self):
        """Return ``{(eps, U, V): largest relative change of a peak stress}`` (both runs)."""
        out = {_key(c): 0.0 for c in self.base}
        for _r, cases in self.grids:
            for base, case in zip(self.base, cases):
                for k in (0, 1):
                    change = abs(relative_error(case.peak_stress[k], base.peak_stress[k]))
                    out[_key(base)] = max(out[_key(base)], change)
        return out


def _key(case):
    return (case.angle_deg, case.horizontal_speed, case.vertical_speed)


def run_perturbed(overrides=None, count=len(PERTURBATIONS), progress=None, cases=None,
                  perturbations=PERTURBATIONS, base=None):
    """Run the grid (or ``cases``) once as given and ``count`` times with perturbed inputs.

    The ``count`` first of ``perturbations`` scale each case's vertical speed by ``1 + r``
    (``run_case``'s ``speed_scale``); ``base``: the unperturbed cases if run already (their
    half step and ladder are not compared). ``progress`` gets ``(r, cases)``
    after each grid. Returns ``PerturbedGrids``.
    """
    cases = grid_cases() if cases is None else list(cases)
    if base is None:
        base = [run_case(*case, overrides=overrides) for case in cases]
    grids = []
    for r in perturbations[:count]:
        run = [run_case(*case, overrides=overrides, speed_scale=1.0 + r) for case in cases]
        grids.append((r, run))
        if progress is not None:
            progress(r, run)
    return PerturbedGrids(base, grids)


def perturbed_table(result):
    """Markdown summary of ``PerturbedGrids``: the verdicts' spread under round-off."""
    count = len(result.base)
    resolved = result.resolved_counts()
    at_step = result.resolved_counts('resolved_at_step')
    failures = result.failures()
    failures_at_step = result.failures('resolved_at_step')
    changes = result.stress_changes()
    header = ['eps deg', 'U m/s', 'V m/s', 'resolved unperturbed', 'grids not resolved',
              'resolved at the step unperturbed', 'grids not resolved at the step',
              'largest change of the peak stress']
    grids = len(resolved)
    rows = [[f'{c.angle_deg:g}', f'{c.horizontal_speed:g}', f'{c.vertical_speed:g}',
             yes_no(c.resolved), f'{failures.get(_key(c), 0)} of {grids}',
             yes_no(c.resolved_at_step), f'{failures_at_step.get(_key(c), 0)} of {grids}',
             _fmt(changes[_key(c)], '.1e')] for c in result.base]

    def summary(name, counts, verdict):
        return (f'{name} ' + ', '.join(str(n) for n in counts) + f' of {count}; all {count} '
                f'in {sum(n == count for n in counts)} of {grids} perturbed grids '
                f'(unperturbed: {sum(bool(getattr(c, verdict)) for c in result.base)} of {count})')
    return '\n'.join([
        table(header, rows), '',
        'the vertical speed scaled by 1 + r, r = '
        + ', '.join(f'{r:g}' for r, _cases in result.grids) + ': '
        + summary('resolved', resolved, 'resolved') + '; '
        + summary(f'resolved at the step (phases shorter than {EPISODE_STEPS} steps dropped)',
                  at_step, 'resolved_at_step')])


def grid_table(cases):
    """Markdown table of the grid: both runs' stops and switches, deviations, verdicts."""
    header = ['eps deg', 'U m/s', 'V m/s', 'stop (adaptive / 64 nodes)', 'stop time',
              'switches', 'peak force kN/m', 'away from folds (fold samples)', 'rel. dev.',
              'peak stress MPa', 'rel. dev.',
              'agree', 'physical', 'loads agree', 'resolved', 'resolved at the step',
              'half step (stop, switches)']
    rows = []
    for c in cases:
        stop = c.stop[0] if c.stop[0] == c.stop[1] else f'{c.stop[0]} / {c.stop[1]}'
        rows.append([f'{c.angle_deg:g}', f'{c.horizontal_speed:g}', f'{c.vertical_speed:g}',
                     stop, f'{c.stop_time[0]:.4f} / {c.stop_time[1]:.4f}',
                     f'{c.switches[0]} / {c.switches[1]}',
                     _fmt(c.peak_force[0] / 1e3, '.1f'),
                     '-' if c.peak_force_away is None else
                     f'{_fmt(c.peak_force_away[0] / 1e3, ".1f")} ({c.fold_count[0]} / '
                     f'{c.fold_count[1]})', _fmt(c.force_deviation, '.1e'),
                     _fmt(c.peak_stress[0] / 1e6, '.2f'), _fmt(c.stress_deviation, '.1e'),
                     yes_no(c.agree), yes_no(c.physical), yes_no(c.loads_agree),
                     yes_no(c.resolved), yes_no(c.resolved_at_step),
                     '-' if c.half_step is None else
                     f'{yes_no(c.step_agree)} ({c.half_step[0]}, {c.half_step[1]})'])
    lines = [table(header, rows)]
    count = len(cases)
    lines.append('')
    lines.append(f'resolved {sum(c.resolved for c in cases)} of {count}; the doc\'s criterion '
                 f'(same stop and switch count with both quadratures) '
                 f'{sum(c.agree for c in cases)} of {count}; resolved at the step (the '
                 f'sequences without their phases shorter than {EPISODE_STEPS} steps) '
                 f'{sum(bool(c.resolved_at_step) for c in cases)} of {count}')
    if all(c.half_step is not None for c in cases):
        lines.append(f'resolved and the same stop and switch count at half the step: '
                     f'{sum(c.resolved and c.step_agree for c in cases)} of {count}')
    if all(c.ladder for c in cases):
        lines += ['', ladder_table(cases)]
    return '\n'.join(lines)


def ladder_table(cases):
    """Markdown table of the step ladder: each rung's stop and switches, the verdicts."""
    rungs = len(cases[0].ladder)
    header = (['eps deg', 'U m/s', 'V m/s', 'nominal (stop, switches)']
              + [f'h/{2 ** k}' for k in range(1, rungs + 1)]
              + ['settled', 'nominal = finest', 'peak stress vs finest'])
    rows = []
    for c in cases:
        rows.append([f'{c.angle_deg:g}', f'{c.horizontal_speed:g}', f'{c.vertical_speed:g}',
                     f'{c.stop[0]}, {c.switches[0]}']
                    + [r[1] if r[0] == c.stop[0] else f'{r[0]}, {r[1]}' for r in c.ladder]
                    + [yes_no(c.settled), yes_no(c.matches_finest),
                       _fmt(c.stress_vs_finest, '.1e')])
    count = len(cases)
    settled = [c for c in cases if c.settled]
    close = sum(abs(c.stress_vs_finest) <= LOAD_TOLERANCE for c in cases)
    return '\n'.join([
        table(header, rows), '',
        f'regime sequence settled (the two finest rungs alike) in {len(settled)} of {count}; '
        f'the nominal run ends as the finest in {sum(c.matches_finest for c in cases)} of '
        f'{count} ({sum(c.matches_finest for c in settled)} of the settled); nominal peak '
        f'stress within {LOAD_TOLERANCE:g} of the finest rung\'s in {close} of {count}'])
