"""The paper's qualitative statements (section 3, Figs. 2-5), each checked on the solutions.

Each ``Claim`` carries the statement, the number it was judged on and whether it holds; the
comparison times are the samples common to the compared runs (linear interpolation of the
other run's series onto the first run's times).
"""

from dataclasses import dataclass

import numpy as np

from plate_impact_ros.report import metrics
from plate_impact_ros.report.cases import FREE_SURFACE_TIME, PRESSURE_TIMES


@dataclass
class Claim:
    """A statement of the paper, the evidence from the package and whether it holds.

    ``holds`` is None when the solver output needed to judge it is missing.
    """

    statement: str
    evidence: str
    holds: object      # True, False, or None (not available)


def _common(sol_a, sol_b, attr, mask=None):
    """Return ``(t, series_a, series_b)`` on ``sol_a``'s times within both runs."""
    t = np.asarray(sol_a.t)
    keep = (t >= sol_b.t[0]) & (t <= sol_b.t[-1])
    if mask is not None:
        keep &= mask
    values_a = np.asarray(getattr(sol_a, attr))[keep]
    values_b = np.interp(t[keep], sol_b.t, getattr(sol_b, attr))
    return t[keep], values_a, values_b


def _force(vent, nonvent):
    regime = np.array(metrics.output(vent, 'regime'))
    detached = (regime != 'trailing_edge') & (np.asarray(vent.t) > 0.05)
    t, fv, fn = _common(vent, nonvent, 'force', detached)
    if t.size == 0:
        return Claim('ventilated force higher than non-ventilated once d1 > t',
                     'no detached samples', False)
    share = float(np.mean(fv >= fn))
    lower = ', '.join(f'{start:.3f}..{stop:.3f}' for start, stop in _runs(t, fv < fn))
    return Claim('ventilated elastic plate: higher vertical force than the non-ventilated one '
                 'as soon as d1 > t (Fig. 2b)',
                 f'F_vent >= F_nonvent at {share:.0%} of the {t.size} detached samples '
                 f'(t = {t[0]:.3f}..{t[-1]:.3f}); lower for t in {lower or "none"} '
                 f'(judged: at least 95 %)', share >= 0.95)


def _runs(t, flags, shortest=0.002):
    """Return ``[(t_first, t_last), ...]`` of the runs of True in ``flags`` (>= ``shortest``)."""
    runs, start = [], None
    for i, flag in enumerate(flags):
        if flag and start is None:
            start = i
        if start is not None and (not flag or i == len(flags) - 1):
            stop = i if flag else i - 1
            if t[stop] - t[start] >= shortest:
                runs.append((float(t[start]), float(t[stop])))
            start = None
    return runs


def _at_common_end(vent, nonvent, attr):
    t_cmp = min(0.4, float(vent.t[-1]), float(nonvent.t[-1]))
    return t_cmp, float(np.interp(t_cmp, vent.t, getattr(vent, attr))), \
        float(np.interp(t_cmp, nonvent.t, getattr(nonvent, attr)))


def _rise(vent, nonvent):
    t, dv, dn = _at_common_end(vent, nonvent, 'trailing_edge_depth')
    return Claim('the ventilated plate\'s trailing edge rises quicker (Fig. 3a)',
                 f'eps zeta(0, t) at t = {t:.3f}: ventilated {dv:.4f}, non-ventilated {dn:.4f}',
                 dv > dn)


def _angle(vent, nonvent):
    t, av, an = _at_common_end(vent, nonvent, 'alpha')
    return Claim('the ventilated plate\'s angle of attack decays to zero quicker (Fig. 3b)',
                 f'alpha at t = {t:.3f}: ventilated {av:.4f} rad, non-ventilated {an:.4f} rad; '
                 f'ventilated run ends at t = {vent.stop_time:.4f} ({vent.stop_reason})',
                 av < an)


def _stress(vent, nonvent, angle):
    pv, _t = metrics.peak(vent, 'sigma_max')
    pn, _t = metrics.peak(nonvent, 'sigma_max')
    return Claim(f'bending stress of the ventilated plate lower than the non-ventilated '
                 f'plate\'s, {angle} (Fig. 5a)',
                 f'peak sigma_max {pv / 1e6:.1f} MPa (ventilated) vs {pn / 1e6:.1f} MPa',
                 pv < pn)


def _pressure_sign(vent, nonvent):
    t = PRESSURE_TIMES[0]
    lows = []
    for sol in (vent, nonvent):
        snaps = [s for s in sol.pressure_snapshots if abs(s['t'] - t) < 1e-9]
        if not snaps:
            return Claim('no suction in the ventilated plate\'s Brillouin-Villat phase',
                         f'no pressure snapshot at t = {t}', False)
        lows.append(float(np.min(snaps[0]['p'])))
    i = metrics.nearest_sample(vent, t)
    regime = metrics.output(vent, 'regime')[i]
    return Claim(f'ventilated plate: no sub-atmospheric pressure when d1 > t; the '
                 f'non-ventilated plate has a suction zone (Fig. 2a, t = {t})',
                 f'min p: ventilated {lows[0]:.4f} (regime {regime}), non-ventilated '
                 f'{lows[1]:.4f}', lows[0] >= -1e-9 and lows[1] < 0.0)


def _rigid_forward(rigid):
    regime = metrics.output(rigid, 'regime')
    rear = sum(1 for r in regime if r == 'wagner_rear')
    return Claim('rigid plate: the separation point only moves forward (d1\' > 0)',
                 f'{rear} of {len(regime)} samples in the rear Wagner regime', rear == 0)


def _few_modes(m10, m3):
    t, s10, s3 = _common(m10, m3, 'sigma_mid')
    scale = float(np.max(np.abs(s10)))
    error = float(np.max(np.abs(s3 - s10))) / scale if scale else float('nan')
    peak10, peak3 = float(np.max(np.abs(s10))), float(np.max(np.abs(s3)))
    return Claim('the stress at the centre is well approximated with one elastic mode '
                 '(M = 3, Fig. 5b)',
                 f'max |sigma_M3 - sigma_M10| / max |sigma_M10| = {error:.0%}; peaks '
                 f'{peak3 / 1e6:.1f} vs {peak10 / 1e6:.1f} MPa (judged: peaks within 20 %)',
                 abs(peak3 - peak10) <= 0.2 * peak10)


def _below_plate(vent):
    t = FREE_SURFACE_TIME
    surfaces = [item for item in metrics.output(vent, 'free_surface')
                if abs(item['t'] - t) < 1e-9]
    if not surfaces:
        raise metrics.Unavailable(f'the solver\'s free_surface has no profile at t = {t}')
    item = surfaces[0]
    x, eta, omega = (np.asarray(item[key], float) for key in ('x', 'eta', 'omega'))
    behind = (x >= item['t']) & (x < item['d1'])
    gap = omega[behind] - eta[behind]
    found = [v for v in metrics.output(vent, 'violations') if v.get('where') == 'behind']
    if gap.size == 0:
        evidence = f'no dry plate behind d1 at t = {t}'
    else:
        evidence = (f'min (omega - eta) on t <= x < d1 at t = {t}: {gap.min():.2e} eps L '
                    f'({gap.size} points of the solver\'s profile)')
    evidence += (f'. Over the whole run the solver reports {len(found)} eq. (11) '
                 f'violation(s) behind d1' + ''.join(
                     f'; t = {v["t"]:.4f}, x = {v["x"]:.4f}, gap {v["gap"]:.1e}'
                     for v in found))
    return Claim(f'the free surface stays below the plate between the trailing edge and the '
                 f'separation point, eq. (11), at t = {t} (Fig. 6)', evidence,
                 gap.size == 0 or gap.min() >= 0.0)


def paper_claims(runs):
    """Return the list of ``Claim`` judged on the runs (``{case name: Run}``)."""
    sol = {name: run.solution for name, run in runs.items()}
    checks = [
        ('force', lambda: _force(sol['vent_elastic'], sol['nonvent_elastic'])),
        ('trailing-edge rise', lambda: _rise(sol['vent_elastic'], sol['nonvent_elastic'])),
        ('angle decay', lambda: _angle(sol['vent_elastic'], sol['nonvent_elastic'])),
        ('stress 8 deg', lambda: _stress(sol['vent_elastic'], sol['nonvent_elastic'], '8 deg')),
        ('stress 5.5 deg', lambda: _stress(sol['vent_elastic_55'], sol['nonvent_elastic_55'],
                                           '5.5 deg')),
        ('pressure sign', lambda: _pressure_sign(sol['vent_elastic'], sol['nonvent_elastic'])),
        ('rigid separation point', lambda: _rigid_forward(sol['vent_rigid'])),
        ('M = 3 stress', lambda: _few_modes(sol['vent_elastic'], sol['vent_elastic_m3'])),
        ('eq. (11) at t = 0.37', lambda: _below_plate(sol['vent_elastic'])),
    ]
    claims = []
    for topic, check in checks:
        try:
            claims.append(check())
        except metrics.Unavailable as missing:
            claims.append(Claim(topic, f'not available: {missing}', None))
    return claims
