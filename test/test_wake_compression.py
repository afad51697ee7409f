import numpy as np
import pytest

from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.wake import FAR_BLOCK, FarBlock, Wake, WakeQuadrature


def _wake(count=300, seed=3):
    # a nonuniform, nonlinear spline wake on [0, 0.3] (nodes 1e-3 apart on average)
    rng = np.random.default_rng(seed)
    steps = 1e-3 * (0.5 + rng.random(count - 1))
    x = np.concatenate([[0.0], np.cumsum(steps)])
    wake = Wake()
    for xi in x:
        wake.append(xi, -1.1 + 0.5 * xi + 0.3 * np.cos(30 * xi), 0.2 * np.sin(20 * xi) + xi)
    return wake


def _reference(wake, d1, d2, stop):
    # the product integration (hat weights, 8 Gauss points per segment) over nodes 0..stop
    quad = WakeQuadrature(8)
    x, phi, big_a = wake.x[:stop + 1], wake.phi[:stop + 1], wake.big_a[:stop + 1]
    tau, base_minus, base_plus, gap = quad.prepare(x, d1, d2)
    root = np.sqrt(gap)
    # the far part ends at node `stop` < d1: integrate (d1 - xi)^a directly (v = sqrt(d1-xi)
    # is smooth there, the hat weights hold for any sub-interval of [0, d1])
    out = {}
    for name, factor in (('mp', base_minus * root), ('pm', base_plus / root),
                         ('r2', base_plus / (gap * root)), ('mm', base_minus / root)):
        weights = quad.hat(tau, factor)
        out[name] = (weights @ phi, weights @ big_a)
        slopes = np.diff(phi) / np.diff(x), np.diff(big_a) / np.diff(x)
        out[name + "'"] = tuple(quad.box(factor) @ s for s in slopes)
    return out


def test_far_blocks_reproduce_the_product_integration():
    wake = _wake()
    d1, d2 = wake.x[wake.count - 1] + 1e-4, 0.6
    wake.compress(d1)
    far = wake.far_field(d1)
    assert far is not None and len(wake.blocks) >= 2
    i_near, xq, nu, _phi0, _a0 = far
    assert any(b.segments > FAR_BLOCK for b in wake.blocks)       # merged blocks exist
    ref = _reference(wake, d1, d2, i_near)
    root_d, root_g = np.sqrt(d1 - xq), np.sqrt(d2 - xq)
    kernels = {'mp': root_g / root_d, 'pm': root_d / root_g, 'r2': root_d / root_g ** 3,
               'mm': 1.0 / (root_d * root_g)}
    for name, kernel in kernels.items():
        for j in range(2):
            # block interpolation error < 1e-15 relative (24 Chebyshev points at separation
            # 1); the reference's own 8-point quadrature error is ~1e-15 here: 1e-12 relative
            # covers both with margin
            assert kernel @ nu[j] == pytest.approx(ref[name][j], rel=1e-12, abs=1e-14)
    for j in range(2):        # the derivative moments (S1 of the rear phase)
        assert kernels['mp'] @ nu[2 + j] == pytest.approx(ref["mp'"][j], rel=1e-12, abs=1e-14)


def test_merged_block_equals_a_leaf_over_the_union():
    wake = _wake()
    args = (wake.x, wake.phi, wake.big_a)
    first, second = FarBlock.leaf(*args, 0, 32), FarBlock.leaf(*args, 32, 64)
    merged, direct = FarBlock.merge(first, second), FarBlock.leaf(*args, 0, 64)
    # exact polynomial identity; only round-off (the moments are O(1e-2))
    assert np.max(np.abs(merged.nu - direct.nu)) < 1e-15


def _leaf_extended(x, phi, big_a, i0, i1):
    # FarBlock.leaf's sums in extended precision (x86's 80-bit long double): the reference
    # against which the float64 moments' round-off is measured
    ld = np.longdouble
    xs = x[i0:i1 + 1].astype(ld)
    nodes, weights = (np.asarray(v, dtype=ld) for v in np.polynomial.legendre.leggauss(13))
    angles = (2 * np.arange(24, dtype=ld) + 1) * ld(np.pi) / 48
    left, length = xs[:-1], np.diff(xs)
    xg = left + ld(0.5) * length * (nodes[:, None] + 1)
    wg, tau = ld(0.5) * length * weights[:, None], (xg - left) / length
    y = ((xg - (xs[0] + xs[-1]) / 2) / ((xs[-1] - xs[0]) / 2)).ravel()
    terms = ((-1.0) ** np.arange(24) * np.sin(angles))[:, None] / (y[None, :]
                                                                   - np.cos(angles)[:, None])
    basis = terms / terms.sum(axis=0)
    values = [v[i0:i1 + 1].astype(ld) for v in (phi, big_a)]
    rows = [(wg * (v[:-1] + tau * np.diff(v))).ravel() for v in values]
    rows += [(wg * (np.diff(v) / length)).ravel() for v in values]
    return np.array(rows) @ basis.T


def test_block_moments_equal_the_exact_ones():
    # kernel.block_leaf (the Gauss sums for the moments of T_m, then the Lagrange basis) and
    # kernel.block_merge (the children's moments in the parent's basis) against the moments
    # summed in extended precision (_leaf_extended). Each leaf sums 32 x 13 Gauss points; the
    # bound is 64 eps of the largest moment (O(1e-2)) (measured: 18-25 eps, the merged block
    # included; the numpy twin retired from wake.py measured the same)
    if np.finfo(np.longdouble).eps > 1e-18:
        pytest.skip('no extended precision here for the reference moments')
    wake = _wake()
    args = (wake.x, wake.phi, wake.big_a)
    first, second = FarBlock.leaf(*args, 0, 32), FarBlock.leaf(*args, 32, 64)
    union = FarBlock.merge(first, second)
    bound = 64 * np.finfo(float).eps * np.max(np.abs(union.nu))
    for moments, (i0, i1) in ((first.nu, (0, 32)), (second.nu, (32, 64)), (union.nu, (0, 64))):
        exact = _leaf_extended(*args, i0, i1)
        assert np.max(np.abs(moments - exact)) < bound
    # not vacuous: a moment of the next leaf is far outside it
    assert np.max(np.abs(FarBlock.leaf(*args, 64, 96).nu - second.nu)) > 1e3 * bound


def test_truncation_drops_blocks_reaching_the_cut():
    wake = _wake()
    wake.compress(wake.x[wake.count - 1])
    ends = [b.i1 for b in wake.blocks]
    wake.truncate(wake.x[ends[-1]] - 1e-5)
    assert all(b.i1 <= wake.count - 2 for b in wake.blocks)
    assert wake.copy().blocks == wake.blocks


@pytest.mark.parametrize('ventilation', [False, True])
def test_solve_with_and_without_compression_agree(ventilation):
    # the uncompressed path (node by node, the reference method) against the default; M = 6
    # to t = 0.3: ~600 wake nodes (merged blocks of up to 256 segments) and, ventilated, the
    # separation, Brillouin-Villat and rear Wagner phases (5 switches). Differences are
    # round-off amplified by the root solves (tolerance 1e-9 in u): 1e-8 relative.
    problem = ImpactProblem()
    runs = [solve(problem, SolverSettings(modes=6, ventilation=ventilation, t_end=0.3,
                                          wake_compression=flag)) for flag in (False, True)]
    plain, fast = runs
    assert plain.stop_reason == fast.stop_reason and len(plain.t) == len(fast.t)
    assert plain.regime == fast.regime
    np.testing.assert_allclose(fast.force, plain.force, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(fast.d1, plain.d1, rtol=1e-9)
    np.testing.assert_allclose(fast.d2, plain.d2, rtol=1e-12)
    np.testing.assert_allclose(fast.a, plain.a, rtol=1e-9, atol=1e-12)
    assert [s['to'] for s in fast.switches] == [s['to'] for s in plain.switches]
    assert fast.wake_nodes == plain.wake_nodes
    if ventilation:
        assert {'brillouin_villat', 'wagner_rear'} <= set(fast.regime)


def test_free_surface_with_far_blocks_equals_the_node_by_node_sum():
    # eta behind d1 (principal value, blocks on both sides of the point and blocks too close
    # to it) and ahead of d2, on a ventilated state (M = 4 to t = 0.25, d1 - t ~ 0.19, ~1280
    # nodes in 9 blocks), by the far blocks' moments against every segment summed
    from plate_impact_ros.solver.driver import integrate
    from plate_impact_ros.solver.integrator import Stepper
    from plate_impact_ros.solver.free_surface import elevation, wake_arrays
    stepper = Stepper(ImpactProblem(), SolverSettings(modes=4, t_end=0.25), 2e-4)
    sol = integrate(stepper)
    t, a, d1, d2 = sol.t[-1], sol.a[-1], sol.d1[-1], sol.d2[-1]
    ev = stepper.kutta_eval(t, a, sol.a_dot[-1], d2, d1)
    wx, wphi, wa = wake_arrays(stepper, ev)
    blocks = stepper.wake.block_arrays()
    assert len(stepper.wake.blocks) >= 4 and d1 - t > 0.1
    x = np.concatenate([np.linspace(1e-3, d1 - 1e-3, 25), np.linspace(d2 + 0.01, t + 1, 9)])
    near = elevation(stepper.model, t, a, d1, d2, wx, wphi, wa, x)
    far = elevation(stepper.model, t, a, d1, d2, wx, wphi, wa, x, blocks)
    # the moments are exact for the spline and the kernel's interpolant is good to < 1e-15
    # relative; the node-by-node Gauss sums (4 points in v per segment) and round-off over
    # ~5100 terms differ by ~1e-14 (measured 1.8e-15): 1e-12 of the largest |eta|
    assert np.max(np.abs(far - near)) <= 1e-12 * np.max(np.abs(near))
    # the blocks too close to a point by their leaves far from it: the same to 1e-12
    leaves = stepper.wake.leaf_arrays()
    assert leaves[1] * FAR_BLOCK == stepper.wake.blocks[-1].i1 and leaves[1] >= 8
    for leaf in range(leaves[1]):          # the stored moments are the leaves' own
        reference = FarBlock.leaf(stepper.wake.x, stepper.wake.phi, stepper.wake.big_a,
                                  leaf * FAR_BLOCK, (leaf + 1) * FAR_BLOCK).nu
        assert np.allclose(leaves[0][leaf], reference, rtol=1e-13, atol=1e-15)
    by_leaves = elevation(stepper.model, t, a, d1, d2, wx, wphi, wa, x, blocks, leaves)
    assert np.max(np.abs(by_leaves - near)) <= 1e-12 * np.max(np.abs(near))
    assert not np.array_equal(by_leaves, far)          # the leaves were used


def test_blocks_of_the_compiled_runs_are_those_of_the_farblocks():
    # kernel.kutta_run compresses the wake itself and Wake.set_blocks keeps its arrays as
    # block_arrays()'s cache: they must equal the arrays built from the FarBlock objects
    from plate_impact_ros.solver.driver import integrate
    from plate_impact_ros.solver.integrator import Stepper
    stepper = Stepper(ImpactProblem(), SolverSettings(modes=4, t_end=0.25), 2e-4)
    integrate(stepper)
    assert stepper.run_steps > 0 and len(stepper.wake.blocks) >= 4
    kept = stepper.wake.block_arrays()
    stepper.wake._arrays = None
    built = stepper.wake.block_arrays()
    assert all(np.array_equal(k, b) for k, b in zip(kept, built))
    assert kept[2].dtype == built[2].dtype
