"""``Solution.peak_stress``, ``peak_force``, ``peak_support``: the peaks between the samples.

The samples of the default step can fall beside a peak (the highest modes oscillate within
a step); ``peak_stress`` and ``peak_support`` find it from the quintic Hermite interpolant of
the solver's own ``a, a', a''``, ``peak_force`` from its second derivative by Newton's law
of the heave coordinate (free motion). A second solve told to land a sample at that time
(``pressure_times``) computes the load there from the equations, not by interpolation.
"""

import copy
import math

import numpy as np
import pytest

from plate_impact_ros.perf.bench import hull_panel, hull_panel_settings
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.checks import fold_samples


def _landed(problem, settings, t_peak):
    """Solve again landing a sample on ``t_peak``; return the solution and that sample."""
    landed = solve(problem, settings, pressure_times=(t_peak,))
    i = int(np.argmin(np.abs(landed.t - t_peak)))
    assert landed.t[i] == pytest.approx(t_peak, abs=1e-12)
    return landed, i


def test_the_peak_between_the_samples_is_the_stress_a_solve_landing_there_computes():
    # 5 deg, 20, 7.5 m/s, M = 10 (the bench's sweep, the largest gain of its 100): the
    # peak lies 3.8e-3 above the largest sample (measured); the solve landing on its time
    # agrees to 1.5e-7 and at the same station. Allowed 1e-5: the landing changes the last
    # steps before it, whose local error is of that order (2.5e-6 in F in
    # test_solver_robustness.py), still 380 times below the gain
    problem = ImpactProblem(angle_deg=5.0, horizontal_speed=20.0, vertical_speed=7.5)
    solution = solve(problem, SolverSettings(modes=10))
    sigma, t_peak, s_peak = solution.peak_stress()
    largest = solution.peak('sigma_max')[0]
    assert sigma > largest * (1.0 + 1e-3)
    assert not np.any(solution.t == t_peak)             # between two samples
    landed, i = _landed(problem, SolverSettings(modes=10), t_peak)
    assert landed.sigma_max[i] == pytest.approx(sigma, rel=1e-5)
    # the same station (measured), allowed its neighbour: two runs, round-off 1.5e-7, may
    # pick either of two stations 1/400 apart whose stresses lie within it
    spacing = 1.0 / (solution.settings.stress_stations - 1)
    assert abs(landed.sigma_max_position[i] - s_peak) <= spacing * (1.0 + 1e-9)
    # the sample's own peak is the landed run's largest sample there too
    assert landed.peak('sigma_max')[0] == pytest.approx(sigma, rel=1e-5)


def test_the_yield_note_takes_the_peak_between_the_samples():
    # the same impact with the yield stress between its largest sample (319.77 MPa) and the
    # peak between the samples (320.98 MPa): the plate yields by the peak the summaries
    # report, and the solution's note says so with that peak
    largest, peak = 319.77e6, 320.98e6
    problem = ImpactProblem(angle_deg=5.0, horizontal_speed=20.0, vertical_speed=7.5,
                            yield_stress=0.5 * (largest + peak))
    solution = solve(problem, SolverSettings(modes=10))
    assert solution.peak('sigma_max')[0] < problem.yield_stress < solution.peak_stress()[0]
    notes = [note for note in solution.warnings if 'plate.yield_stress' in note]
    assert len(notes) == 1
    assert f'{solution.peak_stress()[0] / 1e6:.4g} MPa' in notes[0]


@pytest.mark.parametrize('problem', [
    ImpactProblem(angle_deg=8.0, horizontal_speed=20.0, vertical_speed=9.0),
    ImpactProblem(supports='clamped', carrier_mass=2e4, carrier_pitch_inertia=2e3),
], ids=['free plate', 'clamped on a carrier'])
def test_the_force_samples_obey_newtons_law_of_the_heave_coordinate(problem):
    # what peak_force interpolates: in free motion F = (mass a'')_0 + (weight)_0, eq. (31)'s
    # first row (the heave has no stiffness), at every sample to round-off (measured 6.0e-16
    # and 7.4e-16 of the peak force)
    solution = solve(problem, SolverSettings(modes=10))
    model = solution._model
    assert model.first == 0 and model.stiffness[0] == 0.0
    newton = solution.a_ddot @ model.mass[0] + model.gravity[0]
    scale = np.max(np.abs(solution.force))
    assert np.max(np.abs(newton - solution.force)) <= 1e-12 * scale


def test_the_peak_force_between_the_samples_is_the_force_a_solve_landing_there_computes():
    # 5 deg, 25, 4.5 m/s, M = 10, to the leading edge (the bench's M = 10 sweep, its
    # largest gain): the peak lies 1.3e-3 above the largest sample (measured) and a solve
    # landing on its time computes 3.3e-7 from it. Allowed 1e-5, the landed steps' local
    # error as for the stress, 130 times below the gain
    problem = ImpactProblem(angle_deg=5.0, horizontal_speed=25.0, vertical_speed=4.5)
    solution = solve(problem, SolverSettings(modes=10))
    force, t_peak = solution.peak_force()
    largest = solution.peak('force_per_span')[0]
    assert force > largest * (1.0 + 1e-3)
    assert not np.any(solution.t == t_peak)             # between two samples
    landed, i = _landed(problem, SolverSettings(modes=10), t_peak)
    assert abs(landed.force_per_span[i]) == pytest.approx(force, rel=1e-5)
    assert f'{force / 1e3:.1f} kN/m' in solution.summary()
    # the CLI's JSON carries the same peaks
    data = solution.to_dict()
    assert (data['peak_force_per_span'], data['peak_force_time']) == (force, t_peak)
    assert (data['peak_stress'], data['peak_stress_time'], data['peak_stress_position']) == \
        solution.peak_stress()


def test_no_peak_force_is_interpolated_through_a_rear_fold():
    # 7.5 deg, 17.5, 10 m/s, M = 3, ventilated: its largest force samples lie beside samples
    # at a fold of eq. (17) (|d1'| > 20), where a'' diverges. Interpolated through them,
    # Newton's law would report 21 % above the largest sample (measured; more than 10 %
    # asserted); the intervals at a fold are not searched: within 1e-3 of it (measured 0)
    solution = solve(ImpactProblem(angle_deg=7.5, horizontal_speed=17.5, vertical_speed=10.0),
                     SolverSettings(modes=3))
    largest = solution.peak('force_per_span')[0]
    j = solution._beside(np.argsort(-np.abs(solution.force_per_span))[:4])
    _times, _a, second = solution._between(j, 32, second=True)    # a'' between the samples
    model = solution._model
    through = np.max(np.abs(np.einsum('kum,m->ku', second, model.mass[0]) + model.gravity[0]))
    assert fold_samples(solution)[np.concatenate([j, j + 1])].any()
    assert through * solution.groups['force_scale'] > 1.1 * largest
    assert largest <= solution.peak_force()[0] <= largest * (1.0 + 1e-3)


def test_a_prescribed_motion_reports_its_largest_force_sample():
    # no law of the state gives the force when the supports take part of it: the sample.
    # Here Newton's law of a free heave, (mass a'')_0 + weight, would reach 1.27 times it
    # between the samples (measured; more than 1.1 times asserted)
    solution = solve(ImpactProblem(angle_deg=3.0, horizontal_speed=10.0, vertical_speed=9.0,
                                   supports='pinned', motion='prescribed'),
                     SolverSettings(modes=10))
    model = solution._model
    newton = np.abs(solution.a_ddot @ model.mass[0] + model.gravity[0])
    assert model.first == 2 and np.max(newton) > 1.1 * np.max(np.abs(solution.force))
    assert solution.peak_force() == solution.peak('force_per_span')


def test_the_peak_at_the_supports_between_the_samples_is_what_a_solve_landing_there_computes():
    # the users' panel (config/hull_panel.yaml) at 3 deg, 15, 4 m/s: its stress at the
    # frames peaks 2.5e-4 above the largest sample (measured); a solve landing on that time
    # computes 1.5e-7 from it (test 1e-5, the landed steps' local error, as above)
    problem = ImpactProblem(**dict(hull_panel(), angle_deg=3.0, horizontal_speed=15.0,
                                   vertical_speed=4.0))
    settings = SolverSettings(**hull_panel_settings())
    solution = solve(problem, settings)
    sigma, moment, t_peak, end = solution.peak_support()
    largest = np.max(np.abs(solution.sigma_supports))
    assert sigma > largest * (1.0 + 1e-4) and end in (0.0, 1.0)
    landed, i = _landed(problem, settings, t_peak)
    assert abs(landed.sigma_supports[i, int(end)]) == pytest.approx(sigma, rel=1e-5)
    # the moment there is the stress's, as the samples' series are (theta zeta'' at an end)
    k = np.unravel_index(np.argmax(np.abs(solution.sigma_supports)),
                         solution.sigma_supports.shape)
    ratio = abs(solution.support_moment_per_span[k] / solution.sigma_supports[k])
    assert moment / sigma == pytest.approx(ratio, rel=1e-12)
    # the panel's largest stress is at a frame: peak_stress (kernel.stress_peaks over the
    # stations) finds the same peak, to round-off (measured equal)
    stress, t_stress, s_stress = solution.peak_stress()
    assert stress == pytest.approx(sigma, rel=1e-12) and s_stress == end
    assert t_stress == pytest.approx(t_peak, abs=1e-12)


def test_a_peak_at_the_supports_on_a_sample_is_that_sample():
    # a clamped plate in prescribed motion to t_end = 0.1, its stress at s = 0 still rising:
    # the largest is the last sample's, which peak_support returns with its time and end
    solution = solve(ImpactProblem(supports='clamped', motion='prescribed'),
                     SolverSettings(modes=4, t_end=0.1))
    stress = np.abs(solution.sigma_supports)
    i, end = np.unravel_index(np.argmax(stress), stress.shape)
    assert (i, end) == (len(solution) - 1, 0)
    sigma, moment, t_peak, s_peak = solution.peak_support()
    assert (sigma, t_peak, s_peak) == (stress[i, end], solution.t[i], 0.0)
    assert moment == abs(solution.support_moment_per_span[i, end])


def test_a_free_plate_has_no_peak_at_supports():
    solution = solve(ImpactProblem(), SolverSettings(modes=4))
    assert all(math.isnan(value) for value in solution.peak_support())


def test_the_peak_searches_skip_a_sample_that_is_not_finite():
    # No valid input is known to give a sample that is not finite; one is put into a real
    # solution here (a clamped plate on a carrier: its force, stress and supports are all
    # searched between the samples). Such a sample is skipped as a value and as an
    # interval's end: far from the peaks nothing changes; at a peak's sample the peak is the
    # others' (a finite value at least their largest sample, outside the intervals beside
    # it); the node's summary gives the methods' numbers
    from plate_impact_ros import conversions
    problem = ImpactProblem(supports='clamped', carrier_mass=1e5,
                            carrier_pitch_inertia=1e5 * 2.5 ** 2 / 12.0)
    clean = solve(problem, SolverSettings(modes=4))

    def peaks(solution):
        return solution.peak_force(), solution.peak_stress(), solution.peak_support()

    def spoiled(i):
        solution = copy.copy(clean)
        for name in ('a', 'force_per_span', 'sigma_max', 'sigma_supports'):
            values = np.array(getattr(clean, name), dtype=float)
            values[i] = np.nan
            setattr(solution, name, values)
        return solution

    assert peaks(spoiled(1)) == peaks(clean)          # an early sample, far from the peaks
    series = (np.abs(clean.force_per_span), clean.sigma_max,
              np.max(np.abs(clean.sigma_supports), axis=1))
    for which, values in enumerate(series):
        k = int(np.argmax(values))
        solution = spoiled(k)
        found = peaks(solution)[which]
        value, t_peak = found[0], found[2 if which == 2 else 1]     # peak_support: (.., t, s)
        assert math.isfinite(value) and value >= np.delete(values, k).max()
        assert not clean.t[max(k - 1, 0)] < t_peak < clean.t[min(k + 1, len(clean) - 1)]
        summary = conversions.impact_summary(solution, 1.0, 250e6)
        assert summary[('peak_force', 'peak_stress', 'peak_support_stress')[which]] == value
    # every sample not finite: no peak
    nothing = copy.copy(clean)
    nothing.sigma_max = np.full(len(clean), np.nan)
    assert all(math.isnan(value) for value in nothing.peak_stress())


def test_what_a_carrier_receives_between_the_samples_is_what_a_solve_landing_there_computes():
    # A pinned plate on a carrier (1e5 kg/m), 3 deg, 10, 7 m/s, M = 8: in free motion the
    # transmitted force and moment and the supports' shear are functions of a and a''
    # (Solution.peak_carrier). Its transmitted force peaks 8.7e-4 above its largest sample,
    # its shear 1.4e-3 (measured), and a solve landing a sample on each peak's time computes
    # them within 6e-7. Allowed 1e-5, the landed steps' local error as for the force
    from plate_impact_ros import batch, conversions
    problem = ImpactProblem(angle_deg=3.0, horizontal_speed=10.0, vertical_speed=7.0,
                            supports='pinned', carrier_mass=1e5,
                            carrier_pitch_inertia=1e5 * 2.5 ** 2 / 12.0)
    settings = SolverSettings(modes=8)
    solution = solve(problem, settings)
    carrier = solution.peak_carrier()
    for name, series in (('transmitted_force', solution.transmitted_force_per_span),
                         ('support_shear', solution.support_shear_per_span)):
        value, t_peak = carrier[name][:2]
        assert value > np.abs(series).max() * (1.0 + 5e-4)
        assert not np.any(solution.t == t_peak)             # between two samples
        landed, i = _landed(problem, settings, t_peak)
        at = np.abs(getattr(landed, f'{name}_per_span')[i])
        if name == 'support_shear':
            at = at[int(carrier[name][2])]
        assert at == pytest.approx(value, rel=1e-5)
    moment = carrier['transmitted_moment'][0]
    assert moment >= np.abs(solution.transmitted_moment_per_span).max()
    # what the sweep row and the node's summary report
    row = batch.solution_row(solution)
    assert row['peak_transmitted_force_N_per_m'] == carrier['transmitted_force'][0]
    assert row['peak_transmitted_moment_N_m_per_m'] == moment
    assert row['peak_support_shear_N_per_m'] == carrier['support_shear'][0]
    summary = conversions.impact_summary(solution, 2.0, 250e6)
    assert summary['peak_transmitted_force'] == carrier['transmitted_force'][0] * 2.0
    assert summary['peak_support_shear_per_span'] == carrier['support_shear'][0]
    # in prescribed motion the water's loads are no function of the state: the largest samples
    held = solve(ImpactProblem(angle_deg=3.0, horizontal_speed=10.0, vertical_speed=7.0,
                               supports='pinned', motion='prescribed'), settings)
    carrier = held.peak_carrier()
    assert carrier['transmitted_force'][0] == np.abs(held.transmitted_force_per_span).max()
    assert carrier['support_shear'][0] == np.abs(held.support_shear_per_span).max()
