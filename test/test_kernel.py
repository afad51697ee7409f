"""The compiled kernel's parts against independent computations (solver/kernel/).

The kernel is the solver's one implementation of the right-hand side, the free surface, the
steps and the stress search. Its numpy twins (``hydro.py``'s evaluation, ``free_surface.py``'s
elevation, the numpy blocks and stress search) were retired after these tests had shown them
equal (1e-11 relative per evaluation in every phase, 1e-8 over whole solves, 1e-12 for the
elevation); here its parts are checked against the mode set's direct formulas, numpy's
linear algebra and abs-argmax, and the model's arrays.
"""

import math

import numpy as np
import pytest

from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver import kernel
from plate_impact_ros.solver.chebyshev import ChebyshevRule
from plate_impact_ros.solver.hydro import HydroModel
from plate_impact_ros.solver.modes import ModeSet


def test_kernel_modes_match_the_mode_set():
    # angle and exponent addition over the symmetric nodes against the direct formulas
    modes, rule = ModeSet(12), ChebyshevRule(33)      # odd N: the middle node y = 0 too
    c, r = 0.37, 0.21
    values = np.empty((3, rule.count, modes.count))
    kernel._modes(modes.lam, modes.by_mode, rule.y, c, r, values)
    direct = modes.values(c + r * rule.y)
    for order in range(3):
        scale = np.max(np.abs(direct[order]))
        # 1e-13 of the largest value: round-off of products of exponentials of ~lambda r
        assert np.max(np.abs(values[order] - direct[order])) < 1e-13 * scale


def test_the_compiled_kernel_is_the_only_one():
    assert SolverSettings().kernel == 'auto'
    run = solve(ImpactProblem(), SolverSettings(modes=2, t_end=0.01))
    assert run.kernel == 'numba'
    from plate_impact_ros.solver import SolverInputError
    with pytest.raises(SolverInputError, match="kernel = 'numpy' is retired.*NUMBA_DISABLE_JIT"):
        SolverSettings(kernel='numpy')


def test_warm_up_compiles_the_signatures_a_solve_uses():
    # the node and `make env` warm the kernels up so that no impact compiles: a ventilated
    # solve with far blocks, rear phases and contact checks must add no new signature
    kernel.warm_up()
    functions = (kernel.evaluate_compiled, kernel.surface_elevation, kernel.etd_kutta_step,
                 kernel.etd_rear_step, kernel.kutta_run, kernel.rear_run, kernel.resolve_kutta,
                 kernel.block_leaf, kernel.block_merge)
    before = [list(f.signatures) for f in functions]
    # every entry point is ready (compiled in this process, or loaded from the disk cache:
    # a compilation also lists the signatures of the calls between kernels)
    assert all(before)
    run = solve(ImpactProblem(), SolverSettings(modes=6, t_end=0.3))
    assert 'wagner_rear' in run.regime and run.wake_nodes > 200
    assert [list(f.signatures) for f in functions] == before


def test_kernels_compile_without_a_writable_cache():
    # numba refuses cache=True for a function whose source has no writable cache location
    # (here: source '<string>'); `compiled` then compiles without the disk cache
    namespace = {}
    exec('def twice(x):\n    return 2.0 * x\n', namespace)
    with pytest.raises(RuntimeError, match='cannot cache'):
        kernel.njit(cache=True)(namespace['twice'])
    function = kernel.compiled(nogil=True)(namespace['twice'])
    assert function(3.5) == 7.0


def test_unknown_kernel_is_refused_by_name():
    from plate_impact_ros.solver import SolverInputError
    with pytest.raises(SolverInputError, match="kernel = 'fast': valid values are 'auto'"):
        SolverSettings(kernel='fast')


def test_stress_peaks_first_maximum_and_nan():
    # kernel.stress_peaks as numpy's abs-argmax: the first of equal maxima, and a NaN sample
    # gives NaN at its first NaN station
    a = np.array([[1.0, 0.0], [0.0, -2.0], [np.nan, 1.0]])
    table = np.array([[1.0, -3.0, 3.0], [0.5, 0.5, -1.0]])
    peak, where = kernel.stress_peaks(a, table, 2.0, np.ones((2, 2)), 0.5)
    reference = np.abs((a @ table) * 2.0)
    assert list(where[:2]) == list(np.argmax(reference[:2], axis=1)) == [1, 2]
    assert np.array_equal(peak[:2], reference[[0, 1], [1, 2]])
    assert math.isnan(peak[2]) and where[2] == 0


def test_stress_peaks_skip_only_intervals_that_cannot_hold_the_maximum():
    # the paper's elastic case: the stations between every 8th one are evaluated only where
    # the curvature bound allows the maximum; the result equals the full table's (infinite
    # bounds: every station evaluated), value and first station, for every sample
    solution = solve(ImpactProblem(), SolverSettings(modes=10, t_end=0.25))
    modes = solution._model.modes
    stations = np.linspace(0.0, 1.0, solution.settings.stress_stations)
    table = np.ascontiguousarray(modes.values(stations)[2].T)
    bounds = modes.derivative_bounds((2, 4))
    scale = float(solution.groups['stress_scale'])
    a = np.ascontiguousarray(solution.a)
    full = kernel.stress_peaks(a, table, scale, np.full((2, modes.count), np.inf), 0.0025)
    pruned = kernel.stress_peaks(a, table, scale, bounds, float(stations[1]))
    assert np.array_equal(pruned[0], full[0]) and np.array_equal(pruned[1], full[1])
    assert np.array_equal(solution.sigma_max, full[0] * 1.0)
    # the bound is not vacuous: psi^(4) = lambda^4 psi, |psi| <= 2 on [0, 1] for these modes
    psi = modes.values(np.linspace(0.0, 1.0, 2001), derivatives=4)
    assert np.all(np.abs(psi[4]).max(axis=0)[2:] <= bounds[1, 2:])
    assert np.all(np.abs(psi[2]).max(axis=0)[2:] <= bounds[0, 2:])


def test_mass_system_against_numpy_and_singular():
    # kernel._mass_system (eq. 31 with the added mass -projector P, Cholesky's factorisation):
    # a'' against numpy's solve of the same system, the modal forces f0 - M_add a''; an
    # exactly singular matrix (no plate mass, no wetted nodes) gives ok False
    rng = np.random.default_rng(3)
    half = rng.normal(size=(6, 6))           # W as the rules' are: symmetric, -W definite
    pt, operator = rng.normal(size=(4, 6)), -(half @ half.T) - 0.1 * np.eye(6)
    singular, omega_tt0, a = rng.normal(size=6), rng.normal(size=6), rng.normal(size=4)
    stiffness, gravity, rr, mu = rng.uniform(1.0, 2.0, 4), rng.normal(size=4), 0.3, 0.16
    plate = np.zeros((7, 6))                 # evaluate_compiled's rows: 4 omega_tt0, 5 singular
    plate[4], plate[5] = omega_tt0, singular
    projector = rr * pt @ operator
    f0 = pt @ singular + projector @ omega_tt0
    # the free plate's mu I, and a supported plate's mu G (the Gram matrix of clamped modes:
    # rigid-elastic entries) plus a carrier's mass and pitch inertia
    supported = mu * ModeSet(4, 'clamped').gram + np.diag([3.0, 5.0, 0.0, 0.0])
    for mass in (mu * np.eye(4), supported):
        matrix = mass - projector @ pt.T
        for first in (0, 2):                 # free motion, prescribed motion (elastic rows)
            system, matrices, ok = kernel._mass_system(pt, operator, plate, rr, mass,
                                                       float(first), stiffness, gravity, a)
            add = np.zeros(4)
            add[first:] = np.linalg.solve(matrix[first:, first:],
                                          (f0 - stiffness * a - gravity)[first:])
            assert ok
            # Cholesky against LU of a well-conditioned 4 x 4 system: round-off
            assert np.allclose(system[1], add, rtol=1e-12, atol=1e-12)
            assert np.allclose(system[2], f0 + projector @ pt.T @ add, rtol=1e-12, atol=1e-12)
            assert np.all(system[1][:first] == 0.0)
            # the wet mass of the exponential integrator: mass - matrices[1] (round-off)
            assert np.allclose(mass - matrices[1], matrix, rtol=1e-13, atol=1e-13)
    _system, _matrices, ok = kernel._mass_system(np.zeros((4, 6)), operator, plate, rr,
                                                 np.zeros((4, 4)), 0.0, stiffness, gravity, a)
    assert not ok


def test_packed_constants_unpack_to_the_models_arrays():
    # hydro.packed_constants puts the kernel's constants in one array (one reference count
    # per call instead of ten); kernel._unpack's views are the model's arrays and rule_for's
    # rule at every rung of the ladder
    model = HydroModel(0.16, 0.24, 0.28, 7, nodes=0)   # the adaptive ladder
    packed, layout, lam_max, first = model._constants
    assert len(layout) == len(kernel.LAYOUT_FIELDS) and packed.ndim == 1 and first == 0.0
    for r in (1e-4, 0.05, 0.2, 0.5):
        (lam, by_mode, y, w_minus, w_plus, operator, unit, weights2, stiffness, gravity,
         mass, level) = kernel._unpack(packed, layout, lam_max, r)
        rule = model.rule_for(r)
        assert model.rules[level] is rule
        for view, array in ((lam, model.modes.lam), (by_mode, model.modes.by_mode),
                            (y, rule.y), (w_minus, rule.w_minus), (w_plus, rule.w_plus),
                            (operator, rule.weighted_operator), (unit, model.quad.unit),
                            (weights2, model.quad.point_weights),
                            (stiffness, model.stiffness), (gravity, model.gravity),
                            (mass, model.mass)):
            assert np.array_equal(view, array)
    assert len({model.rule_for(r).count for r in (1e-4, 0.05, 0.2, 0.5)}) > 1


def test_weighted_operators_are_symmetric_and_negative_definite():
    # kernel._mass_system forms M_add = -r^2 P^T W P on and above its diagonal and solves
    # mu I + M_add by Cholesky: W of every rule of the ladder must be symmetric to round-off
    # (its entries are sums over the N nodes: N eps of the largest; measured 1.5-5.9 eps)
    # and -W positive definite
    for rule in HydroModel(0.16, 0.24, 0.28, 10, nodes=0).rules:
        w = rule.weighted_operator
        assert np.max(np.abs(w - w.T)) <= rule.count * np.finfo(float).eps * np.max(np.abs(w))
        assert np.linalg.eigvalsh(-0.5 * (w + w.T)).min() > 0.0
