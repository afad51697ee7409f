"""In-range impacts that used to end in a bare 'math domain error': physical stops now.

Root cause of all three reported cases: a stage of Heun's method (the integrator then)
stepped past a singular event and
evaluated the hydrodynamics outside ``0 < d1 < d2`` (``sqrt(d2 - d1 + v^2)``,
``sqrt(d2 / d1)`` of eqs. 13-21). eps = 5 deg, U = 20, V = 9, M = 3: a Wagner turning
point, ``d2' = K(d2)/R2 -> inf`` like ``(t* - t)^(-1/2)``, stepped over because the step
limit ``Delta d2 <= 0.1 (d2 - d1)`` allows a step longer than the time left to the pole.
(a) V = 1e-3 m/s and (b) the light flexible plate: the wetted region closes (``d2' < 1``,
the trailing edge overtakes the forward contact point): ``plate_exit``, now located to the
event resolution instead of extrapolated from a wetted length of 1e-3.
"""

import math
import os
import re
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from plate_impact_ros.solver import (checks, driver, events, free_surface, ImpactProblem,
                                     SolverSettings, solve, stops)
from plate_impact_ros.solver.failures import NoSeparationPoint, NumericalFailure
from plate_impact_ros.solver.hydro import HydroModel, StateOutOfDomain
from plate_impact_ros.solver.driver import integrate
from plate_impact_ros.solver.integrator import EVENT_REFINEMENT, Stepper


def _turning_point_case():
    return ImpactProblem(angle_deg=5.0, horizontal_speed=20.0, vertical_speed=9.0)


def _first_run(problem, settings):
    """Return ``solve``'s first run, which stops at the pole.

    ``solve`` then locates a contact ahead of d2 that a check at every step finds before the
    pole (this case: 2.3e-4 before it at the default step; the test of the second pass below).
    """
    return integrate(Stepper(problem, settings, checks.check_inputs(problem, settings)))


def test_wagner_turning_point_is_located_not_stepped_over():
    sol = _first_run(_turning_point_case(), SolverSettings(modes=3))
    assert sol.stop_reason == 'free_surface_contact', sol.message
    assert 'diverges' in sol.message and 'math domain' not in sol.message
    assert f't = {sol.stop_time:.5f}' in sol.message
    # located to the event resolution of a regime switch, dt_nominal / 64
    resolution = sol.step_nominal / EVENT_REFINEMENT
    assert sol.t[-1] < sol.stop_time < sol.t[-1] + resolution
    # the run really approached the pole: d2' grew from ~84 (where the old stepper crossed
    # the pole at t = 0.1496) to several hundred, and d2 increased monotonically
    assert sol.dd2[-1] > 300.0 and np.all(np.diff(sol.d2) > 0.0)
    # square-root turning point: d2' ~ (t* - t)^(-1/2). Exponent fitted over the last 8
    # samples: -0.511, -0.506, -0.503 at dt = 8.8e-4, 4.4e-4, 2.2e-4; +-0.05 admits the
    # coarse-step bias and excludes a simple pole (-1) or a log law (0)
    tail = slice(-8, None)
    exponent = np.polyfit(np.log(sol.stop_time - sol.t[tail]), np.log(sol.dd2[tail]), 1)[0]
    assert abs(exponent + 0.5) < 0.05, exponent
    # d2 = d2* - b sqrt(t* - t): the contact point stops short of the leading edge (c2* ~ 0.98)
    # with alpha > 0, so this is not leading_edge_wetted nor alpha_negative
    design = np.vstack([np.ones(8), np.sqrt(sol.stop_time - sol.t[tail])]).T
    d2_star = np.linalg.lstsq(design, sol.d2[tail], rcond=None)[0][0]
    assert 0.97 < d2_star - sol.stop_time < 1.0 and sol.alpha[-1] > 0.0
    # a finer event location (SolverSettings.event_refinement) locates the pole finer
    finer = _first_run(_turning_point_case(), SolverSettings(modes=3, event_refinement=1024))
    assert finer.stop_reason == 'free_surface_contact'
    assert finer.t[-1] < finer.stop_time < finer.t[-1] + finer.step_nominal / 1024
    assert abs(finer.stop_time - sol.stop_time) < resolution


#: 8 deg, 15, 9 m/s of the 12-impact grid (a free-surface contact stop): its peak stress from
#: the run at h/16 with the switches located to h/4096 (2026-12-24; the run at h/8 agrees to
#: 3.7e-7; docs/validation.md, the grid)
CONTACT_8_15_9_PEAK_STRESS = 278.9022104e6


def test_finer_event_location_resolves_a_contact_impact():
    problem = ImpactProblem(angle_deg=8.0, horizontal_speed=15.0, vertical_speed=9.0)
    default = solve(problem, SolverSettings())
    finer = solve(problem, SolverSettings(event_refinement=512))
    # (it ends at a free-surface contact near t = 0.21, or reaches the leading edge at 0.223
    # where output times move the steps: the peak stress at t = 0.144 is the same)
    assert 'numerical_failure' not in (default.stop_reason, finer.stop_reason)
    # its switches located to h/512 instead of h/64: the peak stress within 0.05 % (issue
    # 21's accuracy goal) of the reference (measured 1.2e-4; at h/64 2.0e-3), for the
    # halvings' extra evaluations (measured 2588 against 2241)
    error = finer.peak_stress()[0] / CONTACT_8_15_9_PEAK_STRESS - 1.0
    assert abs(error) < 5e-4, error
    assert finer.evaluations > default.evaluations
    with pytest.raises(checks.SolverInputError,
                       match=r'solver\.event_refinement = 1 is out of range.*\[2, 65536\]'):
        SolverSettings(event_refinement=1)
    with pytest.raises(checks.SolverInputError, match='expected an integer, got 1.5'):
        SolverSettings(event_refinement=1.5)
    # the ROS parameter of the same name (parameters.py), as the node and the CLI take it
    assert SolverSettings.from_parameters({'solver.event_refinement': 512.0}) == SolverSettings(
        event_refinement=512)


def test_turning_point_stop_time_converges_with_the_step():
    times = [_first_run(_turning_point_case(), SolverSettings(modes=3, dt=dt)).stop_time
             for dt in (4.4e-4, 2.2e-4)]
    coarse = _first_run(_turning_point_case(), SolverSettings(modes=3)).stop_time
    # measured 0.149964, 0.149978, 0.149983: differences shrink (1.4e-5, 5e-6)
    assert abs(times[1] - times[0]) < abs(times[0] - coarse) < 3e-5


def test_without_the_step_control_near_the_pole_the_turning_point_is_still_found(monkeypatch):
    # without the step control near the pole the steps approach it by the leading edge's and
    # d2's bounds and the driver's divergence check stops them at the same physical stop
    # (Heun's method, retired, stepped across it and was caught by d2 moving backwards)
    with_control = _first_run(_turning_point_case(), SolverSettings(modes=3))
    monkeypatch.setattr(driver, 'D2_POLE_RATIO', 0.0)
    sol = _first_run(_turning_point_case(), SolverSettings(modes=3))
    assert sol.stop_reason == with_control.stop_reason == 'free_surface_contact', sol.message
    # within 10 % of a nominal step (8.8e-4) of the located pole (measured 1.4e-9)
    assert abs(sol.stop_time - with_control.stop_time) < 0.1 * sol.step_nominal


def test_no_bare_math_domain_error_when_the_events_are_missed(monkeypatch):
    # both turning-point detections off: the steps shrink with the leading edge's approach
    # until one crosses the pole (d2' < 0, 'Wagner condition fails', measured) or they
    # underflow (d2' ~ 1e13); a stage may also leave 0 < d1 < d2 or the rear phase's Kutta
    # retry find no root (Heun's method, retired, ended so): which one depends on where the
    # step sequence lands. The message names the failure and the last accepted state. The
    # check before the leading edge is off too: where the steps' round-off lets the run reach
    # its dry length first (generic CPU code), it finds the contact before the pole and stops
    monkeypatch.setattr(driver, 'D2_POLE_RATIO', 0.0)
    monkeypatch.setattr(driver, 'D2_RATE_LARGE', math.inf)
    monkeypatch.setattr(driver, 'EDGE_CHECK', -math.inf)
    sol = solve(_turning_point_case(), SolverSettings(modes=3))
    assert sol.stop_reason == 'numerical_failure'
    assert 'math domain' not in sol.message
    diagnoses = ('wetted interval outside 0 < d1 < d2',
                 'no Brillouin-Villat root E(d1) = 0 in', 'Wagner condition fails',
                 'below 1e-10')
    assert any(text in sol.message for text in diagnoses), sol.message
    for part in (f'regime {sol.regime[-1]}', 'd1 = ', 'd2 = ', "d2' = ",
                 f't = {sol.t[-1]:.6g}'):
        assert part in sol.message, sol.message


def test_evaluation_outside_the_wetted_domain_names_it():
    model = HydroModel(0.16, 0.37, 0.7, 3)
    with pytest.raises(StateOutOfDomain, match=r'd1 = 0\.5, d2 = 0\.4'):
        model.evaluate(0.3, np.zeros(3), np.zeros(3), 0.5, 0.4, np.array([0.0, 0.5]),
                       np.zeros(2), np.zeros(2))


def _wetted_close(sol):
    w = sol.d2 - sol.d1
    shrink = (w[-2] - w[-1]) / (sol.t[-1] - sol.t[-2])
    return w, shrink


def test_fast_slow_descent_exits_the_water():
    # (a) of the report: V = 1e-3 m/s, eps = 20 deg, U = 200 m/s (chi ~ 1.4e-5)
    sol = solve(ImpactProblem(angle_deg=20.0, horizontal_speed=200.0, vertical_speed=1e-3),
                SolverSettings(modes=3))
    assert sol.stop_reason == 'plate_exit', sol.message
    w, shrink = _wetted_close(sol)
    # the trailing edge (speed 1) overtakes the forward contact point (d2' < 1)
    assert sol.regime[-1] == 'trailing_edge' and sol.dd2[-1] < 1.0 and shrink > 0.0
    assert w[-1] < shrink * sol.step_nominal / EVENT_REFINEMENT
    # the stop time: the trailing edge d1 = t (speed 1) reaches d2 (speed d2') ...
    assert sol.stop_time == pytest.approx(sol.t[-1] + w[-1] / (1.0 - sol.dd2[-1]), abs=1e-12)
    # ... and agrees with the chord of the last two samples to 5 % of the last step (the
    # closing rate changes by O(dt) over a step; measured 1.8 %)
    assert sol.stop_time == pytest.approx(sol.t[-1] + w[-1] / shrink,
                                          abs=0.05 * (sol.t[-1] - sol.t[-2]))
    assert 'math domain' not in sol.message and '0.2727' in sol.message


def _half_step_stop(problem, settings, sol):
    """Assert the run at half the step stops as ``sol`` does, within the events' resolution.

    The stop as the method gives it, converged in the step: measured at 1/2 and 1/4 of the
    step within 2e-7 of the default's in the three impacts that call this (the resolution,
    ``step_nominal / EVENT_REFINEMENT``, is 1.4e-5). The callers also hold the stop to that
    converged value (measured 2026-12-25), so that a change moving it at every step fails.
    """
    half = solve(problem, replace(settings, **settings.step_refinement(2.0)))
    assert half.stop_reason == sol.stop_reason, half.message
    assert half.stop_time == pytest.approx(sol.stop_time,
                                           abs=sol.step_nominal / EVENT_REFINEMENT)


def test_light_flexible_plate_exits_without_premature_stop():
    # (b) of the report: h = 1e-4 m, D = 1e-3 N m, rho_s = 100 kg/m^3. The wetted length never
    # exceeds 3.1e-4; the old rule (d2 - d1 < 1e-3 and shrinking) stopped at t = 1.7e-4 with a
    # closure extrapolated to 0.0087, 7 times the real one (t = 0.001258, where a run
    # without the exit stop runs into step underflow as d2 - d1 -> 0)
    problem = ImpactProblem(plate_thickness=1e-4, flexural_rigidity=1e-3, plate_density=100.0)
    sol = solve(problem, SolverSettings())
    assert sol.stop_reason == 'plate_exit', sol.message
    w, shrink = _wetted_close(sol)
    assert w[-1] < shrink * sol.step_nominal / EVENT_REFINEMENT and sol.dd2[-1] < 1.0
    assert sol.stop_time > 1e-3            # not the old rule's premature stop at 1.7e-4
    _half_step_stop(problem, SolverSettings(), sol)
    assert sol.stop_time == pytest.approx(0.001258, abs=2e-6)    # 0.00125786-0.00125806
    assert sol.wetted_length_max < 3.2e-4


def _front_stop_case():
    # found by a sweep of 1000 random impacts (M = 3): one of the 15 that ended in
    # 'numerical_failure: forward contact point stops (d2' <= 0, Wagner condition fails)', all
    # non-ventilated, at t = 0.64-0.74 with a wetted length of 0.005-0.15 (M = 10: 19 of 1000),
    # the entry's end
    return ImpactProblem(angle_deg=5.505, horizontal_speed=36.698, vertical_speed=2.617)


def test_the_forward_contact_point_stopping_ends_the_entry_located():
    # d2' falls smoothly through zero (no pole: 4.6 per unit time at the end, measured) while
    # the trailing edge moves on at speed 1: the wetted region no longer grows, and Wagner's
    # condition (an advancing contact point) has no continuation: the water entry ends, the
    # exit begins (not modelled). Located like a regime switch, to step_nominal /
    # EVENT_REFINEMENT
    settings = SolverSettings(modes=3, ventilation=False)
    sol = solve(_front_stop_case(), settings)
    assert sol.stop_reason == 'entry_end', sol.message
    assert 'forward contact point stops advancing' in sol.message
    resolution = sol.step_nominal / EVENT_REFINEMENT
    assert sol.t[-1] < sol.stop_time <= sol.t[-1] + resolution
    # the last state is one resolution or less before d2' = 0: d2' <= 4.6 * resolution
    # = 6.3e-5 there (measured 6.7e-6); twice that bounds it (a stop one nominal step short
    # of the zero would leave up to 4e-3)
    assert 0.0 < sol.dd2[-1] < 2.0 * 4.6 * resolution
    assert sol.wetted_length_max > 0.1 and 0.02 < sol.d2[-1] - sol.d1[-1] < 0.04
    # independent of the located crossing: the line through the last ten samples' d2'
    # (spanning 4.8e-3) crosses zero within three resolutions of the stop (measured 1.1e-5)
    slope, offset = np.polyfit(sol.t[-10:] - sol.t[-1], sol.dd2[-10:], 1)
    assert sol.t[-1] - offset / slope == pytest.approx(sol.stop_time, abs=3.0 * resolution)
    # the stop converges with the step: at half of it within the coarser resolution
    # (measured 3e-8 apart)
    half = solve(_front_stop_case(), SolverSettings(modes=3, ventilation=False,
                                                    dt_max=0.5 * sol.step_nominal))
    assert half.stop_reason == 'entry_end'
    assert half.stop_time == pytest.approx(sol.stop_time, abs=resolution)


def test_a_fall_of_d2_rate_that_its_trend_does_not_predict_is_not_the_entry_end(monkeypatch):
    # 3.94 deg, 40.3, 1.92 m/s, M = 3, ventilated (a review's sweep): the full step after a
    # rear -> Brillouin-Villat jump at t = 0.657758 ends with d2' = -0.078 from +0.216, and
    # the half step with +0.214; the run goes on to alpha_negative at 0.72776 (as at 1/2 and
    # 1/4 of the step, and with event_refinement 2). Had that fall stood at the events'
    # resolution it would not be the entry's end: the step before it rose (0.2122 -> 0.2163)
    problem = ImpactProblem(angle_deg=3.941613037623805, horizontal_speed=40.259547132841675,
                            vertical_speed=1.916208634734788)
    sol = solve(problem, SolverSettings(modes=3))
    assert sol.stop_reason == 'alpha_negative' and sol.stop_time > 0.72
    _half_step_stop(problem, SolverSettings(modes=3), sol)
    assert sol.stop_time == pytest.approx(0.727757, abs=1e-5)    # 0.7277569-0.7277574
    i = int(np.argmin(np.abs(sol.t - 0.6577583349425697)))
    assert sol.t[i] == pytest.approx(0.6577583349425697, abs=1e-12)
    jump = SimpleNamespace(dd2=sol.dd2[i])
    assert not stops.front_stop_on_trend(jump, 8.8e-4, sol.dd2[i - 1], sol.t[i] - sol.t[i - 1])
    # the entry's end itself: d2' at the last state is 0.11 of the last step's fall over the
    # located step (measured), within FRONT_STOP_TREND = 4
    calls = []
    checked = stops.front_stop_on_trend

    def recorded(*args):
        calls.append(checked(*args))
        return calls[-1]

    monkeypatch.setattr(stops, 'front_stop_on_trend', recorded)
    end = solve(_front_stop_case(), SolverSettings(modes=3, ventilation=False))
    assert end.stop_reason == 'entry_end' and calls == [True]


def test_closing_wetted_region_is_resolved_not_stepped_over():
    # eps = 10 deg, V = 3 m/s, M = 3: d2' = 0.06 at the end, the wetted length closes at rate
    # 0.94, ~one nominal step from d2 - d1 = 8e-4. Without the step limit dt <= 0.1 (d2 - d1)
    # / (d1' - d2') a stage stepped past the closure (d2 < d1)
    problem = ImpactProblem(angle_deg=10.0, vertical_speed=3.0)
    sol = solve(problem, SolverSettings(modes=3))
    assert sol.stop_reason == 'plate_exit', sol.message
    w, shrink = _wetted_close(sol)
    assert w[-1] < shrink * sol.step_nominal / EVENT_REFINEMENT
    # consecutive wetted lengths shrink by at most the step fraction 0.1 (+ O(dt) change
    # of the closing rate within a step: 0.12)
    small = w < 1e-3
    ratios = w[1:][small[:-1]] / w[:-1][small[:-1]]
    assert ratios.min() > 0.88
    _half_step_stop(problem, SolverSettings(modes=3), sol)
    assert sol.stop_time == pytest.approx(0.72982, abs=1e-5)     # 0.72981598-0.72981601


def test_ventilated_high_chi_turning_point_is_not_a_missing_root():
    # eps = 3 deg, V = 12 m/s, M = 6, ventilated (chi = 9.2): before, the step over the
    # turning point at t = 0.0871 ended in 'no Brillouin-Villat root' at t = 0.0875. (solve
    # ends earlier, at the free surface's contact with the leading edge at t = 0.0838)
    sol = _first_run(ImpactProblem(angle_deg=3.0, vertical_speed=12.0), SolverSettings(modes=6))
    assert sol.stop_reason == 'free_surface_contact', sol.message
    assert 'diverges' in sol.message
    # the turning point's time as both integrators give it at 1 to 1/8 (Heun) and 1/16
    # (etd4) of their default steps: 0.087089-0.087097 and 0.087103-0.087105 (the rear
    # phases before it differ between the methods at every step: suction episodes entered
    # at a critical point of eq. 17, docs/rear_fold.md); the step over it is ~1e-4
    assert sol.stop_time == pytest.approx(0.08710, abs=2e-5) and sol.dd2[-1] > 100.0


@pytest.mark.parametrize('angle, speed_u, speed_v, stop', [
    (5.0, 30.0, 9.0, 'free_surface_contact'),
    (8.0, 15.0, 3.0, 'alpha_negative'),
    (8.0, 30.0, 3.0, 'alpha_negative')])
def test_bracket_finds_the_first_root_of_e(angle, speed_u, speed_v, stop):
    # E(d1) changes sign more than once between the last wake node and d2 in these impacts
    # of the 12-impact grid (M = 10): a bracket search that jumped ahead (by an extrapolated
    # root, up to 64x in u) passed over the first sign change, reached d2 with E > 0 and
    # stopped with 'no Brillouin-Villat root'; doubling u finds the first root
    sol = solve(ImpactProblem(angle_deg=angle, horizontal_speed=speed_u,
                              vertical_speed=speed_v), SolverSettings(modes=10))
    assert sol.stop_reason == stop, sol.message
    assert 'brillouin_villat' in sol.regime and 'wagner_rear' in sol.regime


def test_bracket_scans_for_the_first_root_the_doubling_steps_over(monkeypatch):
    # eps = 8 deg, U = 15, V = 9 m/s of the 12-impact grid (M = 10): at t = 0.2059 (the root
    # at 0.63 of the interval, measured; Heun's method, retired, met it at 0.2082) the rear
    # phase's d1' turns positive and Kutta + E = 0 is tried ahead of d1. E > 0 up to ~0.6 of
    # the wetted interval, < 0 to ~0.95 and > 0 again next to d2 (where d2' < 0): doubling u
    # = sqrt(d1 - low) stepped from ~0.24 to ~0.96 of it and found no sign change, and the
    # solve ended in 'no Brillouin-Villat root'. The scan of BRACKET_SCAN points finds it.
    tried = []
    original = events.try_kutta

    def record(stepper, t1, ev_rear, dt):
        result = original(stepper, t1, ev_rear, dt)
        if result[1] == 'brillouin_villat':
            # the state, the wake the root solve saw (truncated at d1) and the root
            tried.append((stepper, stepper.wake.copy(), t1, ev_rear, result[0].d1))
        return result

    monkeypatch.setattr(events, 'try_kutta', record)
    problem = ImpactProblem(angle_deg=8.0, horizontal_speed=15.0, vertical_speed=9.0)
    sol = solve(problem, SolverSettings(modes=10))
    assert sol.stop_reason == 'free_surface_contact', sol.message
    stepper, wake, t1, ev, d1 = next(item for item in tried if 0.205 < item[2] < 0.207)
    # the root is the first sign change of E sampled independently on 400 points of the
    # interval (finer than the scan's 64), far ahead of d1: the jump the scan found
    stepper.wake = wake
    fractions = np.linspace(1e-6, 0.999, 400)
    energies = [stepper.kutta_eval(t1, ev.a, ev.ad, ev.d2, ev.d1 + f * (ev.d2 - ev.d1)).e
                for f in fractions]
    first = next(i for i, e in enumerate(energies) if e <= 0.0)
    root_fraction = (d1 - ev.d1) / (ev.d2 - ev.d1)
    assert fractions[first - 1] < root_fraction <= fractions[first]
    assert root_fraction > 0.3 and any(e > 0.0 for e in energies[first:])
    assert stepper.kutta_eval(t1, ev.a, ev.ad, ev.d2, d1).dd2 > 0.0     # a physical root


def test_a_peak_force_at_a_rear_fold_is_named_with_the_peak_of_the_others():
    # eps = 11 deg, U = 15, V = 9 m/s of the 12-impact grid (M = 10, 64 Chebyshev nodes): in
    # its rear phases d1' = K/S1 grows without bound where S1 -> 0 (docs/rear_fold.md), and
    # the force sampled next to such a fold is as large as the sample lies close (1.53 MN/m
    # at d1' = -558 on the developers' machine, against 0.36 MN/m for the others). How close
    # a sample lies is decided by round-off: of the runs with the vertical speed scaled by 1,
    # 1 +- 1e-15 and 1 +- 2e-15, the peak force is a fold sample in 4 (0.37 to 3.6 MN/m) on
    # the developers' machine and in 1 compiled for another CPU (NUMBA_CPU_NAME=generic; the
    # unperturbed run there has none). What holds in every run, and is checked in each: it
    # has fold samples, the peak of the others is the same load (362.0 kN/m, 1e-6), and the
    # warning names a fold sample exactly when it is the peak, with the peak of the others
    # computed here independently. At least five runs, and more (up to twelve) until both
    # branches of the warning have been checked
    aways = []
    branches = set()
    scales = (0.0, 1e-15, -1e-15, 2e-15, -2e-15, 5e-15, -5e-15, 1e-14, -1e-14, 1e-13, -1e-13,
              1e-12)
    for r in scales:
        if len(aways) >= 5 and branches == {True, False}:
            break
        sol = solve(ImpactProblem(angle_deg=11.0, horizontal_speed=15.0,
                                  vertical_speed=9.0 * (1.0 + r)),
                    SolverSettings(modes=10, chebyshev_nodes=64))
        force = np.abs(sol.force_per_span)
        fold = np.array([reg == 'wagner_rear' and abs(rate) > checks.REAR_RATE_FOLD
                         for reg, rate in zip(sol.regime, sol.dd1)])
        assert fold.any() and np.array_equal(fold, checks.fold_samples(sol))
        away = force[~fold].max()
        aways.append(away)
        # the peak away from the folds between the samples too (the note's, the sweep rows'
        # and the summary's): at or above the largest of the other samples, by less than the
        # largest such gain of the 700-impact survey (1.2e-3, docs/validation.md)
        between, t_between = sol.peak_force(folds=False)
        assert away <= between < away * (1.0 + 1.2e-3)
        assert not fold[np.searchsorted(sol.t, t_between)]
        notes = [w for w in sol.warnings if 'fold of eq. (17)' in w]
        i = int(np.argmax(force))
        branches.add(bool(fold[i]))
        if fold[i]:
            assert len(notes) == 1
            assert f'{force[i] / 1e3:.4g} kN/m is a sample' in notes[0]
            assert f'{int(fold.sum())} samples have' in notes[0]
            assert f'the peak force of the others is {between / 1e3:.4g} kN/m' in notes[0]
            assert sol.peak_force()[0] == force[i]      # the peak of all: the fold sample
        else:
            assert notes == [] and force[i] == away
    assert len(aways) >= 5
    assert max(aways) / min(aways) - 1.0 < 1e-6 and 3.5e5 < aways[0] < 3.7e5
    print(f'branches checked: {sorted(branches)} in {len(aways)} runs')
    # the paper's case has no such sample: no warning
    paper = solve(ImpactProblem(), SolverSettings(modes=10, t_end=0.3))
    assert not [w for w in paper.warnings if 'fold' in w]


def test_a_rear_point_with_suction_returns_to_the_kutta_phase_as_finer_steps_do():
    # eps = 11 deg, U = 30, V = 9 m/s of the 12-impact grid with etd4 (docs/rear_fold.md 3):
    # near t = 0.2142 K and S1 of the rear phase pass through zero together; at a quarter of
    # the default step K turns positive first (d1' > 0) and the run returns to a
    # Brillouin-Villat phase there. At the default step S1 turned negative first in one
    # step with K > 0 (d1' < 0, c1 < 0: suction), the run receded with suction to t = 0.2328
    # and its peak stress came out 4.1e-3 high. S1 < 0 is now an event and the Kutta retry.
    problem = ImpactProblem(angle_deg=11.0, horizontal_speed=30.0, vertical_speed=9.0)
    default = SolverSettings(modes=10, integrator='etd4')
    sol = solve(problem, default)
    finer = solve(problem, SolverSettings(modes=10, integrator='etd4',
                                          dt=checks.nominal_step(problem, default) / 4.0))
    assert sol.stop_reason == finer.stop_reason == 'alpha_negative'

    def back_to_kutta(s):
        return [w['t'] for w in s.switches
                if w['from'] == 'wagner_rear' and 0.21 < w['t'] < 0.24]
    # the return within a tenth of the default step (8.8e-4) of the finer run's (measured
    # 2.6e-5 apart, the events' resolutions being 1.4e-5 and 3.4e-6); before, 0.0186 apart
    assert len(back_to_kutta(sol)) == len(back_to_kutta(finer)) == 1
    assert back_to_kutta(sol)[0] == pytest.approx(back_to_kutta(finer)[0], abs=8.8e-5)
    suction = [v for v in sol.violations
               if v['where'] == 'separation_pressure' and 0.2144 < v['t'] < 0.24]
    assert not suction
    # the 0.05 % (measured 3.6e-6; 4.1e-3 before)
    assert sol.peak('sigma_max')[0] == pytest.approx(finer.peak('sigma_max')[0], rel=5e-4)


def test_a_contact_between_two_checks_is_located_to_a_step():
    # the free surface is checked every CHECK_INTERVAL = 0.01: 5 deg, 30, 9 m/s meets the dry
    # plate ahead of d2 0.007 before the check that finds it, and that run interpolates the
    # contact between its last two checks (0.21424, where checks every 0.001 put it at
    # 0.21681). solve runs the impact on again from a state it kept at or before the last
    # check passed, checked at every step from that check: the same steps as a run checked at
    # every step from the start (measured equal to the last bit; allowed 1e-12, round-off),
    # the contact found within a step of the check that finds it
    problem = ImpactProblem(angle_deg=5.0, horizontal_speed=30.0, vertical_speed=9.0)
    settings = SolverSettings()
    step = checks.check_inputs(problem, settings)
    first = integrate(Stepper(problem, settings, step))
    found = float(re.search(r'checked at t = ([0-9.]+)', first.message).group(1))
    assert first.stop_reason == 'free_surface_contact' and first.contact_after < found - 0.005
    solution = solve(problem, settings)
    reference = integrate(Stepper(problem, settings, step), dense_after=settings.t_start)
    assert solution.stop_reason == reference.stop_reason == 'free_surface_contact'
    assert abs(solution.stop_time - reference.stop_time) <= 1e-12
    assert solution.stop_time > first.stop_time + 1e-3
    checked = float(re.search(r'checked at t = ([0-9.]+)', solution.message).group(1))
    assert abs(checked - solution.stop_time) <= solution.step_nominal
    assert len(solution) == len(reference)
    assert np.max(np.abs(solution.sigma_max - reference.sigma_max)) <= 1e-12 * np.max(
        reference.sigma_max)
    # the cost: the first pass's evaluations and those from the state kept on (measured 1849
    # against 1813 for the first pass; a second solve from the start took 1801 more)
    assert first.evaluations < solution.evaluations < 1.5 * first.evaluations


@pytest.mark.parametrize('problem, settings, first_stop', [
    # the contact at the first check, with no check passed before it: located from the start
    # (without the contact's sweep bound: with it, this slam's steps, d2' = 60-122, are so
    # short that its first pass stops only 4.7e-6 after the contact)
    (ImpactProblem(angle_deg=3.0, horizontal_speed=5.0, vertical_speed=20.0),
     SolverSettings(modes=6, contact_sweep=0.0), 'free_surface_contact'),
    # a stop at alpha < 0 whose last state kept shows a contact that no check found
    (ImpactProblem(angle_deg=1.0, horizontal_speed=40.0, vertical_speed=1.0),
     SolverSettings(modes=6), 'alpha_negative'),
    # a Wagner turning point's pole, after the free surface met the dry plate's leading edge
    (ImpactProblem(angle_deg=10.0), SolverSettings(modes=3, ventilation=False), 'pole'),
    (ImpactProblem(angle_deg=5.0, horizontal_speed=15.0, vertical_speed=9.0),
     SolverSettings(modes=10), 'pole'),
])
def test_a_contact_no_check_located_is_located_by_the_second_pass(
        problem, settings, first_stop):
    # measured: the first 0.010203 -> 0.010090, the second alpha < 0 at 0.4587 -> a contact
    # at 0.4538; the poles at 0.52603 and 0.11280
    # -> contacts at the leading edge at 0.52275 and 0.11187 (the latter, of the 12-impact
    # grid, had its peak stress 8.8e-3 high from the samples after its contact); each equal
    # to the run checked at every step from the start (1e-12, as above)
    step = checks.check_inputs(problem, settings)
    first = integrate(Stepper(problem, settings, step))
    if first_stop == 'pole':
        assert first.stop_reason == 'free_surface_contact' and 'diverges' in first.message
    else:
        assert first.stop_reason == first_stop
    assert first.contact_after is not None
    solution = solve(problem, settings)
    reference = integrate(Stepper(problem, settings, step), dense_after=settings.t_start)
    assert solution.stop_reason == reference.stop_reason == 'free_surface_contact'
    assert abs(solution.stop_time - reference.stop_time) <= 1e-12
    assert solution.stop_time < first.stop_time - 1e-4
    assert solution.t[-1] <= solution.stop_time
    assert solution.peak('sigma_max')[0] == pytest.approx(reference.peak('sigma_max')[0],
                                                          rel=1e-12)


def test_a_contact_before_the_leading_edge_is_found_by_the_check_at_the_edge(monkeypatch):
    # 3 deg, 10, 6 m/s, M = 3 (the 700-impact review): the free surface meets the dry plate at
    # x = 0.857 at t = 0.06355, its dry length still 0.23, after the check at 0.06; the
    # wetted region then runs on to the leading edge at 0.0690, whose stop is not checked,
    # with the peak stress 16.5 % and the peak force 2.2 times the contact's. The check at
    # the first step with a dry length of at most 0.02 finds it (gap -3.7e-2 there, as
    # measured), and the second pass locates it, equal to the run checked at every step
    problem = ImpactProblem(angle_deg=3.0, horizontal_speed=10.0, vertical_speed=6.0)
    settings = SolverSettings(modes=3)
    step = checks.check_inputs(problem, settings)
    solution = solve(problem, settings)
    reference = integrate(Stepper(problem, settings, step), dense_after=settings.t_start)
    assert solution.stop_reason == reference.stop_reason == 'free_surface_contact'
    assert abs(solution.stop_time - reference.stop_time) <= 1e-12     # as above
    assert solution.peak('sigma_max')[0] == pytest.approx(reference.peak('sigma_max')[0],
                                                          rel=1e-12)
    assert 1.0 + solution.t[-1] - solution.d2[-1] > 0.2     # inside the dry part
    monkeypatch.setattr(driver, 'EDGE_CHECK', -math.inf)
    unchecked = solve(problem, settings)
    assert unchecked.stop_reason == 'leading_edge_wetted'
    assert unchecked.stop_time > solution.stop_time + 5e-3
    assert unchecked.peak('sigma_max')[0] > 1.1 * solution.peak('sigma_max')[0]
    # where it finds nothing the check changes no step: the paper's plate, non-ventilated,
    # reaches the edge in the same steps (the step at the check's dry length committed by the
    # driver instead of the compiled run: 1e-12, round-off; the check may add eq. (11)
    # findings behind d1 to the violations)
    monkeypatch.undo()
    plain = ImpactProblem(), SolverSettings(ventilation=False)
    edge = solve(*plain)
    monkeypatch.setattr(driver, 'EDGE_CHECK', -math.inf)
    without = solve(*plain)
    assert edge.stop_reason == without.stop_reason == 'leading_edge_wetted'
    assert len(edge) == len(without) and edge.evaluations == without.evaluations
    assert abs(edge.stop_time - without.stop_time) <= 1e-12
    for name in ('sigma_max', 'force_per_span'):
        assert np.allclose(getattr(edge, name), getattr(without, name), rtol=1e-12, atol=0.0)


def test_the_check_before_the_edge_leaves_the_other_checks_where_they_were(monkeypatch):
    # the paper's plate, non-ventilated, by the driver's loop alone (every check visible
    # here), with the check before the edge moved to a dry length of 0.3 so that checks every
    # 0.01 follow it (3, measured): its check times are those without it and one more, at
    # the first step with that dry length; the stop is the same
    problem, settings = ImpactProblem(), SolverSettings(ventilation=False)
    original = free_surface.contact_check

    def checked(edge_length):
        times = []

        def spy(stepper, ev):
            times.append(ev.t)
            return original(stepper, ev)

        monkeypatch.setattr(free_surface, 'contact_check', spy)
        monkeypatch.setattr(driver, 'EDGE_CHECK', edge_length)
        stepper = Stepper(problem, settings, checks.check_inputs(problem, settings))
        stepper.plain_run = False
        return times, integrate(stepper)

    with_edge, solution = checked(0.3)
    without_edge, reference = checked(-math.inf)
    extra = sorted(set(with_edge) - set(without_edge))
    assert len(extra) == 1 and set(without_edge) <= set(with_edge)
    assert len(with_edge) == len(without_edge) + 1
    assert sum(t > extra[0] for t in with_edge) >= 2          # checks after it (3 measured)
    i = int(np.searchsorted(solution.t, extra[0]))
    assert solution.t[i] == extra[0] and 1.0 + solution.t[i] - solution.d2[i] <= 0.3
    assert 1.0 + solution.t[i - 1] - solution.d2[i - 1] > 0.3
    assert solution.stop_reason == reference.stop_reason == 'leading_edge_wetted'
    assert abs(solution.stop_time - reference.stop_time) <= 1e-12


def test_a_contact_inside_a_step_is_landed_on():
    # 11 deg, 20, 7.5 m/s (the bench's sweep): the check at the end of a step finds the free
    # surface on the dry plate's leading edge, its contact interpolated 5e-5 before that
    # step's end. The samples used to end with the step before, 7.8e-4 before the stop, and
    # the peak stress and force, rising into the contact, came out 1.2e-2 and 1.6e-1 low
    # against a run at a quarter of the step. The step is now taken again from its start,
    # landing on the contact: the last sample is the state at the stop
    problem = ImpactProblem(angle_deg=11.0, horizontal_speed=20.0, vertical_speed=7.5)
    solution = solve(problem, SolverSettings())
    finer = solve(problem, SolverSettings(dt_max=8.8e-4 / 4, event_refinement=256,
                                          max_steps=800000))
    assert solution.stop_reason == finer.stop_reason == 'free_surface_contact'
    assert solution.t[-1] == solution.stop_time and finer.t[-1] == finer.stop_time
    # the contact times, each interpolated between two checks a step apart: measured 4.5e-6
    # apart, allowed a tenth of the step (an interpolation across the step's 8.8e-4)
    assert abs(solution.stop_time - finer.stop_time) < 0.1 * solution.step_nominal
    # the 0.05 % for the peak stress (measured 3.8e-5), and for the force, which
    # rises by 1.1e-3 over those 4.5e-6 (dF/dt = 250 F), four times that (measured 1.1e-3)
    assert solution.peak('sigma_max')[0] == pytest.approx(finer.peak('sigma_max')[0],
                                                          rel=5e-4)
    assert solution.peak('force_per_span')[0] == pytest.approx(
        finer.peak('force_per_span')[0], rel=2e-3)
    assert solution.peak('sigma_max')[1] == solution.stop_time
    # the state at the stop is the solver's: a run that lands there through an output time
    # (its last two steps split evenly) agrees to the steps' local error, measured 2.5e-6 in
    # F, 1.5e-6 in sigma_max and 2.6e-9 in d1; a step taken again with the undone step's wake
    # put d1 2.2e-5 and F 2.0e-5 off
    landed = solve(problem, SolverSettings(), pressure_times=(solution.stop_time,))
    i = int(np.argmin(np.abs(landed.t - solution.stop_time)))
    assert landed.t[i] == pytest.approx(solution.stop_time, abs=1e-12)
    assert solution.force_per_span[-1] == pytest.approx(landed.force_per_span[i], rel=1e-5)
    assert solution.sigma_max[-1] == pytest.approx(landed.sigma_max[i], rel=1e-5)
    assert solution.d1[-1] == pytest.approx(landed.d1[i], abs=1e-7)


def test_the_episodes_of_a_step_taken_again_are_recorded_once():
    # 3 deg, 25, 8 m/s: the step taken again to land on its contact starts inside an episode
    # of negative rear singular pressure (eq. 12) that the undone step had extended to its
    # end. Without the episodes restored the list ended "suction 0.122027-0.122907, ahead at
    # 0.122907, suction 0.122401": out of time order, one episode twice
    sol = solve(ImpactProblem(angle_deg=3.0, horizontal_speed=25.0, vertical_speed=8.0),
                SolverSettings())
    assert sol.stop_reason == 'free_surface_contact' and sol.t[-1] == sol.stop_time
    times = [item['t'] for item in sol.violations]
    assert times == sorted(times)
    episodes = [item for item in sol.violations if item['where'] == 'separation_pressure']
    assert all(a['t_end'] < b['t'] for a, b in zip(episodes, episodes[1:]))
    assert episodes[-1]['t_end'] <= sol.stop_time
    # the findings of the check that found the contact are kept, as at a contact not landed on
    assert sol.violations[-1]['where'] == 'ahead' and sol.violations[-1]['t'] > sol.stop_time


def test_a_failure_at_the_end_of_a_compiled_run_keeps_the_runs_steps():
    # 8 deg, 30, 2 m/s at a fixed dt = 0.004: the pending step of the last compiled run leaves
    # 0 < d1 < d2. The run's accepted steps stay and the stop is the last of them, as in the
    # driver's Python loop (measured: 237 samples, 0.667558 both; before, the compiled path
    # stopped at the run's start, 0.651558)
    problem = ImpactProblem(angle_deg=8.0, horizontal_speed=30.0, vertical_speed=2.0)
    settings = SolverSettings(dt=0.004)
    compiled = solve(problem, settings)
    stepper = Stepper(problem, settings, checks.check_inputs(problem, settings))
    stepper.plain_run = False
    python = integrate(stepper)
    assert compiled.stop_reason == python.stop_reason == 'numerical_failure'
    assert 'accepted steps to t = ' in compiled.message
    assert len(compiled) == len(python)
    assert compiled.stop_time == compiled.t[-1]
    assert abs(compiled.stop_time - python.stop_time) <= 1e-12


def test_a_start_state_that_fails_is_a_numerical_failure_with_no_samples():
    # the contract of integrate: a start state that fails its checks ends the solve as a
    # numerical_failure saying why, with no samples (before, the energy balance of the
    # empty solution raised IndexError). The failure is injected: no valid input gives it
    problem, settings = ImpactProblem(), SolverSettings(modes=6)
    stepper = Stepper(problem, settings, checks.check_inputs(problem, settings))

    def fails():
        raise NumericalFailure('the start state is not finite')

    stepper.start_state = fails
    solution = integrate(stepper)
    assert solution.stop_reason == 'numerical_failure'
    assert 'the start state is not finite' in solution.message
    assert len(solution) == 0 and solution.energy_residual.size == 0
    assert solution.stop_time == settings.t_start
    assert all(math.isnan(value) for value in solution.peak_force() + solution.peak_stress())


DATA = os.path.join(os.path.dirname(__file__), 'data')


def _stage_state(name, problem, settings, dt):
    """Return ``(stepper, t, a, a', d2, state)`` at a stage ``dt`` after a stored last state.

    ``data/<name>_state.npz``: the last accepted state of a run before the step whose search
    failed (t, a, a', a'', d1, d2, d2' and the wake's nodes), written from that run on
    2026-12-25 (the code at 5b7e80f). The stage's state is its Taylor polynomial; the wake
    is integrated node by node (no far blocks), so the search's inputs are the same on every
    machine to round-off.
    """
    state = np.load(os.path.join(DATA, f'{name}_state.npz'))
    stepper = Stepper(problem, settings, checks.check_inputs(problem, settings))
    stepper.compress = False
    for x, phi, big_a in zip(state['x'], state['phi'], state['big_a']):
        stepper.wake.append(float(x), float(phi), float(big_a))
    a = state['a'] + state['ad'] * dt + 0.5 * state['add'] * dt * dt
    ad = state['ad'] + state['add'] * dt
    d2 = float(state['d2'] + state['dd2'] * dt)
    return stepper, float(state['t']) + dt, a, ad, d2, state


def _sampled(stepper, t, a, ad, d2, low, count=4000):
    """Return ``d1`` at ``count`` points of ``(low, d2)`` (denser at ``low``) and E, R2 there."""
    d1 = low + (d2 - low) * np.linspace(0.0, 1.0, count + 1)[1:-1] ** 2
    evs = [stepper.kutta_eval(t, a, ad, d2, x) for x in d1]
    return d1, np.array([ev.e for ev in evs]), np.array([ev.r2 for ev in evs])


POLE_CASE = ImpactProblem(angle_deg=14.313831836686294, horizontal_speed=13.588876604721145,
                          vertical_speed=6.152704636227236, pitch_rate=2.9176779818417193)


def test_a_brillouin_villat_root_just_before_a_pole_of_d2_rate_is_found():
    # 14.31 deg, 13.59, 6.15 m/s, pitch rate 2.92 rad/s, M = 6, ventilated (a sweep of 600
    # random impacts): near its end (wetted length 0.0033) a stage 4.4e-4 after t = 0.91607
    # has E > 0 from the last wake node to d1 = 0.926131 and below zero only from there to a
    # pole of d2' = K(d2)/R2 at 0.926155, a band 4e-3 of u_max wide that the bracket's 64
    # points in u step over: "no Brillouin-Villat root" (numerical_failure). Where R2 turns
    # negative between two points the search bisects to the pole's near side
    # (kernel/steps.py's _before_the_pole) and finds the root there
    stepper, t, a, ad, d2, state = _stage_state('pole', POLE_CASE, SolverSettings(modes=6),
                                                4.4e-4)
    low = float(state['x'][-1])
    u_max = math.sqrt(0.999 * (d2 - low))
    u_small = math.sqrt(1e-12 * (d2 - low)) + 1e-7
    scan = [stepper.kutta_eval(t, a, ad, d2, low + u * u) for u in
            (u_small + (u_max - u_small) * i / 64 for i in range(1, 65))]
    # the scan alone: E > 0 wherever R2 > 0, and R2 turns negative once (the pole)
    assert all(ev.e > 0.0 for ev in scan if ev.r2 > 0.0)
    assert sum(1 for one, two in zip(scan, scan[1:]) if one.r2 > 0.0 >= two.r2) == 1
    regime, ev = stepper.brillouin_villat_root(t, a, ad, d2, low, None)
    assert regime == 'brillouin_villat'
    # the root: E = 0 (to the search's tolerance in u; measured -1.7e-7 against E's 2.5 of
    # scale), R2 > 0 (0.49) and d2' small and positive (0.0037) ...
    assert abs(ev.e) < 1e-5 and ev.r2 > 0.0 and 0.0 < ev.dd2 < 0.01
    # ... where 4000 samples of E have their first fall through zero with R2 > 0
    d1, e, r2 = _sampled(stepper, t, a, ad, d2, low)
    first = np.nonzero((e[:-1] > 0.0) & (e[1:] <= 0.0) & (r2[1:] > 0.0))[0][0]
    assert d1[first] <= ev.d1 <= d1[first + 1]
    # the whole impact, whose path near its end is round-off's (a free-surface contact at
    # 0.91687 here; under other arithmetic its wetted region closes first): a physical stop
    sol = solve(POLE_CASE, SolverSettings(modes=6))
    assert sol.stop_reason in ('free_surface_contact', 'plate_exit'), sol.message


EXIT_CASE = ImpactProblem(angle_deg=11.275717120307336, horizontal_speed=24.791639411001782,
                          vertical_speed=3.330756754112018)


def test_no_separation_point_on_the_last_wetted_length_is_the_plate_exit():
    # 11.28 deg, 24.79, 3.33 m/s, M = 10, ventilated (a review's sweep): a stage 1e-4 after
    # t = 0.727879, where the wetted length is 1.2e-4 (below driver.EXIT_LENGTH, closing: d2'
    # = 0.44 < 1), has E > 0 over all of it: the water leaves it at once. A search without a
    # root there is the plate's exit (stops.detachment_exit); on a longer wetted length a
    # numerical failure
    stepper, t, a, ad, d2, state = _stage_state('exit', EXIT_CASE, SolverSettings(modes=10),
                                                1e-4)
    d1, e, _r2 = _sampled(stepper, t, a, ad, d2, t)
    assert e.min() > 0.0                                  # measured 0.008 to 0.43
    with pytest.raises(NoSeparationPoint) as caught:
        stepper.brillouin_villat_root(t, a, ad, d2, t, None)
    last = stepper.kutta_eval(float(state['t']), state['a'], state['ad'], float(state['d2']),
                              float(state['d1']))
    assert last.d2 - last.d1 < driver.EXIT_LENGTH
    stop = stops.detachment_exit(float(state['t']), last, float(state['t']), caught.value,
                                 driver.EXIT_LENGTH)
    assert stop[:2] == ('plate_exit', caught.value.t)
    assert 'no separation point on the last wetted length' in stop[2]
    assert stops.detachment_exit(float(state['t']), last, float(state['t']), caught.value,
                                 1e-5) is None                  # a longer one than the exit's
    # the whole impact: the plate's exit, by this stop or (under other arithmetic) by the
    # closing region's a step later
    sol = solve(EXIT_CASE, SolverSettings(modes=10))
    assert sol.stop_reason == 'plate_exit', sol.message
    assert sol.d2[-1] - sol.d1[-1] < driver.EXIT_LENGTH
