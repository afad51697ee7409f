"""The time stepper: prescribed rigid motion, convergence, the paper's steel plate (no vent)."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from plate_impact_ros.solver import checks, ImpactProblem, self_similar, solve, SolverSettings
from plate_impact_ros.solver.driver import integrate
from plate_impact_ros.solver.hydro import HydroModel
from plate_impact_ros.solver.integrator import Stepper

PHYSICAL_STOPS = ('alpha_negative', 'leading_edge_wetted')


def test_prescribed_constant_velocity_reproduces_self_similar_solution():
    # A very heavy rigid plate (mu = 1e12, no gravity) moves at constant velocity: the full
    # stepper (wake marching, d2 ODE, pressure) must give d2 = c t and F = (F/t) t.
    problem = ImpactProblem(gravity=0.0)
    settings = SolverSettings(modes=2, ventilation=False, t_end=0.35, dt=2e-3)
    stepper = Stepper(problem, settings, settings.dt)
    stepper.model = HydroModel(1e12, problem.theta, 0.0, 2, settings.chebyshev_nodes,
                               settings.wake_gauss)
    solution = integrate(stepper)
    similar = self_similar(problem.chi)
    assert solution.stop_reason == 't_end'
    assert solution.d2[-1] < solution.t[-1] + 1.0          # still inside the plate
    late = solution.t > 1e-3
    # the self-similar state is exactly representable (phibar_x = B, A = a x linear, d2'
    # constant): what remains is wake quadrature at the start (8e-8 at t = 1e-6, decaying;
    # measured for t > 1e-3 at most 3.8e-10 with etd4, 2.3e-12 with Heun's method)
    assert np.abs(solution.d2[late] / solution.t[late] - similar.c).max() < 1e-8
    assert np.abs(solution.force[late] / solution.t[late] / similar.force_per_t - 1).max() < 1e-8
    assert np.abs(solution.moment[late] / solution.t[late] ** 2
                  / similar.moment_per_t2 - 1).max() < 1e-8
    assert np.abs(solution.e[late] * np.sqrt(solution.t[late])
                  / similar.e_sqrt_t - 1).max() < 1e-8
    assert np.all(solution.d1 == solution.t)


@pytest.mark.slow
def test_mode_convergence_non_ventilated():
    values = {}
    for modes in (4, 6, 8, 10, 12):
        sol = solve(ImpactProblem(), SolverSettings(modes=modes, ventilation=False,
                                                    t_end=0.3, dt=1e-4))
        values[modes] = (sol.c2[-1], np.abs(sol.sigma_mid).max(), sol.trailing_edge_depth[-1])
    # successive differences decrease with M
    diffs = [np.abs(np.subtract(values[m + 2], values[m])) for m in (4, 6, 8, 10)]
    assert np.all(diffs[-1] < diffs[0])


@pytest.fixture(scope='module')
def steel_rigid():
    return solve(ImpactProblem(), SolverSettings(modes=2, ventilation=False),
                 pressure_times=(0.20, 0.39))


@pytest.fixture(scope='module')
def steel_elastic():
    return solve(ImpactProblem(), SolverSettings(modes=10, ventilation=False),
                 pressure_times=(0.20, 0.39))


def test_steel_rigid_non_ventilated_runs_to_physical_stop(steel_rigid):
    sol = steel_rigid
    assert sol.stop_reason in PHYSICAL_STOPS, sol.message
    # the paper's runs end near t = 0.42-0.47 (Figs. 2-5); our value is in docs/validation.md
    assert 0.40 < sol.stop_time < 0.50
    assert np.all(sol.d1 == sol.t) and set(sol.regime) == {'trailing_edge'}
    # only its time derivative is integrated: eq. (18) itself must stay satisfied
    assert np.abs(sol.residual18).max() < 1e-4
    assert np.all(sol.sigma_max < 1e-6)         # a rigid plate does not bend
    assert np.all(np.diff(sol.d2) > 0)           # Wagner: the contact point advances
    assert np.all(sol.alpha <= sol.alpha[0]) and sol.alpha[-1] < 0.1 * sol.alpha[0]
    assert len(sol.pressure_snapshots) == 2
    for snap in sol.pressure_snapshots:
        # the non-ventilated plate has a sub-atmospheric zone behind mid-plate (paper, ref. 7)
        assert snap['p'].min() < 0.0 < snap['p'].max()


def test_steel_elastic_non_ventilated_runs_to_physical_stop(steel_elastic, steel_rigid):
    sol = steel_elastic
    assert sol.stop_reason in PHYSICAL_STOPS, sol.message
    assert 0.40 < sol.stop_time < 0.50
    assert np.abs(sol.residual18).max() < 1e-4
    peak = sol.sigma_max.max()
    # Fig. 5(a) dash-dotted: non-ventilated elastic bending stress of order 100-200 MPa
    assert 80e6 < peak < 300e6
    # the elastic modes stay small compared with the rigid motion (max_t |a_k| decays)
    amplitude = np.abs(sol.a).max(axis=0)
    assert np.all(amplitude[3:] < amplitude[2])
    # contact point of the elastic plate close to the rigid one (high rigidity, Fig. 4a)
    common = min(len(sol.t), len(steel_rigid.t))
    t_common = np.linspace(0.05, 0.4, 8)
    c2_e = np.interp(t_common, sol.t, sol.c2)
    c2_r = np.interp(t_common, steel_rigid.t, steel_rigid.c2)
    assert common > 0 and np.abs(c2_e - c2_r).max() < 0.05


def test_plate_state_and_si_outputs(steel_elastic):
    sol = steel_elastic
    i = len(sol.t) // 2
    s = np.linspace(0.0, 1.0, 101)
    state = sol.plate_state(i, s)
    groups = sol.groups
    assert np.allclose(state['stress'][50], sol.sigma_mid[i], rtol=1e-12)
    assert np.abs(state['stress']).max() <= sol.sigma_max[i] * (1 + 1e-9) + 1.0
    wet = state['wetted']
    assert wet.any() and not wet.all()
    assert np.all(state['pressure'][~wet] == 0.0)
    # the paper's scales of its case (8 deg, rho_F 1000 kg/m^3, U 25 m/s, L 2.5 m): force per
    # span eps rho_F U^2 L = 0.13962634 x 1000 x 625 x 2.5 = 218 166.1565 N/m, time L/U = 0.1 s
    assert groups['force_scale'] == pytest.approx(218166.1565, rel=1e-9)
    assert sol.time_scale == pytest.approx(0.1, rel=1e-15)
    assert np.allclose(sol.force_per_span, sol.force * 218166.1565, rtol=1e-9, atol=0.0)
    assert np.allclose(sol.physical_time, sol.t * 0.1, rtol=1e-14, atol=0.0)
    # alpha, the plate's angle to the water: the least-squares slope of its deflection over
    # its length, 12 int zeta (s - 1/2) ds (the elastic modes are orthogonal to the rigid
    # rotation psi_1 = sqrt(3) (2s - 1)), by Simpson's rule on the 101 stations (its error on
    # the elastic modes measured <= 3e-10 of alpha at a quarter, half and the end)
    from scipy.integrate import simpson
    slope = 12.0 * simpson(state['deflection'] * (s - 0.5), x=s) / 2.5     # L = 2.5 m
    assert slope == pytest.approx(sol.alpha[i], rel=1e-8)
    # the pressure at arbitrary points (eq. 15 from the Chebyshev series) integrates to the
    # modal force f_0 of the stepper: the d2 singularity c2 sqrt((x-d1)/(d2-x)) exactly
    # (pi r c2), the rest by adaptive QUADPACK (QAGS never evaluates the end points)
    d1, d2 = sol.d1[i], sol.d2[i]
    c2 = sol.singular_front[i]

    def regular(x):
        return sol.pressure(i, np.array([x]))[0] - c2 * math.sqrt((x - d1) / (d2 - x))

    integral = 0.5 * math.pi * (d2 - d1) * c2 + quad(regular, d1, d2, epsabs=1e-11,
                                                     epsrel=1e-10, limit=200)[0]
    assert abs(integral - sol.force[i]) < 1e-8 * abs(sol.force[i])


def test_peak_stress_search_equals_the_whole_table(steel_elastic):
    # Solution._stress_max searches |sigma| over the stations by the compiled kernel
    # (kernel.stress_peaks: bounded intervals, no BLAS, sums in mode order), which must find
    # the same peaks as numpy's whole (samples x stations) table. These are products of
    # different shapes (OpenBLAS picks its kernel, and so the order of the M products of a
    # sum, by processor and block shape), so they agree to round-off, not bit for bit: each
    # entry sum_k a_k psi_k'' has an error of at most gamma_M sum_k |a_k psi_k''| (Higham,
    # "Accuracy and Stability of Numerical Algorithms", eq. 3.5), and the scaling adds one
    # rounding; two computations of one entry differ by at most twice that
    sol = steel_elastic
    stations = np.linspace(0.0, 1.0, sol.settings.stress_stations)
    table = np.abs(sol._stress(stations))
    where = np.argmax(table, axis=1)
    best = table[np.arange(len(where)), where]
    second = sol._model.modes.values(stations)[2]
    m = sol.a.shape[1]
    eps = np.finfo(float).eps
    # the round-off bound of every entry of the table, as a multiple of its absolute sum
    bound = 2.0 * (m + 2) * eps * (np.abs(sol.a) @ np.abs(second.T)) \
        * sol.groups['stress_scale']
    rows = np.arange(len(where))

    def assert_same_peaks(peak, index):
        # the peak is the table's maximum to round-off, and the station found holds it: a
        # station other than the table's may be picked only where the two tie to round-off
        assert np.all(np.abs(peak - best) <= bound[rows, where] + bound[rows, index])
        assert np.all(np.abs(table[rows, index] - best) <= bound[rows, where]
                      + bound[rows, index])
        assert np.mean(index == where) > 0.99

    assert bound.max() < 1e-12 * best.max()      # the bound is round-off, not a tolerance
    assert_same_peaks(*sol._stress_max(stations))
    # the same function on the same data: the same operations in the same order
    assert np.array_equal(sol.sigma_max_position, stations[sol._stress_max(stations)[1]])
    assert sol.sigma_max.max() > 80e6            # the case bends (not a trivial zero table)
    # the stress at mid-plate and the trailing-edge depth (einsum) against the products
    # (different products, and the mode values at s = 0.5 alone against those in the
    # table: numpy's exp, cos and sin take other (SIMD) paths for one value than for 401,
    # each within 4 ulp of its term (numpy's documented accuracy); the terms of psi_k'' are
    # at most derivative_bounds in magnitude: two evaluations, 4 ulp each, one rounding more)
    mid = np.argmin(np.abs(stations - 0.5))
    assert stations[mid] == 0.5
    terms = np.abs(sol.a) @ sol._model.modes.derivative_bounds((2,))[0]
    assert np.all(np.abs(sol.sigma_mid - sol._stress(np.array([0.5]))[:, 0])
                  <= bound[:, mid] + 10.0 * eps * terms * sol.groups['stress_scale'])
    edge = sol._model.modes.values(np.array([0.0]), derivatives=0)[0][0]
    assert np.allclose(sol.trailing_edge_depth, sol.groups['eps'] * (sol.a @ edge),
                       rtol=1e-12, atol=1e-15)


def test_slow_descent_plate_exit_is_a_physical_stop():
    # V = 1 m/s: d2' falls below the trailing edge's speed 1 and the wetted region closes
    # (the paper: "for small vertical velocity V, the plate may also exit the fluid")
    sol = solve(ImpactProblem(vertical_speed=1.0), SolverSettings(modes=2))
    assert sol.stop_reason == 'plate_exit', sol.message
    assert (sol.d2 - sol.d1)[-1] < 1e-3 and sol.alpha[-1] > 0.0
    assert sol.dd2[-1] < 1.0 and sol.stop_time >= sol.t[-1]


def test_wagner_turning_point_is_free_surface_contact():
    # eps = 10 deg, M = 3: the bent plate meets the free surface ahead over a finite length;
    # d2' = K(d2)/R2 diverges as R2 -> 0 and then turns negative. Not a numerical failure.
    # (The run stops at the pole; solve then finds the free surface on the dry plate's leading
    # edge 0.0033 before it: test_solver_robustness.py, the second pass.)
    problem = ImpactProblem(angle_deg=10.0)
    settings = SolverSettings(modes=3, ventilation=False)
    sol = integrate(Stepper(problem, settings, checks.check_inputs(problem, settings)))
    assert sol.stop_reason == 'free_surface_contact', sol.message
    assert 'diverges' in sol.message
    assert sol.dd2[-1] > 20.0 and sol.c2[-1] < 1.0 and sol.alpha[-1] > 0.0
    assert sol.t[-1] <= sol.stop_time < sol.t[-1] + 1e-3
