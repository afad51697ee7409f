"""The paper's Figs. 2-6 drawn from the package's solutions (matplotlib, Agg backend).

Axes use the paper's nondimensional variables (time in L/U, lengths in L, pressure in
eps rho_F U^2, force in eps rho_F U^2 L); the captions give the SI scales. Time axes are
shaded by the regime of the ventilated elastic 8 deg run: Brillouin-Villat (blue) and rear
Wagner (orange); unshaded is the trailing-edge regime. Line styles follow the paper: ventilated
elastic solid, ventilated rigid dashed, non-ventilated elastic dash-dotted.

Each ``fig_*`` function takes the runs (``{case name: Run}``) and returns a ``Figure`` record
(file name, caption, notes); ``draw_all`` writes every PNG into a directory.
"""

from dataclasses import dataclass, field
import os

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure as MplFigure
from matplotlib.patches import Patch
import numpy as np

from plate_impact_ros.report import metrics
from plate_impact_ros.report.cases import FREE_SURFACE_TIME, PRESSURE_TIMES, SWITCH_WINDOW_END

matplotlib.use('Agg')

DPI = 110
SIZE = (6.4, 4.0)
SHADES = {'brillouin_villat': ('#cfe3f7', 'Brillouin–Villat (vent. elastic)'),
          'wagner_rear': ('#fbd9b0', 'rear Wagner (vent. elastic)')}
STYLE = {'vent_elastic': dict(color='C0', linestyle='-'),
         'vent_rigid': dict(color='C1', linestyle='--'),
         'nonvent_elastic': dict(color='C2', linestyle='-.'),
         'vent_elastic_55': dict(color='C0', linestyle='-'),
         'nonvent_elastic_55': dict(color='C2', linestyle='-.'),
         'vent_elastic_m3': dict(color='C3', linestyle='--')}


@dataclass
class Figure:
    """A written figure: PNG file name, caption (with the SI scales) and notes."""

    name: str
    title: str
    caption: str
    notes: list = field(default_factory=list)


def _new(ncols=1):
    fig = MplFigure(figsize=(SIZE[0] * (1 if ncols == 1 else 1.6), SIZE[1]), dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols)
    return fig, axes


def _save(fig, directory, name):
    fig.tight_layout()
    fig.savefig(os.path.join(directory, name), dpi=DPI, metadata={'Software': None})


def _shade(ax, run):
    """Shade the ventilated elastic run's non-trailing-edge regimes on a time axis."""
    handles = []
    try:
        intervals = metrics.regime_intervals(run.solution)
    except metrics.Unavailable:
        return handles
    seen = set()
    for start, stop, regime in intervals:
        if regime in SHADES:
            ax.axvspan(start, stop, color=SHADES[regime][0], lw=0, zorder=0)
            seen.add(regime)
    for regime in SHADES:
        if regime in seen:
            handles.append(Patch(color=SHADES[regime][0], label=SHADES[regime][1]))
    return handles


def _legend(ax, extra=(), **kwargs):
    handles, _labels = ax.get_legend_handles_labels()
    ax.legend(handles=handles + list(extra), fontsize=7, **kwargs)


def _si_time(runs):
    g = runs['vent_elastic'].solution.groups
    return f't in units of L/U = {g["time_scale"] * 1e3:.0f} ms'


def _plot_series(ax, runs, names, attr, scale=1.0, label_suffix=''):
    for name in names:
        run = runs[name]
        sol = run.solution
        ax.plot(sol.t, np.asarray(getattr(sol, attr)) * scale, label=run.case.label
                + label_suffix, lw=1.3, **STYLE[name])


def _snapshot(sol, t):
    for snap in sol.pressure_snapshots:
        if abs(snap['t'] - t) < 1e-9:
            return snap
    return None


def fig2a(runs, directory):
    """Fig. 2a: pressure p(s + t, 0, t) along the plate at t = 0.20 (thin) and 0.39 (thick)."""
    fig, ax = _new()
    notes = []
    for name in ('vent_elastic', 'nonvent_elastic'):
        run = runs[name]
        for t, lw in zip(PRESSURE_TIMES, (0.9, 2.0)):
            snap = _snapshot(run.solution, t)
            if snap is None:
                notes.append(f'{run.case.label}: no pressure at t = {t} (run stopped at '
                             f't = {run.solution.stop_time:.4f} or t_end below it)')
                continue
            ax.plot(snap['s'], snap['p'], lw=lw, label=f'{run.case.label}, t = {t:.2f}',
                    **STYLE[name])
    ax.axhline(0.0, color='k', lw=0.5)
    ax.set_xlabel('s = x - t')
    ax.set_ylabel('p(s + t, 0, t)')
    ax.set_ylim(-3, 8)
    _legend(ax)
    _save(fig, directory, 'fig2a_pressure.png')
    g = runs['vent_elastic'].solution.groups
    caption = (f'Fig. 2(a): pressure along the plate at t = 0.20 (thin) and 0.39 (thick), '
               f'ventilated (solid) and non-ventilated (dash-dotted) elastic plate, 8 deg. '
               f'p = 1 is eps rho_F U^2 = {g["pressure_scale"] / 1e3:.1f} kPa; s = 1 is '
               f'L = {runs["vent_elastic"].solution.problem.plate_length} m; t = 0.20 is '
               f'{0.2 * g["time_scale"] * 1e3:.0f} ms. The y-axis is cut at -3 and 8 '
               f'(square-root singularities at the contact points).')
    return Figure('fig2a_pressure.png', 'Fig. 2(a) pressure distribution', caption, notes)


def fig2b(runs, directory):
    """Fig. 2b: vertical hydrodynamic force F(t) for the three 8 deg cases."""
    fig, ax = _new()
    shades = _shade(ax, runs['vent_elastic'])
    _plot_series(ax, runs, ('vent_elastic', 'vent_rigid', 'nonvent_elastic'), 'force')
    ax.set_xlabel('t')
    ax.set_ylabel('F')
    _legend(ax, shades, loc='upper left')
    _save(fig, directory, 'fig2b_force.png')
    g = runs['vent_elastic'].solution.groups
    caption = (f'Fig. 2(b): vertical hydrodynamic force. F = 1 is eps rho_F U^2 L = '
               f'{g["force_scale"] / 1e3:.0f} kN per metre span; {_si_time(runs)}.')
    return Figure('fig2b_force.png', 'Fig. 2(b) vertical force', caption)


def fig3(runs, directory):
    """Fig. 3: (a) trailing-edge penetration eps zeta(0, t); (b) mean angle alpha(t)/eps."""
    files = []
    names = ('vent_elastic', 'vent_rigid', 'nonvent_elastic')
    g = runs['vent_elastic'].solution.groups
    for part, attr, ylabel, scale in (
            ('a', 'trailing_edge_depth', 'εζ(0, t)', 1.0),
            ('b', 'alpha', 'α(t) / ε', 1.0 / g['eps'])):
        fig, ax = _new()
        shades = _shade(ax, runs['vent_elastic'])
        _plot_series(ax, runs, names, attr, scale)
        ax.axhline(0.0, color='k', lw=0.5)
        ax.set_xlabel('t')
        ax.set_ylabel(ylabel)
        _legend(ax, shades, loc='lower left')
        name = f'fig3{part}_{"penetration" if part == "a" else "angle"}.png'
        _save(fig, directory, name)
        if part == 'a':
            caption = (f'Fig. 3(a): trailing-edge penetration depth eps zeta(0, t) in units '
                       f'of L = {runs["vent_elastic"].solution.problem.plate_length} m '
                       f'(0.05 is 12.5 cm); {_si_time(runs)}.')
            title = 'Fig. 3(a) trailing-edge penetration'
        else:
            caption = (f'Fig. 3(b): mean angle of attack alpha = 2 sqrt(3) eps a_1, divided by '
                       f'eps = {g["eps"]:.4f} rad (8 deg), so 1 is the initial angle; '
                       f'{_si_time(runs)}.')
            title = 'Fig. 3(b) mean angle'
        files.append(Figure(name, title, caption))
    return files


def fig4a(runs, directory):
    """Fig. 4a: contact points c1 = d1 - t and c2 = d2 - t, ventilated rigid and elastic."""
    fig, ax = _new()
    shades = _shade(ax, runs['vent_elastic'])
    for name in ('vent_elastic', 'vent_rigid'):
        run = runs[name]
        sol = run.solution
        ax.plot(sol.t, sol.c1, lw=1.3, label=f'c1, {run.case.label}', **STYLE[name])
        ax.plot(sol.t, sol.c2, lw=1.3, label=f'c2, {run.case.label}', alpha=0.7,
                **STYLE[name])
        t0 = getattr(sol, 't0_separation', None)
        if t0 is not None and np.isfinite(t0):
            ax.axvline(t0, color=STYLE[name]['color'], lw=0.8, linestyle=':')
            ax.annotate(f't0 = {t0:.3f}', (t0, 0.5 if name == 'vent_rigid' else 0.6),
                        fontsize=7, color=STYLE[name]['color'], xytext=(3, 0),
                        textcoords='offset points')
    ax.set_xlabel('t')
    ax.set_ylabel('c1, c2')
    ax.set_ylim(0, 1)
    _legend(ax, shades, loc='upper left')
    _save(fig, directory, 'fig4a_contact_points.png')
    caption = (f'Fig. 4(a): contact points in the plate frame, c1 = d1 - t (separation) and '
               f'c2 = d2 - t (forward contact), ventilated rigid (dashed) and elastic (solid) '
               f'plate; dotted lines mark t0. c = 1 is L = '
               f'{runs["vent_elastic"].solution.problem.plate_length} m; {_si_time(runs)}.')
    return Figure('fig4a_contact_points.png', 'Fig. 4(a) contact points', caption)


def fig4b(runs, directory):
    """Fig. 4b: log10 of max_t |d^n a_k / dt^n|, n = 0, 1, 2, ventilated elastic plate."""
    fig, ax = _new()
    run = runs['vent_elastic']
    maxima = metrics.amplitude_maxima(run.solution, SWITCH_WINDOW_END)
    ks = np.arange(maxima.shape[1])
    for n, marker in zip(range(3), ('o', 's', '^')):
        ax.plot(ks, np.log10(maxima[n]), marker=marker, lw=1.0, label=f'n = {n}')
    exponent, fit_ks = metrics.decay_exponent(maxima[0])
    if fit_ks.size >= 2:
        intercept = np.mean(np.log10(maxima[0][fit_ks]) - exponent * np.log10(fit_ks))
        ax.plot(fit_ks, intercept + exponent * np.log10(fit_ks), 'k:', lw=1.0,
                label=f'fit k^{exponent:.2f} (k = {fit_ks[0]}..{fit_ks[-1]})')
    ax.set_xlabel('k')
    ax.set_ylabel('log10(max_t |d^n a_k / dt^n|)')
    ax.set_xticks(ks)
    _legend(ax)
    _save(fig, directory, 'fig4b_mode_maxima.png')
    caption = (f'Fig. 4(b): largest amplitude of the principal coordinates a_k and of their '
               f'first and second time derivatives over 0 < t <= {SWITCH_WINDOW_END}, '
               f'{run.case.label}. a_k is in units of eps L = '
               f'{run.solution.groups["deflection_scale"]:.3f} m, time derivatives per L/U.')
    return Figure('fig4b_mode_maxima.png', 'Fig. 4(b) modal amplitudes', caption)


def fig5a(runs, directory):
    """Fig. 5a: maximum bending stress, 8 deg (thick) and 5.5 deg (thin), 250 MPa line."""
    fig, ax = _new()
    shades = _shade(ax, runs['vent_elastic'])
    for name, lw in (('vent_elastic', 2.0), ('nonvent_elastic', 2.0),
                     ('vent_elastic_55', 0.9), ('nonvent_elastic_55', 0.9)):
        run = runs[name]
        ax.plot(run.solution.t, run.solution.sigma_max / 1e6, lw=lw, label=run.case.label,
                **STYLE[name])
    yield_stress = runs['vent_elastic'].solution.problem.yield_stress / 1e6
    ax.axhline(yield_stress, color='r', lw=0.8, linestyle='--',
               label=f'yield stress {yield_stress:.0f} MPa (A36)')
    ax.set_xlabel('t')
    ax.set_ylabel('σ_max (MN m⁻²)')
    ax.set_ylim(0.0, 1.45 * yield_stress)
    _legend(ax, shades, loc='upper left', ncol=2)
    _save(fig, directory, 'fig5a_max_stress.png')
    caption = (f'Fig. 5(a): maximum bending stress max_s |sigma(s, t)|, sigma = eps E h '
               f'zeta\'\'/(2L), ventilated (solid) and non-ventilated (dash-dotted) elastic '
               f'plate; '
               f'thick 8 deg, thin 5.5 deg; {_si_time(runs)}. The regime shading is that of the '
               f'8 deg ventilated run.')
    return Figure('fig5a_max_stress.png', 'Fig. 5(a) maximum bending stress', caption)


def fig5b(runs, directory):
    """Fig. 5b: bending stress at the plate's centre, M = 10 against M = 3."""
    fig, ax = _new()
    shades = _shade(ax, runs['vent_elastic'])
    _plot_series(ax, runs, ('vent_elastic', 'vent_elastic_m3'), 'sigma_mid', 1e-6)
    ax.axhline(0.0, color='k', lw=0.5)
    ax.set_xlabel('t')
    ax.set_ylabel('σ(0.5, t) (MN m⁻²)')
    _legend(ax, shades, loc='lower left')
    _save(fig, directory, 'fig5b_mid_stress.png')
    caption = (f'Fig. 5(b): bending stress at the centre s = 0.5 of the ventilated elastic '
               f'plate (8 deg) with 8 elastic modes (solid) and 1 elastic mode (M = 3, dashed); '
               f'{_si_time(runs)}.')
    return Figure('fig5b_mid_stress.png', 'Fig. 5(b) stress at the centre', caption)


def _free_surface_curves(solution, t):
    """Return ``[(x, eta), ...]`` of the solver's free surface at time ``t`` (units of L, eps L).

    The solver's profile (``{'t', 'x', 'eta', 'd1', 'd2', ...}``) is split into the wake
    ``x < d1`` and the part ahead of ``d2``. Raises ``metrics.Unavailable`` if the solver gives
    none at ``t`` or in a form not recognised.
    """
    surfaces = metrics.output(solution, 'free_surface')
    if isinstance(surfaces, dict):
        surfaces = [surfaces]
    for item in surfaces:
        if isinstance(item, dict) and abs(float(item.get('t', np.nan)) - t) < 1e-9:
            if 'x' not in item or 'eta' not in item:
                raise metrics.Unavailable(
                    f'free_surface at t = {t} has keys {sorted(item)} (no x/eta arrays)')
            x, eta = np.asarray(item['x'], float), np.asarray(item['eta'], float)
            if 'd1' in item and 'd2' in item:
                return [(x[x <= item['d1']], eta[x <= item['d1']]),
                        (x[x >= item['d2']], eta[x >= item['d2']])]
            return [(x, eta)]
    raise metrics.Unavailable(f'free_surface has no entry at t = {t}')


def fig6(runs, directory):
    """Fig. 6: free-surface elevation eps eta and plate position eps omega at t = 0.37."""
    fig, ax = _new()
    run = runs['vent_elastic']
    sol = run.solution
    t = FREE_SURFACE_TIME
    notes = list(run.unavailable)
    i = metrics.nearest_sample(sol, t)
    eps = sol.groups['eps']
    length = sol.problem.plate_length
    s = np.linspace(0.0, 1.0, 401)
    state = sol.plate_state(i, s)
    x = s + sol.t[i]
    y = state['deflection'] / length
    ax.plot(x, y, color='k', lw=1.0, label=f'plate y = εω(x, t), t = {sol.t[i]:.4f}')
    ax.plot(x[state['wetted']], y[state['wetted']], color='k', lw=3.0, label='wetted part')
    if not notes:
        try:
            for number, (xs, eta) in enumerate(_free_surface_curves(sol, t)):
                ax.plot(xs, eps * eta, color='C0', lw=1.2,
                        label='free surface y = εη(x, t)' if number == 0 else None)
        except metrics.Unavailable as missing:
            notes.append(str(missing))
    if notes:
        ax.text(0.02, 0.05, 'free surface not available:\n' + '\n'.join(notes), fontsize=7,
                transform=ax.transAxes, color='C3', wrap=True)
    ax.axhline(0.0, color='0.6', lw=0.5)
    for value, text in ((sol.d1[i], 'd1'), (sol.d2[i], 'd2')):
        ax.axvline(value, color='0.5', lw=0.6, linestyle=':')
        ax.annotate(text, (value, 0.04), fontsize=7, xytext=(2, 0), textcoords='offset points')
    ax.set_xlabel('x')
    ax.set_ylabel('y')
    ax.set_xlim(0.0, 1.6)
    ax.set_ylim(-0.08, 0.08)
    _legend(ax, loc='upper left')
    _save(fig, directory, 'fig6_free_surface.png')
    caption = (f'Fig. 6: plate position y = eps omega(x, t) and free-surface elevation '
               f'y = eps eta(x, t) behind the separation point and ahead of the forward contact '
               f'point at t = {t} ({t * sol.time_scale * 1e3:.0f} ms), {run.case.label}. '
               f'x, y in units of L = {length} m.')
    return Figure('fig6_free_surface.png', 'Fig. 6 free surface at t = 0.37', caption, notes)


def draw_all(runs, directory, progress=None):
    """Write every figure into ``directory``; return the list of ``Figure`` in paper order."""
    say = progress or (lambda text: None)
    os.makedirs(directory, exist_ok=True)
    figures = []
    for draw in (fig2a, fig2b, fig3, fig4a, fig4b, fig5a, fig5b, fig6):
        made = draw(runs, directory)
        made = made if isinstance(made, list) else [made]
        for figure in made:
            say(f'figure {figure.name}')
        figures.extend(made)
    return figures
