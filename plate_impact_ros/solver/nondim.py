"""Problem and settings dataclasses, and the ONLY place the nondimensional groups are formed.

Scales (section 2 of the paper): length ``L``, time ``L/U``, plate deflection ``eps L``,
potential ``eps U L``, pressure ``eps rho_F U^2``. The groups of eq. (1) and the initial
conditions::

    mu = rho_S h / (rho_F L),   theta = D / (rho_F L^3 U^2),   kappa = g L / (eps U^2),
    chi = V / (eps U)

and, for a plate held by a carrier (``docs/supported_plate.md``), the carrier's mass and pitch
inertia about the plate centre in the units of ``mu`` (``mu_c = m_c / (rho_F L^2)``,
``iota_c = 12 I_c / (rho_F L^4)``) and the pitch rate as the rate of the rigid rotation
coordinate, ``a_1' = q L / (2 sqrt(3) eps U)``
with ``eps`` the angle of attack in radians, and the bending-stress scale of the paper's
``sigma = eps E h zeta'' / (2 L)`` with ``E = 12 (1 - nu^2) D / h^3``.
"""

from dataclasses import asdict, dataclass
import math


class SolverInputError(ValueError):
    """Invalid solver input; the message names the parameter and its valid range."""


# SolverSettings field -> parameters.py name (used by from_parameters and in messages).
SETTINGS_NAMES = {
    'modes': 'solver.modes',
    'ventilation': 'solver.ventilation',
    't_end': 'solver.t_end',
    'dt_max': 'solver.dt_max',
    'dt_max_trailing_edge': 'solver.dt_max_trailing_edge',
    'steps_per_period': 'solver.steps_per_period',
    'dt': 'solver.dt',
    'chebyshev_nodes': 'solver.chebyshev_nodes',
    'integrator': 'solver.integrator',
    'event_refinement': 'solver.event_refinement',
    'rear_rule': 'solver.rear_rule',
    'frozen_mass_steps': 'solver.frozen_mass_steps',
    'contact_sweep': 'solver.contact_sweep',
}

PROBLEM_NAMES = {
    'plate_length': 'plate.length',
    'plate_thickness': 'plate.thickness',
    'plate_density': 'plate.density',
    'flexural_rigidity': 'plate.flexural_rigidity',
    'poisson_ratio': 'plate.poisson_ratio',
    'yield_stress': 'plate.yield_stress',
    'water_density': 'water.density',
    'angle_deg': 'impact.angle_deg',
    'horizontal_speed': 'impact.horizontal_speed',
    'vertical_speed': 'impact.vertical_speed',
    'gravity': 'gravity',
    'supports': 'plate.supports',
    'motion': 'impact.motion',
    'pitch_rate': 'impact.pitch_rate',
    'carrier_mass': 'carrier.mass_per_span',
    'carrier_pitch_inertia': 'carrier.pitch_inertia_per_span',
}
TEXT_FIELDS = ('supports', 'motion')


def held_by_carrier(supports, motion):
    """Return whether a plate of these ``plate.supports`` and ``impact.motion`` is held.

    Supported edges, or the carrier's rigid motion given: the plate then turns with its
    carrier and transmits loads to it.
    """
    return supports != 'free' or motion == 'prescribed'


@dataclass(frozen=True)
class ImpactProblem:
    """The physical impact, SI units (angle in degrees), and its nondimensional groups.

    Defaults are the paper's steel plate (Figs. 2-6). Construction validates the fields
    (``SolverInputError`` naming the parameter and range).
    """

    plate_length: float = 2.5          # L [m]
    plate_thickness: float = 0.05      # h [m]
    plate_density: float = 8000.0      # rho_S [kg/m^3]
    flexural_rigidity: float = 2.3e6   # D [N m]
    poisson_ratio: float = 0.3         # nu [-]
    yield_stress: float = 250e6        # [Pa]
    water_density: float = 1000.0      # rho_F [kg/m^3]
    angle_deg: float = 8.0             # eps [deg]
    horizontal_speed: float = 25.0     # U [m/s]
    vertical_speed: float = 6.0        # V [m/s], downward
    gravity: float = 9.81              # g [m/s^2]
    supports: str = 'free'             # 'free' (the paper), 'clamped', 'pinned'
    motion: str = 'free'               # 'free' (Newton's law), 'prescribed'
    pitch_rate: float = 0.0            # q = d eps / dt at touchdown [rad/s]
    carrier_mass: float = 0.0          # m_c per span [kg/m] (free motion, supported edges)
    carrier_pitch_inertia: float = 0.0  # I_c about the plate centre per span [kg m^2/m]

    def __post_init__(self):
        """Validate the physical inputs (see ``checks.check_problem``)."""
        from plate_impact_ros.solver.checks import check_problem
        check_problem(self)

    @classmethod
    def from_parameters(cls, values):
        """Build from a flat ``{parameters.py name: value}`` mapping (missing names: defaults)."""
        kwargs = {field: str(values[name]) if field in TEXT_FIELDS else float(values[name])
                  for field, name in PROBLEM_NAMES.items() if name in values}
        return cls(**kwargs)

    # --- groups (the only place they are formed) ---------------------------------------
    @property
    def eps(self):
        """Angle of attack ``eps`` [rad]."""
        return math.radians(self.angle_deg)

    @property
    def mu(self):
        """Mass ratio ``mu = rho_S h / (rho_F L)`` (eq. 1)."""
        return self.plate_density * self.plate_thickness / (self.water_density * self.plate_length)

    @property
    def theta(self):
        """Rigidity ``theta = D / (rho_F L^3 U^2)`` (eq. 1)."""
        return self.flexural_rigidity / (
            self.water_density * self.plate_length ** 3 * self.horizontal_speed ** 2)

    @property
    def kappa(self):
        """Gravity ``kappa = g L / (eps U^2)`` (eq. 1)."""
        return self.gravity * self.plate_length / (self.eps * self.horizontal_speed ** 2)

    @property
    def chi(self):
        """Initial vertical speed ``chi = V / (eps U)``."""
        return self.vertical_speed / (self.eps * self.horizontal_speed)

    @property
    def prescribed(self):
        """Return whether the carrier's rigid motion is given instead of Newton's law."""
        return self.motion == 'prescribed'

    @property
    def held(self):
        """Return whether the carrier holds the plate (supported edges or given motion)."""
        return held_by_carrier(self.supports, self.motion)

    @property
    def carrier_groups(self):
        """Return the carrier's mass and pitch inertia ``(mu_c, iota_c)`` in units of ``mu``.

        ``mu_c = m_c / (rho_F L^2)`` joins ``mu G`` at the heave coordinate, ``iota_c = 12
        I_c / (rho_F L^4)`` at the rotation coordinate (the kinetic energy ``I_c
        (2 sqrt(3) eps U a_1' / L)^2 / 2`` in the units of the plate's).
        """
        scale = self.water_density * self.plate_length ** 2
        return (self.carrier_mass / scale,
                12.0 * self.carrier_pitch_inertia / (scale * self.plate_length ** 2))

    @property
    def rotation_rate(self):
        """``a_1' = q L / (2 sqrt(3) eps U)``: the pitch rate as the rotation coordinate's."""
        return self.pitch_rate * self.plate_length / (
            2.0 * math.sqrt(3.0) * self.eps * self.horizontal_speed)

    @property
    def youngs_modulus(self):
        """``E = 12 (1 - nu^2) D / h^3`` [Pa]."""
        return 12.0 * (1.0 - self.poisson_ratio ** 2) * self.flexural_rigidity \
            / self.plate_thickness ** 3

    @property
    def time_scale(self):
        """``L / U`` [s]."""
        return self.plate_length / self.horizontal_speed

    @property
    def pressure_scale(self):
        """``eps rho_F U^2`` [Pa]."""
        return self.eps * self.water_density * self.horizontal_speed ** 2

    @property
    def force_scale(self):
        """Force per span ``eps rho_F U^2 L`` [N/m]."""
        return self.pressure_scale * self.plate_length

    @property
    def moment_scale(self):
        """Moment per span ``eps rho_F U^2 L^2`` [N m/m]."""
        return self.force_scale * self.plate_length

    @property
    def deflection_scale(self):
        """Deflection ``eps L`` [m]."""
        return self.eps * self.plate_length

    @property
    def stress_scale(self):
        """Bending stress ``eps E h / (2 L)`` [Pa] (multiplies ``zeta''``)."""
        return self.eps * self.youngs_modulus * self.plate_thickness / (2.0 * self.plate_length)

    @property
    def froude(self):
        """Froude number ``U / sqrt(g L)`` (``inf`` without gravity)."""
        if self.gravity <= 0.0:
            return math.inf
        return self.horizontal_speed / math.sqrt(self.gravity * self.plate_length)

    def groups(self):
        """Return the nondimensional groups and the scales as a JSON-ready dict."""
        return {
            'eps': self.eps, 'mu': self.mu, 'theta': self.theta, 'kappa': self.kappa,
            'chi': self.chi, 'froude': self.froude, 'time_scale': self.time_scale,
            'pressure_scale': self.pressure_scale, 'force_scale': self.force_scale,
            'moment_scale': self.moment_scale, 'deflection_scale': self.deflection_scale,
            'stress_scale': self.stress_scale, 'youngs_modulus': self.youngs_modulus,
        }

    def to_parameters(self):
        """Return the ``{parameters.py name: value}`` mapping of this problem."""
        return {name: getattr(self, field) for field, name in PROBLEM_NAMES.items()}


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings; times are nondimensional (units of ``L/U``).

    ``dt = 0`` selects the automatic step ``min(dt_max, T_2 / steps_per_period)``, ``T_2`` the
    first elastic dry period; a fixed ``dt > 0`` must resolve ``T_2`` with 10 steps
    (``checks.nominal_step``). Either is bounded further within the impact
    (``kernel._step_bounds``: the start's growth, the contact point's advance, among them
    ``contact_sweep``'s, and the approaches to the ends).
    """

    modes: int = 10
    ventilation: bool = True
    t_end: float = 1.0
    dt_max: float = 8.8e-4
    # the largest step until the first regime switch (0: dt_max; checks.trailing_edge_step)
    dt_max_trailing_edge: float = 0.0
    steps_per_period: float = 40.0
    dt: float = 0.0
    chebyshev_nodes: int = 0       # 0: adaptive (HydroModel.rule_for)
    wake_gauss: int = 4            # Gauss points per wake spline segment
    t_start: float = 1e-6          # start of the self-similar state (model.md 3.3)
    start_growth: float = 0.3      # geometric start: dt_n <= start_growth * t_n
    stress_stations: int = 401     # stations on [0, 1] for sigma_max
    max_steps: int = 200000
    rear_rule: str = 'creep'       # rear phase with d1' > 0 and no Brillouin-Villat root ahead
    wake_compression: bool = True  # far wake in Chebyshev blocks (wake.py; False: node by node)
    kernel: str = 'auto'           # 'auto' or 'numba': the compiled kernel ('numpy' retired)
    integrator: str = 'etd4'       # 'etd4' (integrator.Stepper); 'heun' retired
    # a regime switch and a Wagner turning point are located to dt_nominal / event_refinement
    # (the step halved while the regime changes; docs/validation.md, the grid)
    event_refinement: int = 64
    # a step of a Kutta phase keeps the frozen wet mass and its decomposition of a start less
    # than this many nominal steps minus a half earlier (one decomposition in this many steps;
    # 1, the default: each start its own; docs/integrator2.md section 2)
    frozen_mass_steps: int = 1
    # the largest phase lambda_(M-1) * (the advance of d2 - t) of a step, in radians of the
    # highest retained elastic mode's shape that the forward contact point sweeps along the
    # plate (0: no bound; else at least 1e-3; Stepper.d2_advance, docs/integrator2.md
    # section 2)
    contact_sweep: float = 0.5

    def __post_init__(self):
        """Validate the ranges that do not depend on the problem (see ``checks``)."""
        from plate_impact_ros.solver.checks import check_settings
        check_settings(self)

    @classmethod
    def from_parameters(cls, values):
        """Build from a flat ``{parameters.py name: value}`` mapping (missing names: defaults)."""
        kwargs = {}
        for field, name in SETTINGS_NAMES.items():
            if name in values:
                kwargs[field] = values[name]
        for name in ('modes', 'chebyshev_nodes', 'event_refinement', 'frozen_mass_steps'):
            if name in kwargs:
                kwargs[name] = int(kwargs[name])
        if 'ventilation' in kwargs:
            kwargs['ventilation'] = bool(kwargs['ventilation'])
        return cls(**kwargs)

    def to_dict(self):
        """Return the settings as a JSON-ready dict."""
        return asdict(self)

    def step_refinement(self, factor):
        """Return ``{field: value}``: these settings at a step ``factor`` times shorter.

        The one refinement of the convergence ladders, the bench's references, the grid's
        rungs and the report's twins, so that a finer run is the same method at a finer
        step. The fields that bound the step in absolute terms move with it: the nominal
        step (``checks.nominal_step``), a fixed ``dt`` divided, else ``dt_max`` and the step
        until the first switch (``dt_max_trailing_edge``, ``checks.trailing_edge_step``)
        divided and ``steps_per_period`` multiplied (neither is used with a fixed ``dt``, and
        they keep their values and ranges there); the contact's sweep bound
        (``contact_sweep``, ``checks.contact_advance``) divided; ``max_steps`` multiplied, so
        that the limit refuses no finer run that the coarse one passes. ``start_growth``
        (``dt_n <= start_growth t_n``, the geometric start) is relative to ``t`` and stays; so
        do the events' resolution relative to the step (``event_refinement``) and the bounds
        relative to the wetted length. A refinement that takes a field out of its range
        (``contact_sweep`` below 1e-3, ``dt_max`` below 1e-6) is refused by the settings' own
        check, naming it.
        """
        if self.dt > 0.0:
            changes = {'dt': self.dt / factor}
        else:
            changes = {'dt_max': self.dt_max / factor,
                       'dt_max_trailing_edge': self.dt_max_trailing_edge / factor,
                       'steps_per_period': self.steps_per_period * factor}
        changes['contact_sweep'] = self.contact_sweep / factor
        changes['max_steps'] = max(self.max_steps, int(math.ceil(self.max_steps * factor)))
        return changes
