"""The compiled runs (kernel.kutta_run, rear_run) against the driver's Python loop.

On the same compiled steps (``kernel/etd.py``): the loop of ``driver.integrate`` taking every
step itself (the reference), and the plain steps taken by ``kernel.kutta_run`` and
``kernel.rear_run`` (with their halvings across a switch and their free-surface checks).
"""

import math

import numpy as np
import pytest

from plate_impact_ros.solver import checks, free_surface, ImpactProblem, kernel, SolverSettings
from plate_impact_ros.solver.driver import integrate
from plate_impact_ros.solver.integrator import Stepper
from plate_impact_ros.solver.wake import FAR_BLOCK

CASES = {
    # the paper's steel plate, both models (trailing-edge, Brillouin-Villat, rear phases)
    'steel M=10 vent': (ImpactProblem(), dict(modes=10)),
    'steel M=6 non-vent': (ImpactProblem(), dict(modes=6, ventilation=False, t_end=0.3)),
    # the 'pin' rule of the rear phase, 5.5 deg (pinned phases occur)
    'pin rule 5.5 deg': (ImpactProblem(angle_deg=5.5),
                         dict(modes=6, rear_rule='pin', t_end=0.3)),
    # a Wagner turning point: stop free_surface_contact
    'turning point': (ImpactProblem(angle_deg=5.0, horizontal_speed=20.0, vertical_speed=9.0),
                      dict(modes=3)),
    # the free-surface check finds the dry plate ahead touched: stop free_surface_contact
    # interpolated from the previous check (the runs make the checks: kernel._run_check)
    'contact ahead': (ImpactProblem(angle_deg=5.0, horizontal_speed=30.0, vertical_speed=9.0),
                      dict(modes=10)),
    # the Brillouin-Villat root found by the bracket's scan (E > 0 at every doubling of u)
    'scanned root': (ImpactProblem(angle_deg=11.0, horizontal_speed=15.0,
                                   vertical_speed=6.0), dict(modes=3)),
    # the plate leaves the water
    'plate exit': (ImpactProblem(angle_deg=20.0, horizontal_speed=200.0, vertical_speed=1e-3),
                   dict(modes=3)),
    # the forward contact point stops advancing: d2' through zero, halved to the events'
    # resolution by the driver after the runs hand back the step (stop entry_end)
    'entry end': (ImpactProblem(angle_deg=5.505, horizontal_speed=36.698, vertical_speed=2.617),
                  dict(modes=3, ventilation=False)),
    # landings on output times (pressure and free surface) and the stop at t_end
    'landings': (ImpactProblem(), dict(modes=4, t_end=0.25)),
    # the step limit: a diagnosed numerical failure after max_steps steps
    'step limit': (ImpactProblem(), dict(modes=3, t_end=0.35, max_steps=400)),
}
OUTPUT_TIMES = {'landings': dict(pressure_times=(0.05, 0.1, 0.2), free_surface_times=(0.15,))}


def _run(name, plain_run=True):
    problem, overrides = CASES[name]
    settings = SolverSettings(**overrides)
    stepper = Stepper(problem, settings, checks.nominal_step(problem, settings))
    assert stepper.plain_run                                # the default
    stepper.plain_run = plain_run
    solution = integrate(stepper, **OUTPUT_TIMES.get(name, {}))
    solution.run_steps = stepper.run_steps
    return solution


#: the compiled runs and the driver's loop call the same compiled steps (equal to the last
#: bit here), but from different compiled callers, which the compiler may inline and order
#: differently on another machine: their values are compared to 1e-12 (absolute, in the
#: nondimensional units of O(1) values, and relative), far above the round-off of the few
#: thousand steps' sums and far below the method's error of ~1e-5; their decisions exactly
ROUNDOFF = 1e-12


def _close(mine, theirs, where):
    """Assert ``mine`` equals ``theirs``: structures and strings exactly, numbers to ROUNDOFF."""
    if isinstance(theirs, dict):
        assert mine.keys() == theirs.keys(), where
        for key in theirs:
            _close(mine[key], theirs[key], f'{where}[{key!r}]')
    elif isinstance(theirs, (list, tuple)):
        assert len(mine) == len(theirs), where
        for k, (m, t) in enumerate(zip(mine, theirs)):
            _close(m, t, f'{where}[{k}]')
    elif isinstance(theirs, (str, bool, type(None))):
        assert mine == theirs, where
    else:
        mine, theirs = np.asarray(mine, dtype=float), np.asarray(theirs, dtype=float)
        assert mine.shape == theirs.shape, where
        assert np.array_equal(np.isnan(mine), np.isnan(theirs)), where   # e: NaN when rear
        assert np.allclose(mine, theirs, rtol=ROUNDOFF, atol=ROUNDOFF, equal_nan=True), where


@pytest.mark.parametrize('name', sorted(CASES))
def test_compiled_runs_give_the_same_solve(name):
    reference = _run(name, plain_run=False)
    assert reference.run_steps == 0
    compiled = _run(name)
    # the same algorithm on the same kernel: the same decisions, the same values to
    # round-off (ROUNDOFF; the message's numbers are printed to 5 digits)
    assert compiled.stop_reason == reference.stop_reason
    assert compiled.message == reference.message
    assert compiled.evaluations == reference.evaluations
    assert compiled.regime == reference.regime
    assert [(s['from'], s['to']) for s in compiled.switches] == [
        (s['from'], s['to']) for s in reference.switches]
    _close(compiled.stop_time, reference.stop_time, 'stop_time')
    _close(compiled.switches, reference.switches, 'switches')
    _close(compiled.violations, reference.violations, 'violations')
    for field in ('t', 'd1', 'd2', 'force', 'moment', 'e', 'k1', 'dd1', 'dd2',
                  'singular_rear', 'singular_front', 'residual18', 'a', 'a_dot', 'a_ddot'):
        _close(getattr(compiled, field), getattr(reference, field), field)
    _close(compiled.pressure_snapshots, reference.pressure_snapshots, 'pressure_snapshots')
    _close(compiled.free_surface, reference.free_surface, 'free_surface')


def test_plain_runs_take_most_steps():
    # kernel.kutta_run and kernel.rear_run are the path of the steps, not an exception: on
    # the paper's case they take most of the steps of both kinds of phase (the others:
    # events, checks, compressions, truncations across a far block)
    run = _run('steel M=10 vent')
    assert run.run_steps > 0.8 * run.steps
    assert {'trailing_edge', 'brillouin_villat', 'wagner_rear'} <= set(run.regime)


def test_cases_cover_the_phases_and_stops():
    # the comparison above is only as good as what the cases exercise
    runs = {name: _run(name) for name in CASES}
    regimes = set().union(*(set(run.regime) for run in runs.values()))
    assert {'trailing_edge', 'brillouin_villat', 'wagner_rear'} <= regimes
    stops = {run.stop_reason for run in runs.values()}
    assert {'alpha_negative', 'free_surface_contact', 'numerical_failure',
            'plate_exit', 'entry_end'} <= stops
    assert runs['scanned root'].stop_reason == 'leading_edge_wetted'
    assert 'step limit 400 reached' in runs['step limit'].message
    assert runs['landings'].stop_reason == 't_end'
    assert len(runs['landings'].pressure_snapshots) == 3 and runs['landings'].free_surface
    assert 'touches the dry plate ahead' in runs['contact ahead'].message
    # violations of eq. (11) behind d1 found by the checks, reported and passed
    assert any(item['where'] == 'behind' for item in runs['steel M=10 vent'].violations)
    # the pin rule held d1 at least once (recorded as 'rear_pinned')
    assert any(item['where'] == 'rear_pinned' for item in runs['pin rule 5.5 deg'].violations)
    # the ventilated runs retry the Kutta phase from the rear phase (d1' > 0)
    assert any(s['from'] == 'wagner_rear' and s['to'] == 'brillouin_villat'
               for s in runs['steel M=10 vent'].switches)


@pytest.mark.parametrize('name', ['contact ahead', 'steel M=10 vent'])
def test_run_check_is_the_drivers_check(name, monkeypatch):
    # kernel._run_check (the runs' free-surface check on the wake's buffers) against
    # free_surface.contact_check (on free_surface.wake_arrays) at every check of the Python
    # path: both call kernel.contact_gaps, and the two ways of ending the wake at d1 give the
    # same verdict and the same smallest gap ahead (the driver interpolates a contact time
    # from it), bit for bit
    problem, overrides = CASES[name]
    settings = SolverSettings(**overrides)
    stepper = Stepper(problem, settings, checks.nominal_step(problem, settings))
    stepper.plain_run = False
    seen = []
    drivers_check = free_surface.contact_check

    def both(stepper, ev):
        found, smallest = drivers_check(stepper, ev)
        wake = stepper.wake
        violation, gap = kernel._run_check(
            ev.t, ev.a, ev.d1, ev.d2, wake.x, wake.phi, wake.big_a, wake.count,
            wake.block_arrays(), stepper.run_constants, FAR_BLOCK,
            stepper._check_args())
        seen.append((bool(found), smallest.get('ahead', math.inf), violation, gap))
        return found, smallest

    monkeypatch.setattr(free_surface, 'contact_check', both)
    integrate(stepper)
    assert len(seen) > 10
    assert all(found == violation for found, _, violation, _ in seen)
    assert all(mine == theirs for _, theirs, _, mine in seen)
    assert any(found for found, *_ in seen) and not all(found for found, *_ in seen)
