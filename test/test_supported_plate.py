"""The plate held by a hull (docs/supported_plate.md).

Prescribed motion against the closed form, a heavy carrier against prescribed motion, a stiff
plate against the static beam, the energy balance, the loads the carrier receives, and the
input checks.
"""

import numpy as np
import pytest
from scipy.integrate import quad

from plate_impact_ros.solver import ImpactProblem, self_similar, solve, SolverSettings
from plate_impact_ros.solver.nondim import SolverInputError


def test_prescribed_rigid_plate_is_the_self_similar_solution():
    # a rigid plate (M = 2) in prescribed constant-velocity motion, separation at the
    # trailing edge: exactly self-similar (model.md) until the forward contact point reaches
    # the leading edge, c t = 1 + t. The wake spline represents phibar_x = B exactly and the
    # contact-point ODE is integrated (etd4: by RK4) on a linear solution: round-off only
    problem = ImpactProblem(motion='prescribed')
    solution = solve(problem, SolverSettings(modes=2, ventilation=False))
    similar = self_similar(problem.chi)
    assert solution.stop_reason == 'leading_edge_wetted', solution.message
    assert solution.stop_time == pytest.approx(1.0 / (similar.c - 1.0), rel=1e-8)
    late = solution.t > 1e-3
    t = solution.t[late]
    assert np.abs(solution.d2[late] / t - similar.c).max() < 1e-8 * similar.c
    assert np.abs(solution.force[late] / t - similar.force_per_t).max() \
        < 1e-8 * similar.force_per_t
    assert np.abs(solution.moment[late] / t ** 2 - similar.moment_per_t2).max() \
        < 1e-8 * similar.moment_per_t2
    # the rigid motion is the given one: constant velocity, no acceleration
    assert np.all(solution.a_ddot == 0.0)
    assert np.allclose(solution.a_dot[:, 0], -problem.chi, rtol=0, atol=1e-15)


def test_free_plate_with_free_motion_is_the_papers_case():
    # the defaults are the paper's free plate: naming them changes nothing (the same
    # operations: mu G = mu I, the weight on psi_0 only)
    settings = SolverSettings(modes=6, t_end=0.3)
    default = solve(ImpactProblem(), settings)
    named = solve(ImpactProblem(supports='free', motion='free', carrier_mass=0.0,
                                carrier_pitch_inertia=0.0, pitch_rate=0.0), settings)
    for name in ('t', 'd1', 'd2', 'force', 'a', 'sigma_max'):
        assert np.array_equal(getattr(default, name), getattr(named, name)), name
    # the free plate in free motion transmits nothing: the water's force is its own inertia
    # and weight (to the round-off of the force, 1e-12 of its peak)
    assert np.abs(default.transmitted_force_per_span).max() \
        < 1e-12 * np.abs(default.force_per_span).max()
    assert np.all(np.isnan(default.support_moment_per_span))


@pytest.fixture(scope='module')
def carrier_ladder():
    settings = SolverSettings(modes=4, t_end=0.3)
    prescribed = solve(ImpactProblem(supports='clamped', motion='prescribed'), settings)
    plate = 8000.0 * 0.05 * 2.5                   # the plate's mass per span [kg/m]
    free = {}
    for ratio in (10.0, 100.0, 1000.0, 10000.0):
        problem = ImpactProblem(supports='clamped', carrier_mass=ratio * plate,
                                carrier_pitch_inertia=ratio * plate * 2.5 ** 2 / 12.0)
        free[ratio] = solve(problem, settings)
    return prescribed, free


def test_heavy_carrier_tends_to_prescribed_motion(carrier_ladder):
    # free motion with a carrier m_c times heavier than the plate: the difference from the
    # prescribed motion falls like 1/m_c (the carrier's deceleration is F / m_c)
    prescribed, free = carrier_ladder
    differences = []
    for ratio, solution in free.items():
        # compare on the common time span, interpolated on the prescribed run's grid
        end = min(solution.t[-1], prescribed.t[-1])
        t = prescribed.t[prescribed.t <= end]
        force = np.interp(t, solution.t, solution.force_per_span)
        reference = prescribed.force_per_span[prescribed.t <= end]
        differences.append(np.abs(force - reference).max() / np.abs(reference).max())
    differences = np.array(differences)
    assert differences[-1] < 1e-3
    # each tenfold carrier divides the difference by 6 to 14 (first order in 1/m_c)
    ratios = differences[:-1] / differences[1:]
    assert np.all((ratios > 6.0) & (ratios < 14.0)), differences


def _static_clamped(q):
    """Return the integrands of the clamped-clamped beam's support moment and reaction.

    Timoshenko's fixed-end formulas (the beam's Green's function): the bending moment theta
    w'' at s = 0 and the force the support at s = 0 receives, for the load q on [0, 1].
    """
    def moment(sigma):
        return sigma * (1.0 - sigma) ** 2 * q(sigma)

    def reaction(sigma):
        return (1.0 - sigma) ** 2 * (1.0 + 2.0 * sigma) * q(sigma)
    return moment, reaction


def test_stiff_clamped_plate_is_the_static_beam_under_the_same_pressure():
    # a clamped plate 1000 times stiffer than the paper's: its lowest period is short
    # against the wetting time, so it carries the pressure quasi-statically; its support
    # moment and reaction then equal the static clamped beam's under the instantaneous
    # pressure, integrated with the beam's Green's function (no modes involved)
    problem = ImpactProblem(supports='clamped', motion='prescribed', flexural_rigidity=2.3e9)
    settings = SolverSettings(modes=14, ventilation=False, t_end=0.3)
    solution = solve(problem, settings)
    mu, kappa = problem.mu, problem.kappa
    for time in (0.1, 0.2, 0.28):
        i = int(np.argmin(np.abs(solution.t - time)))
        t, d1, d2 = solution.t[i], solution.d1[i], solution.d2[i]

        def load(s):
            x = s + t
            inside = d1 < x < d2
            p = solution.pressure(i, np.array([x]))[0] if inside else 0.0
            return p - mu * kappa

        moment, reaction = _static_clamped(load)
        edges = [d1 - t, d2 - t]                 # the pressure's square-root end points
        m0 = quad(moment, 0.0, 1.0, points=edges, limit=200, epsabs=1e-12)[0]
        r0 = quad(reaction, 0.0, 1.0, points=edges, limit=200, epsabs=1e-12)[0]
        scale = problem.force_scale
        m_modal = solution.support_moment_per_span[i, 0] / problem.moment_scale
        r_modal = solution.support_shear_per_span[i, 0] / scale
        # 14 modes: the support moment within 2 %, the reaction (by equilibrium) within 1 %
        # (measured at most 5.6e-3 and 4.3e-3 over the three times: the modal series of the
        # moment at a clamped end converges slowly, and the response is static only to the
        # ratio of its lowest period to the wetting time; the margins are 3.6 and 2.3)
        assert m_modal == pytest.approx(m0, rel=0.02), (time, m_modal, m0)
        assert r_modal == pytest.approx(r0, rel=0.01), (time, r_modal, r0)


def test_energy_balance_closes_and_converges_with_the_step():
    # the work of the pressure and of the carrier equals the change of the kinetic, strain
    # and potential energy, up to the time-discretisation error (second order, the works
    # integrated on the samples by the trapezoidal rule: halving the step quarters it)
    residuals = []
    for dt in (4e-4, 2e-4):
        solution = solve(ImpactProblem(supports='clamped', motion='prescribed'),
                         SolverSettings(modes=6, dt=dt, ventilation=False, t_end=0.2))
        scale = np.abs(solution.pressure_work).max() + np.abs(solution.carrier_work).max()
        residuals.append(np.abs(solution.energy_residual).max() / scale)
        assert solution.strain_energy.max() > 0.01 * scale       # the plate bends
    assert residuals[0] < 1e-4
    assert 2.5 < residuals[0] / residuals[1] < 6.0, residuals


def test_modal_forces_are_the_pressures_projections():
    # the modal forces the energy balance and the transmitted loads use, from eq. (31)'s
    # rows, against int p psi_k by adaptive quadrature of the pressure itself
    from plate_impact_ros.solver import loads
    solution = solve(ImpactProblem(supports='pinned', motion='prescribed'),
                     SolverSettings(modes=5, ventilation=False, t_end=0.2))
    model = solution._model
    f = loads.modal_forces(model, solution.a, solution.a_ddot,
                           solution.force, solution.moment)
    i = len(solution.t) // 2
    t, d1, d2 = solution.t[i], solution.d1[i], solution.d2[i]
    for k in range(model.modes.count):
        def density(x, k=k):
            psi = model.modes.values(np.array([x - t]), derivatives=0)[0][0, k]
            return solution.pressure(i, np.array([x]))[0] * psi
        projection = quad(density, d1, d2, limit=200, epsabs=1e-11, epsrel=1e-10)[0]
        assert f[i, k] == pytest.approx(projection, rel=1e-7, abs=1e-7 * abs(f[i, 0])), k


def test_transmitted_load_is_what_the_supports_receive():
    solution = solve(ImpactProblem(supports='clamped', motion='prescribed'),
                     SolverSettings(modes=6, t_end=0.2))
    shear = solution.support_shear_per_span
    assert np.allclose(shear.sum(axis=1), solution.transmitted_force_per_span,
                       rtol=1e-12, atol=1e-9 * np.abs(shear).max())
    # the stress at the supports is the paper's sigma = E h zeta'' / 2 (per unit eps/L) of
    # the bending moment D zeta'': sigma = E h m / (2 D)
    problem = solution.problem
    expected = problem.youngs_modulus * problem.plate_thickness / (
        2.0 * problem.flexural_rigidity) * solution.support_moment_per_span
    assert np.allclose(solution.sigma_supports, expected, rtol=1e-12,
                       atol=1e-12 * np.abs(expected).max())
    assert np.abs(solution.sigma_supports).max() > 100e6      # a clamped panel's peak


def test_combinations_the_theory_does_not_cover_are_refused_by_name():
    settings = SolverSettings(modes=3, t_end=0.05)
    with pytest.raises(SolverInputError, match="plate.supports = 'free' the plate is not held"):
        solve(ImpactProblem(carrier_mass=1e4), settings)
    with pytest.raises(SolverInputError, match="impact.motion = 'prescribed'"):
        solve(ImpactProblem(supports='clamped', motion='prescribed', carrier_mass=1e4),
              settings)
    with pytest.raises(SolverInputError, match='plate.supports'):
        ImpactProblem(supports='welded')
    rigid = solve(ImpactProblem(supports='clamped', motion='prescribed'),
                  SolverSettings(modes=2, t_end=0.05))
    assert any('the supports change nothing' in note for note in rigid.warnings)
    few = solve(ImpactProblem(supports='clamped', motion='prescribed'), settings)
    assert any('bending moment at the supports needs' in note for note in few.warnings)
    # a pitch rate that turns the plate by more than half its angle over the impact
    # (10 rad/s x 50 ms = 29 deg against 8 deg) is named; a slow one (0.5 rad/s: 1.4 deg) not
    long = SolverSettings(modes=2, t_end=0.5)                # 0.5 L/U = 50 ms
    fast = solve(ImpactProblem(motion='prescribed', pitch_rate=10.0), long)
    assert any('impact.pitch_rate = 10 rad/s' in note for note in fast.warnings)
    slow = solve(ImpactProblem(motion='prescribed', pitch_rate=0.5), long)
    assert not any('impact.pitch_rate' in note for note in slow.warnings)
