"""The parameters of an impact: names, units, defaults and valid ranges, in one table.

The names are the ROS parameter names of ``slamming_node`` and the ``NAME`` of
``plate-impact solve --set NAME=VALUE``; ``config/*.yaml`` files use them in the ROS 2
parameters-file format (``/**: ros__parameters: {plate: {length: ...}}``). Values are SI
except where the name says otherwise (``impact.angle_deg``) and the nondimensional solver
settings (times in units of L/U). No ROS import: the node turns these specs into
``ParameterDescriptor`` objects itself.
"""

from dataclasses import dataclass
import math

from plate_impact_ros import safe_yaml


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: name, type, default, range [low, high] or choices, unit and meaning.

    ``choices`` are the valid values of a string parameter; ``retired``, former values and
    what replaced them (refused with that reason).
    """

    name: str
    type: type
    default: object
    low: float = None
    high: float = None
    unit: str = ''
    description: str = ''
    choices: tuple = None
    retired: tuple = ()            # ((value, reason), ...)

    def describe(self):
        """Human text with unit and range, used for ROS descriptors and CLI help."""
        text = self.description
        if self.unit:
            text += f' [{self.unit}]'
        if self.low is not None or self.high is not None:
            text += f'; range [{self.low}, {self.high}]'
        if self.choices:
            text += '; one of: ' + ', '.join(self.choices)
        return text

    def coerce(self, value):
        """Convert ``value`` (a str from the command line, or YAML/ROS value) to the type."""
        if self.type is bool:
            if isinstance(value, bool):
                return value
            text = str(value).strip().lower()
            if text in ('true', '1', 'yes', 'on'):
                return True
            if text in ('false', '0', 'no', 'off'):
                return False
            raise ParameterError(f'{self.name}: expected true or false, got {value!r}')
        if self.type is int:
            if isinstance(value, bool):
                raise ParameterError(f'{self.name}: expected an integer, got {value!r}')
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ParameterError(
                    f'{self.name}: expected an integer, got {value!r}') from None
            if not number.is_integer():
                raise ParameterError(f'{self.name}: expected an integer, got {value!r}')
            return int(number)
        if self.type is float:
            try:
                return float(value)
            except (TypeError, ValueError):
                raise ParameterError(f'{self.name}: expected a number, got {value!r}') from None
        return self.type(value)

    def check(self, value):
        """Return the coerced value, or raise ParameterError naming the valid range."""
        value = self.coerce(value)
        if self.type in (int, float):
            if isinstance(value, float) and not math.isfinite(value):
                raise ParameterError(f'{self.name} must be finite, got {value}')
            low_ok = self.low is None or value >= self.low
            high_ok = self.high is None or value <= self.high
            if not (low_ok and high_ok):
                raise ParameterError(
                    f'{self.name} = {value} {self.unit} is out of range: valid range is '
                    f'[{self.low}, {self.high}] {self.unit}'.replace('  ', ' ').strip())
        if self.choices and value not in self.choices:
            reason = dict(self.retired).get(value)
            raise ParameterError(f'{self.name} = {value!r}: '
                                 + (f'retired, {reason}; ' if reason else '')
                                 + 'valid values are ' + ', '.join(self.choices))
        return value


class ParameterError(ValueError):
    """A parameter value that is of the wrong type, out of range or inconsistent."""


# --- physical parameters (SI) -------------------------------------------------------------
PHYSICAL = (
    ParameterSpec('plate.length', float, 2.5, 0.01, 100.0, 'm', 'plate length L'),
    ParameterSpec('plate.thickness', float, 0.05, 1e-4, 1.0, 'm', 'plate thickness h'),
    ParameterSpec('plate.density', float, 8000.0, 100.0, 30000.0, 'kg/m^3',
                  'plate material density rho_S'),
    ParameterSpec('plate.flexural_rigidity', float, 2.3e6, 1e-3, 1e12, 'N m',
                  'flexural rigidity D = E h^3 / (12 (1 - nu^2)) per unit span'),
    ParameterSpec('plate.poisson_ratio', float, 0.3, 0.0, 0.4999, '',
                  'Poisson ratio nu (gives E from D and h)'),
    ParameterSpec('plate.yield_stress', float, 250e6, 1e5, 1e10, 'Pa',
                  'yield stress of the plate material (A36 steel: 250 MPa)'),
    ParameterSpec('water.density', float, 1000.0, 500.0, 2000.0, 'kg/m^3',
                  'water density rho_F'),
    ParameterSpec('gravity', float, 9.81, 0.0, 30.0, 'm/s^2',
                  'gravitational acceleration g acting on the plate'),
    ParameterSpec('impact.angle_deg', float, 8.0, 0.1, 20.0, 'deg',
                  'angle of attack epsilon between plate and calm water at touchdown'),
    ParameterSpec('impact.horizontal_speed', float, 25.0, 0.1, 200.0, 'm/s',
                  'horizontal speed U of the plate along the water'),
    ParameterSpec('impact.vertical_speed', float, 6.0, 1e-3, 50.0, 'm/s',
                  'initial descent speed V of the trailing edge (positive downward)'),
    # the plate held by a hull (docs/supported_plate.md)
    ParameterSpec('plate.supports', str, 'free',
                  description="edges of the plate: 'free' (the paper's free plate), "
                              "'clamped' (deflection and slope held by the carrier at both "
                              "ends) or 'pinned' (deflection held, no moment)",
                  choices=('free', 'clamped', 'pinned')),
    ParameterSpec('impact.motion', str, 'free',
                  description="rigid motion of the plate (its carrier): 'free' (Newton's "
                              "law with the carrier's mass and inertia) or 'prescribed' "
                              '(constant descent speed and pitch rate through the impact)',
                  choices=('free', 'prescribed')),
    ParameterSpec('impact.pitch_rate', float, 0.0, -10.0, 10.0, 'rad/s',
                  'rate of change of the angle epsilon at touchdown (positive raises the '
                  'leading edge; rotation about the plate centre); held through the impact '
                  'when impact.motion = prescribed'),
    ParameterSpec('carrier.mass_per_span', float, 0.0, 0.0, 1e9, 'kg/m',
                  'mass of the carrier (hull) moving with the plate, per metre of span: '
                  'joins the plate\'s with free motion and supported edges'),
    ParameterSpec('carrier.pitch_inertia_per_span', float, 0.0, 0.0, 1e12, 'kg m^2/m',
                  'pitch inertia of the carrier about the plate centre, per metre of span '
                  '(free motion, supported edges)'),
)

# --- solver settings (nondimensional times in units of L/U) -------------------------------
SOLVER = (
    ParameterSpec('solver.modes', int, 10, 2, 40, '',
                  'number M of retained dry modes (2 = rigid plate)'),
    ParameterSpec('solver.ventilation', bool, True, None, None, '',
                  'early water detachment (Brillouin-Villat); false keeps d1 = t'),
    ParameterSpec('solver.t_end', float, 1.0, 1e-4, 10.0, 'L/U',
                  'nondimensional end time if no physical stop comes first'),
    ParameterSpec('solver.dt_max', float, 8.8e-4, 1e-6, 1e-2, 'L/U',
                  'largest nondimensional time step'),
    ParameterSpec('solver.dt_max_trailing_edge', float, 0.0, 0.0, 1e-2, 'L/U',
                  'largest nondimensional time step until the first regime switch, while '
                  'the flow leaves the plate at its trailing edge (0: the nominal step '
                  'throughout): '
                  'there the step resolves the modes and the wake, not the events; 0.0029 '
                  'halves the cost of an impact without early detachment '
                  '(docs/integrator2.md, the step)'),
    ParameterSpec('solver.contact_sweep', float, 0.5, 0.0, 10.0, 'rad',
                  'largest advance of the forward contact point in one step, as the phase '
                  'lambda_(M-1) delta (d2 - t) of the highest retained elastic mode that it '
                  'sweeps along the plate '
                  '(0: no bound; else at least 1e-3): the pressure moving over the mode '
                  'shapes, the time scale of a fast slam, which T_2 does not bound '
                  '(docs/integrator2.md, the step)'),
    ParameterSpec('solver.steps_per_period', float, 40.0, 10.0, 1000.0, '',
                  'time steps per resolved dry period: the first elastic one, T_2'),
    ParameterSpec('solver.dt', float, 0.0, 0.0, 1e-2, 'L/U',
                  'fixed nondimensional time step (0 = automatic from dt_max and '
                  'steps_per_period); must resolve the period of steps_per_period with at '
                  'least 10 steps; the start\'s growth, the contact\'s sweep '
                  '(solver.contact_sweep) and the approaches to the ends shorten it'),
    ParameterSpec('solver.integrator', str, 'etd4',
                  description="time integration: 'etd4', the exponential integrator of "
                              'docs/integrator2.md (the modal oscillators exactly, its step '
                              'resolving the first elastic period T_2 and the contact\'s '
                              "sweep, solver.contact_sweep); Heun's method ('heun') is "
                              'retired',
                  choices=('etd4',),
                  retired=(('heun', "Heun's method was replaced by the exponential integrator "
                                    '(more accurate at a longer step)'),)),
    ParameterSpec('solver.rear_rule', str, 'creep',
                  description='a rear phase whose contact point would move forward with no '
                              "Brillouin-Villat root ahead: 'creep' keeps Wagner's rear "
                              'condition (eq. 17; suction at the rear point, eq. 12 violated), '
                              "'pin' holds the point until the condition moves it backwards "
                              '(eq. 17 drifts); the loads of impacts with such phases move less '
                              "with the step under 'pin' (docs/validation.md, the open question)",
                  choices=('creep', 'pin')),
    ParameterSpec('solver.chebyshev_nodes', int, 0, 0, 256, '',
                  'Chebyshev nodes on the wetted interval (hydrodynamic quadrature); 0 = '
                  'adaptive: 8 to 96 nodes by the wetted length and the highest mode; '
                  'otherwise at least 8'),
    ParameterSpec('solver.event_refinement', int, 64, 2, 65536, '',
                  'regime switches and Wagner turning points are located to the time step '
                  'over this (the step halved while the regime changes); 512 resolves the '
                  'loads of impacts that end at a free-surface contact, for 5-15 % more '
                  'evaluations (docs/validation.md, the 12-impact grid)'),
    ParameterSpec('solver.frozen_mass_steps', int, 1, 1, 100, '',
                  "the exponential integrator's steps of a Kutta phase keep the frozen wet "
                  'mass and its decomposition of a start less than this many nominal steps '
                  'minus one half earlier, while the mass has changed by at most 2 % (one '
                  'decomposition in this many steps; 1: every step decomposes its own); 5 '
                  'saves 12-13 % of the CPU and moves the loads by about 1e-7, but the '
                  'regime sequences of chaotic impacts are another draw, which round-off '
                  'may decide (docs/integrator2.md, section 2)'),
)

IMPACT_PARAMETERS = {spec.name: spec for spec in PHYSICAL + SOLVER}


def defaults(specs=None):
    """Return ``{name: default}`` for ``specs`` (all impact parameters by default)."""
    specs = IMPACT_PARAMETERS if specs is None else specs
    return {name: spec.default for name, spec in specs.items()}


def flatten(tree, prefix=''):
    """Flatten a nested mapping ``{'plate': {'length': 2.5}}`` to ``{'plate.length': 2.5}``."""
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}.{key}' if prefix else str(key)
        if isinstance(value, dict):
            flat.update(flatten(value, name))
        else:
            flat[name] = value
    return flat


#: largest parameters file read (bytes); the package's files are about 2 kB
MAX_PARAMETERS_FILE_BYTES = 256 * 1024


def read_parameters_file(path, node_name=None):
    """Read a ROS 2 parameters file and return its flat ``{name: value}`` mapping.

    The ``/**`` section applies to every node; a section named after ``node_name`` (with or
    without a leading slash) is merged over it. A file with one node's section only (what
    ``ros2 param dump`` writes) is that node's. The file is read with a safe loader that
    refuses ``!!python`` tags and YAML aliases and files over
    :data:`MAX_PARAMETERS_FILE_BYTES` (:mod:`plate_impact_ros.safe_yaml`).

    Raises
    ------
    ParameterError
        One line naming the file (and the line for YAML errors) if the file cannot be read,
        is not YAML, is empty (a file that sets nothing is taken for a mistake: leave out
        ``--config`` to run with the defaults), or is not a parameters file
        (``ros__parameters`` missing or not a map).
    """
    try:
        document = safe_yaml.load_file(path, MAX_PARAMETERS_FILE_BYTES)
    except safe_yaml.YAMLInputError as error:
        raise ParameterError(f'parameters file {error}') from None
    except OSError as error:
        raise ParameterError(f'cannot read parameters file {path}: '
                             f'{error.strerror or error}') from None
    if document is None:
        raise ParameterError(f'parameters file {path} is empty: it sets no parameters (leave '
                             'out the file to run with the defaults)')
    if not isinstance(document, dict):
        raise ParameterError(f'{path}: not a ROS 2 parameters file (top level is a '
                             f'{type(document).__name__}, not a map of node names)')
    sections = ['/**']
    if node_name:
        sections += [node_name.lstrip('/'), '/' + node_name.lstrip('/')]
    elif '/**' not in document and len(document) == 1:
        sections = list(document)          # one node's section: a dump of its parameters
    values = {}
    for section in sections:
        body = document.get(section)
        if body is None:
            continue
        if not isinstance(body, dict) or 'ros__parameters' not in body:
            raise ParameterError(f'{path}: section {section!r} has no ros__parameters')
        params = body['ros__parameters']
        if params is None:
            continue
        if not isinstance(params, dict):
            raise ParameterError(
                f'{path}: ros__parameters of section {section!r} is a '
                f'{type(params).__name__}, not a map of parameter names to values')
        values.update(flatten(params))
    if not values:
        raise ParameterError(f'{path}: no /** or node section with ros__parameters sets any '
                             'parameter')
    return values


def parse_assignments(assignments):
    """Parse ``['plate.length=2.5', ...]`` into ``{'plate.length': '2.5', ...}``."""
    values = {}
    for item in assignments or ():
        name, sep, value = item.partition('=')
        if not sep or not name.strip():
            raise ParameterError(f'--set expects NAME=VALUE, got {item!r}')
        values[name.strip()] = value.strip()
    return values


def command_line_overrides(config=None, assignments=None):
    """Return the flat overrides of a ``--config FILE.yaml`` and ``--set NAME=VALUE`` pair.

    The parameters file (``/**`` section) comes first, the ``--set`` assignments win over it;
    a slamming node's own parameters in the file (a node's parameters file, or a dump of a
    running node's) are left out. Values are not checked here: pass the result to
    :func:`resolve`.
    """
    values = read_parameters_file(config) if config else {}
    for name in [name for name in values if node_only(name)]:
        del values[name]          # a slamming node's own: nothing to do with one solve
    values.update(parse_assignments(assignments))
    return values


#: parameters rclpy declares on every node (a dump of the node's parameters has them)
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def node_only(name):
    """Return whether ``name`` is a slamming node's own parameter, not an impact's."""
    if name in IMPACT_PARAMETERS:
        return False
    if name in RCLPY_PARAMETERS or name == 'record.topics' or name.startswith('qos_overrides.'):
        return True
    try:
        from plate_impact_ros.node_parameters import NODE_PARAMETERS
    except ImportError:           # without ROS: the node's names are unknown names here
        return False
    return name in NODE_PARAMETERS


def resolve(overrides=None, specs=None):
    """Return the complete, checked parameter set: defaults updated by ``overrides``.

    Unknown names and out-of-range values raise ParameterError naming the parameter and
    its valid range; nothing is partially applied.
    """
    specs = IMPACT_PARAMETERS if specs is None else specs
    values = defaults(specs)
    for name, value in (overrides or {}).items():
        if name not in specs:
            known = ', '.join(sorted(specs))
            raise ParameterError(f'unknown parameter {name!r}; known parameters: {known}')
        values[name] = specs[name].check(value)
    return values
