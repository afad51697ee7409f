"""Compiled evaluation of the coupled right-hand side: eqs. (13)-(21), (30)-(31).

``evaluate_compiled`` is the arithmetic of ``HydroModel.evaluate`` (``hydro.py``, which holds
the equations and their derivation) as one loop kernel compiled by numba: the modes (eqs.
25-26), the plate functions, the wake integrals of eqs. (14), (17)-(19) (product integration
near ``d1``, the compressed far blocks of ``wake.py`` behind it), the Kutta node of (19) and
(17) - t (19), ``K(d1)``, ``K(d2)``, ``d2'`` (18)', ``d1'`` (17)', the pressure's modal
projection (30), the mass system (31) and ``E`` of eq. (21). Same operations as the numpy
path, in a different order of summation: the two agree to round-off
(``test_kernel.py``: 1e-11 relative for the states of every phase, 1e-8 for whole solves).

Why compiled: the numpy path spends ~1 us per array operation whatever its size on ~100
operations on 32-element arrays per evaluation (``docs/performance.md``); here they are loops.

Savings of arithmetic, by exact identities:

* the elastic modes need ``e^{l(s-1)}``, ``e^{-l s}``, ``cos l s``, ``sin l s`` at ``s_i =
  c + r y_i`` (``c = m - t``). With the Chebyshev nodes symmetric, ``y_{N-1-i} = -y_i``, the
  angle-addition and exponent-addition formulas give them from ``e^{+-l r y_i}``, ``cos l r
  y_i``, ``sin l r y_i`` on half the nodes and four values at ``c``: 4 transcendental calls
  per node pair and mode instead of 8;
* in the far wake ``(d1-xi)^{-1/2} (d2-xi)^{-1/2}`` is computed first (one square root, one
  division) and the other kernels from it;
* ``M_add = -r^2 P^T W P`` (``W`` the weighted pressure operator) is formed as ``projector @
  P`` with ``projector = r^2 P^T W`` reused for ``f0``, as in the numpy path.

``wake_elevation`` is the wake sum of the free-surface elevation (``free_surface.py``), an
O(wake nodes) loop per point of the along-the-way checks of eq. (11).

Both release the GIL (``nogil``): in the slamming node the executor thread keeps serving
callbacks while the solver thread is inside a kernel.

Without numba (``AVAILABLE`` False) the numpy path is used (``HydroModel``,
``SolverSettings.kernel``).
"""

import math

import numpy as np

try:                                  # numba is a dependency; the numpy path is the fallback
    from numba import njit
    AVAILABLE = True
except ImportError:                   # pragma: no cover - exercised only without numba
    AVAILABLE = False

    def njit(*_args, **_kwargs):
        """Stand-in decorator: leave the function as plain Python (not used for solves)."""
        return lambda function: function


def compiled(**options):
    """``njit`` with numba's on-disk cache, or without it where no cache directory is writable.

    numba refuses ``cache=True`` at decoration time when neither ``__pycache__`` beside the
    source nor the user cache directory can be written (a read-only install run by a user
    without a writable home): the kernels are then compiled in every process instead of
    making the solver unimportable.
    """
    def decorate(function):
        try:
            return njit(cache=True, **options)(function)
        except RuntimeError:        # "cannot cache function ...: no locator available"
            return njit(**options)(function)
    return decorate


KUTTA_CODE, REAR_CODE, PINNED_CODE = 0, 1, 2
SCALARS = 17              # leading scalars of the result of ``evaluate_compiled``
SQRT3 = math.sqrt(3.0)


@compiled()
def _modes(lam, by_mode, y, c, r, values):
    """Fill ``values[o, i, k] = psi_k^(o)(c + r y_i)``, o = 0, 1, 2 (eqs. 25-26).

    ``by_mode[j, b, o]`` are the coefficients of the basis ``e^{l(s-1)}``, ``e^{-ls}``,
    ``cos ls``, ``sin ls`` of elastic mode ``k = j + 2`` (``ModeSet``).
    """
    n = y.size
    half = n // 2
    for i in range(n):
        s = c + r * y[i]
        values[0, i, 0] = 1.0
        values[1, i, 0] = 0.0
        values[2, i, 0] = 0.0
        values[0, i, 1] = SQRT3 * (2.0 * s - 1.0)
        values[1, i, 1] = 2.0 * SQRT3
        values[2, i, 1] = 0.0
    for j in range(lam.size):
        lj = lam[j]
        k = j + 2
        grow_c = math.exp(lj * (c - 1.0))          # e^{l(c-1)}
        decay_c = math.exp(-lj * c)                 # e^{-lc}
        cos_c = math.cos(lj * c)
        sin_c = math.sin(lj * c)
        for i in range(half, n):                    # y_i > 0; partner n-1-i has -y_i
            u = lj * r * y[i]
            eu = math.exp(u)
            emu = math.exp(-u)
            cu = math.cos(u)
            su = math.sin(u)
            for side in range(2):
                if side == 0:
                    idx, ep, em, sn = i, eu, emu, su
                else:
                    idx, ep, em, sn = n - 1 - i, emu, eu, -su
                b0 = grow_c * ep                    # e^{l(s-1)}
                b1 = decay_c * em                   # e^{-ls}
                b2 = cos_c * cu - sin_c * sn        # cos ls
                b3 = sin_c * cu + cos_c * sn        # sin ls
                for o in range(3):
                    values[o, idx, k] = (by_mode[j, 0, o] * b0 + by_mode[j, 1, o] * b1
                                         + by_mode[j, 2, o] * b2 + by_mode[j, 3, o] * b3)
        if n % 2 == 1:                              # the middle node y = 0 (odd N)
            b0 = grow_c
            b1 = decay_c
            for o in range(3):
                values[o, half, k] = (by_mode[j, 0, o] * b0 + by_mode[j, 1, o] * b1
                                      + by_mode[j, 2, o] * cos_c + by_mode[j, 3, o] * sin_c)


@compiled()
def _solve(matrix, rhs):
    """Solve ``matrix x = rhs`` by Gaussian elimination with partial pivoting (eq. 31).

    Returns ``(x, ok)``; ``ok`` is False for an exactly singular matrix. ``matrix`` and
    ``rhs`` are overwritten.
    """
    n = rhs.size
    for col in range(n):
        pivot = col
        big = abs(matrix[col, col])
        for row in range(col + 1, n):
            if abs(matrix[row, col]) > big:
                big = abs(matrix[row, col])
                pivot = row
        if big == 0.0:
            return rhs, False
        if pivot != col:
            for j in range(n):
                tmp = matrix[col, j]
                matrix[col, j] = matrix[pivot, j]
                matrix[pivot, j] = tmp
            tmp = rhs[col]
            rhs[col] = rhs[pivot]
            rhs[pivot] = tmp
        inv = 1.0 / matrix[col, col]
        for row in range(col + 1, n):
            factor = matrix[row, col] * inv
            if factor != 0.0:
                for j in range(col + 1, n):
                    matrix[row, j] -= factor * matrix[col, j]
                rhs[row] -= factor * rhs[col]
    for col in range(n - 1, -1, -1):
        total = rhs[col]
        for j in range(col + 1, n):
            total -= matrix[col, j] * rhs[j]
        rhs[col] = total / matrix[col, col]
    return rhs, True


@compiled(fastmath={'reassoc', 'contract'})
def _mass_system(pt, weighted_operator, singular, omega_tt0, rr, mu, stiffness, gravity, a):
    """Solve eq. (31), ``(mu I + M_add) a'' = f0 - theta Lambda^4 a - mu kappa e_0``.

    ``projector = r^2 P^T W`` (``W`` the weighted pressure operator of ``chebyshev.py``):
    ``f0 = P^T singular + projector omega_tt0`` and ``M_add = -projector P``. Returns
    ``(a'', modal forces f0 - M_add a'', ok)``. Loops over contiguous rows (vectorised;
    ``reassoc`` lets the compiler split the dot products).
    """
    n_modes, n = pt.shape
    projector = np.zeros((n_modes, n))
    for k in range(n_modes):
        row = projector[k]
        for j in range(n):
            pk = pt[k, j]
            weights = weighted_operator[j]
            for i in range(n):
                row[i] += pk * weights[i]
        for i in range(n):
            row[i] *= rr
    f0 = np.empty(n_modes)
    matrix = np.empty((n_modes, n_modes))
    minus_m_add = np.empty((n_modes, n_modes))
    rhs = np.empty(n_modes)
    for k in range(n_modes):
        total = 0.0
        for i in range(n):
            total += pt[k, i] * singular[i] + projector[k, i] * omega_tt0[i]
        f0[k] = total
        for ll in range(n_modes):
            acc = 0.0
            for i in range(n):
                acc += projector[k, i] * pt[ll, i]
            minus_m_add[k, ll] = acc
            matrix[k, ll] = -acc
        matrix[k, k] += mu
        rhs[k] = f0[k] - (stiffness[k] * a[k] + gravity[k])
    add, ok = _solve(matrix, rhs)
    modal = np.empty(n_modes)
    for k in range(n_modes):
        total = f0[k]
        for ll in range(n_modes):
            total += minus_m_add[k, ll] * add[ll]
        modal[k] = total
    return add, modal, ok


@compiled(nogil=True)
def evaluate_compiled(t, a, ad, d1, d2, wx, wphi, wa, kind, has_far, xq, nu, phi0, a0,
                      lam, by_mode, y, w_minus, w_plus, weighted_operator, unit, weights2,
                      mu, stiffness, gravity):
    """Evaluate the coupled right-hand side at one state (``HydroModel.evaluate``).

    ``wx, wphi, wa``: the near wake (from the first node after the far blocks); in a Kutta
    phase (``kind == 0``) the last node's values are solved and written into ``wphi[-1]``,
    ``wa[-1]``. ``has_far``: the far blocks' points ``xq`` and moments ``nu`` (4 rows) are
    used, with the wake's values ``phi0``, ``a0`` at ``x = 0``.

    Returns
    -------
    array
        ``[dd1, dd2, k1, k2, r2, s1, e, force, moment, c1, c2, phi_new, a_new, residual17,
        residual18, rate_free, ok]`` (``SCALARS`` values; ``nan`` where a phase has no such
        value, ``ok`` 0 for a singular mass matrix), then ``a''`` (M), the modal forces (M)
        and ``omega_tt`` at the nodes (N).
    """
    n_modes = a.size
    n = y.size
    delta = d2 - d1
    r = 0.5 * delta
    m = 0.5 * (d1 + d2)
    # --- plate functions at the nodes ----------------------------------------------------
    values = np.empty((3, n, n_modes))
    _modes(lam, by_mode, y, m - t, r, values)
    x = np.empty(n)
    omega = np.empty(n)
    omega_x = np.empty(n)
    omega_t = np.empty(n)
    omega_tt0 = np.empty(n)
    for i in range(n):
        x[i] = m + r * y[i]
        s0 = 0.0
        s1_ = 0.0
        s2 = 0.0
        q0 = 0.0
        q1 = 0.0
        for k in range(n_modes):
            s0 += values[0, i, k] * a[k]
            s1_ += values[1, i, k] * a[k]
            s2 += values[2, i, k] * a[k]
            q0 += values[0, i, k] * ad[k]
            q1 += values[1, i, k] * ad[k]
        omega[i] = s0
        omega_x[i] = s1_
        omega_t[i] = q0 - s1_
        omega_tt0[i] = s2 - 2.0 * q1
    # plate integrals of eqs. (14), (17)-(19): weights w_minus (m_) and w_plus (p_)
    m_omega = m_omega_t = m_omega_x = m_x_omega_x = 0.0
    p_omega = p_omega_t = p_x_omega_x = 0.0
    for i in range(n):
        xo = (x[i] - d1) * omega_x[i]
        m_omega += w_minus[i] * omega[i]
        m_omega_t += w_minus[i] * omega_t[i]
        m_omega_x += w_minus[i] * omega_x[i]
        m_x_omega_x += w_minus[i] * xo
        p_omega += w_plus[i] * omega[i]
        p_omega_t += w_plus[i] * omega_t[i]
        p_x_omega_x += w_plus[i] * xo
    # --- near wake: product integration in v = sqrt(d1 - xi) (wake.py) -------------------
    kutta = kind == KUTTA_CODE
    nodes = wx.size
    if kutta:
        wphi[nodes - 1] = 0.0
        wa[nodes - 1] = 0.0
    mp_phi = mp_a = pm_phi = pm_a = r2_phi = r2_a = 0.0
    mm_phi = mm_a = box_slope = 0.0              # rear phases: S1 of eq. (17)'
    w_last0 = w_last1 = w_last2 = 0.0
    points = unit.size
    root_b = math.sqrt(max(d1 - wx[0], 0.0))
    for j in range(nodes - 1):
        root_a = root_b
        root_b = math.sqrt(max(d1 - wx[j + 1], 0.0))
        span = root_a - root_b
        length = wx[j + 1] - wx[j]
        inv_length = 1.0 / length
        left = d1 - wx[j]
        dphi = wphi[j + 1] - wphi[j]
        da = wa[j + 1] - wa[j]
        box = 0.0
        last = j == nodes - 2
        for g in range(points):
            v = root_b + unit[g] * span
            v2 = v * v
            tau = (left - v2) * inv_length
            base_minus = weights2[g] * span
            base_plus = base_minus * v2
            gap = delta + v2
            root_gap = math.sqrt(gap)
            inv_root_gap = 1.0 / root_gap
            f_mp = base_minus * root_gap
            f_pm = base_plus * inv_root_gap
            f_r2 = f_pm / gap
            phi_g = wphi[j] + tau * dphi
            a_g = wa[j] + tau * da
            mp_phi += f_mp * phi_g
            mp_a += f_mp * a_g
            pm_phi += f_pm * phi_g
            pm_a += f_pm * a_g
            r2_phi += f_r2 * phi_g
            r2_a += f_r2 * a_g
            if not kutta:
                f_mm = base_minus * inv_root_gap
                mm_phi += f_mm * phi_g
                mm_a += f_mm * a_g
                box += f_mp
            if kutta and last:
                w_last0 += f_mp * tau
                w_last1 += f_pm * tau
                w_last2 += f_r2 * tau
        if not kutta:
            slope = ((t * wphi[j + 1] + wa[j + 1]) - (t * wphi[j] + wa[j])) * inv_length
            box_slope += box * slope
    # --- far blocks: interpolated kernels times moments (wake.py, FarBlock) -------------
    far_s1 = 0.0
    if has_far:
        for q in range(xq.size):
            dist_d = d1 - xq[q]
            dist_g = d2 - xq[q]
            k_mm = 1.0 / math.sqrt(dist_d * dist_g)     # (d1-xi)^-1/2 (d2-xi)^-1/2
            k_mp = dist_g * k_mm
            k_pm = dist_d * k_mm
            k_r2 = k_pm / dist_g
            mp_phi += k_mp * nu[0, q]
            mp_a += k_mp * nu[1, q]
            pm_phi += k_pm * nu[0, q]
            pm_a += k_pm * nu[1, q]
            r2_phi += k_r2 * nu[0, q]
            r2_a += k_r2 * nu[1, q]
            if not kutta:
                far_s1 += (k_mp * (t * nu[2, q] + nu[3, q])
                           - 0.5 * k_mm * (t * nu[0, q] + nu[1, q]))
    nan = math.nan
    phi_new = a_new = nan
    if kutta:
        rhs19 = r * m_omega_t
        rhs17 = r * (m_omega - t * m_omega_t)
        phi_new = (rhs19 - mp_phi) / w_last0
        a_new = (rhs17 - mp_a) / w_last0
        wphi[nodes - 1] = phi_new
        wa[nodes - 1] = a_new
        mp_phi += w_last0 * phi_new
        pm_phi += w_last1 * phi_new
        r2_phi += w_last2 * phi_new
        mp_a += w_last0 * a_new
        pm_a += w_last1 * a_new
        r2_a += w_last2 * a_new
    k2 = -pm_phi - r * p_omega_t                                   # K(d2), eq. (14)
    r2 = -0.5 * (t * r2_phi + r2_a) + (r / delta) * (p_omega + p_x_omega_x)
    dd2 = k2 / r2
    residual18 = (t * pm_phi + pm_a) + r * p_omega                  # eq. (18)
    residual17 = (t * mp_phi + mp_a) - r * m_omega                  # eq. (17)
    if kutta:
        k1, s1, dd1, c1, rate_free = 0.0, nan, nan, 0.0, nan
    else:
        k1 = -mp_phi + r * m_omega_t                                # K(d1), eq. (14)
        wake_s1 = box_slope - 0.5 * (t * mm_phi + mm_a)
        if has_far:
            phi_start = t * phi0 + a0
            wake_s1 += far_s1
        else:
            phi_start = t * wphi[0] + wa[0]
        s1 = (math.sqrt(d2 / d1) * phi_start + wake_s1
              + (r / delta) * (m_omega - delta * m_omega_x + m_x_omega_x))
        rate_free = k1 / s1                                         # d1' of eq. (17)'
        dd1 = rate_free if kind == REAR_CODE else 0.0
        c1 = dd1 * k1 / (math.pi * delta)
    c2 = dd2 * k2 / (math.pi * delta)
    # --- modal forces and the mass system (30)-(31) -------------------------------------
    singular = np.empty(n)
    for i in range(n):
        singular[i] = (r * c2) * w_plus[i]
        if c1 != 0.0:
            singular[i] += (r * c1) * w_minus[i]
    pt = np.empty((n_modes, n))                  # P^T: mode values at the nodes
    for k in range(n_modes):
        for i in range(n):
            pt[k, i] = values[0, i, k]
    add, modal, ok = _mass_system(pt, weighted_operator, singular, omega_tt0, r * r, mu,
                                  stiffness, gravity, a)
    omega_tt = np.empty(n)
    e_sum = 0.0
    for i in range(n):
        total = omega_tt0[i]
        for k in range(n_modes):
            total += values[0, i, k] * add[k]
        omega_tt[i] = total
        e_sum += w_minus[i] * total
    if kutta:
        e = (r * e_sum - dd2 * k2 / (2.0 * delta)) / (math.pi * math.sqrt(delta))  # (21)
    else:
        e = nan
    # one array (one object to return to Python): the scalars, then a'', f, omega_tt
    out = np.empty(SCALARS + 2 * n_modes + n)
    scalars = (dd1, dd2, k1, k2, r2, s1, e, modal[0],          # F = f_0
               0.5 * (modal[1] / SQRT3 + modal[0]),           # moment about the trailing edge
               c1, c2, phi_new, a_new, residual17, residual18, rate_free, 1.0 if ok else 0.0)
    for i in range(SCALARS):
        out[i] = scalars[i]
    out[SCALARS:SCALARS + n_modes] = add
    out[SCALARS + n_modes:SCALARS + 2 * n_modes] = modal
    out[SCALARS + 2 * n_modes:] = omega_tt
    return out


@compiled(nogil=True)
def wake_elevation(x, xi, f_xi, dxi, wx, big_phi, d1, d2):
    """Wake part ``int_0^{d1} F(xi) / (xi - x) dxi`` of ``K_Phi`` (``free_surface.py``).

    ``F = sqrt((d1 - xi)(d2 - xi)) Phi_x`` sampled at the Gauss points ``xi`` with weights
    ``dxi``; for ``0 < x < d1`` the principal value with ``F(x)`` subtracted and ``F(x)
    ln((d1 - x)/x)`` added. The loop of ``free_surface.elevation``, compiled.
    """
    out = np.empty(x.size)
    for k in range(x.size):
        xv = x[k]
        total = 0.0
        if 0.0 < xv < d1:
            f_x = math.sqrt((d1 - xv) * (d2 - xv)) * np.interp(xv, wx, big_phi)
            for j in range(xi.size):
                if xi[j] != xv:
                    total += (f_xi[j] - f_x) / (xi[j] - xv) * dxi[j]
            total += f_x * math.log((d1 - xv) / xv)
        else:
            for j in range(xi.size):
                total += f_xi[j] * dxi[j] / (xi[j] - xv)
        out[k] = total
    return out


def warm_up():
    """Compile the kernels, or load them from numba's cache; return the seconds it took.

    numba compiles on the first call in a process unless its on-disk cache (``__pycache__``
    beside this file, or the user cache directory) holds the machine code: about 6 s on the
    2-core machine of ``docs/performance.md`` when cold, 0.2 s from the cache. ``make env``
    and the slamming node's solver thread call this once, so that no impact pays it.
    Returns 0.0 without numba.
    """
    if not AVAILABLE:
        return 0.0
    import time
    from plate_impact_ros.solver.hydro import HydroModel, KUTTA, REAR
    clock = time.perf_counter()
    model = HydroModel(0.16, 0.24, 0.28, 3, compiled=True)
    a, ad = model.modes.initial_coordinates(), np.zeros(3)
    x = np.array([0.0, 0.01, 0.02])
    far = (1, x[:1] - 0.5, np.zeros((4, 1)), 0.0, 0.0)     # same argument types as a run
    for kind in (KUTTA, REAR):
        for use_far in (None, far):
            model.evaluate(0.02, a, ad, 0.02, 0.05, x.copy(), np.ones(3), np.zeros(3), kind,
                           use_far)
    points = np.array([0.03, 0.06])
    wake_elevation(points, x, x, x, x, x, 0.02, 0.05)
    return time.perf_counter() - clock
