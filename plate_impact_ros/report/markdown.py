"""``report.md``: the figures, the table of the paper's numbers and the parameters used.

The text contains nothing that changes between two runs of the same code (no wall times, no
dates), so the report is reproducible byte for byte; the header names the git commit of the
package that produced it.
"""

from plate_impact_ros.report.table import markdown_table
from plate_impact_ros.solver.chebyshev import LADDER

PHYSICAL = (('plate.length', 'L', 'm', 1.0), ('plate.thickness', 'h', 'm', 1.0),
            ('plate.density', 'rho_S', 'kg/m^3', 1.0),
            ('plate.flexural_rigidity', 'D', 'MN m', 1e-6),
            ('plate.poisson_ratio', 'nu', '', 1.0), ('water.density', 'rho_F', 'kg/m^3', 1.0),
            ('impact.horizontal_speed', 'U', 'm/s', 1.0),
            ('impact.vertical_speed', 'V', 'm/s', 1.0), ('gravity', 'g', 'm/s^2', 1.0),
            ('plate.yield_stress', 'yield stress', 'MPa', 1e-6))


def _parameters(runs):
    first = next(iter(runs.values())).solution.problem.to_parameters()
    lines = ['| parameter | symbol | value | unit |', '|---|---|---|---|']
    for name, symbol, unit, scale in PHYSICAL:
        lines.append(f'| `{name}` | {symbol} | {first[name] * scale:g} | {unit} |')
    return '\n'.join(lines)


def _cases(runs):
    lines = ['| case | eps [deg] | M | ventilation | supports | motion | mu | theta | kappa | '
             'chi | time step | steps | stop |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    for run in runs.values():
        sol = run.solution
        g = sol.groups
        st = sol.settings
        step = getattr(sol, 'step_nominal', None)
        steps = getattr(sol, 'steps', None)
        lines.append(
            f'| {run.case.label} | {sol.problem.angle_deg:g} | {st.modes} | '
            f'{"yes" if st.ventilation else "no"} | {sol.problem.supports} | '
            f'{sol.problem.motion} | {g["mu"]:.4f} | {g["theta"]:.5f} | '
            f'{g["kappa"]:.4f} | {g["chi"]:.4f} | '
            f'{"-" if step is None else f"{step:.3g}"} | {"-" if steps is None else steps} | '
            f'{sol.stop_reason} at t = {sol.stop_time:.4f} |')
    return '\n'.join(lines)


INTEGRATORS = {'etd4': 'the exponential integrator of docs/integrator2.md'}
REAR_RULES = {'creep': 'a rear point that would move forward with no Brillouin-Villat root '
                       'ahead creeps forward, with suction at it',
              'pin': 'such a rear point is held where it is'}


def _settings(runs):
    st = next(iter(runs.values())).solution.settings
    adaptive = (f' (adaptive: {LADDER[0]} to {LADDER[-1]} nodes by the wetted length)'
                if not st.chebyshev_nodes else '')
    method = INTEGRATORS.get(st.integrator, st.integrator)
    return (f'Solver settings of the paper\'s cases (the "half step" twins halve dt and dt_max '
            f'and double steps_per_period): integrator = {st.integrator} ({method}), '
            f't_end = {st.t_end:g}, dt_max = {st.dt_max:g}, '
            f'steps_per_period = {st.steps_per_period:g}, dt = {st.dt:g} (0 = automatic: '
            f'min(dt_max, T_2 / steps_per_period)), chebyshev_nodes = '
            f'{st.chebyshev_nodes}{adaptive}, wake_gauss = {st.wake_gauss}, '
            f't_start = {st.t_start:g}, event_refinement = {st.event_refinement} (switches '
            f'located to the step over it), dt_max_trailing_edge = {st.dt_max_trailing_edge:g} '
            f'(0 = dt_max), rear_rule = {st.rear_rule} ({REAR_RULES.get(st.rear_rule, "")}), '
            f'wake_compression = {"on" if st.wake_compression else "off"}, '
            f'frozen_mass_steps = {st.frozen_mass_steps} (a step of a Kutta phase keeps the '
            f'decomposed wet mass of a start less than this many steps minus a half earlier; '
            f'1: every step its own), contact_sweep = {st.contact_sweep:g} rad (the forward '
            f'contact point sweeps at most this phase of the highest retained mode along the '
            f'plate a step; halved in the twins).')


def render(runs, rows, claims, figures, revision, command, beyond=()):
    """Return the text of ``report.md``.

    Parameters
    ----------
    runs : dict
        ``{case name: Run}``.
    rows : list of table.Row
        The paper-vs-package table.
    claims : list of claims.Claim
        The qualitative statements checked.
    figures : list of figures.Figure
        The PNG files written next to the report.
    revision : str
        Git commit (and state) of the package that produced the report.
    command : str
        The command line that produced it.
    beyond : list of str
        Markdown lines of a section beyond the paper, after its statements.

    Returns
    -------
    str
    """
    unavailable = sorted({note for run in runs.values() for note in run.unavailable}
                         | {note for fig in figures for note in fig.notes}
                         | {row.note for row in rows if row.note.startswith('not available')})
    out = [
        '# Reproduction of Reinhard, Korobkin & Cooker (2012), Figs. 2-6',
        '',
        f'Produced by `{command}` from `plate_impact_ros` at git commit {revision}. '
        'Every number and curve below comes from `plate_impact_ros.solver.solve` runs of the '
        'cases listed under "Parameters"; the paper\'s values are quoted from its text.',
        '',
        'Variables are the paper\'s nondimensional ones: lengths in units of the plate length '
        'L, time in L/U, pressure in eps rho_F U^2, force per span in eps rho_F U^2 L, plate '
        'deflection in eps L; the captions give the SI values of the scales. Time axes are '
        'shaded by the regime of the ventilated elastic 8 deg run: blue = Brillouin–Villat '
        'separation ahead of the trailing edge, orange = rear Wagner condition, unshaded = '
        'separation at the trailing edge.',
        '',
        '## The paper\'s numbers and the package\'s',
        '',
        markdown_table(rows),
        '',
        'Difference = package - paper (relative to the paper in brackets). "package, half '
        'step" and "package, M + 2" are the same quantity from the same case run with half '
        'the time step and with two more modes: the part of the difference that is '
        'discretisation shows there.',
        '',
        '## The paper\'s qualitative statements',
        '',
        '| statement | package | holds |',
        '|---|---|---|',
    ]
    for claim in claims:
        verdict = {True: 'yes', False: 'NO', None: 'not available'}[claim.holds]
        cells = [claim.statement, claim.evidence, verdict]
        out.append('| ' + ' | '.join(cell.replace('|', '\\|') for cell in cells) + ' |')
    if beyond:
        out += [''] + list(beyond)
    if unavailable:
        out += ['', '## Not available in this report', '']
        out += [f'- {note}' for note in unavailable]
    out += ['', '## Figures', '']
    for fig in figures:
        out += [f'### {fig.title}', '', f'![{fig.title}]({fig.name})', '', fig.caption, '']
        out += [f'*Note: {note}*\n' for note in fig.notes]
    out += ['## Parameters', '', 'The paper\'s steel plate (water density 1000 kg/m^3, not '
            'stated in the paper, reproduces its nondimensional groups):', '',
            _parameters(runs), '', _cases(runs), '', _settings(runs), '']
    return '\n'.join(out)
