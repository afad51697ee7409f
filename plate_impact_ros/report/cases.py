"""The paper's cases (Figs. 2-6 of Reinhard, Korobkin & Cooker 2012) as parameter sets.

Every case is the paper's steel plate (L = 2.5 m, h = 0.05 m, rho_S = 8000 kg/m^3,
D = 2.3 MN m, U = 25 m/s, V = 6 m/s, g = 9.81 m/s^2; water density 1000 kg/m^3, the defaults
of ``plate_impact_ros.parameters``) with one angle of attack, number of modes M and
ventilation switch:

=========================  =====  ==  ===========  ==========================
case                       eps    M   ventilation  used in
=========================  =====  ==  ===========  ==========================
``vent_elastic``           8 deg  10  yes          Figs. 2-6, all table rows
``vent_rigid``             8 deg  2   yes          Figs. 2b, 3, 4a; t0 rigid
``nonvent_elastic``        8 deg  10  no           Figs. 2, 3, 5a
``vent_elastic_55``        5.5    10  yes          Fig. 5a; peak stress 5.5 deg
``nonvent_elastic_55``     5.5    10  no           Fig. 5a
``vent_elastic_m3``        8 deg  3   yes          Fig. 5b
``vent_elastic_half``      8 deg  10  yes          table: half time step
``vent_rigid_half``        8 deg  2   yes          table: half time step
``vent_elastic_more``      8 deg  12  yes          table: two more modes
=========================  =====  ==  ===========  ==========================

The two ``_half`` cases repeat a case with half the time step (``half_step``) and
``vent_elastic_more`` with two more modes (``more_modes``), so that the table shows how much of
each difference to the paper is discretisation.

``PAPER`` holds what the paper states in its text, with the sentence it comes from.
"""

from dataclasses import dataclass, field

from plate_impact_ros import parameters
from plate_impact_ros.solver.nondim import SETTINGS_NAMES, SolverSettings

PRESSURE_TIMES = (0.20, 0.39)     # Fig. 2a
FREE_SURFACE_TIME = 0.37          # Fig. 6
SWITCH_WINDOW_END = 0.42          # "nine times between t0 and 0.42"
PAPER_ELASTIC_MODES = 10          # "we use 8 elastic modes (M = 10)"

# The solver settings a user may change for every case (the others define the cases).
ADJUSTABLE_SETTINGS = ('solver.t_end', 'solver.dt_max', 'solver.steps_per_period', 'solver.dt',
                       'solver.chebyshev_nodes', 'solver.event_refinement',
                       'solver.dt_max_trailing_edge', 'solver.rear_rule',
                       'solver.frozen_mass_steps', 'solver.contact_sweep')


@dataclass(frozen=True)
class Case:
    """One solver run of the report: a name, a legend label and the parameter overrides."""

    name: str
    label: str
    overrides: dict = field(default_factory=dict)
    pressure_times: tuple = ()
    free_surface_times: tuple = ()
    twin_of: str = ''

    def values(self):
        """Return the complete checked parameter set (``parameters.resolve``)."""
        return parameters.resolve(self.overrides)


@dataclass(frozen=True)
class PaperValue:
    """A number the paper states: value (None if only qualitative), unit and its sentence."""

    value: float
    unit: str
    quote: str


PAPER = {
    't0_rigid': PaperValue(0.09, 'L/U', 'For the rigid plate the separation point departs from '
                           'the trailing edge earlier (t0 = 0.09)'),
    't0_elastic': PaperValue(0.16, 'L/U', 'than for the elastic plate (t0 = 0.16)'),
    'switches': PaperValue(9, '', 'For M = 10 the computation changes the separation point '
                           'condition to Wagner\'s condition and back nine times between t0 '
                           'and 0.42.'),
    'wetted_length': PaperValue(1.0 / 3.0, 'L', 'The length of the wetted region does not '
                                'exceed one-third of the length of the plate.'),
    'decay_exponent': PaperValue(-5.0, '', 'We found that max_t |a_k(t)| decays as O(k^-5) for '
                                 'the first 8 elastic modes'),
    'stop_time': PaperValue(0.42, 'L/U', 'max_t |a_k(t)| where 0 < t < 0.42 (the computation '
                            'stops when alpha(t) becomes negative)'),
    'stress_8': PaperValue(None, 'MPa', 'Fig. 5(a): the bending stress for a non-ventilated '
                           'elastic plate is higher than for a ventilated plate (no number in '
                           'the text; the axis of Fig. 5a runs to 200 MPa)'),
    'stress_55': PaperValue(250.0, 'MPa', 'for initial plate inclination eps = 5.5 deg the '
                            'bending stress approaches the yield stress of A36 steel: '
                            '250 MN m^-2'),
}


def _settings(extra):
    unknown = sorted(set(extra) - set(ADJUSTABLE_SETTINGS))
    if unknown:
        raise parameters.ParameterError(
            f'{unknown[0]} cannot be changed for the reproduction (it defines the paper\'s '
            f'cases); adjustable: {", ".join(ADJUSTABLE_SETTINGS)}')
    return parameters.resolve(extra)


def paper_cases(settings=None, elastic_modes=PAPER_ELASTIC_MODES):
    """Return the report's cases in a fixed order.

    Parameters
    ----------
    settings : dict, optional
        ``{solver setting name: value}`` applied to every case; only ``ADJUSTABLE_SETTINGS``
        (a bad name or value raises ``parameters.ParameterError`` naming it and its range).
    elastic_modes : int
        M of the "elastic" cases (the paper's 10; fewer for a quick run, at least 4).

    Returns
    -------
    list of Case
    """
    extra = dict(settings or {})
    checked = _settings(extra)
    if not isinstance(elastic_modes, int) or not 4 <= elastic_modes <= 40:
        raise parameters.ParameterError(
            f'elastic modes = {elastic_modes!r}: valid range is [4, 40] (the paper uses 10)')
    t_end = checked['solver.t_end']
    snapshot = tuple(t for t in PRESSURE_TIMES + (FREE_SURFACE_TIME,) if t <= t_end)
    common = {name: checked[name] for name in extra}
    m = elastic_modes

    surface = tuple(t for t in (FREE_SURFACE_TIME,) if t <= t_end)

    def case(name, label, angle, modes, ventilation, times=(), surface_times=()):
        overrides = dict(common)
        overrides.update({'impact.angle_deg': angle, 'solver.modes': modes,
                          'solver.ventilation': ventilation})
        return Case(name, label, overrides, tuple(times), tuple(surface_times))

    vent = case('vent_elastic', f'ventilated elastic (M = {m})', 8.0, m, True, snapshot, surface)
    rigid = case('vent_rigid', 'ventilated rigid (M = 2)', 8.0, 2, True)
    return [
        vent,
        rigid,
        case('nonvent_elastic', f'non-ventilated elastic (M = {m})', 8.0, m, False, snapshot),
        case('vent_elastic_55', f'ventilated elastic, 5.5 deg (M = {m})', 5.5, m, True),
        case('nonvent_elastic_55', f'non-ventilated elastic, 5.5 deg (M = {m})', 5.5, m, False),
        case('vent_elastic_m3', 'ventilated elastic (M = 3)', 8.0, 3, True),
        half_step(vent),
        half_step(rigid),
        more_modes(vent),
    ]


def more_modes(case, extra=2):
    """Return ``case`` with ``extra`` more modes (``<name>_more``, no snapshots)."""
    overrides = dict(case.overrides)
    modes = case.values()['solver.modes'] + extra
    overrides['solver.modes'] = modes
    label = case.label.replace(f'(M = {modes - extra})', f'(M = {modes})')
    return Case(case.name + '_more', label, overrides, twin_of=case.name)


def half_step(case):
    """Return ``case`` with half its time step (``<name>_half``, no snapshots).

    Every bound of the step is refined with it (``SolverSettings.step_refinement``), as the
    named parameters of the case; ``max_steps``, which is not one, stays (a twin at half the
    step takes a few thousand steps of its 200 000).
    """
    changes = SolverSettings.from_parameters(case.values()).step_refinement(2.0)
    overrides = dict(case.overrides)
    overrides.update({SETTINGS_NAMES[name]: value for name, value in changes.items()
                      if name in SETTINGS_NAMES})
    return Case(case.name + '_half', case.label + ', half step', overrides, twin_of=case.name)
