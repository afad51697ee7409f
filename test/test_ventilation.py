"""Early water detachment (issue 4): regimes, switches, the paper's steel-plate findings."""

import numpy as np
import pytest

from plate_impact_ros.solver import checks, ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.driver import integrate
from plate_impact_ros.solver.integrator import Stepper
from plate_impact_ros.solver.free_surface import elevation, wake_arrays


@pytest.fixture(scope='module')
def rigid():
    return solve(ImpactProblem(), SolverSettings(modes=2), pressure_times=(0.20, 0.39))


@pytest.fixture(scope='module')
def elastic():
    return solve(ImpactProblem(), SolverSettings(modes=10), pressure_times=(0.20, 0.39),
                 free_surface_times=(0.37,))


@pytest.fixture(scope='module')
def elastic_no_vent():
    return solve(ImpactProblem(), SolverSettings(modes=10, ventilation=False))


def rear_entries(sol, after):
    return [s for s in sol.switches if s['to'] == 'wagner_rear' and s['t'] >= after]


def test_rigid_separation_leaves_trailing_edge_near_0_09(rigid):
    # paper Fig. 4(a): t0 = 0.09 for the rigid plate (read to +-0.01 from the text)
    assert abs(rigid.t0_separation - 0.09) < 0.01
    # rigid plates keep d1' > 0: one switch, trailing edge -> Brillouin-Villat, no rear phase
    assert [(s['from'], s['to']) for s in rigid.switches] == [
        ('trailing_edge', 'brillouin_villat')]
    assert np.all(np.diff(rigid.d1) > 0)
    assert rigid.stop_reason == 'alpha_negative'
    assert abs(rigid.stop_time - 0.42) < 0.03           # runs end near t = 0.42


def test_elastic_separation_lasting_departure_near_0_16(elastic):
    assert elastic.stop_reason == 'alpha_negative', elastic.message
    # paper: t0 = 0.16 for the elastic plate (M = 10)
    assert abs(elastic.t0_separation - 0.16) < 0.01
    # several switches to the rear Wagner condition and back between t0 and 0.42 (paper:
    # nine; we find six, docs/validation.md): at least three, each returning except a last
    entries = rear_entries(elastic, elastic.t0_separation)
    assert len(entries) >= 3
    returns = [s for s in elastic.switches if s['from'] == 'wagner_rear'
               and s['t'] >= elastic.t0_separation]
    assert len(returns) >= len(entries) - 1
    for switch in elastic.switches:
        assert switch['resolution'] <= elastic.step_nominal / 32    # located events
    regimes = set(elastic.regime)
    assert regimes == {'trailing_edge', 'brillouin_villat', 'wagner_rear'}


def test_wetted_length_below_one_third(elastic):
    mask = elastic.t <= 0.42
    assert (elastic.d2 - elastic.d1)[mask].max() < 1.0 / 3.0


def test_principal_coordinates_decay_fast(elastic):
    amplitude = np.abs(elastic.a).max(axis=0)
    k = np.arange(2, 10)
    slope = np.polyfit(np.log(k), np.log(amplitude[2:]), 1)[0]
    # paper: O(k^-5) over the first 8 elastic modes; we find k^-4.4 (docs/validation.md):
    # asserted as a decay faster than k^-3.5 and not faster than k^-6
    assert -6.0 < slope < -3.5


def test_ventilated_versus_non_ventilated(elastic, elastic_no_vent):
    times = np.array([0.2, 0.25, 0.3])
    force_v = np.interp(times, elastic.t, elastic.force)
    force_n = np.interp(times, elastic_no_vent.t, elastic_no_vent.force)
    # no suction on the ventilated plate: higher force once d1 > t (true to t = 0.33 here;
    # later the rigid motions diverge, see docs/validation.md)
    assert np.all(force_v > force_n)
    late = np.array([0.3, 0.35, 0.4])
    # its angle decays faster and its trailing edge rises faster (Fig. 3)
    assert np.all(np.interp(late, elastic.t, elastic.alpha)
                  < np.interp(late, elastic_no_vent.t, elastic_no_vent.alpha))
    assert np.all(np.interp(late, elastic.t, elastic.trailing_edge_depth)
                  > np.interp(late, elastic_no_vent.t, elastic_no_vent.trailing_edge_depth))
    # its bending stress is lower (Fig. 5a)
    assert elastic.sigma_max.max() < elastic_no_vent.sigma_max.max()


def test_no_suction_in_brillouin_villat_phases(elastic, rigid):
    for sol in (elastic, rigid):
        for snap in sol.pressure_snapshots:
            i = int(np.argmin(np.abs(sol.t - snap['t'])))
            assert sol.regime[i] == 'brillouin_villat'
            # p >= 0 on the wetted part (Chebyshev rounding ~1e-6 of p_max ~ 300)
            assert snap['p'].min() > -1e-6 * snap['p'].max()


def test_free_surface_below_plate_at_0_37(elastic):
    surface = elastic.free_surface[0]
    x, gap = surface['x'], surface['omega'] - surface['eta']
    behind = (x > surface['t']) & (x < surface['d1'])
    ahead = (x > surface['d2']) & (x < surface['t'] + 1.0)
    assert behind.any() and ahead.any()
    # eq. (11) (Fig. 6): the free surface stays below the plate behind the separation point
    assert gap[behind].min() > 0.0 and gap[ahead].min() > 0.0


def test_eq22_gap_asymptotics_at_trailing_edge():
    # trailing-edge phase, rigid plate, t = 0.05: omega - eta = 4 E (d1-x)^{3/2} / (3 d1'^2)
    # with d1' = 1; fitted with half-integer powers 3/2, 5/2, 7/2 on 5e-4 < d1 - x < 5e-3
    # (ratio to 4E/3 found: 1.00004 with etd4, 1.00013 at dt = 5e-5; Heun's method 0.99993
    # and 1.00005)
    problem = ImpactProblem()
    settings = SolverSettings(modes=2, ventilation=False, t_end=0.05, dt=2e-4)
    stepper = Stepper(problem, settings, settings.dt)
    sol = integrate(stepper)
    t, a, d1, d2, e = sol.t[-1], sol.a[-1], sol.d1[-1], sol.d2[-1], sol.e[-1]
    wx, wphi, wa = wake_arrays(stepper, _last(stepper, sol))
    distance = np.geomspace(5e-4, 5e-3, 10)
    x = d1 - distance
    eta = elevation(stepper.model, t, a, d1, d2, wx, wphi, wa, x)
    omega = stepper.model.modes.values(x - t, derivatives=0)[0] @ a
    design = np.column_stack([distance ** 1.5, distance ** 2.5, distance ** 3.5])
    coef = np.linalg.lstsq(design, omega - eta, rcond=None)[0]
    assert e < 0.0
    # 0.5 %: the sign of E (eq. 21 as corrected) and the factor 4/3 of eq. (22) are tested
    assert abs(coef[0] - 4.0 * e / 3.0) < 0.005 * abs(4.0 * e / 3.0)


def _last(stepper, sol):
    i = len(sol.t) - 1
    return stepper.kutta_eval(sol.t[i], sol.a[i], sol.a_dot[i], sol.d2[i], sol.d1[i])


def test_free_surface_meets_plate_at_contact_points(elastic):
    surface = elastic.free_surface[0]
    x, eta, omega = surface['x'], surface['eta'], surface['omega']
    ahead = x > surface['d2']
    order = np.argsort(x[ahead])[:12]
    e = x[ahead][order] - surface['d2']                     # 5.8e-5 to 2.6e-2 ahead of d2
    gap = (eta[ahead] - omega[ahead])[order]                 # -1.5e-3 to -3.1e-2
    # Wagner's condition: the free surface meets the plate at d2 and leaves it like sqrt(e)
    # (the square-root pressure singularity there). Fitted gap = g0 + c1 sqrt(e) + c2 e:
    # measured g0 = -4.6e-5, c1 = -0.188, c2 = -0.016, the fit within 6.7e-6 of every point.
    # g0 within 2e-4 (a surface off the plate by a fiftieth of the gap 2.8e-3 ahead fails),
    # the fit within 5e-5, and sqrt(e) the leading term (c1 sqrt(e) over 10 c2 e at every
    # point: 75 at the farthest)
    design = np.column_stack([np.ones_like(e), np.sqrt(e), e])
    (g0, c1, c2), *_ = np.linalg.lstsq(design, gap, rcond=None)
    assert abs(g0) < 2e-4
    assert np.abs(design @ np.array([g0, c1, c2]) - gap).max() < 5e-5
    assert np.all(np.abs(c1) * np.sqrt(e) > 10.0 * np.abs(c2) * e)


def test_ventilation_false_keeps_trailing_edge_model(elastic_no_vent):
    assert set(elastic_no_vent.regime) == {'trailing_edge'}
    assert np.all(elastic_no_vent.d1 == elastic_no_vent.t)
    assert elastic_no_vent.switches == []


@pytest.mark.slow
def test_t0_and_switch_times_converge_in_time_step():
    # the default step, 1/2 and 1/4 of it (dt_max, which binds here, scaled with the steps
    # per period: with dt_max left at 8.8e-4 the three runs were the same run)
    runs = [solve(ImpactProblem(), SolverSettings(modes=10, steps_per_period=40 * f,
                                                  dt_max=8.8e-4 / f))
            for f in (1, 2, 4)]
    t0 = [sol.t0_separation for sol in runs]
    # measured 0.1638889, 0.1638830, 0.1638791 (docs/validation.md): differences 5.9e-6 and
    # 3.9e-6, shrinking; 2e-5 is twice the measured 9.8e-6 between the default and 1/4
    assert abs(t0[1] - t0[2]) < abs(t0[0] - t0[1]) and abs(t0[0] - t0[2]) < 2e-5
    counts = [len(sol.switches) for sol in runs]
    assert counts[0] == counts[1] == counts[2]
    for a, b in zip(runs[1].switches, runs[2].switches):
        assert (a['from'], a['to']) == (b['from'], b['to']) and abs(a['t'] - b['t']) < 1e-3


@pytest.mark.slow
def test_t0_converges_in_modes():
    t0 = {m: solve(ImpactProblem(), SolverSettings(modes=m, dt=1.8e-4)).t0_separation
          for m in (6, 8, 10, 12)}
    # measured 0.16546, 0.16441, 0.16388, 0.16393 (etd4): differences 1.0e-3, 5.3e-4, 5.3e-5
    diffs = [abs(t0[m + 2] - t0[m]) for m in (6, 8, 10)]
    assert diffs[2] < diffs[0] and max(diffs) < 2e-3


def test_contact_check_detects_plate_below_free_surface_ahead():
    from plate_impact_ros.solver.free_surface import contact_check
    problem = ImpactProblem()
    settings = SolverSettings(modes=2, t_end=0.2)
    stepper = Stepper(problem, settings, 8.8e-4)
    sol = integrate(stepper)
    ev = _last(stepper, sol)
    assert contact_check(stepper, ev)[0] == []       # the real state: no contact
    # the same flow with the dry front of the plate tilted below the free surface ahead of
    # d2 (a_1 negative gives omega < 0 < eta there): reported 'ahead' with its place
    ev.a = ev.a.copy()
    ev.a[1] = -0.2
    ev.a[0] = sol.a[-1][0] + 0.2 * np.sqrt(3.0) * (2 * (ev.d2 - ev.t) - 1) \
        - sol.a[-1][1] * np.sqrt(3.0) * (2 * (ev.d2 - ev.t) - 1)
    found, smallest = contact_check(stepper, ev)
    assert [item['where'] for item in found] == ['ahead'] and smallest['ahead'] < -1e-4
    assert ev.d2 < found[0]['x'] <= ev.t + 1.0 and found[0]['gap'] < -1e-4


def test_rear_wagner_phases(elastic):
    sol = elastic
    rear = np.array([regime == 'wagner_rear' for regime in sol.regime])
    assert rear.sum() > 50
    # d1' = K(d1)/S1 < 0 while the wake shrinks; the rear singularity of eq. (15) is weak
    # (paper: "weakly pronounced due to small |K(d1, t)|"): measured <= 0.2 % of the front one
    assert np.all(sol.k1[rear] <= 0.0)
    # a rear phase's first sample is the switch, the critical point K = S1 = 0 where d1' =
    # K/S1 is 0/0, the ratio of two residuals (docs/rear_fold.md section 1): measured |d1'|
    # <= 2.7e-4 there (etd4; Heun 1.1e-6), against -0.04 to -0.28 one step later
    entry = rear & ~np.concatenate(([False], rear[:-1]))
    assert entry.sum() == len(rear_entries(sol, 0.0))
    assert np.all(sol.dd1[rear & ~entry] < 0.0)
    assert np.all(np.abs(sol.dd1[entry]) < 1e-3)
    assert np.all(np.abs(sol.singular_rear[rear]) < 0.01 * sol.singular_front[rear])
    for switch in sol.switches:
        i = int(np.searchsorted(sol.t, switch['t'] - 1e-12))
        jump = sol.d1[min(i + 1, len(sol.t) - 1)] - sol.d1[max(i - 1, 0)]
        if switch['to'] == 'wagner_rear':
            # d1 is continuous when the rear phase starts: the switch's sample (the last of
            # the Brillouin-Villat phase) and the rear phase's first (measured <= 1.3e-9
            # apart, etd4, 1.4e-5 later)
            assert sol.regime[i] != 'wagner_rear' and sol.regime[i + 1] == 'wagner_rear'
            assert abs(sol.d1[i + 1] - sol.d1[i]) < 1e-6
        if (switch['from'], switch['to']) == ('wagner_rear', 'brillouin_villat'):
            assert jump > 0.0                 # the paper's forward jump of d1


@pytest.fixture(scope='module')
def elastic_5_5():
    return solve(ImpactProblem(angle_deg=5.5), SolverSettings(modes=10))


def test_creep_rule_at_5_5_degrees(elastic_5_5):
    # the open question of model.md: d1' > 0 in a rear phase with no Brillouin-Villat root
    # ahead. At 5.5 deg the state occurs (7 episodes); the solver neither fails nor loops.
    # It ends where the free surface ahead of d2 and the wetted region reach the leading edge
    # together, which the default step does not resolve (docs/validation.md): with eps scaled
    # by 1 + k 1e-15 (|k| <= 6) measured at the edge at 0.32601-0.32607 in 9 of 13 runs and at
    # a contact 5e-4 before it (0.32485-0.32508) in 4, a draw of round-off; 2e-3 covers that
    sol = elastic_5_5
    assert sol.stop_reason in ('leading_edge_wetted', 'free_surface_contact'), sol.message
    assert abs(sol.stop_time - 0.32601) < 2e-3, sol.message
    creeping = checks.rear_samples(sol) & (sol.dd1 > 0.0)
    assert creeping.sum() > 10
    assert sol.steps < 5000                  # no collapse of the step while creeping
    # the price of creeping: a small suction singularity at d1 (eq. 12), reported, at most
    # 1.6e-4 of the forward singularity (1e-3 asserted)
    suction = [v for v in sol.violations if v['where'] == 'separation_pressure']
    assert suction and all(-1e-3 < v['relative'] <= 0.0 for v in suction)
    # peak stress below the yield stress (the paper: "approaches" 250 MPa; we find 185 MPa)
    assert 150e6 < sol.sigma_max.max() < 250e6


def test_the_creep_follows_the_cusp_of_the_wake_continued_beyond_its_truncation(elastic_5_5):
    # docs/rear_fold.md section 1, "What the creep follows": a rear point that creeps forward
    # after receding moves into the wake continued by its end values beyond the truncation at
    # the episode's least d1, x_end, where S1 = S1(x_end) + C sqrt(d1 - x_end) + D (d1 - x_end)
    # with C < 0 (the continuation's kink). The fit with the square root is measured 63 times
    # closer than the best line through the same samples at 5.5 deg (the episode from
    # t = 0.1762, 8 samples, C = -0.373; the same under eps scaled by 1 + k 1e-15, |k| <= 5);
    # a tenth is asserted. A continuation with the last segment's slope has no such term.
    sol = elastic_5_5
    d1, dd1 = np.asarray(sol.d1), np.asarray(sol.dd1)
    s1 = np.asarray(sol.k1) / dd1                              # d1' = K / S1
    rear = np.flatnonzero(checks.rear_samples(sol))
    fitted = 0
    for episode in np.split(rear, np.flatnonzero(np.diff(rear) != 1) + 1):
        least = int(np.argmin(d1[episode]))
        creep = [i for i in episode[least + 1:] if dd1[i] > 0.0][:20]
        if len(creep) < 6:
            continue
        delta = d1[creep] - d1[episode[least]]
        root = np.column_stack([np.ones_like(delta), np.sqrt(delta), delta])
        line = np.column_stack([np.ones_like(delta), delta])
        c_root = np.linalg.lstsq(root, s1[creep], rcond=None)[0]
        c_line = np.linalg.lstsq(line, s1[creep], rcond=None)[0]
        miss_root = np.abs(s1[creep] - root @ c_root).max()
        miss_line = np.abs(s1[creep] - line @ c_line).max()
        assert c_root[1] < 0.0 and miss_root < 0.1 * miss_line, (sol.t[episode[0]], c_root)
        fitted += 1
    assert fitted >= 1


@pytest.mark.slow
def test_pin_rule_gives_the_same_run_at_5_5_degrees():
    # at a quarter of the default step, where the end of this impact is resolved: at the
    # default step the pin run ends 1.9e-3 earlier, at a free-surface contact 5e-4 from the
    # leading edge (gap -1.0e-4), the creep run at the leading edge (docs/validation.md,
    # "Early water detachment"). Here both reach the edge at 0.32601, their peak stresses
    # 4e-6 apart; the switch counts differ (21 or, under round-off, 23 creep; 19 pin: short
    # episodes)
    creep, pinned = (solve(ImpactProblem(angle_deg=5.5),
                           SolverSettings(modes=10, rear_rule=rule, dt_max=2.2e-4))
                     for rule in ('creep', 'pin'))
    assert pinned.stop_reason == creep.stop_reason == 'leading_edge_wetted'
    assert abs(pinned.stop_time - creep.stop_time) < 1e-3
    assert abs(pinned.sigma_max.max() / creep.sigma_max.max() - 1.0) < 1e-3
    # holding d1 violates eq. (17) instead, by what the hold implies and no more: while d1
    # is held, d/dt of the residual of (17) is -K(d1) ((17)' asks S1 d1' = K1), so each
    # episode's worst residual is the integral of |K1| over it (measured ratio 1.06-1.34
    # where it dominates; 1.5 allows the trapezoid on the samples and the first step), plus
    # the residual of (17) that the steps leave anyway (measured up to 1.8e-7 in the short
    # episodes where K1 ~ 0; Heun's method, retired, left 5e-8). The longest episode,
    # 0.0092, reaches 1.7e-5
    held = [v for v in pinned.violations if v['where'] == 'rear_pinned']
    assert len(held) >= 5
    for episode in held:
        during = (pinned.t >= episode['t'] - 1e-12) & (pinned.t <= episode['t_end'] + 1e-12)
        hold = np.trapezoid(np.abs(pinned.k1[during]), pinned.t[during])
        assert episode['value'] <= 1.5 * hold + 2.5e-7, episode


def test_a_pinned_rear_point_is_released_onto_a_receding_point_not_a_fold():
    # 3 deg, 10, 10 m/s, M = 10, pin: while held, S1 turns from negative to positive with K <
    # 0, where d1' = K/S1 is a pole (docs/rear_fold.md). At a quarter of the default step a
    # release at the first d1' <= 0 came at d1' = -8.4e4 and the next step left 0 < d1 < d2
    # (numerical_failure at t = 0.0175, before the impact's peak); released only once
    # |d1'| <= checks.REAR_RATE_FOLD, it ends as the runs at 1/2 and 1/8 of the step do
    # (free-surface contact at t = 0.04017). The peak stress comes at the contact; round-off
    # ends the second pinned episode one step apart at 1/4 of the step (t = 0.028208 or
    # 0.028328; measured with eps or V scaled by 1 + k 1e-15, |k| <= 6: 21 of 26 runs on the
    # first, 5 on the second, the run at 1/8 the same in all), and the two peaks differ from
    # the run at 1/8 by 3.0e-5 and 5.5e-4; 1e-3 takes both (the failure it cures: 187 against
    # 401.5 MPa)
    problem = ImpactProblem(angle_deg=3.0, horizontal_speed=10.0, vertical_speed=10.0)
    quarter, eighth = (solve(problem, SolverSettings(modes=10, rear_rule='pin', dt_max=dt,
                                                     steps_per_period=spp))
                       for dt, spp in ((2.2e-4, 160.0), (1.1e-4, 320.0)))
    assert any(v['where'] == 'rear_pinned' for v in quarter.violations)
    assert quarter.stop_reason == eighth.stop_reason == 'free_surface_contact'
    assert abs(quarter.stop_time - eighth.stop_time) < 1e-4
    assert abs(quarter.peak_stress()[0] / eighth.peak_stress()[0] - 1.0) < 1e-3
    # no sample at a pole (the failing run's last one had d1' = -8.4e4): measured 5.5 at most
    assert not checks.fold_samples(quarter).any()       # |d1'| <= REAR_RATE_FOLD, rear


def test_a_pinned_rear_point_jumps_ahead_without_rewriting_the_wake():
    # 9 deg, 30, 3.33 m/s, M = 10, pin: at the end of the impact (0.0054 of the plate wetted)
    # a hold ends in a jump to a Brillouin-Villat root ahead of the held point. The root
    # search's first trial lay within NODE_TOL of the held node, and the Kutta evaluation
    # wrote that node's values (-56 against 0.35 beside it): d2' < 0 a step later
    # (numerical_failure at t = 0.7169, at the default step and at 1/4 of it). Searched from
    # just ahead of the node, the run ends as creep's does: at alpha = 0, which the rotation
    # of the plate sets (measured within 1.4e-9 of creep's stop at both steps; 1e-4 is a
    # tenth of the default step), the peak stress, at t = 0.16 long before the hold, equal
    problem = ImpactProblem(angle_deg=9.0, horizontal_speed=30.0, vertical_speed=10.0 / 3.0)
    for factor in (1.0, 4.0):
        pinned, creep = (solve(problem, SolverSettings(modes=10, rear_rule=rule,
                                                       dt_max=8.8e-4 / factor,
                                                       steps_per_period=40.0 * factor))
                         for rule in ('pin', 'creep'))
        assert any(v['where'] == 'rear_pinned' and v['t'] > 0.69 for v in pinned.violations)
        assert pinned.stop_reason == creep.stop_reason == 'alpha_negative', pinned.message
        assert abs(pinned.stop_time - creep.stop_time) < 1e-4
        assert abs(pinned.peak_stress()[0] / creep.peak_stress()[0] - 1.0) < 1e-9


def test_conditions_hold_in_each_regime(elastic):
    sol = elastic
    bv = np.array([regime == 'brillouin_villat' for regime in sol.regime])
    te = np.array([regime == 'trailing_edge' for regime in sol.regime])
    # eq. (23) E = 0 at the Brillouin-Villat separation point (root tolerance 1e-9 in u;
    # measured |E| <= 1.9e-9 against |E| up to 1.7e3 at the trailing edge)
    assert np.abs(sol.e[bv]).max() < 1e-8
    # at the trailing edge E <= 0 (eq. 12: no suction behind the edge), d1 = t
    assert sol.e[te].max() <= 0.0 and np.all(sol.d1[te] == sol.t[te])
    # eq. (18) everywhere (only its time derivative is integrated); the Kutta node itself is
    # checked in test_hydro.py (K(d1) recomputed from the solved node: < 1e-12)
    assert np.abs(sol.residual18).max() < 1e-4
