"""The step resolves the forward contact point's sweep over the highest retained mode.

``solver.contact_sweep`` (``checks.contact_advance``, ``kernel._step_bounds``): the contact
point ``d2`` advances at most ``contact_sweep / lambda_(M-1)`` a step, the phase of the
highest retained elastic mode's shape that the pressure, singular at ``d2``, sweeps
(``docs/integrator2.md`` section 2, "The step"). Checked against independent eigenvalues,
on the steps of a fast slam of the users' panel, and by the convergence of its peak stress in
the bound.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from plate_impact_ros.perf.bench import hull_panel, hull_panel_settings
from plate_impact_ros.solver import ImpactProblem, SolverSettings, checks, solve

# the users' panel (config/hull_panel.yaml, clamped, M = 10) in a fast slam: 3 deg, 15 m/s,
# 7 m/s down, d2' about 10 through the middle of the impact
FAST = dict(angle_deg=3.0, horizontal_speed=15.0, vertical_speed=7.0)


def clamped_root(k):
    """Return the k-th positive root of cos(x) cosh(x) = 1 (clamped-clamped, free-free)."""
    return brentq(lambda x: math.cos(x) * math.cosh(x) - 1.0, (k + 0.5) * math.pi - 0.5,
                  (k + 0.5) * math.pi + 0.5)


@pytest.fixture(scope='module')
def fast_slam():
    """Return the fast slam's problem, its file's settings and its converged peak stress."""
    problem = ImpactProblem(**dict(hull_panel(), **FAST))
    base = dict(hull_panel_settings())
    # the reference: a step of 2.2e-4 (lambda_9 d2' h = 0.06); at half of it the peak stress
    # moves by 1e-7
    reference = solve(problem, SolverSettings(**dict(base, dt_max=2.2e-4, contact_sweep=0.0)))
    return problem, base, reference.peak_stress()[0]


def test_the_advance_bound_is_the_sweep_over_the_highest_retained_mode():
    # lambda_(M-1): the 8th elastic root for M = 10, cos cosh = 1 for clamped and free ends
    # (26.7035...), k pi for pinned ends (8 pi); none for the rigid plate or a zero sweep
    for supports, highest in (('clamped', clamped_root(8)), ('free', clamped_root(8)),
                              ('pinned', 8.0 * math.pi)):
        problem = ImpactProblem(supports=supports) if supports != 'free' else ImpactProblem()
        advance = checks.contact_advance(problem, SolverSettings(modes=10, contact_sweep=0.5))
        assert advance == pytest.approx(0.5 / highest, rel=1e-10)
    assert checks.contact_advance(ImpactProblem(), SolverSettings(modes=2)) == 0.0
    assert checks.contact_advance(ImpactProblem(), SolverSettings(contact_sweep=0.0)) == 0.0
    assert SolverSettings().contact_sweep == 0.5


def test_every_step_of_a_fast_slam_keeps_its_contact_within_the_bound(fast_slam):
    # at 20 steps per T_2 (dt_max unbound) the panel's step T_2/20 = 4e-3 would let d2 sweep
    # 1.26 rad of lambda_9 a step (measured); with the bound every step sweeps at most 0.5,
    # within the change of d2' over a step, which the bound takes at the step's start
    # (measured 0.5145: 2.9 %; 5 % allowed). A sample per step: the samples are the steps.
    problem, base, _ = fast_slam
    highest = clamped_root(8)
    sweeps = {}
    for sweep in (0.0, 0.5):
        solution = solve(problem, SolverSettings(**dict(base, dt_max=0.01, steps_per_period=20,
                                                        contact_sweep=sweep)))
        assert len(solution) == solution.steps
        sweeps[sweep] = highest * float(np.max(np.diff(solution.d2)))
    assert sweeps[0.5] <= 0.5 * 1.05
    assert sweeps[0.0] > 1.0


def test_the_peak_stress_of_a_fast_slam_converges_in_the_bound(fast_slam):
    # the same slam at 20 steps per T_2: without the bound its peak stress errs by 1.8e-3
    # (measured +1.781e-3), beyond the 0.05 % goal of issue 21; with 0.5, 0.25 and 0.125 rad
    # by +5.5e-5, -6.8e-6 and -4.7e-7: at least second order in the bound (measured factors
    # 8.1 and 14.5 a halving; 4 asked)
    problem, base, converged = fast_slam
    error = {}
    for sweep in (0.0, 0.5, 0.25, 0.125):
        solution = solve(problem, SolverSettings(**dict(base, dt_max=0.01, steps_per_period=20,
                                                        contact_sweep=sweep)))
        assert solution.stop_reason == 'leading_edge_wetted'
        error[sweep] = abs(solution.peak_stress()[0] / converged - 1.0)
    assert error[0.0] > 1e-3
    assert error[0.5] < 5e-4
    assert error[0.25] < error[0.5] / 4.0
    assert error[0.125] < error[0.25] / 4.0


def test_the_bound_leaves_the_papers_case_alone():
    # the paper's plate at its default step: d2' of 1-4 sweeps at most 0.1 rad of lambda_9 a
    # step, so the bound never binds and the solve is the one without it (the same steps)
    plain = solve(ImpactProblem(), SolverSettings(contact_sweep=0.0))
    bounded = solve(ImpactProblem(), SolverSettings())
    assert bounded.evaluations == plain.evaluations
    assert bounded.steps == plain.steps
    assert abs(bounded.stop_time - plain.stop_time) <= 1e-12
    assert bounded.peak_stress()[0] == pytest.approx(plain.peak_stress()[0], rel=1e-12)
