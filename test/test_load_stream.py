"""The load stream for simulators: interval means that deliver the impact's integrals."""

import numpy as np
import pytest
from scipy.integrate import quad

from plate_impact_ros.load_stream import cumulative_integral, interval_means
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings


def test_cumulative_integral_of_the_linear_interpolant_against_quadpack():
    rng = np.random.default_rng(2)
    t = np.sort(np.concatenate([[0.0], rng.uniform(0.0, 1.0, 40), [1.0]]))
    y = np.sin(7.0 * t) + t ** 2
    points = rng.uniform(0.0, 1.0, 25)
    got = cumulative_integral(t, y, points)
    for p, value in zip(points, got):
        reference = quad(lambda s: np.interp(s, t, y), 0.0, p, points=t[t < p], limit=200)[0]
        assert value == pytest.approx(reference, abs=1e-13)


@pytest.mark.parametrize('rate', [1000.0, 3000.0, 250.0])
def test_interval_means_deliver_the_impulse_and_the_angular_impulse(rate):
    # the paper's impact: a simulator applying each message for one interval 1/rate
    # receives the impact's impulse and angular impulse (trapezoidal integrals of the
    # solver's samples, the same interpolant) to round-off; one message per solver sample
    # would have delivered (samples x dt) / duration times too much
    solution = solve(ImpactProblem(), SolverSettings(modes=4, t_end=0.45))
    t = solution.physical_time - solution.physical_time[0]
    loads = np.column_stack([solution.force_per_span, solution.moment_per_span])
    starts, means = interval_means(t, loads, 1.0 / rate)
    delivered = means.sum(axis=0) / rate
    impulse = np.array([np.trapezoid(loads[:, k], t) for k in range(2)])
    # to round-off, far inside the 1e-6 the issue asks for
    assert np.allclose(delivered, impulse, rtol=1e-12, atol=0.0)
    assert starts[0] == 0.0 and np.allclose(np.diff(starts), 1.0 / rate)
    assert starts[-1] < t[-1] <= starts[-1] + 1.0 / rate + 1e-15
    # each mean lies between the series' extremes over its interval (all but the last,
    # which the impact's end cuts: it carries what is left over the whole interval)
    for start, mean in zip(starts[:-1:7], means[:-1:7, 0]):
        inside = (t >= start) & (t <= start + 1.0 / rate)
        values = np.concatenate([loads[inside, 0], np.interp([start, start + 1.0 / rate],
                                                             t, loads[:, 0])])
        assert values.min() - 1e-9 <= mean <= values.max() + 1e-9


def test_a_constant_series_is_its_own_mean_and_a_ramp_its_midpoint():
    t = np.linspace(0.0, 0.01, 11)
    starts, means = interval_means(t, np.full(11, 5.0), 0.001)
    assert np.allclose(means, 5.0, rtol=1e-13)
    starts, means = interval_means(t, 100.0 * t, 0.0025)           # 10 ms in 4 intervals
    assert np.allclose(means, 100.0 * (starts + 0.00125), rtol=1e-12)
    with pytest.raises(ValueError, match='positive'):
        interval_means(t, t, 0.0)


def test_a_simulator_holding_each_message_receives_the_impulse():
    # a simulator at 1 kHz steps takes the wrench in effect at each step (WrenchHold) from a
    # 2 kHz stream that arrived out of order: at each 1 ms step the 0.5 ms mean that starts
    # there, every other one, and nothing after the closing zero. What it integrates is then
    # the impulse: for this pulse, symmetric about its middle and zero at both ends, the
    # half-interval offsets of the sampled means cancel (measured 1.4e-15); one step lost or
    # taken twice would move it by at least 0.3 % (the smallest nonzero step's share), far
    # outside the 1e-9 allowed
    from plate_impact_ros.load_stream import WrenchHold
    t = np.linspace(0.0, 0.02, 201)
    y = 1000.0 * np.sin(np.pi * t / 0.02)
    starts, means = interval_means(t, y, 0.5e-3)
    hold = WrenchHold()
    order = np.random.default_rng(4).permutation(len(starts))
    for k in order:
        hold.add(int(round(starts[k] * 1e9)), means[k])
    hold.add(int(round((starts[-1] + 0.5e-3) * 1e9)), 0.0)       # the closing zero
    assert hold.at(-1) is None
    steps = np.arange(0, 25) * 1_000_000                           # 1 ms steps to 24 ms
    applied = np.array([hold.at(step) for step in steps], dtype=float)
    impulse = np.trapezoid(y, t)
    assert np.array_equal(applied[:len(starts) // 2], means[::2])   # the values it was given
    assert applied.sum() * 1e-3 == pytest.approx(impulse, rel=1e-9)
    assert applied[-1] == 0.0 and applied[-5] == 0.0               # after the impact: zero
    hold.forget(10_000_000)
    # what holds at 10 ms stays, what it superseded is gone
    assert hold.at(10_000_000) == pytest.approx(means[20]) and hold.at(9_000_000) is None


@pytest.mark.parametrize('rate', [1000.0, 7000.0])
def test_the_stream_released_as_the_solver_goes_is_the_whole_series_means(rate):
    # the blocks the solver hands out while it runs, resampled as they come: every interval
    # released once, complete when released, and the means those of the whole series
    from plate_impact_ros.load_stream import IntervalStream
    stream = IntervalStream(1.0 / rate)
    released = []

    def on_samples(block):
        stream.extend(block.physical_time, np.column_stack(
            [block.force_per_span, block.moment_per_span]))
        first, means = stream.ready()
        assert first == sum(len(part) for part in released)
        # complete: the samples so far reach the end of every interval released
        assert (first + len(means)) / rate <= block.physical_time[-1] * (1.0 + 1e-15)
        released.append(means)

    solution = solve(ImpactProblem(), SolverSettings(modes=4, t_end=0.45),
                     on_samples=on_samples)
    first, rest = stream.finish()
    assert first == sum(len(part) for part in released)
    released.append(rest)
    got = np.concatenate(released)
    loads = np.column_stack([solution.force_per_span, solution.moment_per_span])
    _starts, want = interval_means(solution.physical_time, loads, 1.0 / rate)
    assert got.shape == want.shape and sum(len(part) > 0 for part in released) > 5
    # the same cumulative sums; an interval's end that falls on a sample is evaluated from
    # that sample or from the one before it: one step's trapezoid apart, at most
    # 8 eps |integral| / dt <= 8 eps (intervals) max |y| for each mean
    bound = 8 * np.finfo(float).eps * (len(want) + 1) * np.abs(loads).max(axis=0)
    assert np.all(np.abs(got - want) <= bound)
    assert stream.finish()[1].shape[0] == 0            # nothing is released twice
