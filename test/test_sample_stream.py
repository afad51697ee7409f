"""``solve(..., on_samples=...)``: the samples handed out while the solve runs.

Every sample once, in time order, in blocks of at most ``STREAM_STEPS``, each final when
handed out (the blocks put together are the ``Solution``'s series), and the solution the same
as without the callback.
"""

import numpy as np
import pytest

from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
from plate_impact_ros.solver.samples import STREAM_STEPS

#: the cases: the paper's ventilated plate (its Brillouin-Villat and rear phases, stop at
#: alpha < 0, which drops the last sample), the non-ventilated one, a held plate (prescribed
#: motion, clamped), a pinned plate on a carrier (free motion) and a free-surface contact
#: ahead of the wetted region (found 0.007 after it, at a check: located by a second pass),
#: also with the frozen mass kept over five steps (the option; the second pass restores the
#: memo with the state it goes back to)
CONTACT = (ImpactProblem(angle_deg=5.0, horizontal_speed=30.0, vertical_speed=9.0),
           SolverSettings(modes=6))
CASES = {
    'contact ahead': CONTACT,
    'contact ahead, mass kept': (CONTACT[0], SolverSettings(modes=6, frozen_mass_steps=5)),
    'paper ventilated': (ImpactProblem(), SolverSettings(modes=6)),
    'non-ventilated': (ImpactProblem(), SolverSettings(modes=6, ventilation=False)),
    'clamped, prescribed': (ImpactProblem(supports='clamped', motion='prescribed'),
                            SolverSettings(modes=6, t_end=0.5)),
    'pinned, carrier': (ImpactProblem(supports='pinned', carrier_mass=2e4,
                                      carrier_pitch_inertia=1e4),
                        SolverSettings(modes=5, t_end=0.2)),
}

SERIES = ('physical_time', 'force_per_span', 'moment_per_span', 'transmitted_force_per_span',
          'transmitted_moment_per_span')


@pytest.fixture(scope='module', params=sorted(CASES))
def streamed(request):
    problem, settings = CASES[request.param]
    blocks = []
    return solve(problem, settings), solve(problem, settings, on_samples=blocks.append), blocks


def test_the_streamed_solve_is_the_same_solve(streamed):
    plain, solution, _blocks = streamed
    assert (solution.stop_reason, solution.steps, len(solution)) == \
        (plain.stop_reason, plain.steps, len(plain))
    assert solution.stop_time == pytest.approx(plain.stop_time, rel=1e-12)
    for name in ('t', 'd1', 'd2', 'force', 'a', 'sigma_max'):
        got, want = getattr(solution, name), getattr(plain, name)
        # the same operations in the same order: the compiled runs only return to the
        # driver's loop more often, which carries their whole state. Measured bit-equal;
        # allowed: 1e-12 of the series' largest value, round-off of one operation's order
        assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want)), name


def test_every_sample_once_in_order_in_blocks(streamed):
    _plain, solution, blocks = streamed
    assert len(blocks) >= len(solution) / STREAM_STEPS
    assert all(0 < len(block) <= STREAM_STEPS for block in blocks)
    assert [block.start for block in blocks] == \
        np.cumsum([0] + [len(block) for block in blocks[:-1]]).tolist()
    assert sum(len(block) for block in blocks) == len(solution)
    regimes = [regime for block in blocks for regime in block.regime]
    assert regimes == solution.regime


def test_the_blocks_put_together_are_the_solutions_series(streamed):
    _plain, solution, blocks = streamed
    for name in SERIES:
        got = np.concatenate([getattr(block, name) for block in blocks])
        want = getattr(solution, name)
        # elementwise scalings, and the transmitted loads' differences of the water's load
        # and the plate's inertia, products on fewer rows (a BLAS block shape may change the
        # summation order): 1e-13 of the largest term, the water's force or moment
        terms = solution.moment_per_span if 'moment' in name else solution.force_per_span
        scale = np.max(np.abs(want if name == 'physical_time' else terms))
        assert np.max(np.abs(got - want)) <= 1e-13 * scale, name


def test_blocks_come_while_the_solve_runs():
    # each block is handed out before the next step is taken: the times of the samples
    # already handed out when a block arrives are all earlier than the block's own
    seen = []

    def on_samples(block):
        seen.append((block.start, float(block.t[0]), float(block.t[-1])))

    solution = solve(ImpactProblem(), SolverSettings(modes=6), on_samples=on_samples)
    # a block at least every STREAM_STEPS samples, and more at the switches (measured: 10
    # blocks for the 533 samples)
    assert len(seen) > len(solution) / STREAM_STEPS + 1
    ends = [end for _start, _first, end in seen]
    firsts = [first for _start, first, _end in seen]
    assert all(later > earlier for earlier, later in zip(ends, firsts[1:]))
    assert ends[-1] == solution.t[-1]


def test_a_failing_callback_ends_the_solve_and_is_named():
    # the solve stops at the third block: it ends with that block's samples, far short of the
    # whole impact's (measured 274 of 533, 273 streamed), so the blocks come while the solve
    # runs, not held until its end (which the test above cannot tell from its order alone)
    calls = []

    def on_samples(block):
        calls.append(len(block.t))
        if len(calls) == 3:
            raise ValueError('the consumer is full')

    solution = solve(ImpactProblem(), SolverSettings(modes=6), on_samples=on_samples)
    assert solution.stop_reason == 'numerical_failure'
    assert 'on_samples raised ValueError: the consumer is full' in solution.message
    assert len(calls) == 3
    # the solution holds the streamed samples and the one step taken after them (its sample
    # not yet final when the block went out)
    whole = solve(ImpactProblem(), SolverSettings(modes=6))
    assert sum(calls) <= len(solution) <= sum(calls) + 1
    assert len(solution) < 0.75 * len(whole)


def test_a_contact_ahead_ends_the_samples_and_the_stream_at_the_contact():
    # the contact ahead of d2 is found at a check and located between it and the check
    # before (the run's second pass, checked at every step from there: docs/validation.md);
    # the solution ends at the contact, and no sample after it is streamed, although the
    # first run had stepped 0.007 past it
    blocks = []
    solution = solve(*CONTACT, on_samples=blocks.append)
    assert solution.stop_reason == 'free_surface_contact', solution.message
    assert solution.t[-1] <= solution.stop_time
    assert all(switch['t'] <= solution.stop_time for switch in solution.switches)
    streamed = np.concatenate([block.t for block in blocks])
    assert np.array_equal(streamed, solution.t)
    assert [block.start for block in blocks] == sorted({block.start for block in blocks})
