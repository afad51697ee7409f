"""The convergence instrument of issue 21 (``perf/convergence.py``, ``perf/impact_grid.py``).

Fast: the Richardson arithmetic on exact manufactured ladders, the parabola peak, the names of
the overrides, one short ladder through the solver and the command line. Slow
(``make test-slow``): etd4 on the paper's case at its default step and finer, against the
converged solution of ``docs/validation.md``.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from plate_impact_ros.perf import convergence, impact_grid
from plate_impact_ros.solver import checks, ImpactProblem, solve, SolverSettings

Q_STAR, C, D, H0 = 0.4679, -2.5e4, 3.0e7, 1.8e-4


def _manufactured(levels, c=C, d=D):
    """q(h) = q* + C h^2 + D h^3 at h = H0 / 2^k."""
    return [Q_STAR + c * h ** 2 + d * h ** 3 for h in (H0 / 2 ** k for k in range(levels))]


def test_richardson_is_exact_for_a_pure_second_order_error():
    orders, extrapolations, reference, uncertainty = convergence.richardson_table(
        _manufactured(5, d=0.0))
    assert orders == pytest.approx([2.0] * 3, abs=1e-9)
    assert extrapolations == pytest.approx([Q_STAR] * 4, rel=1e-13)
    assert reference == pytest.approx(Q_STAR, rel=1e-13) and uncertainty < 1e-13


def test_richardson_with_a_third_order_term():
    levels = 8
    orders, extrapolations, reference, uncertainty = convergence.richardson_table(
        _manufactured(levels))
    # (4 q(h/2) - q(h)) / 3 = q* - D h^3 / 6 exactly: the D term is what is left
    for k, q in enumerate(extrapolations):
        h = H0 / 2 ** k
        # (abs: the round-off of differences of q ~ 0.47)
        assert q - Q_STAR == pytest.approx(-D * h ** 3 / 6.0, rel=1e-6, abs=2e-15)
    # the observed order tends to 2: p - 2 ~ (D/C) h, so the deviation's ratio from one
    # triple to the next tends to 1/2 (measured 0.447, 0.475, 0.488, 0.494, 0.497)
    deviations = [p - 2.0 for p in orders]
    ratios = [fine / coarse for coarse, fine in zip(deviations, deviations[1:])]
    assert all(a < b < 0.5 for a, b in zip(ratios, ratios[1:]))
    assert ratios[-1] == pytest.approx(0.5, abs=0.005) and abs(deviations[-1]) < 0.01
    # the uncertainty (7/8 of the coarser extrapolation's error) bounds the true error
    assert abs(reference - Q_STAR) < uncertainty
    h = H0 / 2 ** (levels - 3)
    assert uncertainty == pytest.approx(7.0 / 8.0 * D * h ** 3 / 6.0, rel=1e-6, abs=2e-15)


def _result(values):
    runs = [convergence.Run(level=k, step=H0 / 2 ** k, settings={}, steps=0, evaluations=0,
                            wall=0.0, values={name: v for name in convergence.QUANTITIES},
                            stop_reason='t_end', sequence=(), switch_times=())
            for k, v in enumerate(values)]
    return convergence.analyse(convergence.ConvergenceResult(
        problem=None, overrides={}, ratio=2.0, order=2.0, t_force=0.3, runs=runs))


def test_two_methods_converging_to_the_same_answer_or_not():
    heun = _result(_manufactured(5))
    other = _result(_manufactured(5, c=3 * C, d=-D))           # same q*, other error terms
    # references 2.4e-7 apart (relative; the D h^3 / 6 left in each, of opposite signs),
    # within the sum of their uncertainties (1.7e-6)
    for difference, bound in convergence.agreement(heun, other).values():
        assert abs(difference) <= bound < 2e-6
    against = heun.errors_against(other.reference)['t0']
    assert against == pytest.approx(heun.errors['t0'], abs=5e-7)     # references 2.4e-7 apart
    shifted = _result([q + 1e-5 for q in _manufactured(5, c=3 * C, d=-D)])
    for difference, bound in convergence.agreement(heun, shifted).values():
        assert abs(difference) > bound
    # a ladder without an asymptotic range (differences changing sign): the spread counts
    scattered = _result([Q_STAR + x for x in (3e-4, -2e-6, 1e-6, -3e-6, 2e-6)])
    assert convergence.error_indicator(scattered, 't0') == pytest.approx(5e-6, rel=1e-9)
    assert convergence.error_indicator(heun, 't0') == heun.uncertainty['t0']


def test_observed_order_of_other_ratios_and_orders():
    ratio = 3.0
    values = [1.0 + 0.7 * (0.01 / ratio ** k) ** 4 for k in range(3)]
    assert convergence.observed_order(*values, ratio=ratio) == pytest.approx(4.0, abs=1e-6)
    reference = convergence.richardson(values[1], values[2], ratio, 4.0)
    assert reference == pytest.approx(1.0, abs=1e-14)
    # non-monotone differences (oscillation) and no change: no order
    assert math.isnan(convergence.observed_order(1.0, 1.1, 1.05))
    assert math.isnan(convergence.observed_order(1.0, 1.0, 1.0))
    assert math.isnan(convergence.observed_order(1.0, math.nan, 1.0))


def test_parabola_peak_on_a_non_uniform_grid():
    t = np.array([0.0, 0.1, 0.25, 0.33, 0.5])
    y = 3.0 - 7.0 * (t - 0.3) ** 2
    peak, t_peak = convergence.peak_estimate(t, -y)      # |values|
    assert peak == pytest.approx(3.0, abs=1e-12) and t_peak == pytest.approx(0.3, abs=1e-12)
    # the sampled maximum is off, so the test sees the fit used
    assert abs(np.max(y) - 3.0) > 1e-3
    # a maximum at an end: the sample itself
    assert convergence.peak_estimate(t, t) == (0.5, 0.5)


def test_overrides_by_field_or_parameter_name_and_unknown_names_refused():
    assert convergence.normalise_overrides(
        {'solver.modes': 3, 'ventilation': False, 'solver.max_steps': 10}) == {
        'modes': 3, 'ventilation': False, 'max_steps': 10}
    with pytest.raises(ValueError, match='not a solver setting'):
        convergence.normalise_overrides({'solver.stepper': 'rk3'})
    with pytest.raises(ValueError, match='not a solver setting'):
        impact_grid.run_case(8.0, 25.0, 6.0, {'stepper': 'x'})


def test_short_ladder_level_zero_is_the_default_run_and_steps_halve():
    overrides = {'modes': 3, 't_end': 0.32}
    problem = ImpactProblem()
    result = convergence.run_convergence(problem, overrides, levels=3)
    plain = solve(problem, SolverSettings(**overrides), pressure_times=(0.3,))
    first = result.runs[0]
    assert first.steps == plain.steps and first.step == plain.step_nominal
    assert first.values == convergence.measure(plain)
    assert [run.step / first.step for run in result.runs] == [1.0, 0.5, 0.25]
    # extrapolated with the default integrator's order (etd4: 3)
    assert result.order == convergence.ORDERS['etd4'] == 3.0
    # the force sample is landed at t = 0.3 in every run
    assert all(math.isfinite(run.values['force_03']) for run in result.runs)
    assert result.reference['force_03'] == convergence.richardson(
        result.runs[1].values['force_03'], result.runs[2].values['force_03'], order=3.0)
    assert len(result.orders['force_03']) == 1
    assert result.uncertainty['force_03'] == abs(result.extrapolations['force_03'][1]
                                                 - result.extrapolations['force_03'][0])
    errors = result.errors_against(result.reference)
    assert errors['force_03'] == result.errors['force_03']


def test_the_ladders_divide_the_contact_sweep_with_the_step():
    # the bound on the contact point's advance a step (solver.contact_sweep) is a step bound:
    # a ladder that halves the step halves it too, so that its finer rungs are the same method
    # at a finer step (convergence's fixed steps, bench's references, the report's twins)
    from plate_impact_ros.perf import bench
    from plate_impact_ros.report.cases import half_step, paper_cases
    rungs = convergence.ladder_settings(ImpactProblem(), {}, levels=3)
    assert [values['contact_sweep'] for _, _, values in rungs] == [0.5, 0.25, 0.125]
    assert [values['dt'] for _, _, values in rungs] == [8.8e-4, 4.4e-4, 2.2e-4]
    assert bench.reference_settings({'modes': 10}, 4.0).contact_sweep == 0.125
    case = paper_cases()[0]
    twin = half_step(case)
    assert twin.values()['solver.contact_sweep'] == case.values()['solver.contact_sweep'] / 2


@pytest.mark.parametrize('overrides', [{}, {'dt_max': 2e-3, 'dt_max_trailing_edge': 3e-3},
                                       {'modes': 6, 'steps_per_period': 80.0, 'dt_max': 0.01},
                                       {'dt': 5e-4}])
def test_a_step_refinement_divides_every_step_bound(overrides):
    # SolverSettings.step_refinement, the one refinement of the ladders, the references and
    # the twins: the nominal step, the step until the first switch and the contact point's
    # largest advance of the refined settings are the coarse ones over the factor (to
    # round-off: a division and a multiplication by 4 are exact in binary), whichever bound
    # sets the step (dt_max, T_2 / steps_per_period or a fixed dt)
    from dataclasses import replace
    problem = ImpactProblem()
    coarse = SolverSettings(**overrides)
    fine = replace(coarse, **coarse.step_refinement(4.0))
    step = checks.nominal_step(problem, coarse)
    assert checks.nominal_step(problem, fine) == step / 4.0
    assert (checks.trailing_edge_step(problem, fine, step / 4.0)
            == checks.trailing_edge_step(problem, coarse, step) / 4.0)
    assert checks.contact_advance(problem, fine) == checks.contact_advance(problem, coarse) / 4
    assert fine.max_steps == 4 * coarse.max_steps
    if coarse.dt > 0.0:      # the bounds a fixed step does not use keep their values
        assert (fine.dt_max, fine.steps_per_period) == (coarse.dt_max, coarse.steps_per_period)


def test_cli_convergence_table_and_bad_setting():
    base = [sys.executable, '-m', 'plate_impact_ros', 'bench', '--convergence', '--modes', '3',
            '--levels', '3', '--set', 'solver.t_end=0.32']
    done = subprocess.run(base, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert '## Convergence in the time step: M = 3, ventilated' in done.stdout
    rows = [line for line in done.stdout.splitlines() if line.startswith('| ')]
    assert len(rows) == 1 + 3 + 1 + len(convergence.QUANTITIES)   # headers, runs, quantities
    refused = subprocess.run(base + ['--set', 'solver.stepper=rk3'], capture_output=True,
                             text=True, timeout=60)
    assert refused.returncode == 2 and 'not a solver setting' in refused.stderr
    refused = subprocess.run(base + ['--set', 'solver.integrator=rk3'], capture_output=True,
                             text=True, timeout=60)
    assert refused.returncode == 2 and 'valid values are etd4' in refused.stderr
    grid = [sys.executable, '-m', 'plate_impact_ros', 'bench', '--grid', '--ladder', '7']
    refused = subprocess.run(grid, capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and '--ladder must be in [0, 6]' in refused.stderr
    refused = subprocess.run(grid[:-2] + ['--perturb', '17'], capture_output=True, text=True,
                             timeout=60)
    assert refused.returncode == 2 and '--perturb must be in [0, 16]' in refused.stderr


#: the converged solution of the paper's case (M = 10 ventilated): Heun's method extrapolated
#: from 1280 and 2560 steps per T_9, the method before etd4 (docs/validation.md, "Convergence
#: in time step"; known to 1.5e-8, 3e-10, 3.2e-7 and 7.8e-10 relative)
CONVERGED = {'force_03': 0.467901671, 'peak_stress': 120.572821e6, 't0': 0.16387652,
             'stop_time': 0.423886006}


@pytest.mark.slow
def test_etd4_is_within_the_goal_at_its_default_step_and_finer():
    # etd4 at its default step and at 1/2, 1/4, 1/8 of it against the converged solution:
    # each of F(0.3), the peak stress, t0 and the stop within issue 21's 0.05 % (measured at
    # the default step 6.5e-6, 1.6e-6, 7.5e-5, 4.6e-7, docs/integrator2.md); the default
    # run's regime sequence is the converged one (15 switches; the finer runs' are not
    # asserted: at 3.6e-4 an episode splits, docs/integrator2.md section 4)
    result = convergence.run_convergence(levels=4)
    errors = result.errors_against(CONVERGED)
    for name in CONVERGED:
        assert all(abs(error) < 5e-4 for error in errors[name]), (name, errors[name])
    assert len(result.runs[0].sequence) == 15
    # the errors of F(0.3) fall with the step (not as a power: the switches move by h/64)
    assert abs(errors['force_03'][-1]) < abs(errors['force_03'][0])


def _case(stop, switches, force=(100.0, 100.0), stress=(1e8, 1e8), half=None):
    return impact_grid.GridCase(8.0, 15.0, 3.0, stop=stop, stop_time=(0.4, 0.4),
                                switches=switches, peak_force=force, peak_stress=stress,
                                steps=(1, 1), half_step=half)


def test_grid_verdicts():
    assert len(impact_grid.grid_cases()) == 12
    ok = _case(('alpha_negative',) * 2, (4, 4), half=('alpha_negative', 4))
    assert ok.agree and ok.physical and ok.loads_agree and ok.resolved and ok.step_agree
    # the doc's criterion holds for two runs that fail alike, which are no answer
    failed = _case(('numerical_failure',) * 2, (4, 4))
    assert failed.agree and not failed.resolved and failed.step_agree is None
    assert not _case(('alpha_negative',) * 2, (4, 5)).resolved
    assert not _case(('alpha_negative', 'plate_exit'), (4, 4)).agree
    # loads: 0.05 %; the peak force does not count at a free-surface contact (it diverges)
    assert not _case(('alpha_negative',) * 2, (4, 4), force=(100.0, 100.06)).resolved
    assert _case(('alpha_negative',) * 2, (4, 4), force=(100.0, 100.04)).resolved
    assert _case(('free_surface_contact',) * 2, (4, 4), force=(100.0, 150.0)).resolved
    assert not _case(('free_surface_contact',) * 2, (4, 4), stress=(1e8, 1.0006e8)).resolved
    assert not _case(('alpha_negative',) * 2, (4, 4), half=('alpha_negative', 6)).step_agree
    # a spike at a rear fold (the force diverges there, docs/rear_fold.md) does not count:
    # the peaks away from the folds are compared
    spiked = _case(('alpha_negative',) * 2, (4, 4), force=(100.0, 320.0))
    assert not spiked.loads_agree
    spiked.peak_force_away = (100.0, 100.04)
    assert spiked.loads_agree and spiked.force_deviation == pytest.approx(4e-4)
    spiked.peak_force_away = (100.0, 100.06)
    assert not spiked.loads_agree


def test_grid_ladder_verdicts():
    def laddered(rungs):
        return impact_grid.GridCase(8.0, 15.0, 3.0, stop=('alpha_negative',) * 2,
                                    stop_time=(0.4, 0.4), switches=(4, 4),
                                    peak_force=(100.0, 100.0), peak_stress=(1e8, 1e8),
                                    steps=(1, 1), half_step=rungs[0][:2], ladder=rungs)
    a = ('alpha_negative', 4, 1.0003e8)
    b = ('alpha_negative', 6, 1.0006e8)
    settled = laddered((b, a, a))
    assert settled.settled and settled.matches_finest
    assert settled.stress_vs_finest == pytest.approx(1.0 / 1.0003 - 1.0, rel=1e-9)
    moving = laddered((a, a, b))
    assert moving.settled is False and moving.matches_finest is False
    assert _case(('alpha_negative',) * 2, (4, 4)).settled is None
    assert laddered((a,)).settled is None and laddered((a,)).matches_finest
    text = impact_grid.ladder_table([settled, moving])
    assert '| 8 | 15 | 3 | alpha_negative, 4 | 6 | 4 | 4 | yes | yes | -3.0e-04 |' in text
    assert 'settled (the two finest rungs alike) in 1 of 2' in text
    assert 'nominal run ends as the finest in 1 of 2 (1 of the settled)' in text
    # 0.05 %: the settled case's 3.0e-4 is within, the moving one's 6.0e-4 is not
    assert "within 0.0005 of the finest rung's in 1 of 2" in text


def test_grid_case_runs_three_solves():
    # 11 deg, 30, 3 m/s: plate_exit, the same with both quadratures and at half the step at
    # the default step and at 160 and 320 steps per period (docs/validation.md)
    case = impact_grid.run_case(11.0, 30.0, 3.0, half_step=True)
    assert case.stop == ('plate_exit', 'plate_exit') and case.resolved and case.step_agree
    assert 'resolved 1 of 1' in impact_grid.grid_table([case])
    # the ladder's first rung is the half step
    laddered = impact_grid.run_case(11.0, 30.0, 3.0, ladder=2)
    # no rear-fold sample there: the peak away from the folds is the peak
    assert case.fold_count == (0, 0) and case.peak_force_away == case.peak_force
    assert laddered.half_step == case.half_step == laddered.ladder[0][:2]
    assert len(laddered.ladder) == 2 and laddered.settled and laddered.matches_finest
    # its phases from the solve's switches: contiguous from the start to the stop, one more
    # than the switches, each the regime a switch went to; resolved at the step too
    for phases, switches, stop in zip(case.phases, case.switches, case.stop_time):
        assert len(phases) == switches + 1 and phases[0][0] == 'trailing_edge'
        assert phases[0][1] == pytest.approx(1e-6) and phases[-1][2] == stop
        assert all(a[2] == b[1] and a[0] != b[0] for a, b in zip(phases, phases[1:]))
    assert case.episodes_agree and case.resolved_at_step
    assert case.step == pytest.approx(8.8e-4, rel=1e-12)


def test_regimes_at_the_step_drop_the_phases_shorter_than_two_steps():
    te, bv, rear = 'trailing_edge', 'brillouin_villat', 'wagner_rear'
    phases = ((te, 0.0, 0.1), (bv, 0.1, 0.2), (rear, 0.2, 0.2015), (bv, 0.2015, 0.3),
              (rear, 0.3, 0.35))
    assert impact_grid.regimes_at_step(phases, 0.002) == (te, bv, rear)
    assert impact_grid.regimes_at_step(phases, 0.001) == (te, bv, rear, bv, rear)
    # a phase of exactly two steps, its length a difference of switch times a few ulps
    # short of 2 h (measured -1.6e-17 on the grid), is kept; a shorter first phase goes
    h = 8.8e-4
    exact = ((te, 0.0, 0.1), (bv, 0.1, 0.1 + 2 * h), (rear, 0.1 + 2 * h, 0.3))
    assert exact[1][2] - exact[1][1] < 2 * h
    assert impact_grid.regimes_at_step(exact, 2 * h) == (te, bv, rear)
    assert impact_grid.regimes_at_step(((te, 0.0, h), (bv, h, 0.3)), 2 * h) == (bv,)

    def case(switches, rear_end):
        # the second run has a rear episode of 1.5e-3 (below two steps of 1e-3) or of 3e-3
        short = ((te, 0.0, 0.1), (bv, 0.1, 0.2))
        other = short + ((rear, 0.2, rear_end), (bv, rear_end, 0.3))
        return impact_grid.GridCase(8.0, 15.0, 3.0, stop=('alpha_negative',) * 2,
                                    stop_time=(0.3, 0.3), switches=switches,
                                    peak_force=(100.0, 100.0), peak_stress=(1e8, 1e8),
                                    steps=(1, 1), phases=(short + ((bv, 0.2, 0.3),), other),
                                    step=1e-3)
    grazing = case((1, 3), 0.2015)
    assert not grazing.resolved and grazing.episodes_agree and grazing.resolved_at_step
    resolved = case((1, 3), 0.203)
    assert not resolved.episodes_agree and not resolved.resolved_at_step
    # the loads still count, and two runs that fail alike are no answer
    moved = impact_grid.GridCase(**dict(vars(grazing), peak_stress=(1e8, 1.0006e8)))
    assert moved.episodes_agree and not moved.resolved_at_step
    failed = impact_grid.GridCase(**dict(vars(grazing), stop=('numerical_failure',) * 2))
    assert failed.episodes_agree and not failed.resolved_at_step
    assert _case(('alpha_negative',) * 2, (4, 4)).resolved_at_step is None


def test_perturbed_grid_counts():
    def case(v, resolved_switches, stress):
        return impact_grid.GridCase(8.0, 15.0, v, stop=('alpha_negative',) * 2,
                                    stop_time=(0.4, 0.4), switches=resolved_switches,
                                    peak_force=(100.0, 100.0), peak_stress=stress,
                                    steps=(1, 1))
    base = [case(3.0, (4, 4), (1e8, 1e8)), case(9.0, (6, 6), (2e8, 2e8))]
    grids = [(1e-15, [case(3.0, (4, 4), (1e8, 1e8)), case(9.0, (6, 7), (2e8, 2.0004e8))]),
             (-1e-15, [case(3.0, (4, 4), (1.00001e8, 1e8)), case(9.0, (6, 6), (2e8, 2e8))])]
    result = impact_grid.PerturbedGrids(base, grids)
    assert result.resolved_counts() == [1, 2]
    assert result.failures() == {(8.0, 15.0, 9.0): 1}
    changes = result.stress_changes()
    assert changes[(8.0, 15.0, 3.0)] == pytest.approx(1e-5, rel=1e-6)
    assert changes[(8.0, 15.0, 9.0)] == pytest.approx(2e-4, rel=1e-6)
    text = impact_grid.perturbed_table(result)
    # no phases recorded: no verdict at the step ('-', counted as not resolved)
    assert '| 8 | 15 | 9 | yes | 1 of 2 | - | 2 of 2 | 2.0e-04 |' in text
    assert 'resolved 1, 2 of 2; all 2 in 1 of 2 perturbed grids (unperturbed: 2 of 2)' in text
    assert len(impact_grid.PERTURBATIONS) == 16 and 1e-15 in impact_grid.PERTURBATIONS


def test_perturbed_grid_changes_the_inputs():
    # 11 deg, 30, 3 m/s (plate_exit, no rear chatter) is well conditioned: the vertical speed
    # changed by 1e-10 moves its peak stress by about that much (measured 7.9e-11 over the
    # grid's 16 perturbations), not by zero (the change reached the solve) and far less than
    # the grid's 5e-4
    result = impact_grid.run_perturbed(cases=[(11.0, 30.0, 3.0)], count=2,
                                       perturbations=(1e-10, -1e-10))
    assert [r for r, _cases in result.grids] == [1e-10, -1e-10]
    assert result.resolved_counts() == [1, 1] and result.base[0].resolved
    assert all(cases[0].vertical_speed == 3.0 for _r, cases in result.grids)
    change = result.stress_changes()[(11.0, 30.0, 3.0)]
    assert 0.0 < change < 1e-8
