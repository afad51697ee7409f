"""The compiled Kutta-phase step (solver/kernel.py, kutta_step) against the Python methods."""

import numpy as np
import pytest

from plate_impact_ros.solver import checks, ImpactProblem, kernel, SolverSettings
from plate_impact_ros.solver.driver import integrate
from plate_impact_ros.solver.integrator import Stepper

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason='numba not installed')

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
    # no Brillouin-Villat root: a diagnosed numerical failure with its message
    'no root': (ImpactProblem(angle_deg=11.0, horizontal_speed=15.0, vertical_speed=6.0),
                dict(modes=3)),
    # the plate leaves the water
    'plate exit': (ImpactProblem(angle_deg=20.0, horizontal_speed=200.0, vertical_speed=1e-3),
                   dict(modes=3)),
}


def _run(problem, overrides, compiled_step):
    settings = SolverSettings(**overrides)
    stepper = Stepper(problem, settings, checks.nominal_step(problem, settings))
    assert stepper.compiled_step and stepper.model.compiled   # the default with numba
    stepper.compiled_step = compiled_step
    return integrate(stepper)


@pytest.mark.parametrize('name', sorted(CASES))
def test_compiled_step_gives_the_same_solve(name):
    problem, overrides = CASES[name]
    reference, compiled = (_run(problem, overrides, flag) for flag in (False, True))
    # the same algorithm on the same kernel: the same decisions and the same floating-point
    # operations, so the solves are equal, not only close
    assert compiled.stop_reason == reference.stop_reason
    assert compiled.message == reference.message
    assert compiled.stop_time == reference.stop_time
    assert compiled.evaluations == reference.evaluations
    assert compiled.regime == reference.regime
    assert compiled.switches == reference.switches
    for field in ('t', 'd1', 'd2', 'force', 'moment', 'e', 'a', 'a_dot', 'a_ddot'):
        assert np.array_equal(getattr(compiled, field), getattr(reference, field),
                              equal_nan=True), field   # e is NaN in rear phases


def test_cases_cover_the_phases_and_stops():
    # the comparison above is only as good as what the cases exercise
    runs = {name: _run(problem, overrides, True) for name, (problem, overrides)
            in CASES.items()}
    regimes = set().union(*(set(run.regime) for run in runs.values()))
    assert {'trailing_edge', 'brillouin_villat', 'wagner_rear'} <= regimes
    stops = {run.stop_reason for run in runs.values()}
    assert {'alpha_negative', 'free_surface_contact', 'numerical_failure',
            'plate_exit'} <= stops
    assert 'E > 0 on the whole wetted interval' in runs['no root'].message
    # the pin rule held d1 at least once (recorded as 'rear_pinned')
    assert any(item['where'] == 'rear_pinned' for item in runs['pin rule 5.5 deg'].violations)
    # the ventilated runs retry the Kutta phase from the rear phase (d1' > 0)
    assert any(s['from'] == 'wagner_rear' and s['to'] == 'brillouin_villat'
               for s in runs['steel M=10 vent'].switches)
