"""The exponential integrator (``solver.integrator = 'etd4'``, ``docs/integrator2.md``).

``kernel/etd.py`` is its one implementation; before the Python prototype of the same steps
(numpy and scipy's ``eigh``, the same driver) was removed, the two gave the same solves to
round-off (the paper's plate free and clamped, ventilated or not, dt = 2.88e-3: modal
coordinates within 1.1e-13, forces within 1.2e-12, the same steps and stops).

Checked against what is known independently: the phi-functions against their power series
in exact rational arithmetic, and the solves against Heun's method, the integrator before
etd4, converged by Richardson extrapolation (order 2 measured: the differences of successive
halvings fall by 3.9-4.0): the paper's plate from 1280 and 2560 steps per T_9
(``docs/validation.md``, "Convergence in time step", known to 1.5e-8), the held plate and
the users' panel from 80 and 160 (2026-12-24, before Heun's method was retired: the two
runs 4.6e-6 and 1.4e-6 apart in F(0.3), so their extrapolation is known far better than
the bounds here).
"""

import json
import math
import os
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

from plate_impact_ros import parameters
from plate_impact_ros.share import package_file
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.checks import check_inputs
from plate_impact_ros.solver.driver import integrate
from plate_impact_ros.solver.hydro import StateOutOfDomain
from plate_impact_ros.solver.integrator import END_LANDING, EVENT_REFINEMENT, Stepper
from plate_impact_ros.solver.kernel import phi_table
from plate_impact_ros.solver.nondim import SolverInputError
from test_convergence import CONVERGED as PAPER_VENTILATED


#: the stop of 5 deg, 30, 9 m/s (M = 10) under Heun's method at its default step
HEUN_CONTACT_5_30_9 = 0.214183

#: the converged F(0.3) and stop of each case (Heun's method extrapolated, see above)
CONVERGED = {
    'paper ventilated': (PAPER_VENTILATED['force_03'], PAPER_VENTILATED['stop_time']),
    'paper non-ventilated': (0.327609444, 0.445634279),
    'clamped, prescribed': (5.423573292, 0.4151431825),
    'hull panel': (1.380827725, 0.7994630508),
}


def _series(x, k, terms=80):
    """``sum_m (-x^2)^m / (2m + k)!`` in exact rational arithmetic, rounded once."""
    x2 = Fraction(x) ** 2
    total, power = Fraction(0), Fraction(1)
    for m in range(terms):
        total += power / math.factorial(2 * m + k)
        power *= -x2
    return float(total)


def test_phi_functions_equal_their_series():
    # across the switch from the series to the closed forms (0.5) and up to omega dt = 20
    x = np.array([0.0, 1e-8, 0.1, 0.3, 0.4999, 0.5, 0.5001, 0.9, 2.0, 5.0, 11.3, 20.0])
    table = phi_table(x)
    worst = 0.0
    for k in range(5):
        for value, xi in zip(table[k], x):
            worst = max(worst, abs(value - _series(xi, k)))
    # the recurrence g_(k+2) = (1/k! - g_k)/x^2 loses about log10(1/x^2) digits a level at
    # x = 0.5 (four levels: 2.4 digits of 16), the series 0: 1e-13 absolute (|g_k| <= 1)
    assert worst < 1e-13, worst


def _same_decomposition(kept, fresh):
    """Assert that a held decomposition ``(omega^2, V, V^T M)`` is a fresh one's values.

    The held values are ``_oscillators``' own, copied; a fresh call may take other paths in
    LAPACK and BLAS (alignment): round-off of a 6 x 6 decomposition, 1e-12 of each array's
    largest entry.
    """
    for held, made in zip(kept, fresh):
        np.testing.assert_allclose(held, made, rtol=0.0,
                                   atol=1e-12 * max(np.max(np.abs(made)), 1.0))


def test_the_frozen_mass_is_decomposed_once_per_start():
    # etd._frozen with no age (frozen_mass_steps 1, the default): the attempts from one start
    # (the halvings at an event) reuse its decomposition from the memo; a memo holding
    # another start's mass is not used
    from plate_impact_ros.solver.kernel.etd import (_frozen, _oscillators, frozen_memo,
                                                    MEMO_DECOMPOSITIONS, MEMO_HEAD)
    rng = np.random.default_rng(7)
    stiffness = np.array([0.0, 0.0, 5.0, 40.0, 300.0, 2000.0])
    masses = []
    for _ in range(2):
        b = rng.standard_normal((6, 6))
        masses.append(b @ b.T + 6.0 * np.eye(6))
    memo = frozen_memo(6)
    first = _frozen(masses[0], stiffness, 0, memo, 0.1, True)
    omega2, vectors, _to_q, held = first
    # the generalised eigenproblem K V = M V Omega^2 with V^T M V = I (round-off of 6 x 6)
    assert np.allclose(vectors.T @ masses[0] @ vectors, np.eye(6), atol=1e-12)
    assert np.allclose(vectors.T @ np.diag(stiffness) @ vectors, np.diag(omega2), atol=1e-9)
    assert np.array_equal(held, masses[0])
    _same_decomposition(first[:3], _oscillators(masses[0], stiffness, 0))
    memo[MEMO_HEAD + 36 + 6] = 123.0         # V[0, 0] as held: the next call returns it
    assert _frozen(masses[0].copy(), stiffness, 0, memo, 0.1, True)[1][0, 0] == 123.0
    _same_decomposition(_frozen(masses[1], stiffness, 0, memo, 0.1, True)[:3],
                        _oscillators(masses[1], stiffness, 0))
    assert memo[MEMO_DECOMPOSITIONS] == 2
    with pytest.raises(ValueError, match='too small'):
        _frozen(masses[0], stiffness, 0, frozen_memo(5), 0.1, True)


def test_the_frozen_mass_is_kept_by_the_later_starts_within_its_age_and_change():
    # frozen_memo(age, change) (frozen_mass_steps - 1/2 nominal steps, 2e-2;
    # docs/integrator2.md section 2): a later start of a Kutta phase (kept True) keeps the
    # held mass and its decomposition, returned with it (the forcing is r = M_f a'' + K a
    # with the same M_f), while it is younger than the age and its wet mass differs by at
    # most the change relative to the held diagonal; beyond either, before the held start
    # (a driver gone back), or in a rear step (kept False) it freezes and decomposes its own
    from plate_impact_ros.solver.kernel.etd import (_frozen, _mass_change, _oscillators,
                                                    frozen_memo, MEMO_DECOMPOSITIONS)
    rng = np.random.default_rng(11)
    stiffness = np.array([0.0, 0.0, 5.0, 40.0, 300.0, 2000.0])
    b = rng.standard_normal((6, 6))
    mass = b @ b.T + 6.0 * np.eye(6)
    scale = np.sqrt(np.outer(np.diag(mass), np.diag(mass)))
    near = mass + 0.9e-2 * scale * np.sign(rng.standard_normal((6, 6)))
    near = 0.5 * (near + near.T)
    far = mass.copy()
    far[2, 4] = far[4, 2] = mass[2, 4] + 1.1e-2 * scale[2, 4]

    def fresh_memo():
        memo = frozen_memo(6, 4.5e-3, 1e-2)
        _frozen(mass, stiffness, 0, memo, 0.1, True)
        return memo

    memo = fresh_memo()
    assert 0.0 < _mass_change(memo, near, 6) <= 0.9e-2 * (1 + 1e-12)
    assert _mass_change(memo, far, 6) == pytest.approx(1.1e-2, rel=1e-12)
    broken = near.copy()
    broken[3, 1] = math.nan                       # a NaN entry is never within the change
    assert _mass_change(memo, broken, 6) == math.inf
    omega2, vectors, _to_q, held = _frozen(near, stiffness, 0, memo, 0.104, True)
    assert memo[MEMO_DECOMPOSITIONS] == 1
    assert np.array_equal(held, mass)             # the held mass, not the start's
    assert np.allclose(vectors.T @ mass @ vectors, np.eye(6), atol=1e-12)
    for t, wet, kept in ((0.1046, near, True), (0.104, far, True), (0.099, near, True),
                         (0.104, near, False)):
        memo = fresh_memo()
        result = _frozen(wet, stiffness, 0, memo, t, kept)
        assert memo[MEMO_DECOMPOSITIONS] == 2, (t, kept)
        assert np.array_equal(result[3], wet)
        _same_decomposition(result[:3], _oscillators(wet, stiffness, 0))


def test_a_restored_stepper_holds_the_frozen_mass_it_held_at_its_checkpoint():
    # Stepper.checkpoint / restore (the driver going back to a kept state, the contact
    # check's second pass): the memo comes back with the state, so that with
    # frozen_mass_steps > 1 the steps after it keep what the first pass kept; the count of
    # decompositions is not restored (the work was done)
    from plate_impact_ros.solver.integrator import Stepper
    from plate_impact_ros.solver.kernel.etd import MEMO_DECOMPOSITIONS, MEMO_HEAD
    stepper = Stepper(ImpactProblem(), SolverSettings(frozen_mass_steps=5), 8.8e-4)
    stepper.memo[MEMO_HEAD:] = np.arange(stepper.memo.size - MEMO_HEAD)
    held = stepper.memo.copy()
    state = stepper.checkpoint()
    stepper.memo[MEMO_HEAD:] = -1.0                 # the steps after the checkpoint
    stepper.memo[MEMO_DECOMPOSITIONS] = 3.0
    stepper.restore(state)
    assert stepper.memo[MEMO_DECOMPOSITIONS] == 3.0
    held[MEMO_DECOMPOSITIONS] = 3.0
    assert np.array_equal(stepper.memo, held, equal_nan=True)      # the phi step: NaN, none


def test_the_phi_tables_are_kept_for_the_same_step_and_decomposition():
    # etd._phi_tables: the tables of omega h / 2 and omega h, recomputed when h changes or a
    # new decomposition clears them; kept ones are the values computed for that step, and
    # those are phi_table's (compiled in another caller: round-off, 1e-15 for |g_k| <= 1)
    from plate_impact_ros.solver.kernel.etd import (_frozen, _phi_tables, frozen_memo,
                                                    MEMO_PHI_STEP, phi_table)
    stiffness = np.array([0.0, 0.0, 5.0, 40.0, 300.0, 2000.0])
    mass = np.eye(6) + 0.1 * np.ones((6, 6))
    memo = frozen_memo(6)
    omega2 = _frozen(mass, stiffness, 0, memo, 0.1, True)[0]
    assert math.isnan(memo[MEMO_PHI_STEP])
    computed = None
    for h in (1e-3, 1e-3, 5e-4):
        half, full = _phi_tables(omega2, h, memo)
        assert memo[MEMO_PHI_STEP] == h
        if computed is not None and computed[0] == h:      # kept: the same numbers
            assert np.array_equal(half, computed[1]) and np.array_equal(full, computed[2])
        computed = (h, half.copy(), full.copy())
        omega = np.sqrt(omega2)
        np.testing.assert_allclose(half, phi_table(omega * (0.5 * h)), rtol=0.0, atol=1e-15)
        np.testing.assert_allclose(full, phi_table(omega * h), rtol=0.0, atol=1e-15)
    _frozen(2.0 * mass, stiffness, 0, memo, 0.1, True)   # a new decomposition clears the step
    assert math.isnan(memo[MEMO_PHI_STEP])


def _at(solution, t):
    i = int(np.argmin(np.abs(solution.t - t)))
    assert abs(solution.t[i] - t) < 1e-12        # pressure_times lands a step on t
    return float(solution.force[i])


def test_etd4_default_step_matches_the_converged_solution():
    force, stop = CONVERGED['paper non-ventilated']
    settings = SolverSettings(ventilation=False, integrator='etd4')
    solution = solve(ImpactProblem(), settings, pressure_times=(0.3,))
    assert solution.stop_reason == 'leading_edge_wetted', solution.message
    # 5e-6: a hundredth of the 0.05 % goal (measured 3e-7; Heun's method at its default step
    # was 5e-3 off here)
    assert abs(_at(solution, 0.3) / force - 1.0) < 5e-6
    # the stop is interpolated linearly between the last two steps (error O(dt^2))
    assert abs(solution.stop_time / stop - 1.0) < 2e-5


def test_keeping_the_frozen_mass_moves_the_paper_case_by_round_off_of_the_goal():
    # frozen_mass_steps 5 (the option: a Kutta phase's steps keep a decomposition up to 4.5
    # nominal steps old; the rear phase's decompose their own) against 1 (the default, every
    # start decomposed): measured 187 against 556 decompositions, the same 15 switches and
    # stop, F(0.3) -3.7e-9, the peak stress +7.0e-9, the stop +5.3e-10 (docs/integrator2.md
    # section 2). Bound 1e-6: a sixth of the default step's own error in F(0.3) (6.1e-6), so
    # that the kept mass cannot hide a loss of accuracy; the decompositions at most half
    every, kept = [solve(ImpactProblem(), SolverSettings(frozen_mass_steps=steps),
                         pressure_times=(0.3,)) for steps in (1, 5)]
    assert every.decompositions >= every.steps
    assert kept.decompositions < 0.5 * every.decompositions
    assert kept.stop_reason == every.stop_reason == 'alpha_negative'
    assert len(kept.switches) == len(every.switches) == 15
    assert abs(_at(kept, 0.3) / _at(every, 0.3) - 1.0) < 1e-6
    assert abs(kept.peak_stress()[0] / every.peak_stress()[0] - 1.0) < 1e-6
    assert abs(kept.t0_separation / every.t0_separation - 1.0) < 1e-6
    assert abs(kept.stop_time / every.stop_time - 1.0) < 1e-6


def test_etd4_order_is_above_two():
    # the order of the splitting of section 3 (every start decomposed, the default): measured
    # 3.4 here (2.8 for the next halving; docs/integrator2.md); Heun's was 2.0
    problem = ImpactProblem()
    steps = (2.88e-3, 1.44e-3, 7.2e-4)
    every, kept = [[_at(solve(problem, SolverSettings(ventilation=False, dt=dt,
                                                      frozen_mass_steps=kept_steps),
                              pressure_times=(0.3,)), 0.3) for dt in steps]
                   for kept_steps in (1, 5)]
    order = math.log2(abs(every[0] - every[1]) / abs(every[1] - every[2]))
    assert 2.4 < order < 5.0, (order, every)
    # the frozen mass kept over 5 steps converges to the same limit: its difference from
    # every start decomposed shrinks with the step, measured 4.2e-6, 6.0e-7, 2.1e-8 relative
    # (its own errors against h = 9e-5: +3.3e-6, +1.7e-7, +9.1e-8, against +7.5e-6,
    # +7.6e-7, +1.1e-7); bounds: 2e-7 at the finest (10 times the measured), 20 times below
    # the first
    differences = [abs(k / e - 1.0) for k, e in zip(kept, every)]
    assert differences[2] < 2e-7 and differences[2] < differences[0] / 20.0, differences


def test_etd4_steps_far_beyond_the_highest_modes_period():
    # the paper's case, ventilated, at 2.5 steps per shortest retained period T_9 (Heun's
    # method failed below about 14: docs/integrator2.md)
    problem = ImpactProblem()
    force, stop = CONVERGED['paper ventilated']
    solution = solve(problem, SolverSettings(integrator='etd4', dt=2.88e-3),
                     pressure_times=(0.3,))
    assert solution.stop_reason == 'alpha_negative', solution.message
    # measured 1.7e-5 and 2.7e-5 (the events are located to dt/64 = 4.5e-5 here)
    assert abs(_at(solution, 0.3) / force - 1.0) < 5e-5
    assert abs(solution.stop_time / stop - 1.0) < 1e-4
    assert abs(solution.t0_separation - 0.16388) < 1e-4


def test_etd4_clamped_plate_in_prescribed_motion():
    problem = ImpactProblem(supports='clamped', motion='prescribed')
    force, stop = CONVERGED['clamped, prescribed']
    solution = solve(problem, SolverSettings(integrator='etd4'), pressure_times=(0.3,))
    assert abs(_at(solution, 0.3) / force - 1.0) < 5e-5
    assert abs(solution.stop_time / stop - 1.0) < 1e-4


def test_the_users_panel_is_solved_by_etd4_to_the_converged_loads():
    # config/hull_panel.yaml, the demo's and the users' case, sets solver.integrator = etd4
    # and solver.dt_max = 0.002 (T_2/40 of the panel): its slam (10 deg, 15, 2 m/s, clamped,
    # prescribed motion) against Heun's method extrapolated from 80 and 160 steps per period.
    # Measured 9.7e-7 (F) and 6.7e-7 (stop) (at the package's dt_max 8.8e-4: 4.3e-7, 7.6e-8);
    # Heun's method at its default step: 1.3e-5 and 4e-10 (docs/integrator2.md). The bound:
    # a tenth of the 0.05 % goal, as for the paper's held plate above
    values = parameters.resolve(parameters.read_parameters_file(
        package_file('config/hull_panel.yaml')))
    settings = SolverSettings.from_parameters(values)
    assert settings.integrator == 'etd4'
    problem = ImpactProblem.from_parameters(values)
    force, stop = CONVERGED['hull panel']
    solution = solve(problem, settings, pressure_times=(0.3,))
    assert solution.stop_reason == 'leading_edge_wetted', solution.message
    assert abs(_at(solution, 0.3) / force - 1.0) < 5e-5
    assert abs(solution.stop_time / stop - 1.0) < 1e-4


def test_the_step_resolves_t2_and_heun_is_retired():
    problem = ImpactProblem()
    # 5e-3 is 0.7 T_9 (Heun's method needed T_9 / 10) but T_2 / 46 (etd4 needs T_2 / 10)
    assert check_inputs(problem, SolverSettings(dt=5e-3)) == 5e-3
    with pytest.raises(SolverInputError, match="'heun': retired, Heun's method was replaced.*"
                                               'valid values are etd4'):
        SolverSettings(integrator='heun')
    with pytest.raises(SolverInputError, match='valid values are etd4'):
        SolverSettings(integrator='rk4')


def test_the_same_source_runs_without_the_compiler(tmp_path):
    # one source: under NUMBA_DISABLE_JIT=1 the kernels (the evaluation, the roots, etd.py's
    # steps) run as plain Python in a process of their own; a short etd4 solve equals the
    # compiled one to round-off (the compiler contracts and reassociates some sums:
    # fastmath in the mass system; measured 1.5e-14 of the largest force)
    script = tmp_path / 'solve.py'
    script.write_text(
        'import json\n'
        'from plate_impact_ros.solver import ImpactProblem, SolverSettings, solve\n'
        "s = solve(ImpactProblem(), SolverSettings(modes=3, integrator='etd4', t_end=0.004,"
        ' dt=1e-3))\n'
        "print(json.dumps({'t': s.t.tolist(), 'force': s.force.tolist(),"
        " 'stop': s.stop_reason}))\n")
    environment = dict(os.environ, NUMBA_DISABLE_JIT='1')
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                            env=environment, timeout=300, check=True)
    plain = json.loads(result.stdout)
    compiled = solve(ImpactProblem(), SolverSettings(modes=3, integrator='etd4', t_end=0.004,
                                                     dt=1e-3))
    assert plain['stop'] == compiled.stop_reason == 't_end'
    assert len(plain['t']) == len(compiled.t) > 20
    force = np.array(plain['force'])
    assert np.max(np.abs(force - compiled.force)) <= 1e-12 * np.max(np.abs(compiled.force))


@pytest.mark.parametrize('fields, ventilation', [({}, True), ({}, False),
                                                 ({'supports': 'clamped',
                                                   'motion': 'prescribed'}, True)])
def test_etd4_compiled_runs_take_the_same_steps(fields, ventilation):
    # kernel.kutta_run and rear_run with the exponential steps against the driver's Python
    # loop stepping one etd4 step at a time: the same steps and decisions, and the same
    # values to round-off. Both call the same compiled step (measured equal here), but from
    # different compiled callers, which the compiler may inline and order differently on
    # another machine: 1e-12 of each series' largest value (over ~200 steps, far above the
    # round-off of double sums and far below the method's error of ~1e-5)
    problem = ImpactProblem(**fields)
    settings = SolverSettings(integrator='etd4', dt_max=2.89e-3, ventilation=ventilation)
    step = check_inputs(problem, settings)
    solutions = []
    for plain_run in (True, False):
        stepper = Stepper(problem, settings, step)
        stepper.plain_run = plain_run
        solutions.append((integrate(stepper, pressure_times=(0.3,)), stepper.run_steps))
    (runs, run_steps), (python, python_steps) = solutions
    assert python_steps == 0 and run_steps > 0.8 * runs.steps
    assert runs.stop_reason == python.stop_reason
    assert runs.stop_time == pytest.approx(python.stop_time, rel=1e-12)
    assert runs.evaluations == python.evaluations and len(runs.t) == len(python.t)
    assert [s['to'] for s in runs.switches] == [s['to'] for s in python.switches]
    assert [s['t'] for s in runs.switches] == pytest.approx(
        [s['t'] for s in python.switches], rel=1e-12)
    for name in ('t', 'd1', 'd2', 'force', 'a', 'a_dot', 'a_ddot', 'e'):
        ours, theirs = np.asarray(getattr(runs, name)), np.asarray(getattr(python, name))
        assert np.array_equal(np.isnan(ours), np.isnan(theirs)), name
        scale = np.nanmax(np.abs(theirs)) if np.isfinite(theirs).any() else 0.0
        assert np.nanmax(np.abs(ours - theirs), initial=0.0) <= 1e-12 * scale, name


def test_a_rear_step_leaving_the_wetted_interval_is_halved():
    # eps = 5 deg, U = 30, V = 9 m/s of the 12-impact grid: the rear phase entered at t =
    # 0.13998 creeps (d1' = 3e-6, 0.04, 0.8 a step) towards a fold of eq. (17) where d1'
    # diverges (docs/rear_fold.md), and a stage of the next etd4 step lands at d1 = -1.2.
    # That step is halved (to the events' resolution at most) instead of ending the solve
    # in 'numerical_failure' at 0.1418: the compiled run (kernel.rear_run) and the driver's
    # Python loop halve alike and reach the contact ahead of d2 that Heun's method finds
    # (0.2142 at its default step). That contact is found by the free-surface checks every
    # 0.01 in t and its time interpolated between two of them (docs/validation.md): the
    # solves agree within a tenth of that interval
    problem = ImpactProblem(angle_deg=5.0, horizontal_speed=30.0, vertical_speed=9.0)
    settings = SolverSettings(integrator='etd4')
    step = check_inputs(problem, settings)
    rejected = []
    original = Stepper.rear_step

    def rear_step(self, t, ev, dt):
        try:
            return original(self, t, ev, dt)
        except StateOutOfDomain as error:
            rejected.append((t, dt, str(error)))
            raise

    solutions = []
    for plain_run in (True, False):
        stepper = Stepper(problem, settings, step)
        stepper.plain_run = plain_run
        if not plain_run:
            stepper.rear_step = rear_step.__get__(stepper)
        solutions.append(integrate(stepper))
    runs, python = solutions
    assert rejected and all('outside 0 < d1 < d2' in message for _t, _dt, message in rejected)
    assert rejected[0][0] == pytest.approx(0.14176, abs=1e-5)
    for sol in (runs, python):
        # Heun's method found the contact at 0.214183 at its default step (measured before it
        # was retired)
        assert sol.stop_reason == 'free_surface_contact', sol.message
        assert sol.stop_time == pytest.approx(HEUN_CONTACT_5_30_9, abs=1e-3)
    assert len(runs.switches) == len(python.switches)
    assert runs.stop_time == pytest.approx(python.stop_time, rel=1e-12)


def _assert_lands_at_its_peak(default, fine, stop):
    """Assert that the last sample of ``default`` lies next to its ``stop``, its peak force.

    Within 2.5 landings (``h/64/END_LANDING``; the end is predicted from a rate, so 2.5
    rather than the rule's 2) before the stop, and the force there within the issue's 0.05 %
    of the force at the stop of ``fine`` (a 16 times shorter step, extrapolated linearly).
    """
    for sol in (default, fine):
        assert sol.stop_reason == stop, sol.message
    landing = default.step_nominal / EVENT_REFINEMENT / END_LANDING
    assert 0.0 < default.stop_time - default.t[-1] <= 2.5 * landing
    slope = (fine.force[-1] - fine.force[-2]) / (fine.t[-1] - fine.t[-2])
    assert slope > 0.0
    at_stop = fine.force[-1] + slope * (fine.stop_time - fine.t[-1])
    assert np.max(np.abs(default.force)) == pytest.approx(default.force[-1], rel=1e-12)
    assert default.force[-1] == pytest.approx(at_stop, rel=5e-4)


def test_the_last_sample_before_alpha_turns_negative_lands_next_to_the_stop():
    # the paper's ventilated case: the force rises steeply as alpha falls to zero, and the
    # peak force is the last sample before the alpha_negative stop. etd4's steps approach
    # that stop (kernel._step_bounds, kernel._end_bound) down to the events' resolution
    # h/64 and then land h/64/END_LANDING short of the predicted zero: measured 1.02
    # landings before the stop, the peak 9.0e-5 from the force at the stop; landing anywhere
    # within h/64 it was 1.8e-3 low, and without the bound 10 %
    problem = ImpactProblem()
    _assert_lands_at_its_peak(solve(problem, SolverSettings(integrator='etd4')),
                              solve(problem, SolverSettings(integrator='etd4', dt_max=5.5e-5)),
                              'alpha_negative')


@pytest.mark.parametrize('times', [(), (0.42,)])
def test_the_last_sample_before_the_leading_edge_is_wetted_lands_next_to_the_stop(times):
    # the report's pinned plate in prescribed motion: the force rises by 0.8 % in the last
    # h/64 before the leading_edge_wetted stop, and its peak is the last sample. The approach
    # to the edge lands next to the predicted end as the approach to alpha = 0 does
    # (kernel._end_bound): measured 1.4e-7 and 6.8e-8 before the stop (0.63 and 0.32
    # landings) with and without an output time at 0.42 that moves the steps, the peak 7.9e-5
    # and 4.0e-5 from the force at the stop; before, 9.6e-7 and 6.4e-6 before it, the peak
    # 4548.1 and 4533.8 kN/m against 4550.3
    problem = ImpactProblem(supports='pinned', motion='prescribed')
    _assert_lands_at_its_peak(solve(problem, SolverSettings(), pressure_times=times),
                              solve(problem, SolverSettings(dt_max=5.5e-5)),
                              'leading_edge_wetted')
