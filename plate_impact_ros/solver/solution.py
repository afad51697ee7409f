"""The ``Solution`` of one impact (the solver contract): time series, snapshots, SI outputs.

Derived quantities (paper's notation): ``c1 = d1 - t``, ``c2 = d2 - t``, the mean angle
``alpha = 2 sqrt(3) eps a_1``, the trailing-edge depth ``eps zeta(0, t)``, the bending stress
``sigma = eps E h zeta'' / (2 L)`` (Fig. 5) at ``s = 0.5`` and its maximum over the plate,
force and moment per span ``eps rho_F U^2 L F`` and ``eps rho_F U^2 L^2 M``.
"""

import math

import numpy as np

from plate_impact_ros.solver import kernel, loads
from plate_impact_ros.solver.checks import fold_samples
from plate_impact_ros.solver.modes import SQRT3
from plate_impact_ros.solver.nondim import SETTINGS_NAMES


STRESS_ROWS = 256         # samples per block of Solution.stress_envelope's products


def quintic_hermite(u, derivative=0):
    """Return the six quintic Hermite basis functions at ``u`` (in [0, 1]), or their ``u''``.

    ``p(u) = sum_k basis_k(u) ends_k`` with ``ends = (p(0), p'(0), p''(0), p(1), p'(1),
    p''(1))`` (derivatives in ``u``) is the quintic that takes those six values; its second
    derivative is the same sum over the basis of ``derivative = 2``.
    """
    if derivative == 2:
        u2, u3 = u * u, u ** 3
        return (-60.0 * u + 180.0 * u2 - 120.0 * u3, -36.0 * u + 96.0 * u2 - 60.0 * u3,
                0.5 * (2.0 - 18.0 * u + 36.0 * u2 - 20.0 * u3), 60.0 * u - 180.0 * u2 + 120.0 * u3,
                -24.0 * u + 84.0 * u2 - 60.0 * u3, 0.5 * (6.0 * u - 24.0 * u2 + 20.0 * u3))
    u3, u4, u5 = u ** 3, u ** 4, u ** 5
    return (1.0 - 10.0 * u3 + 15.0 * u4 - 6.0 * u5, u - 6.0 * u3 + 8.0 * u4 - 3.0 * u5,
            0.5 * (u * u - 3.0 * u3 + 3.0 * u4 - u5), 10.0 * u3 - 15.0 * u4 + 6.0 * u5,
            -4.0 * u3 + 7.0 * u4 - 3.0 * u5, 0.5 * (u3 - 2.0 * u4 + u5))


def transmitted_si(load, moment, groups):
    """Return what the carrier receives per span [N/m, N m/m] from ``loads.transmitted``."""
    return load * groups['force_scale'], moment * groups['moment_scale']


class SampleBlock:
    """Samples of a running solve, as ``solve(..., on_samples=...)`` passes them.

    The accepted samples ``start, start + 1, ...`` (indices into the final ``Solution``), each
    passed once and in time order, and only once final (no stop can drop it any more):
    ``t``, ``physical_time`` [s] from the touchdown, ``regime`` (list), the water's loads
    ``force_per_span`` [N/m] and ``moment_per_span`` [N m/m] about the trailing edge, and what
    the plate transmits to its carrier, ``transmitted_force_per_span`` and
    ``transmitted_moment_per_span``: the same expressions as the ``Solution``'s arrays of the
    same names, so that the blocks put together are those arrays (to round-off: the same
    operations on fewer rows).
    """

    def __init__(self, model, groups, samples, start):
        """Take the block's rows ``samples`` (``SampleRecorder.rows``), the first ``start``."""
        self.start = start
        self.t = samples['t']
        self.physical_time = self.t * groups['time_scale']
        self.regime = samples['regime']
        force, moment = samples['force'], samples['moment']
        self.force_per_span = force * groups['force_scale']
        self.moment_per_span = moment * groups['moment_scale']
        load, moment_t = loads.transmitted(model, samples['a_ddot'], force, moment)
        self.transmitted_force_per_span, self.transmitted_moment_per_span = \
            transmitted_si(load, moment_t, groups)

    def __len__(self):
        """Return the number of samples in the block."""
        return len(self.t)


class Solution:
    """Result of ``solve``: the time series of one impact, its stop and its diagnostics.

    Arrays have one entry per output sample (accepted step) unless noted.

    * ``t`` (units of ``L/U``), ``physical_time`` [s], ``time_scale`` = ``L/U`` [s];
    * ``d1``, ``d2`` and ``c1 = d1 - t``, ``c2 = d2 - t`` (units of ``L``); ``regime`` per
      sample (``'trailing_edge'``, ``'brillouin_villat'``, ``'wagner_rear'``);
    * ``force`` (``F = int p dx``, eq. 30 for k = 0) and ``force_per_span`` [N/m] = ``eps
      rho_F U^2 L F``; ``moment`` about the trailing edge and ``moment_per_span`` [N m/m];
    * ``a``, ``a_dot``, ``a_ddot`` (n, M): principal coordinates; ``alpha`` [rad] = ``2
      sqrt(3) eps a_1``; ``trailing_edge_depth`` (units of ``L``);
    * ``sigma_mid``, ``sigma_max`` [Pa] and ``sigma_max_position`` (``s``);
    * what the carrier receives (``loads.py``): ``transmitted_force_per_span`` [N/m] and
      ``transmitted_moment_per_span`` [N m/m] (about the trailing edge; zero for the free
      plate in free motion); for supported edges (``problem.supports``) the bending moment
      ``support_moment_per_span`` and the force ``support_shear_per_span`` at ``s = 0, 1``
      (n, 2; NaN for free edges) and the stress there, ``sigma_supports`` [Pa];
    * the energy balance [J/m]: ``pressure_work``, ``carrier_work``, ``kinetic_energy``,
      ``strain_energy``, ``potential_energy`` and ``energy_residual``;
    * ``e`` (eq. 21), ``k1``, ``dd1``, ``dd2``, ``singular_rear``, ``singular_front``,
      ``residual18``;
    * scalars and lists: ``stop_reason`` (``alpha_negative``, ``leading_edge_wetted``,
      ``free_surface_contact``, ``plate_exit``, ``t_end``, ``numerical_failure``),
      ``message``, ``stop_time``, ``t0_separation``, ``wetted_length_max``, ``switches``,
      ``free_surface``, ``violations``, ``pressure_snapshots``, ``warnings``, ``groups``,
      ``problem``, ``settings``, and the cost ``wall_time``, ``steps``, ``evaluations``,
      ``wake_nodes``, ``step_nominal``, ``kernel`` (``'numba'``: the compiled kernel, the one
      implementation).

    ``plate_state(i, s)`` gives deflection, stress and pressure along the plate in SI units;
    ``to_dict()`` the JSON form of the CLI.
    """

    def __init__(self, problem, settings, model, samples, stop_reason, message, stop_time,
                 warnings, pressure_snapshots, extras=None):
        self.problem = problem
        self.settings = settings
        self._model = model
        self.stop_reason = stop_reason
        self.message = message
        self.stop_time = float(stop_time)
        self.warnings = list(warnings)
        self.pressure_snapshots = pressure_snapshots
        groups = problem.groups()
        self.groups = groups
        self.time_scale = groups['time_scale']
        eps = groups['eps']
        self.t = samples['t']
        self.physical_time = self.t * self.time_scale
        self.d1 = samples['d1']
        self.d2 = samples['d2']
        self.c1 = self.d1 - self.t
        self.c2 = self.d2 - self.t
        self.force = samples['force']
        self.force_per_span = self.force * groups['force_scale']
        self.moment = samples['moment']
        self.moment_per_span = self.moment * groups['moment_scale']
        self.a = samples['a']
        self.a_dot = samples['a_dot']
        self.a_ddot = samples['a_ddot']
        self.e = samples['e']
        self.k1 = samples['k1']
        self.dd1 = samples['dd1']
        self.dd2 = samples['dd2']
        self.singular_rear = samples['c1_coefficient']
        self.singular_front = samples['c2_coefficient']
        self.residual18 = samples['residual18']
        self.regime = list(samples['regime'])
        self.alpha = 2.0 * SQRT3 * eps * self.a[:, 1]
        modes = model.modes
        edge = modes.values(np.array([0.0]), derivatives=0)[0][0]
        # einsum, not a BLAS product: OpenBLAS threads spin on the other core after a call
        self.trailing_edge_depth = eps * np.einsum('ik,k->i', self.a, edge)
        mid = modes.values(np.array([0.5]))[2][0]
        self.sigma_mid = np.einsum('ik,k->i', self.a, mid) * groups['stress_scale']
        stations = np.linspace(0.0, 1.0, settings.stress_stations)
        self.sigma_max, where = self._stress_max(stations)
        self.sigma_max_position = stations[where]
        self._carrier_loads(groups)
        defaults = {'wall_time': 0.0, 'steps': 0, 'evaluations': 0, 'wake_nodes': 0,
                    'step_nominal': math.nan, 'switches': [],
                    'free_surface': [], 'violations': [], 't0_separation': math.nan,
                    'wetted_length_max': math.nan,
                    'kernel': 'numba', 'contact_after': None}
        defaults.update(extras or {})
        for name, value in defaults.items():
            setattr(self, name, value)

    def _carrier_loads(self, groups):
        """Set what the carrier receives, the supports' loads and the energy balance (SI).

        ``loads.py`` computes them from the samples.
        """
        model = self._model
        f = loads.modal_forces(model, self.a, self.a_ddot, self.force,
                               self.moment)
        load, moment = loads.transmitted(model, self.a_ddot, self.force, self.moment)
        self.transmitted_force_per_span, self.transmitted_moment_per_span = \
            transmitted_si(load, moment, groups)
        if model.modes.supports == 'free':
            nothing = np.full((len(self.t), 2), math.nan)
            self.support_moment_per_span = self.support_shear_per_span = nothing
            self.sigma_supports = nothing
        else:
            bending, shear = loads.support_reactions(model, self.a, load, moment)
            self.support_moment_per_span = bending * groups['moment_scale']
            self.support_shear_per_span = shear * groups['force_scale']
            self.sigma_supports = bending / model.theta * groups['stress_scale']
        scale = groups['force_scale'] * groups['deflection_scale']
        for name, series in loads.energy(model, self.t, self.a, self.a_dot, self.a_ddot,
                                         f).items():
            setattr(self, name, series * scale)

    def __len__(self):
        """Return the number of output samples."""
        return len(self.t)

    def _stress(self, s):
        second = self._model.modes.values(np.asarray(s, dtype=float))[2]
        return (self.a @ second.T) * self.groups['stress_scale']

    def stress_envelope(self, stations, rows=STRESS_ROWS):
        """Return ``max_t |sigma(s, t)|`` [Pa] at ``stations``: where the plate is loaded most.

        The same products as ``_stress``, ``rows`` samples at a time.
        """
        second = self._model.modes.values(np.asarray(stations, dtype=float))[2]
        envelope = np.zeros(len(stations))
        for begin in range(0, len(self.a), rows):
            block = np.abs(self.a[begin:begin + rows] @ second.T).max(axis=0)
            np.maximum(envelope, block, out=envelope)
        return envelope * abs(self.groups['stress_scale'])

    def _stress_max(self, stations, a=None):
        """Return ``(|sigma| max over stations, its station index)`` for every sample.

        ``a``: other principal coordinates (rows of M) than the samples'.

        ``kernel.stress_peaks``: the (samples x stations) table of ``_stress`` is never held
        whole, each sample's row searched by bounded intervals (0.8 ms for the 2538 x 401
        samples of the paper's case under Heun's method, the integrator then; 9.3 ms by
        numpy's whole table).
        """
        table = np.ascontiguousarray(self._model.modes.values(stations)[2].T)
        return kernel.stress_peaks(np.ascontiguousarray(self.a if a is None else a), table,
                                   float(self.groups['stress_scale']),
                                   self._model.modes.derivative_bounds((2, 4)),
                                   float(stations[1] - stations[0]))

    def plate_state(self, i, s):
        """SI state of the plate at output sample ``i`` and stations ``s`` (0..1).

        Returns
        -------
        dict
            ``deflection`` [m] (``eps L zeta``), ``stress`` [Pa] (``eps E h zeta''/(2L)``),
            ``pressure`` [Pa] (``eps rho_F U^2 p``, zero where dry) and ``wetted`` (bool).
        """
        s = np.asarray(s, dtype=float)
        psi, _first, second = self._model.modes.values(s)
        a = self.a[i]
        x = s + self.t[i]
        wetted = (x > self.d1[i]) & (x < self.d2[i])
        pressure = np.zeros_like(s)
        if np.any(wetted):
            pressure[wetted] = self.pressure(i, x[wetted])
        return {
            'deflection': self.groups['deflection_scale'] * (psi @ a),
            'stress': self.groups['stress_scale'] * (second @ a),
            'pressure': self.groups['pressure_scale'] * pressure,
            'wetted': wetted,
        }

    def pressure(self, i, x):
        """Return the nondimensional eq. (15) pressure at sample ``i``, points ``x`` in (d1,d2)."""
        model = self._model
        t, d1, d2 = self.t[i], self.d1[i], self.d2[i]
        _x, p0, p1, p2, *_rest = model.plate_functions(t, self.a[i], self.a_dot[i], d1, d2)
        omega_tt = p2 @ self.a[i] - 2.0 * (p1 @ self.a_dot[i]) + p0 @ self.a_ddot[i]
        x = np.asarray(x, dtype=float)
        r = 0.5 * (d2 - d1)
        y = (x - 0.5 * (d1 + d2)) / r
        with np.errstate(divide='ignore', invalid='ignore'):
            p = self.singular_front[i] * np.sqrt((x - d1) / (d2 - x))
            if self.singular_rear[i]:
                p = p + self.singular_rear[i] * np.sqrt((d2 - x) / (x - d1))
        return p + model.rule_of(omega_tt).regular_pressure_at(omega_tt, r, y)

    def peak(self, name):
        """Return ``(value, t)`` of the maximum of ``|series|`` for a time-series attribute."""
        series = np.abs(np.asarray(getattr(self, name)))
        if series.size == 0:
            return math.nan, math.nan
        i = int(np.argmax(series))
        return float(series[i]), float(self.t[i])

    def _beside(self, candidates):
        """Return the intervals beside the ``candidates`` samples, ``i - 1`` and ``i`` for each.

        The interval ``j`` is the one from sample ``j`` to ``j + 1``; only intervals whose two
        samples have a finite state (``a, a', a''``) are returned, the others having no
        interpolant.
        """
        count = len(self.t)
        j = np.array([j for i in candidates for j in (i - 1, i) if j >= 0 and j + 1 < count],
                     dtype=int)
        finite = (np.isfinite(self.a).all(axis=1) & np.isfinite(self.a_dot).all(axis=1)
                  & np.isfinite(self.a_ddot).all(axis=1))
        return j[finite[j] & finite[j + 1]]

    @staticmethod
    def _usable(values, usable=True):
        """Return ``values`` with its non-finite (and not ``usable``) entries at ``-inf``.

        The peak searches skip such samples, as values and as candidates; ``None`` if none is
        left.
        """
        usable = np.isfinite(values) & usable
        return np.where(usable, values, -np.inf) if usable.any() else None

    def _between(self, j, points, derivative=0, ends=False):
        """Return ``(times, values)``: ``a`` (or ``a''``) between the samples, intervals ``j``.

        The quintic Hermite interpolant (``quintic_hermite``) of ``a, a', a''`` at both ends
        of each interval (the interval ``j`` from sample ``j`` to ``j + 1``), at ``points - 1``
        inner times of each, or at ``points + 1`` with its ends (``ends``): ``values`` of
        shape ``(intervals, times, M)``, ``times`` of shape ``(intervals, times)``.
        """
        u = np.linspace(0.0, 1.0, points + 1)[:, None]
        if not ends:
            u = u[1:-1]
        h = (self.t[j + 1] - self.t[j])[:, None, None]
        data = (self.a[j][:, None], h * self.a_dot[j][:, None], h * h * self.a_ddot[j][:, None],
                self.a[j + 1][:, None], h * self.a_dot[j + 1][:, None],
                h * h * self.a_ddot[j + 1][:, None])
        values = sum(weight * value for weight, value in zip(quintic_hermite(u, derivative),
                                                             data))
        if derivative == 2:
            values = values / (h * h)
        return self.t[j][:, None] + u[:, 0] * h[:, 0], values

    def peak_stress(self, candidates=4, points=32):
        """Return ``(sigma, t, s)``: the peak bending stress between the samples too [Pa].

        The largest ``sigma_max`` sample has an error of order ``h^2`` from where the samples
        fall, large for a step of a period's fraction (``solver.integrator`` 'etd4'). Between
        two samples ``a(t)`` is the quintic Hermite interpolant of ``a, a', a''`` at both
        (the solver's own values; interpolation error ``O(h^6) a^(6)``); ``|sigma|`` is
        evaluated at ``points`` times of the two intervals beside each of the ``candidates``
        largest samples, at the ``stress_stations`` (``kernel.stress_peaks``, as the samples'
        ``sigma_max``). Non-finite samples are skipped; NaN without a finite one.
        """
        sigma = self._usable(self.sigma_max)
        if sigma is None:
            return math.nan, math.nan, math.nan
        stations = np.linspace(0.0, 1.0, self.settings.stress_stations)
        i = int(np.argmax(sigma))
        best = (float(sigma[i]), float(self.t[i]), float(self.sigma_max_position[i]))
        j = self._beside(np.argsort(-sigma)[:candidates])
        if j.size:
            times, rows = self._between(j, points, ends=True)
            peaks, where = self._stress_max(stations, rows.reshape(-1, rows.shape[-1]))
            k = int(np.argmax(peaks))
            if peaks[k] > best[0]:
                best = (float(peaks[k]), float(times.ravel()[k]), float(stations[where[k]]))
        return best

    def peak_force(self, candidates=4, points=32, folds=True):
        """Return ``(force, t)``: the peak ``|force per span|`` between the samples too [N/m].

        In free motion (eq. 31 solved from its first row) the force is Newton's law of the
        heave coordinate, ``F = (mass a'')_0 + mu kappa (1, psi_0)`` (``mass`` with the
        carrier's; the heave has no stiffness, ``lambda_0 = 0``), which the samples satisfy to
        round-off (``test_peak_stress.py``); between two samples ``a''`` is then the second
        derivative of the quintic Hermite interpolant of ``a`` that ``peak_stress`` takes
        (``O(h^4) a^(6)``), searched at ``points - 1`` inner times of the two intervals beside
        each of the ``candidates`` largest samples, but for those that end at a sample at a
        fold of eq. (17) (``checks.fold_samples``: ``a''`` diverges there, and an interpolant
        through it reported up to 21 % above the largest sample, ``test_peak_stress.py``). A
        prescribed motion has no such law for the force (the supports take it: there
        Newton's law of a free heave gives up to 1.27 times the largest sample), so it
        reports the largest sample. Non-finite samples are skipped; NaN without a finite one.

        ``folds = False``: the fold samples themselves are left out too, as candidates and as
        the peak. At a fold the force diverges like ``(t* - t)^(-1/2)`` (``docs/rear_fold.md``
        section 1) and a sample's value there is as large as it happens to lie close to it;
        the peak of the others is the force the solution leaves defined (NaN if every sample
        is a fold sample). ``checks.rear_fold_note`` gives it where a fold sample is the peak.
        """
        fold = fold_samples(self)
        # without folds, the fold samples are neither the peak nor candidates
        force = self._usable(np.abs(self.force_per_span), True if folds else ~fold)
        if force is None:
            return math.nan, math.nan
        i = int(np.argmax(force))
        best = (float(force[i]), float(self.t[i]))
        model = self._model
        if model.first != 0:
            return best
        j = self._beside(np.argsort(-force)[:candidates])
        j = j[~fold[j] & ~fold[j + 1]]
        if j.size == 0:
            return best
        times, second = self._between(j, points, derivative=2)     # a'', the samples excluded
        # einsum, not a BLAS product (its threads spin on the other core after a call)
        between = np.abs((np.einsum('kum,m->ku', second, model.mass[0]) + model.gravity[0])
                         * self.groups['force_scale'])
        k = int(np.argmax(np.nan_to_num(between, nan=-1.0)))  # a NaN never wins
        if between.flat[k] > best[0]:
            best = (float(between.flat[k]), float(times.flat[k]))
        return best

    def peak_support(self, candidates=4, points=32):
        """Return ``(sigma, moment, t, s)``: the peak at the supports between the samples too.

        The stress at the supports [Pa] and the bending moment there [N m/m], at the end
        ``s`` (0 or 1) and time ``t`` of the largest stress. Both are the bending moment
        ``theta zeta''`` at the ends (``loads.support_reactions``), a function of ``a``
        alone, so between two samples they follow from the quintic Hermite interpolant of
        ``a`` as ``peak_stress`` does, at the inner times of the two intervals beside each of
        the ``candidates`` largest samples. Non-finite samples are skipped; NaN for free ends.
        """
        stress = self._usable(np.abs(self.sigma_supports))
        if stress is None:
            return math.nan, math.nan, math.nan, math.nan
        i, end = np.unravel_index(np.argmax(stress), stress.shape)
        best = (float(stress[i, end]), float(abs(self.support_moment_per_span[i, end])),
                float(self.t[i]), float(end))
        j = self._beside(np.argsort(-np.max(stress, axis=1))[:candidates])
        if j.size == 0:
            return best
        times, a = self._between(j, points)                     # the samples excluded
        model, groups = self._model, self.groups
        # the bending moment at s = 0, 1 as the samples' (loads.support_reactions)
        bending = model.theta * np.einsum('kum,em->kue', a, model.modes.values(
            np.array([0.0, 1.0]))[2])
        between = np.abs(bending / model.theta * groups['stress_scale'])
        k = int(np.argmax(np.nan_to_num(between, nan=-1.0)))  # a NaN never wins
        if between.flat[k] > best[0]:
            interval, inner, end = np.unravel_index(k, between.shape)
            best = (float(between.flat[k]), float(abs(bending.flat[k] * groups['moment_scale'])),
                    float(times[interval, inner]), float(end))
        return best

    def peak_carrier(self, candidates=4, points=32):
        """Return the peaks of what the carrier and the supports receive, between the samples.

        ``{'transmitted_force': (F, t), 'transmitted_moment': (M, t), 'support_shear': (V, t,
        s)}``: ``|transmitted_force_per_span|`` [N/m], ``|transmitted_moment_per_span|`` [N
        m/m] and ``|support_shear_per_span|`` [N/m] at the end ``s`` (0 or 1; NaN for free
        ends). In free motion every row of eq. (31) is solved, so the modal forces are ``f =
        mass a'' + theta Lambda^4 a + g`` (``loads.modal_forces``), the water's force and
        moment ``f_0`` and ``(f_1 / sqrt 3 + f_0) / 2``, and what is transmitted and the
        supports' shear follow from them (``loads.transmitted``, ``loads.support_reactions``):
        functions of ``a`` and ``a''``, which between two samples are the quintic Hermite
        interpolant that ``peak_stress`` takes and its second derivative, searched at the
        inner times of the intervals beside the ``candidates`` largest samples of each (but
        those that end at a rear-fold sample, as ``peak_force``). In prescribed motion the
        water's force and moment are no function of the state, so the largest samples; so
        too for a free plate without a carrier, which transmits nothing (its samples are
        round-off). Non-finite samples are skipped; NaN without a finite one.
        """
        model, groups = self._model, self.groups
        series = {'transmitted_force': np.abs(self.transmitted_force_per_span)[:, None],
                  'transmitted_moment': np.abs(self.transmitted_moment_per_span)[:, None],
                  'support_shear': np.abs(self.support_shear_per_span)}
        best, usable = {}, {}
        for name, values in series.items():
            usable[name] = self._usable(values)
            if usable[name] is None:
                best[name] = (math.nan,) * (3 if name == 'support_shear' else 2)
                continue
            i, end = np.unravel_index(np.argmax(usable[name]), values.shape)
            best[name] = (float(values[i, end]), float(self.t[i])) + (
                (float(end),) if name == 'support_shear' else ())
        if model.first != 0 or not self.problem.held:   # prescribed; or no carrier: F_T = 0
            return best
        fold = fold_samples(self)
        j = np.unique(np.concatenate([self._beside(np.argsort(-values.max(axis=1))[:candidates])
                                      for values in usable.values() if values is not None]
                                     or [np.zeros(0, dtype=int)]))
        j = j[~fold[j] & ~fold[j + 1]]
        if j.size == 0:
            return best
        times, a = self._between(j, points)                   # the samples excluded
        second = self._between(j, points, derivative=2)[1]
        a, second = a.reshape(-1, a.shape[-1]), second.reshape(-1, second.shape[-1])
        f = loads.modal_forces(model, a, second, None, None)
        load, moment = loads.transmitted(model, second, f[:, 0],
                                         0.5 * (f[:, 1] / SQRT3 + f[:, 0]))
        force_si, moment_si = transmitted_si(load, moment, groups)
        between = {'transmitted_force': np.abs(force_si)[:, None],
                   'transmitted_moment': np.abs(moment_si)[:, None]}
        if model.modes.supports != 'free':
            shear = loads.support_reactions(model, a, load, moment)[1]
            between['support_shear'] = np.abs(shear * groups['force_scale'])
        for name, values in between.items():
            k, end = np.unravel_index(np.argmax(np.nan_to_num(values, nan=-1.0)), values.shape)
            if values[k, end] > best[name][0]:
                best[name] = (float(values[k, end]), float(times.flat[k])) + (
                    (float(end),) if name == 'support_shear' else ())
        return best

    def summary(self):
        """Return one line for humans: stop reason, peak force and stress in SI units."""
        force, t_force = self.peak_force()
        away = self.peak_force(folds=False)[0]
        stress, t_stress, _s = self.peak_stress()
        yield_stress = self.problem.yield_stress
        fold = (f' (a sample at a rear fold; {away / 1e3:.1f} kN/m without those samples)'
                if away < force else '')
        return (f'stop: {self.stop_reason} at t = {self.stop_time:.4f} L/U '
                f'({self.stop_time * self.time_scale * 1e3:.2f} ms); peak force '
                f'{force / 1e3:.1f} kN/m at t = {t_force:.4f}{fold}; peak stress '
                f'{stress / 1e6:.1f} MPa at t = {t_stress:.4f} ({stress / yield_stress:.0%} of '
                f'yield {yield_stress / 1e6:.0f} MPa); {len(self)} samples')

    SERIES = ('t', 'd1', 'd2', 'c1', 'c2', 'force', 'force_per_span', 'moment',
              'moment_per_span', 'alpha', 'trailing_edge_depth', 'a', 'a_dot', 'a_ddot',
              'sigma_mid', 'sigma_max', 'sigma_max_position', 'physical_time', 'e',
              'transmitted_force_per_span', 'transmitted_moment_per_span',
              'support_moment_per_span', 'support_shear_per_span', 'sigma_supports',
              'pressure_work', 'carrier_work', 'kinetic_energy', 'strain_energy',
              'potential_energy', 'energy_residual')

    def to_dict(self):
        """Return a JSON-ready dict: series under the CLI names, scalars, groups, parameters."""
        out = {name: np.asarray(getattr(self, name)).tolist() for name in self.SERIES}
        out.update({
            'stop_reason': self.stop_reason,
            'stop_time': self.stop_time,
            'message': self.message,
            'time_scale': self.time_scale,
            'groups': dict(self.groups),
            'warnings': list(self.warnings),
            'parameters': self.problem.to_parameters(),
            'settings': self.settings.to_dict(),
            'regime': list(self.regime),
            'pressure_snapshots': [
                {key: (np.asarray(value).tolist() if not np.isscalar(value) else value)
                 for key, value in snap.items()} for snap in self.pressure_snapshots],
        })
        force, t_force = self.peak_force()
        away, t_away = self.peak_force(folds=False)
        stress, t_stress, s_stress = self.peak_stress()
        if not stress > 0.0:      # a rigid plate: no bending, no time or place of a peak
            t_stress = s_stress = math.nan
        # the peaks between the samples, as the summaries report them (SI; t in L/U)
        out.update({'peak_force_per_span': force, 'peak_force_time': t_force,
                    'peak_force_away_from_folds_per_span': away,
                    'peak_force_away_from_folds_time': t_away,
                    'fold_samples': int(fold_samples(self).sum()),
                    'peak_stress': stress, 'peak_stress_time': t_stress,
                    'peak_stress_position': s_stress})
        for name in ('t0_separation', 'switches', 'wetted_length_max', 'free_surface',
                     'violations'):
            if hasattr(self, name):
                value = getattr(self, name)
                out[name] = _jsonable(value)
        # the numerical settings under their parameter names, as the CLI and the node take them
        out['parameters'].update({name: getattr(self.settings, field)
                                  for field, name in SETTINGS_NAMES.items()})
        return out


def _jsonable(value):
    if isinstance(value, dict):
        return {key: _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
