"""The adaptive Chebyshev rule (solver.chebyshev_nodes = 0): its bound, its choice, its solves."""

import math

import numpy as np
import pytest
from numpy.polynomial import chebyshev as cheb

from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.chebyshev import COEFFICIENT_BOUND, LADDER, reach
from plate_impact_ros.solver.hydro import HydroModel
from plate_impact_ros.solver.modes import ModeSet


@pytest.mark.parametrize('count', LADDER[:-1])
@pytest.mark.parametrize('centre', [0.3, 0.5, 0.75])
def test_mode_coefficients_at_the_reach_are_below_the_bound(count, centre):
    # the bound of chebyshev.reach against the modes themselves: on a wetted interval with
    # lambda_max r = reach(N), the Chebyshev coefficients of degree >= N of every mode
    # (interpolated at 160 points, exact to round-off for these entire functions) are at most
    # the bound 2 (x/2)^N / N! = COEFFICIENT_BOUND, for each elastic mode of M = 20
    modes = ModeSet(20)
    lam_max = modes.lam.max()
    r = reach(count) / lam_max
    r = min(r, centre, 1.0 - centre)          # the interval must lie on the plate
    x = lam_max * r
    y = np.cos(np.pi * (np.arange(160) + 0.5) / 160)
    values = modes.values(centre + r * y, derivatives=0)[0]
    bound = 2.0 * (x / 2.0) ** count / math.gamma(count + 1.0)
    assert bound <= COEFFICIENT_BOUND * (1.0 + 1e-12)
    for k in range(2, 20):
        coefficients = cheb.chebfit(y, values[:, k], 159)
        scale = max(1.0, np.abs(values[:, k]).max())
        # the basis coefficients of the modes are O(1): a factor 2 of margin
        assert np.abs(coefficients[count:]).max() <= 2.0 * bound * scale + 1e-14, k


def test_reach_solves_the_bound():
    for count in LADDER:
        x = reach(count)
        assert 2.0 * (x / 2.0) ** count / math.gamma(count + 1.0) == pytest.approx(
            COEFFICIENT_BOUND, rel=1e-9)


def test_rule_grows_with_the_wetted_length_and_the_modes():
    rigid, elastic, fine = (HydroModel(0.16, 0.24, 0.28, m, nodes=0) for m in (2, 10, 20))
    assert rigid.rule_for(0.5).count == LADDER[0]           # polynomial plate functions
    counts = [elastic.rule_for(r).count for r in (0.01, 0.2, 0.3, 0.45, 0.5)]
    assert counts == sorted(counts) and counts[0] == 8 and counts[-1] == 32
    assert fine.rule_for(0.5).count == 48                   # lambda_19 r = 29 at r = 0.5
    fixed = HydroModel(0.16, 0.24, 0.28, 20, nodes=32)
    assert {fixed.rule_for(r).count for r in (0.01, 0.5)} == {32}


#: how closely two quadratures of one impact can agree: the spread of its root solves of E = 0.
#: The inner stages stop their secant 1e4 times sooner than the committed end (1e-9 in u =
#: sqrt(d1 - low), kernel.STAGE_LOOSER, docs/integrator2.md section 2), so a 1e-13 change of
#: the quadrature can move a stage's root by the secant's last step and the force with it
#: (measured 4.0e-10 in the peak force, 1.2e-10 in the peak stress, 1.8e-11 in the stop; 8
#: fixed nodes differ by 1.9e-7; Heun's method, which solved every root to 1e-9, agreed to
#: 1.7e-13)
QUADRATURE_AGREEMENT = 1e-9


@pytest.mark.parametrize('ventilation', [True, False])
def test_adaptive_rule_reproduces_64_nodes(ventilation):
    # the paper's steel plate (M = 10): the ventilated case wets at most 0.36 (8 to 16
    # nodes), the non-ventilated one the whole plate (8 to 32 nodes). Measured against 64
    # fixed nodes: the same switches, and within the integrator's root solves
    runs = [solve(ImpactProblem(), SolverSettings(modes=10, ventilation=ventilation,
                                                  chebyshev_nodes=n)) for n in (64, 0)]
    fixed, adaptive = runs
    rel = QUADRATURE_AGREEMENT
    assert adaptive.stop_reason == fixed.stop_reason
    assert [s['to'] for s in adaptive.switches] == [s['to'] for s in fixed.switches]
    for name in ('force_per_span', 'sigma_max'):
        assert adaptive.peak(name)[0] == pytest.approx(fixed.peak(name)[0], rel=rel)
    assert adaptive.stop_time == pytest.approx(fixed.stop_time, rel=rel)


@pytest.mark.slow
def test_adaptive_rule_resolves_twenty_modes_on_the_whole_plate():
    # M = 20 non-ventilated wets the whole plate: lambda_19 r = 29 needs 48 nodes, and 32
    # fixed nodes (the default before the adaptive rule) are off by 1e-6 in the peak force;
    # the adaptive rule agrees with 64 nodes to 6e-14 (measured)
    runs = {n: solve(ImpactProblem(), SolverSettings(modes=20, ventilation=False,
                                                     chebyshev_nodes=n)) for n in (64, 32, 0)}
    force = {n: run.peak('force_per_span')[0] for n, run in runs.items()}
    assert abs(force[32] / force[64] - 1.0) > 1e-7
    assert force[0] == pytest.approx(force[64], rel=1e-11)
