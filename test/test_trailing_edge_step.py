"""The longer step until the first regime switch (``solver.dt_max_trailing_edge``).

Until the first switch the flow leaves the plate at its trailing edge, and the step need
resolve only the modes and the wake (``checks.trailing_edge_step``); from the switch on the
nominal step resolves the episodes of early detachment (``docs/integrator2.md``, the step;
``docs/validation.md``). Checked against the converged values of ``test_exponential.py``
and ``test_convergence.py``, within issue 21's 0.05 %.
"""

import numpy as np
import pytest

from plate_impact_ros.perf import convergence
from plate_impact_ros.perf.bench import hull_panel
from plate_impact_ros.solver import checks, ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.driver import integrate
from plate_impact_ros.solver.integrator import Stepper
from test_convergence import CONVERGED as PAPER_VENTILATED
from test_exponential import CONVERGED

GOAL = 5e-4                 # issue 21's accuracy goal, relative
LONG = 0.0029               # T_2/80 of the paper's plate


def _f03(solution):
    """F(0.3) of a solve that landed a sample there (``convergence.measure``; else NaN)."""
    return convergence.measure(solution)['force_03']


@pytest.mark.parametrize('name, problem, settings', [
    ('hull panel', ImpactProblem(**hull_panel()), {}),
    ('paper non-ventilated', ImpactProblem(), {'modes': 10, 'ventilation': False}),
])
def test_an_impact_without_a_switch_takes_the_longer_step(name, problem, settings):
    # neither impact detaches early: every step is the longer one (but the geometric start,
    # the landings and the approach to the stop), at half the evaluations or fewer
    # (measured: the panel 1945 against 3945, at its T_2/40 = 2.01e-3; the paper's plate
    # non-ventilated 897 against 2269, at 2.9e-3), F(0.3) and the stop within the goal of the
    # converged values (measured: the panel -6.4e-7 and +6.6e-7, non-ventilated +7.0e-6 and
    # +6.9e-7; at the nominal step -3.6e-8 ... +1.9e-7)
    base = SolverSettings(**settings)
    longer = SolverSettings(**dict(settings, dt_max_trailing_edge=LONG))
    step = checks.nominal_step(problem, base)
    cap = checks.trailing_edge_step(problem, longer, step)
    period = checks.resolved_period(problem, longer)[1]
    assert cap == pytest.approx(min(LONG, period / longer.steps_per_period), rel=1e-15)
    assert cap > 2.0 * step
    nominal = solve(problem, base, pressure_times=(0.3,))
    sol = solve(problem, longer, pressure_times=(0.3,))
    assert sol.switches == [] and sol.stop_reason == nominal.stop_reason
    dt = np.diff(sol.t)
    assert dt.max() == pytest.approx(cap, rel=1e-12) and np.median(dt) > 0.99 * cap
    assert sol.evaluations < 0.55 * nominal.evaluations
    force, stop = CONVERGED[name]
    assert abs(_f03(sol) / force - 1.0) < GOAL
    assert abs(sol.stop_time / stop - 1.0) < GOAL


def test_the_nominal_step_resumes_at_the_first_switch():
    # the paper's case: the longer step until its first switch (trailing edge to
    # Brillouin-Villat at t = 0.088), the nominal one after it; its 15 switches and F(0.3),
    # t0 and the stop within the goal of the converged values (measured -7.0e-7, +6.6e-5,
    # -4.1e-7; at the nominal step +6.1e-6, +7.5e-5, -4.6e-7), in 7 % fewer evaluations
    problem = ImpactProblem()
    nominal = solve(problem, SolverSettings(), pressure_times=(0.3,))
    sol = solve(problem, SolverSettings(dt_max_trailing_edge=LONG), pressure_times=(0.3,))
    step = checks.nominal_step(problem, SolverSettings())
    first = sol.switches[0]['t']
    t = np.asarray(sol.t)
    dt = np.diff(t)
    before, after = dt[t[1:] <= first], dt[t[:-1] >= first]
    assert before.max() == pytest.approx(LONG, rel=1e-12)
    assert after.max() <= step * (1.0 + 1e-12)
    assert len(sol.switches) == len(nominal.switches) == 15
    assert [s['to'] for s in sol.switches] == [s['to'] for s in nominal.switches]
    assert sol.evaluations < 0.95 * nominal.evaluations
    assert abs(_f03(sol) / PAPER_VENTILATED['force_03'] - 1.0) < GOAL
    assert abs(sol.t0_separation / PAPER_VENTILATED['t0'] - 1.0) < GOAL
    assert abs(sol.stop_time / PAPER_VENTILATED['stop_time'] - 1.0) < GOAL


@pytest.mark.parametrize('problem, settings', [
    (ImpactProblem(), {}),
    (ImpactProblem(angle_deg=5.0, horizontal_speed=30.0, vertical_speed=9.0), {}),
    (ImpactProblem(), {'ventilation': False}),
])
def test_the_compiled_runs_take_the_longer_step_as_the_python_loop(problem, settings):
    # the compiled runs (limits[8]) and the driver's Python loop (Stepper.step_cap) take the
    # same steps: the same sample times, stop and regimes, the stop time within 1e-12
    # (measured equal), with an output time landed on; the runs take most of the steps
    settings = SolverSettings(**dict(settings, dt_max_trailing_edge=LONG))
    step = checks.check_inputs(problem, settings)
    solutions, run_steps = [], []
    for plain_run in (True, False):
        stepper = Stepper(problem, settings, step)
        stepper.plain_run = plain_run
        solutions.append(integrate(stepper, pressure_times=(0.3,)))
        run_steps.append(stepper.run_steps)
    runs, python = solutions
    assert runs.stop_reason == python.stop_reason
    assert len(runs.t) == len(python.t) and list(runs.regime) == list(python.regime)
    np.testing.assert_allclose(runs.t, python.t, rtol=1e-12, atol=0.0)
    assert runs.stop_time == pytest.approx(python.stop_time, rel=1e-12)
    assert run_steps[1] == 0 and run_steps[0] > 0.8 * (len(runs.t) - 1)


def test_the_longer_step_is_off_by_default_and_with_a_fixed_step():
    problem = ImpactProblem()
    for settings in (SolverSettings(), SolverSettings(dt=1e-3, dt_max_trailing_edge=LONG)):
        step = checks.nominal_step(problem, settings)
        stepper = Stepper(problem, settings, step)
        assert stepper.step_cap('trailing_edge') == stepper.step_cap('brillouin_villat') == step
    # below the nominal step it changes nothing (the cap is never below the nominal step)
    settings = SolverSettings(dt_max_trailing_edge=1e-4)
    step = checks.nominal_step(problem, settings)
    assert checks.trailing_edge_step(problem, settings, step) == step
    with pytest.raises(checks.SolverInputError, match='solver.dt_max_trailing_edge'):
        SolverSettings(dt_max_trailing_edge=-1.0)
    assert SolverSettings.from_parameters({'solver.dt_max_trailing_edge': LONG}) == \
        SolverSettings(dt_max_trailing_edge=LONG)
