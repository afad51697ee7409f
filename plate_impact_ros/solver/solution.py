"""The ``Solution`` of one impact (the solver contract): time series, snapshots, SI outputs.

Derived quantities (paper's notation): ``c1 = d1 - t``, ``c2 = d2 - t``, the mean angle
``alpha = 2 sqrt(3) eps a_1``, the trailing-edge depth ``eps zeta(0, t)``, the bending stress
``sigma = eps E h zeta'' / (2 L)`` (Fig. 5) at ``s = 0.5`` and its maximum over the plate,
force and moment per span ``eps rho_F U^2 L F`` and ``eps rho_F U^2 L^2 M``.
"""

import math

import numpy as np

from plate_impact_ros.solver import kernel, loads
from plate_impact_ros.solver.checks import fold_samples, rear_suction_time
from plate_impact_ros.solver.modes import SQRT3
from plate_impact_ros.solver.nondim import SETTINGS_NAMES
from plate_impact_ros.solver.peaks import PeakSearches


STRESS_ROWS = 256         # samples per block of Solution.stress_envelope's products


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
            loads.transmitted_si(load, moment_t, groups)

    def __len__(self):
        """Return the number of samples in the block."""
        return len(self.t)


class Solution(PeakSearches):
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
      ``free_surface_contact``, ``plate_exit``, ``entry_end``, ``t_end``,
      ``numerical_failure``),
      ``message``, ``stop_time``, ``t0_separation``, ``wetted_length_max``, ``switches``,
      ``free_surface``, ``violations``, ``pressure_snapshots``, ``warnings``, ``groups``,
      ``problem``, ``settings``, and the cost ``wall_time``, ``steps``, ``evaluations``,
      ``decompositions`` (of the frozen wet mass, ``kernel/etd.py``), ``wake_nodes``,
      ``step_nominal``, ``kernel`` (``'numba'``: the compiled kernel, the one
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
        defaults = {'wall_time': 0.0, 'steps': 0, 'evaluations': 0, 'decompositions': 0,
                    'wake_nodes': 0, 'step_nominal': math.nan, 'switches': [],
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
            loads.transmitted_si(load, moment, groups)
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

    def summary(self):
        """Return one line for humans: stop reason, peak force and stress in SI units."""
        (force, t_force), (away, _t) = self.peak_forces()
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
        (force, t_force), (away, t_away) = self.peak_forces()
        stress, t_stress, s_stress = self.peak_stress()
        if not stress > 0.0:      # a rigid plate: no bending, no time or place of a peak
            t_stress = s_stress = math.nan
        # the peaks between the samples, as the summaries report them (SI; t in L/U)
        out.update({'peak_force_per_span': force, 'peak_force_time': t_force,
                    'peak_force_away_from_folds_per_span': away,
                    'peak_force_away_from_folds_time': t_away,
                    'fold_samples': int(fold_samples(self).sum()),
                    'rear_suction_time': rear_suction_time(self),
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
