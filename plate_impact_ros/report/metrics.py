"""Quantities the paper states, derived from a ``Solution`` (nothing here solves anything).

Every function reads the solver's outputs (``t``, ``d1``, ``d2``, ``a``, ``regime``,
``switches``, ...) and returns a number or arrays; a missing solver output raises
``Unavailable`` naming it, so that the report can say "not available" instead of guessing.
"""

import math

import numpy as np

REGIMES = ('trailing_edge', 'brillouin_villat', 'wagner_rear')
REAR = 'wagner_rear'


class Unavailable(LookupError):
    """A solver output the report needs is missing from the ``Solution``."""


def output(solution, name):
    """Return ``solution.name`` or raise ``Unavailable`` naming the missing output."""
    value = getattr(solution, name, None)
    if value is None:
        raise Unavailable(f'the solver\'s Solution has no `{name}` output')
    return value


def window(solution, t_end):
    """Return the boolean mask of the output samples with ``t <= t_end``."""
    return np.asarray(solution.t) <= t_end + 1e-12


def regime_intervals(solution):
    """Return ``[(t_start, t_stop, regime), ...]``: maximal runs of equal ``regime`` samples.

    A run starts at the time of its first sample and ends at the first sample of the next
    run (the located switch time), the last one at the last sample.
    """
    regime = list(output(solution, 'regime'))
    t = np.asarray(solution.t)
    intervals = []
    start = 0
    for i in range(1, len(regime) + 1):
        if i == len(regime) or regime[i] != regime[start]:
            stop = t[i] if i < len(regime) else t[-1]
            intervals.append((float(t[start]), float(stop), regime[start]))
            start = i
    return intervals


def rear_switches(solution, t_from, t_to):
    """Count the changes to the rear Wagner condition and back in ``(t_from, t_to]``.

    Parameters
    ----------
    solution : Solution
        A ventilated run (its ``switches``: list of ``{'t', 'from', 'to'}``).
    t_from, t_to : float
        The time window (the paper's: from t0 to 0.42).

    Returns
    -------
    dict
        ``to_rear`` (entries into ``wagner_rear``), ``from_rear`` (returns from it), ``all``
        (every switch in the window) and ``times`` (the entry times).
    """
    switches = output(solution, 'switches')
    inside = [s for s in switches if t_from < s['t'] <= t_to + 1e-12]
    entries = [s['t'] for s in inside if s['to'] == REAR]
    returns = [s['t'] for s in inside if s['from'] == REAR]
    return {'to_rear': len(entries), 'from_rear': len(returns), 'all': len(inside),
            'times': entries}


def wetted_length_max(solution, t_end):
    """Return ``max (d2 - d1)`` over the samples with ``t <= t_end`` (units of L)."""
    mask = window(solution, t_end)
    wetted = np.asarray(solution.d2)[mask] - np.asarray(solution.d1)[mask]
    return float(wetted.max()) if wetted.size else math.nan


def amplitude_maxima(solution, t_end):
    """Return ``max_t |a_k|``, ``|a_k'|``, ``|a_k''|`` over ``t <= t_end``, shape (3, M)."""
    mask = window(solution, t_end)
    return np.array([np.abs(np.asarray(getattr(solution, name))[mask]).max(axis=0)
                     for name in ('a', 'a_dot', 'a_ddot')])


def decay_exponent(maxima, first=2, last=9):
    """Least-squares slope of ``log max_t|a_k|`` against ``log k`` for ``first <= k <= last``.

    The paper: "max_t |a_k(t)| decays as O(k^-5) for the first 8 elastic modes" (k = 2..9).

    Parameters
    ----------
    maxima : array of shape (M,)
        ``max_t |a_k|`` (first row of ``amplitude_maxima``).
    first, last : int
        The modes fitted (``last`` is cut to M - 1).

    Returns
    -------
    tuple
        ``(exponent, ks)``: the slope and the modes used; ``nan`` with fewer than 2 modes.
    """
    ks = np.arange(first, min(last, len(maxima) - 1) + 1)
    if ks.size < 2:
        return math.nan, ks
    slope = np.polyfit(np.log(ks), np.log(np.asarray(maxima)[ks]), 1)[0]
    return float(slope), ks


def peak(solution, name, t_end=math.inf):
    """Return ``(max |series|, t at the max)`` of a time series over ``t <= t_end``."""
    mask = window(solution, t_end)
    series = np.abs(np.asarray(getattr(solution, name)))[mask]
    if series.size == 0:
        return math.nan, math.nan
    i = int(np.argmax(series))
    return float(series[i]), float(np.asarray(solution.t)[mask][i])


def nearest_sample(solution, t):
    """Return the index of the output sample closest to time ``t``."""
    return int(np.argmin(np.abs(np.asarray(solution.t) - t)))
