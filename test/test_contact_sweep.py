"""The step resolves the forward contact point's sweep over the highest retained mode.

``solver.contact_sweep`` (``checks.contact_advance``, ``kernel._step_bounds``): the contact
point advances at most ``contact_sweep / lambda_(M-1)`` along the plate a step (``d2 - t``, the
mode shapes being ``psi_k(x - t)``), the phase of the highest retained elastic mode's shape
that the pressure, singular at ``d2``, sweeps (``docs/integrator2.md`` section 2, "The
contact's sweep"). Checked against independent eigenvalues,
on the steps of a fast slam of the users' panel, and by the convergence of its peak stress in
the bound.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from plate_impact_ros.perf.bench import hull_panel, hull_panel_settings
from plate_impact_ros.solver import ImpactProblem, SolverSettings, checks, solve
from plate_impact_ros.solver.nondim import SolverInputError

# the users' panel (config/hull_panel.yaml, clamped, M = 10) in a fast slam: 3 deg, 15 m/s,
# 7 m/s down, d2' about 10 through the middle of the impact (the contact point moving along
# the plate at d2' - 1)
FAST = dict(angle_deg=3.0, horizontal_speed=15.0, vertical_speed=7.0)


def clamped_root(k):
    """Return the k-th positive root of cos(x) cosh(x) = 1 (clamped-clamped, free-free)."""
    return brentq(lambda x: math.cos(x) * math.cosh(x) - 1.0, (k + 0.5) * math.pi - 0.5,
                  (k + 0.5) * math.pi + 0.5)


@pytest.fixture(scope='module')
def fast_slam():
    """Return the fast slam's problem, its file's settings, its converged peak stress and stop."""
    problem = ImpactProblem(**dict(hull_panel(), **FAST))
    base = dict(hull_panel_settings())
    # the reference: a step of 2.2e-4 (lambda_9 d2' h = 0.06); at half of it the peak stress
    # moves by 1e-7
    reference = solve(problem, SolverSettings(**dict(base, dt_max=2.2e-4, contact_sweep=0.0)))
    return problem, base, reference.peak_stress()[0], reference.stop_time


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
    # below 1e-3 rad a fast slam takes hundreds of thousands of steps: refused, naming it
    with pytest.raises(SolverInputError, match='solver.contact_sweep = 0.0001 rad'):
        SolverSettings(contact_sweep=1e-4)


def test_every_step_of_a_fast_slam_keeps_its_contact_within_the_bound(fast_slam):
    # at 20 steps per T_2 (dt_max unbound) the panel's step T_2/20 = 4e-3 lets the contact
    # point sweep up to 1.15 rad of lambda_9 along the plate a step (measured); with the
    # bound every step sweeps at most 0.5, within the change of d2' over a step, which the
    # bound takes at the step's start (measured 0.5163: 3.3 %; 5 % allowed). Every step is a
    # sample (a landing may add one), so a sample interval is at most a step.
    problem, base = fast_slam[:2]
    highest = clamped_root(8)
    sweeps = {}
    for sweep in (0.0, 0.5):
        solution = solve(problem, SolverSettings(**dict(base, dt_max=0.01, steps_per_period=20,
                                                        contact_sweep=sweep)))
        assert len(solution) >= solution.steps
        along = np.diff(solution.d2) - np.diff(solution.t)
        sweeps[sweep] = highest * float(np.max(np.abs(along)))
    assert sweeps[0.5] <= 0.5 * 1.05
    assert sweeps[0.0] > 1.0


def test_the_peak_stress_of_a_fast_slam_converges_in_the_bound(fast_slam):
    # the same slam at 20 steps per T_2: without the bound its peak stress errs by 1.8e-3
    # (measured +1.781e-3), beyond the 0.05 % goal of issue 21; with 0.5, 0.25 and 0.125 rad
    # by +1.14e-4, -8.5e-6 and -7.8e-7: at least second order in the bound (measured factors
    # 13.4 and 10.9 a halving; 4 asked). The slam ends where the wetted region and the free
    # surface ahead of it reach the leading edge together: at the edge (the reference, at
    # 0.093847) or at a contact just before it (0.25 rad: 4.2e-5 before), either within 1e-4.
    problem, base, converged, stop = fast_slam
    error = {}
    for sweep in (0.0, 0.5, 0.25, 0.125):
        solution = solve(problem, SolverSettings(**dict(base, dt_max=0.01, steps_per_period=20,
                                                        contact_sweep=sweep)))
        assert solution.stop_reason in ('leading_edge_wetted', 'free_surface_contact')
        assert abs(solution.stop_time - stop) < 1e-4
        error[sweep] = abs(solution.peak_stress()[0] / converged - 1.0)
    assert error[0.0] > 1e-3
    assert error[0.5] < 5e-4
    assert error[0.25] < error[0.5] / 4.0
    assert error[0.125] < error[0.25] / 4.0


def test_the_bound_leaves_the_papers_case_alone():
    # the paper's plate at its default step: its contact point sweeps at most 0.24 rad of
    # lambda_9 along the plate a step (measured; t = 0.4215, d2' = 11 near its stop), so the
    # bound never binds and the solve is the one without it (the same steps)
    plain = solve(ImpactProblem(), SolverSettings(contact_sweep=0.0))
    bounded = solve(ImpactProblem(), SolverSettings())
    assert bounded.evaluations == plain.evaluations
    assert bounded.steps == plain.steps
    assert abs(bounded.stop_time - plain.stop_time) <= 1e-12
    assert bounded.peak_stress()[0] == pytest.approx(plain.peak_stress()[0], rel=1e-12)
