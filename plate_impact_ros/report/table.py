"""The table of the paper's stated numbers beside the package's values and their difference.

Each row is computed from the solutions of the report's runs (``metrics``); the paper's side
comes from ``cases.PAPER`` (the sentence it is quoted from is kept with it). A row whose solver
output is missing says "not available: ..." with the reason, nothing is filled in.
"""

from dataclasses import asdict, dataclass
import math

from plate_impact_ros.report import metrics
from plate_impact_ros.report.cases import PAPER, SWITCH_WINDOW_END


@dataclass
class Row:
    """One compared quantity: the paper's value (None if only qualitative) and the package's."""

    key: str
    quantity: str
    case: str
    paper: float
    paper_text: str
    package: float
    unit: str
    digits: int
    note: str = ''
    package_half: float = None
    package_more: float = None

    @property
    def difference(self):
        """``package - paper`` (None if either is missing)."""
        if self.paper is None or self.package is None or not math.isfinite(self.package):
            return None
        return self.package - self.paper

    def cells(self):
        """Return the Markdown cells: quantity, case, paper, package, difference, twins, note."""
        package = 'not available' if self.package is None else _number(self.package, self.digits)
        diff = self.difference
        if diff is None:
            diff_text = '–'
        else:
            diff_text = f'{diff:+.{self.digits}f}'
            if self.paper:
                diff_text += f' ({diff / abs(self.paper):+.0%})'
        twins = ['–' if value is None else _number(value, self.digits)
                 for value in (self.package_half, self.package_more)]
        return [self.quantity, self.case, self.paper_text, package, diff_text] + twins \
            + [self.note]

    def to_dict(self):
        """Return the row as a JSON-ready dict (with the difference)."""
        out = asdict(self)
        out['difference'] = self.difference
        return out


def _number(value, digits):
    if isinstance(value, float) and not math.isfinite(value):
        return 'nan'
    return f'{value:.{digits}f}'


def _paper_text(key, fmt='{:g}', prefix=''):
    value = PAPER[key].value
    return 'not stated' if value is None else prefix + fmt.format(value)


def _row(key, quantity, run, unit, digits, compute, paper_key=None, paper_text=None,
         half=None, more=None):
    """Build a row; ``compute(solution)`` returns ``(value, note)`` or raises Unavailable.

    ``half`` is the same case with half the time step (``cases.half_step``), ``more`` with
    two more modes (``cases.more_modes``), if run.
    """
    paper = PAPER[paper_key or key]
    try:
        value, note = compute(run.solution)
        value_half = compute(half.solution)[0] if half is not None else None
        value_more = compute(more.solution)[0] if more is not None else None
    except metrics.Unavailable as missing:
        value, value_half, value_more = None, None, None
        note = f'not available: {missing}'
    return Row(key, quantity, run.case.label, paper.value,
               paper_text or _paper_text(paper_key or key), value, unit, digits, note,
               value_half, value_more)


def _t0(solution):
    t0 = metrics.output(solution, 't0_separation')
    return float(t0), f'solver output `t0_separation`; stop: {solution.stop_reason}'


def _switches(solution):
    t0 = float(metrics.output(solution, 't0_separation'))
    counts = metrics.rear_switches(solution, t0, SWITCH_WINDOW_END)
    before = metrics.rear_switches(solution, 0.0, t0)
    times = ', '.join(f'{t:.3f}' for t in counts['times'])
    note = (f'entries into the rear Wagner condition in (t0, {SWITCH_WINDOW_END}] at t = '
            f'{times or "–"}; returns from it: {counts["from_rear"]}; all switch events in '
            f'the window: {counts["all"]}; before t0: {before["all"]} switch events')
    return float(counts['to_rear']), note


def _wetted(solution):
    value = metrics.wetted_length_max(solution, SWITCH_WINDOW_END)
    whole = getattr(solution, 'wetted_length_max', None)
    note = f'max (d2 - d1) for t <= {SWITCH_WINDOW_END}; the paper states an upper bound'
    if whole is not None:
        note += f'; solver output `wetted_length_max` (whole run) = {whole:.4f}'
    return value, note


def _decay(solution):
    maxima = metrics.amplitude_maxima(solution, SWITCH_WINDOW_END)[0]
    exponent, ks = metrics.decay_exponent(maxima)
    if ks.size:
        note = (f'least-squares slope of log max_t|a_k| vs log k, k = {ks[0]}..{ks[-1]}, '
                f't <= {SWITCH_WINDOW_END}')
    else:
        note = 'fewer than 2 elastic modes'
    return exponent, note


def _stop(solution):
    return float(solution.stop_time), f'stop reason: {solution.stop_reason}'


def _stress(solution):
    value, t = metrics.peak(solution, 'sigma_max')
    return value / 1e6, f'max over s and t of |sigma|, at t = {t:.4f}'


def paper_table(runs):
    """Return the list of ``Row`` for the report's runs (``runs.run_cases`` result).

    Parameters
    ----------
    runs : dict
        ``{case name: Run}`` with the cases of ``cases.paper_cases``.

    Returns
    -------
    list of Row
    """
    vent, rigid, nonvent = runs['vent_elastic'], runs['vent_rigid'], runs['nonvent_elastic']
    vent55, nonvent55 = runs['vent_elastic_55'], runs['nonvent_elastic_55']
    vent_half, rigid_half = runs.get('vent_elastic_half'), runs.get('vent_rigid_half')
    twins = {'half': vent_half, 'more': runs.get('vent_elastic_more')}
    stress_ref = 'not stated (Fig. 5a, axis to 200)'
    return [
        _row('t0_rigid', 'separation leaves the trailing edge, t0', rigid, 'L/U', 4, _t0,
             half=rigid_half),
        _row('t0_elastic', 'separation leaves the trailing edge, t0', vent, 'L/U', 4, _t0,
             **twins),
        _row('switches', 'changes to the rear Wagner condition and back, t0 < t <= 0.42',
             vent, '', 0, _switches, **twins),
        _row('wetted_length', 'largest wetted length d2 - d1, t <= 0.42', vent, 'L', 4,
             _wetted, paper_text='< 0.3333', **twins),
        _row('wetted_length_rigid', 'largest wetted length d2 - d1, t <= 0.42', rigid, 'L', 4,
             _wetted, paper_key='wetted_length', paper_text='< 0.3333', half=rigid_half),
        _row('decay_exponent', 'mode-decay exponent of max_t |a_k|', vent, '', 2, _decay,
             **twins),
        _row('stop_time', 'end of the computation (alpha < 0)', vent, 'L/U', 4, _stop,
             **twins),
        _row('stress_8', 'peak bending stress sigma_max, 8 deg [MPa]', vent, 'MPa', 1,
             _stress, paper_text=stress_ref, **twins),
        _row('stress_8_nonvent', 'peak bending stress sigma_max, 8 deg [MPa]', nonvent, 'MPa',
             1, _stress, paper_key='stress_8', paper_text=stress_ref + ', above ventilated'),
        _row('stress_55', 'peak bending stress sigma_max, 5.5 deg [MPa]', vent55, 'MPa', 1,
             _stress, paper_text='≈ 250 ("approaches" the yield stress)'),
        _row('stress_55_nonvent', 'peak bending stress sigma_max, 5.5 deg [MPa]', nonvent55,
             'MPa', 1, _stress, paper_key='stress_8', paper_text='not stated'),
    ]


def markdown_table(rows):
    """Return the rows as a Markdown table (header included)."""
    header = ['quantity', 'case', 'paper', 'package', 'difference', 'package, half step',
              'package, M + 2', 'how obtained']
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for row in rows:
        cells = [str(cell).replace('|', '\\|') for cell in row.cells()]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)
