"""The exponential integrator's steps, ETDRK4 on the modal oscillators (``docs/integrator2.md``).

One source for both paths: these functions are what ``integrator.Stepper`` runs,
compiled, or as plain Python under ``NUMBA_DISABLE_JIT=1`` (for stepping through them).

Over a step from ``t_n`` a wet mass of eq. (31), ``M_f = mass + M_add``, is frozen: the
first evaluation's (``evaluate_compiled``'s last block), or in a Kutta phase an earlier
start's less than ``SolverSettings.frozen_mass_steps - 1/2`` nominal steps before it that
differs little from it (``_frozen``); the oscillators ``M_f a'' + K a = r`` decouple in
``q = V^T M_f a`` (``K V = M_f V Omega^2``, ``V^T M_f V = I``: ``_oscillators``) and are
integrated exactly; the forcing ``r = M_f a'' + K a`` of each stage's evaluation is the slow
part of Cox & Matthews' ETDRK4 (the splitting is exact for any frozen ``M_f``:
``docs/integrator2.md`` section 2, "The frozen mass kept over steps"). The coordinates
before ``first`` (prescribed motion) and the contact points have no linear part: classical
RK4. In a Kutta phase each stage solves its regime and ``E(d1) = 0`` (``_resolve_kutta``)
from the best guess at hand (``_guess``); in the rear phase the wake is truncated at the
stage's ``d1`` (``_rear_eval``).
"""

import math

import numpy as np

from plate_impact_ros.solver.kernel.cache import compiled
from plate_impact_ros.solver.kernel.steps import (ABANDONED_CODE, BRILLOUIN_VILLAT_CODE,
                                                  MIXED_CODE, OK, _rear_eval, _resolve_kutta,
                                                  _unpack, WAGNER_REAR_CODE)

SERIES_BELOW = 0.5        # |omega tau| below this: the phi-functions by their Taylor series
SERIES_TERMS = 12         # terms of the series: (0.5^2)^12 / 24! < 1e-30
PHI_COUNT = 5             # g_0 .. g_4: phi_1 .. phi_3 of the oscillator blocks
GUESS_POINTS = 4          # Brillouin-Villat roots through which a stage's guess is extrapolated
STAGE_A, STAGE_B, STAGE_C, STAGE_END = 0, 1, 2, 3
STAGE_LOOSER = 1e4        # the inner stages' root tolerances, times the end's (the end commits)
# the memo's head (``frozen_memo``): held, its start's time, the kept mass's age and change,
# decompositions, the phi step
(MEMO_HELD, MEMO_HELD_TIME, MEMO_AGE, MEMO_CHANGE, MEMO_DECOMPOSITIONS, MEMO_PHI_STEP,
 MEMO_HEAD) = range(7)
# the largest change of the wet mass a kept frozen mass may have (``_mass_change``): the largest
# between consecutive starts in the paper's case (2.0e-2; docs/integrator2.md section 2)
KEPT_CHANGE = 2e-2


@compiled()
def phi_table(x):
    """Return ``g_k(x) = sum_m (-x^2)^m / (2m + k)!``, ``k = 0 .. 4``, at each ``x``: (5, n).

    For the oscillator block ``L = [[0, 1], [-omega^2, 0]]``, ``(tau L)^2 = -x^2 I`` with ``x
    = omega tau``, so the phi-function ``phi_k(tau L) = g_k I + g_(k+1) tau L``. Closed forms
    ``g_0 = cos x``, ``g_1 = sin x / x`` and ``g_(k+2) = (1/k! - g_k) / x^2``; below
    ``SERIES_BELOW`` the series (the recurrence cancels there).
    """
    n = x.size
    out = np.empty((PHI_COUNT, n))
    for i in range(n):
        xi = x[i]
        if abs(xi) < SERIES_BELOW:
            x2 = -xi * xi
            inverse_factorial = 1.0                  # 1/k!
            for k in range(PHI_COUNT):
                if k > 1:
                    inverse_factorial /= k
                term = inverse_factorial
                total = term
                for m in range(1, SERIES_TERMS):
                    term = term * x2 / ((2 * m + k - 1) * (2 * m + k))
                    total += term
                out[k, i] = total
        else:
            out[0, i] = math.cos(xi)
            out[1, i] = math.sin(xi) / xi
            inverse_factorial = 1.0                  # 1/(k - 2)!
            for k in range(2, PHI_COUNT):
                if k > 3:
                    inverse_factorial /= k - 2
                out[k, i] = (inverse_factorial - out[k - 2, i]) / (xi * xi)
    return out


@compiled()
def _oscillators(wet, stiffness, first):
    """Return ``(omega^2, V, V^T M_n)`` of the solved rows: the frozen mass decomposed.

    ``M_n = wet[first:, first:] = R R^T`` (Cholesky); ``C = R^-1 K R^-T`` is symmetric and
    ``C = Y Omega^2 Y^T`` (``eigh``), so ``V = R^-T Y`` has ``V^T M_n V = I`` and ``V^T K V =
    Omega^2``; ``V^-1 = V^T M_n = Y^T R^T``. Rigid coordinates have ``omega = 0`` (negative
    round-off is clipped).
    """
    n = stiffness.size - first
    mass = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            mass[i, j] = wet[first + i, first + j]
    lower = np.linalg.cholesky(mass)
    inverse = np.linalg.inv(lower)
    c = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            total = 0.0
            for k in range(n):
                total += inverse[i, k] * stiffness[first + k] * inverse[j, k]
            c[i, j] = total
            c[j, i] = total
    omega2, y = np.linalg.eigh(c)
    for j in range(n):
        if omega2[j] < 0.0:
            omega2[j] = 0.0
    vectors = inverse.T @ y
    to_q = y.T @ lower.T
    return omega2, vectors, to_q


def frozen_memo(modes, age=0.0, change=KEPT_CHANGE):
    """Return the memo of ``_frozen`` for ``modes`` coordinates (it holds no start yet).

    ``age``: how much later (in ``t``) a start may keep the held decomposition, ``change``:
    by how much its wet mass may differ (``_mass_change``); ``integrator.Stepper`` sets the age
    from ``SolverSettings.frozen_mass_steps`` (0: each start decomposes its own mass).
    """
    memo = np.zeros(MEMO_HEAD + 3 * modes * modes + modes + 2 * PHI_COUNT * modes)
    memo[MEMO_AGE] = age
    memo[MEMO_CHANGE] = change
    memo[MEMO_PHI_STEP] = math.nan
    return memo


@compiled()
def _mass_change(held, wet, m):
    """Return ``max_ij |wet_ij - held_ij| / sqrt(held_ii held_jj)``: the relative change.

    ``held``: the memo's wet mass, ``m x m`` row by row from ``MEMO_HEAD``. The change of
    ``D^-1/2 M D^-1/2`` (``D`` the held diagonal), so that each coordinate's change is
    measured against its own mass, not against the largest entry.
    """
    change = 0.0
    for i in range(m):
        for j in range(m):
            scale = math.sqrt(abs(held[MEMO_HEAD + i * (m + 1)] * held[MEMO_HEAD + j * (m + 1)]))
            difference = abs(wet[i, j] - held[MEMO_HEAD + i * m + j])
            if not difference <= change * scale:
                if not (scale > 0.0 and difference < math.inf):
                    return math.inf          # a zero diagonal, an infinite or NaN entry
                change = difference / scale
    return change


@compiled()
def _frozen(wet, stiffness, first, memo, t, kept):
    """Return ``(omega^2, V, V^T M_f, M_f)``: the frozen wet mass ``M_f`` of a step, decomposed.

    ``M_f`` is the held mass of ``memo`` when the step's start's ``wet`` equals it (the
    attempts from one start: the halvings that locate an event, an abandoned attempt and its
    repeat) or, if ``kept``, when the held start lies less than the memo's age before ``t``
    and ``wet`` differs from it by at most the memo's change (``_mass_change``;
    ``docs/integrator2.md`` section 2, "The frozen mass kept over steps"); otherwise ``wet``,
    decomposed by ``_oscillators`` and held. ``memo`` (``frozen_memo``): ``[held, its time,
    age, change, decompositions, phi step, M_f (M x M), omega^2 (n), V (n x n), V^T M_f (n x
    n), the phi tables (2 x 5 x n)]``; a new decomposition counts itself and clears the phi
    tables' step.
    """
    m = stiffness.size
    n = m - first
    at_omega2 = MEMO_HEAD + m * m
    at_vectors = at_omega2 + n
    at_to_q = at_vectors + n * n
    end = at_to_q + n * n
    if memo.size < end + 2 * PHI_COUNT * n:
        raise ValueError('the memo of the frozen mass is too small for its coordinates')
    held = memo[MEMO_HELD] == 1.0
    for i in range(m):                    # the same start: its wet mass element for element
        if not held:
            break
        for j in range(m):
            if memo[MEMO_HEAD + i * m + j] != wet[i, j]:
                held = False
                break
    if not held and memo[MEMO_HELD] == 1.0 and kept:
        age = t - memo[MEMO_HELD_TIME]
        held = (0.0 <= age < memo[MEMO_AGE]
                and _mass_change(memo, wet, m) <= memo[MEMO_CHANGE])
    if not held:
        omega2, vectors, to_q = _oscillators(wet, stiffness, first)
        for i in range(m):
            for j in range(m):
                memo[MEMO_HEAD + i * m + j] = wet[i, j]
        for i in range(n):
            memo[at_omega2 + i] = omega2[i]
            for j in range(n):
                memo[at_vectors + i * n + j] = vectors[i, j]
                memo[at_to_q + i * n + j] = to_q[i, j]
        memo[MEMO_HELD] = 1.0
        memo[MEMO_HELD_TIME] = t
        memo[MEMO_DECOMPOSITIONS] += 1.0
        memo[MEMO_PHI_STEP] = math.nan
    return (memo[at_omega2:at_vectors], memo[at_vectors:at_to_q].reshape((n, n)),
            memo[at_to_q:end].reshape((n, n)), memo[MEMO_HEAD:at_omega2].reshape((m, m)))


@compiled()
def _phi_tables(omega2, h, memo):
    """Return the phi-functions of ``omega h / 2`` and ``omega h`` (``phi_table``): (5, n) each.

    Kept in the memo's last ``2 x 5 x n`` entries for the next step of the same length on the
    same decomposition (the same function of the same numbers).
    """
    n = omega2.size
    at = memo.size - 2 * PHI_COUNT * n
    tables = memo[at:].reshape((2, PHI_COUNT, n))
    if memo[MEMO_PHI_STEP] != h:
        omega = np.empty(n)
        for j in range(n):
            omega[j] = math.sqrt(omega2[j])
        tables[0] = phi_table(omega * (0.5 * h))
        tables[1] = phi_table(omega * h)
        memo[MEMO_PHI_STEP] = h
    return tables[0], tables[1]


@compiled()
def _forcing(wet, vectors, stiffness, first, a, add):
    """Return ``V^T r``, ``r = M_f a'' + K a`` on the solved rows (the stage's forcing).

    ``M_f`` is the block of ``wet`` from coordinate ``first`` on (the step's frozen mass).
    """
    n = vectors.shape[0]
    h = np.empty(n)
    for i in range(n):
        total = stiffness[first + i] * a[first + i]
        for j in range(n):
            total += wet[first + i, first + j] * add[first + j]
        h[i] = total
    return vectors.T @ h


@compiled()
def _combine(stage, h, q, p, omega2, half, full, forcings, stage_a):
    """Return the oscillators' ``(q, q')`` of an ETDRK4 stage (Cox & Matthews 2002).

    ``a``, ``b``: ``e^(hL/2) u_n + (h/2) phi_1(hL/2) N`` with ``N_n``, ``N_a``; ``c``:
    ``e^(hL/2) u_a + (h/2) phi_1(hL/2) (2 N_b - N_n)``; the end: ``e^(hL) u_n + h [f_1 N_n +
    2 f_2 (N_a + N_b) + f_3 N_c]``, ``f_1 = phi_1 - 3 phi_2 + 4 phi_3``, ``f_2 = phi_2 - 2
    phi_3``, ``f_3 = -phi_2 + 4 phi_3``. With ``e^(tau L)(q, p) = (g_0 q + tau g_1 p, g_0 p
    - tau omega^2 g_1 q)`` and ``phi_k(tau L)(0, n) = (tau g_(k+1) n, g_k n)``.
    ``forcings``: the rows ``N_n, N_a, N_b, N_c``; ``stage_a``: stage a's ``(q, q')``.
    """
    n = q.size
    n_n, n_a, n_b, n_c = forcings[0], forcings[1], forcings[2], forcings[3]
    q_out = np.empty(n)
    p_out = np.empty(n)
    tau = 0.5 * h
    for j in range(n):
        if stage == STAGE_END:
            g = full[:, j]
            q0 = g[0] * q[j] + h * g[1] * p[j]
            p0 = g[0] * p[j] - h * omega2[j] * g[1] * q[j]
            w_n = (g[2] - 3.0 * g[3] + 4.0 * g[4], g[1] - 3.0 * g[2] + 4.0 * g[3])
            w_ab = (2.0 * g[3] - 4.0 * g[4], 2.0 * g[2] - 4.0 * g[3])
            w_c = (-g[3] + 4.0 * g[4], -g[2] + 4.0 * g[3])
            # phi_k(hL)(0, n) = (h g_(k+1) n, g_k n): the q row takes h g_(k+1), p row g_k
            q_out[j] = q0 + h * h * (w_n[0] * n_n[j] + w_ab[0] * (n_a[j] + n_b[j])
                                     + w_c[0] * n_c[j])
            p_out[j] = p0 + h * (w_n[1] * n_n[j] + w_ab[1] * (n_a[j] + n_b[j])
                                 + w_c[1] * n_c[j])
        else:
            g = half[:, j]
            if stage == STAGE_C:
                qs, ps, force = stage_a[0, j], stage_a[1, j], 2.0 * n_b[j] - n_n[j]
            else:
                qs, ps = q[j], p[j]
                force = n_n[j] if stage == STAGE_A else n_a[j]
            q_out[j] = g[0] * qs + tau * g[1] * ps + tau * tau * g[2] * force
            p_out[j] = g[0] * ps - tau * omega2[j] * g[1] * qs + tau * g[1] * force
    return q_out, p_out


@compiled()
def _state(vectors, q, p, base_a, base_ad, first):
    """Return ``(a, a')``: ``V q``, ``V p`` on the solved rows, the RK4 values before ``first``."""
    a = base_a.copy()
    ad = base_ad.copy()
    qa = vectors @ q
    pa = vectors @ p
    for i in range(qa.size):
        a[first + i] = qa[i]
        ad[first + i] = pa[i]
    return a, ad


@compiled()
def _guess(tc, history, roots_t, roots_d, count, d1, t, guess_rate):
    """Return a stage's guess of ``d1`` (NaN: none).

    An earlier stage's root at ``tc``, or the polynomial through the phase's last roots
    (``history``) and this step's, or ``d1`` moved at ``guess_rate``.
    """
    for i in range(count - 1, -1, -1):
        if roots_t[i] == tc:
            return roots_d[i]
    total_points = history.shape[0] + count
    if total_points < 2:
        return d1 + (tc - t) * guess_rate
    take = min(total_points, GUESS_POINTS)
    ts = np.empty(take)
    ds = np.empty(take)
    for i in range(take):
        index = total_points - take + i
        if index < history.shape[0]:
            ts[i], ds[i] = history[index, 0], history[index, 1]
        else:
            ts[i], ds[i] = roots_t[index - history.shape[0]], roots_d[index - history.shape[0]]
    total = 0.0
    for i in range(take):
        weight = 1.0
        for j in range(take):
            if j != i:
                weight *= (tc - ts[j]) / (ts[i] - ts[j])
        total += weight * ds[i]
    return total


@compiled()
def _begin(t, a, ad, add, contact, contact_rate, wet, memo, kept, h, constants):
    """Return a step's frozen oscillators and its RK4 part at the step's start.

    ``(stiffness, first, omega2, vectors, half, full, q, p, forcings, stage_a, y, rate,
    total, M_f)``: the frozen mass ``M_f`` and its decomposition (``_frozen``, an earlier
    start's if ``kept``) of the step from ``t``, with the
    phi-functions of ``omega h / 2`` and ``omega h`` (``_phi_tables``), the oscillators'
    ``(q, q')``, the forcings' rows (``N_n`` set), stage a's ``(q, q')`` (set by
    ``_stage_done``), and the components without a linear part, ``y = (a, a', contact)``
    (``contact``: ``d2``, and ``d1`` in the rear phase), with their rate and RK4 sum.
    """
    first = int(constants[3])
    stiffness = _unpack(constants[0], constants[1], constants[2], 0.0)[8]
    omega2, vectors, to_q, wet = _frozen(wet, stiffness, first, memo, t, kept)
    n = omega2.size
    half, full = _phi_tables(omega2, h, memo)
    forcings = np.zeros((4, n))
    forcings[0] = _forcing(wet, vectors, stiffness, first, a, add)
    y = np.concatenate((a, ad, contact))
    rate = np.concatenate((ad, add, contact_rate))
    return (stiffness, first, omega2, vectors, half, full, to_q @ a[first:],
            to_q @ ad[first:], forcings, np.zeros((2, n)), y, rate, rate.copy(), wet)


@compiled()
def _stage_state(stage, h, y, rate, total, q, p, omega2, half, full, forcings, stage_a,
                 vectors, first):
    """Return ``(a, a', contact, q, q')`` of a stage: ETDRK4's oscillators, RK4's rest.

    RK4: ``y + (h/2) rate`` (stages a, b), ``y + h rate`` (c), ``y + (h/6) total`` (the end),
    ``rate`` the last stage's derivative.
    """
    m = first + q.size
    if stage == STAGE_END:
        y_s = y + (h / 6.0) * total
    else:
        y_s = y + (0.5 * h if stage < STAGE_C else h) * rate
    q_s, p_s = _combine(stage, h, q, p, omega2, half, full, forcings, stage_a)
    a_s, ad_s = _state(vectors, q_s, p_s, y_s[:m], y_s[m:2 * m], first)
    return a_s, ad_s, y_s[2 * m:], q_s, p_s


@compiled()
def _stage_done(stage, out, a_s, ad_s, q_s, p_s, total, forcings, stage_a, wet, vectors,
                stiffness, first):
    """Record a stage's evaluation ``out``; return its derivative of the RK4 part.

    Its forcing ``N`` (row ``stage + 1``), stage a's ``(q, q')``, and RK4's sum: ``total +=
    2 rate`` (stages a, b), ``+= rate`` (c); ``rate = (a', a'', d2', [d1'])``.
    """
    m = a_s.size
    add_s = out[17:17 + m]
    forcings[stage + 1] = _forcing(wet, vectors, stiffness, first, a_s, add_s)
    if stage == STAGE_A:
        stage_a[0] = q_s
        stage_a[1] = p_s
    contacts = total.size - 2 * m
    rate = np.empty(total.size)
    rate[:m] = ad_s
    rate[m:2 * m] = add_s
    for i in range(contacts):                   # d2' (out[1]), then d1' (out[0])
        rate[2 * m + i] = out[1 - i]
    factor = 1.0 if stage == STAGE_C else 2.0
    for i in range(total.size):
        total[i] = total[i] + factor * rate[i]
    return rate


@compiled(nogil=True)
def etd_kutta_step(t, a, ad, add, d1, d2, dd2, wet, memo, dt, guess_rate, history,
                   ventilation, keep, tol, wake, blocks, constants, status):
    """One ETDRK4 step of a Kutta phase (``Stepper.kutta_step``).

    Returns ``(regime code, d1, out, a, a', d2)`` of the end's evaluation: the stages'
    regimes agree, or ``MIXED_CODE``; ``WAGNER_REAR_CODE`` when a stage finds no root ahead;
    ``ABANDONED_CODE`` when ``keep`` (a regime code, -1 none) is left. ``wet``: the wet mass
    of the evaluation at ``t``; ``memo``: ``_frozen``'s.
    """
    h = dt
    (stiffness, first, omega2, vectors, half, full, q, p, forcings, stage_a, y, rate,
     total, wet) = _begin(t, a, ad, add, np.array([d2]), np.array([dd2]), wet, memo, True,
                          h, constants)
    empty = np.empty(0)
    roots_t = np.empty(4)
    roots_d = np.empty(4)
    count = 0
    regime = -1
    mixed = False
    a_s, ad_s, d2_s = a, ad, d2
    for stage in range(4):
        tc = t + (0.5 * h if stage < STAGE_C else h)
        a_s, ad_s, contact, q_s, p_s = _stage_state(stage, h, y, rate, total, q, p, omega2,
                                                    half, full, forcings, stage_a, vectors,
                                                    first)
        d2_s = contact[0]
        guess = _guess(tc, history, roots_t, roots_d, count, d1, t, guess_rate)
        stage_tol = tol if stage == STAGE_END else (
            tol[0] * STAGE_LOOSER, tol[1] * STAGE_LOOSER, tol[2], tol[3] * STAGE_LOOSER)
        code, d1_s, out = _resolve_kutta(tc, a_s, ad_s, d2_s, guess, ventilation, keep, wake,
                                         blocks, constants, status, stage_tol)
        if status[0] != OK or code == WAGNER_REAR_CODE:
            return WAGNER_REAR_CODE, math.nan, empty, a_s, ad_s, d2_s
        if code == ABANDONED_CODE or (keep >= 0 and code != keep):
            return ABANDONED_CODE, math.nan, empty, a_s, ad_s, d2_s
        if regime < 0:
            regime = code
        elif code != regime:
            mixed = True
        if code == BRILLOUIN_VILLAT_CODE:
            kept = 0
            for i in range(count):                 # one root a time: this stage's replaces
                if roots_t[i] != tc:
                    roots_t[kept], roots_d[kept] = roots_t[i], roots_d[i]
                    kept += 1
            roots_t[kept], roots_d[kept] = tc, d1_s
            count = kept + 1
        if stage == STAGE_END:
            return (MIXED_CODE if mixed else code), d1_s, out, a_s, ad_s, d2_s
        rate = _stage_done(stage, out, a_s, ad_s, q_s, p_s, total, forcings, stage_a, wet,
                           vectors, stiffness, first)
    return WAGNER_REAR_CODE, math.nan, empty, a_s, ad_s, d2_s     # not reached


@compiled(nogil=True)
def etd_rear_step(t, a, ad, add, d1, d2, dd1, dd2, wet, memo, dt, kind, wake, blocks,
                  constants, status):
    """One ETDRK4 step of the rear Wagner phase (``d1`` by RK4 with ``d1' = K(d1)/S1``).

    Returns ``(out, a, a', d1, d2)`` of the end's evaluation; failures in ``status``. Its
    start's own wet mass is frozen (no earlier start's kept: near a fold of eq. 17 ``d1'``,
    and with it the mass's rate, diverge; ``docs/integrator2.md`` section 2).
    """
    h = dt
    (stiffness, first, omega2, vectors, half, full, q, p, forcings, stage_a, y, rate,
     total, wet) = _begin(t, a, ad, add, np.array([d2, d1]), np.array([dd2, dd1]), wet,
                          memo, False, h, constants)
    a_s, ad_s, d2_s, d1_s = a, ad, d2, d1
    out = np.empty(0)
    for stage in range(4):
        tc = t + (0.5 * h if stage < STAGE_C else h)
        a_s, ad_s, contact, q_s, p_s = _stage_state(stage, h, y, rate, total, q, p, omega2,
                                                    half, full, forcings, stage_a, vectors,
                                                    first)
        d2_s, d1_s = contact[0], contact[1]
        out = _rear_eval(tc, a_s, ad_s, d2_s, d1_s, kind, wake, blocks, constants, status)
        if status[0] != OK or stage == STAGE_END:
            return out, a_s, ad_s, d1_s, d2_s
        rate = _stage_done(stage, out, a_s, ad_s, q_s, p_s, total, forcings, stage_a, wet,
                           vectors, stiffness, first)
    return out, a_s, ad_s, d1_s, d2_s
