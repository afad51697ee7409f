"""The compiled right-hand side (solver/kernel.py) against the numpy path (hydro.py)."""

import math

import numpy as np
import pytest

from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver import kernel
from plate_impact_ros.solver.chebyshev import ChebyshevRule
from plate_impact_ros.solver.hydro import HydroModel, KUTTA, PINNED, REAR
from plate_impact_ros.solver.modes import ModeSet
from plate_impact_ros.solver.wake import Wake

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason='numba not installed')

FIELDS = ('dd1', 'dd2', 'k1', 'k2', 'r2', 's1', 'e', 'force', 'moment', 'c1', 'c2',
          'phi_new', 'a_new', 'residual17', 'residual18', 'rate_free')
ARRAYS = ('add', 'modal', 'omega_tt')


def _wake(count, seed=5):
    # a nonuniform, nonlinear spline wake on [0, ~0.3] (nodes 1e-3 apart on average)
    rng = np.random.default_rng(seed)
    x = np.concatenate([[0.0], np.cumsum(1e-3 * (0.5 + rng.random(count - 1)))])
    wake = Wake()
    for xi in x:
        wake.append(xi, -1.1 + 0.5 * xi + 0.3 * np.cos(30 * xi), 0.2 * np.sin(20 * xi) + xi)
    return wake


def _state(modes, seed):
    rng = np.random.default_rng(seed)
    a = 0.01 * rng.standard_normal(modes) / (1.0 + np.arange(modes)) ** 2
    a[:2] = (0.4, 0.1)
    return a, 0.3 * rng.standard_normal(modes) / (1.0 + np.arange(modes)) ** 2


def _compare(numpy_ev, compiled_ev):
    # same operations in another summation order, and the modes by angle addition: both are
    # round-off (~1e-15 relative per value); 1e-11 relative leaves room for the condition of
    # the 10x10 mass system (~1e2) and the cancellations in K and R2, and still fails on any
    # real difference of the equations (a wrong term changes values at 1e-3 or more)
    for name in FIELDS:
        want, got = getattr(numpy_ev, name), getattr(compiled_ev, name)
        if want is None or (isinstance(want, float) and np.isnan(want)):
            assert got is None or np.isnan(got), name
        else:
            assert got == pytest.approx(want, rel=1e-11, abs=1e-12), name
    for name in ARRAYS:
        want, got = getattr(numpy_ev, name), getattr(compiled_ev, name)
        scale = max(np.max(np.abs(want)), 1e-300)
        assert np.max(np.abs(got - want)) <= 1e-11 * scale, name


@pytest.mark.parametrize('kind', [KUTTA, REAR, PINNED])
@pytest.mark.parametrize('compressed', [False, True])
@pytest.mark.parametrize('modes', [2, 10])
def test_kernel_matches_the_numpy_evaluation(kind, compressed, modes):
    numpy_model = HydroModel(0.16, 0.24, 0.28, modes)
    compiled_model = HydroModel(0.16, 0.24, 0.28, modes, compiled=True)
    wake = _wake(400)
    last = wake.x[wake.count - 1]
    t, d2 = 0.2, last + 0.25
    d1 = last + 2e-4 if kind == KUTTA else last - 3e-4
    if compressed:
        wake.compress(d1)
    far = wake.far_field(d1) if compressed else None
    assert (far is not None) == compressed
    a, ad = _state(modes, seed=modes)
    if kind == KUTTA:
        x, phi, big_a = wake.view(1)
        x[-1] = d1
    else:           # the truncated wake of the rear phase ends at d1
        n = int(np.searchsorted(wake.x[:wake.count], d1))
        x = np.append(wake.x[:n], d1)
        phi = np.append(wake.phi[:n], wake.values_at(d1)[0])
        big_a = np.append(wake.big_a[:n], wake.values_at(d1)[1])
    results = []
    for model in (numpy_model, compiled_model):
        results.append(model.evaluate(t, a, ad, d1, d2, x.copy(), phi.copy(), big_a.copy(),
                                      kind, far))
    _compare(*results)
    assert results[1].kind == kind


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


@pytest.mark.parametrize('ventilation', [False, True])
def test_solves_with_both_kernels_agree(ventilation):
    # M = 6 to t = 0.3 (ventilated: trailing-edge, Brillouin-Villat and rear phases)
    problem = ImpactProblem()
    runs = [solve(problem, SolverSettings(modes=6, t_end=0.3, ventilation=ventilation,
                                          kernel=name, integrator='heun'))
            for name in ('numpy', 'numba')]
    assert [run.kernel for run in runs] == ['numpy', 'numba']
    assert len(runs[0].t) == len(runs[1].t)
    assert [s['to'] for s in runs[0].switches] == [s['to'] for s in runs[1].switches]
    # round-off differences carried through ~1000 steps: the Brillouin-Villat root is
    # solved to 1e-9 in u, so d1 agrees to ~1e-10 and the loads to far below 1e-8 relative
    for name in ('force', 'd1', 'd2', 'moment'):
        want, got = getattr(runs[0], name), getattr(runs[1], name)
        assert np.max(np.abs(got - want)) <= 1e-8 * np.max(np.abs(want)), name


def test_numba_kernel_is_the_default_when_available():
    assert SolverSettings().kernel == 'auto'
    run = solve(ImpactProblem(), SolverSettings(modes=2, t_end=0.01))
    assert run.kernel == ('numba' if kernel.AVAILABLE else 'numpy')


def test_compiled_free_surface_matches_numpy():
    # the wake sum of eta (free_surface.elevation) behind d1 (principal value) and ahead of
    # d2, on a ventilated state with d1 > t (M = 4 to t = 0.25)
    from plate_impact_ros.solver.driver import integrate
    from plate_impact_ros.solver.free_surface import elevation, wake_arrays
    from plate_impact_ros.solver.integrator import Stepper
    settings = SolverSettings(modes=4, t_end=0.25)
    stepper = Stepper(ImpactProblem(), settings, 2e-4)
    sol = integrate(stepper)
    t, a, d1, d2 = sol.t[-1], sol.a[-1], sol.d1[-1], sol.d2[-1]
    assert d1 > t + 0.01
    ev = stepper.rear_eval(t, a, sol.a_dot[-1], d2, d1) if sol.regime[-1] == 'wagner_rear' \
        else stepper.kutta_eval(t, a, sol.a_dot[-1], d2, d1)
    wx, wphi, wa = wake_arrays(stepper, ev)
    x = np.concatenate([np.linspace(t + 1e-3, d1 - 1e-3, 9), np.linspace(d2 + 0.01, t + 1, 9)])
    for blocks, leaves in ((None, None), (stepper.wake.block_arrays(), None),
                           (stepper.wake.block_arrays(), stepper.wake.leaf_arrays())):
        stepper.model.compiled = True
        compiled = elevation(stepper.model, t, a, d1, d2, wx, wphi, wa, x, blocks, leaves)
        stepper.model.compiled = False
        reference = elevation(stepper.model, t, a, d1, d2, wx, wphi, wa, x, blocks, leaves)
        # same sums in another order (and the principal-value mask): round-off only
        assert np.max(np.abs(compiled - reference)) <= 1e-12 * np.max(np.abs(reference))


def test_warm_up_compiles_the_signatures_a_solve_uses():
    # the node and `make env` warm the kernels up so that no impact compiles: a ventilated
    # solve with far blocks, rear phases and contact checks must add no new signature
    kernel.warm_up()
    functions = (kernel.evaluate_compiled, kernel.surface_elevation, kernel.kutta_step,
                 kernel.rear_step, kernel.kutta_run, kernel.rear_run, kernel.resolve_kutta,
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
    model = HydroModel(0.16, 0.24, 0.28, 7, nodes=0, compiled=True)   # the adaptive ladder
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
