"""plate-impact reproduce at reduced resolution: files, table from the solver, determinism."""

import json
import math
import os
import re
from pathlib import Path

import numpy as np
from PIL import Image
import pytest

from plate_impact_ros import parameters
from plate_impact_ros.cli import main
from plate_impact_ros.report.cases import paper_cases
from plate_impact_ros.solver import ImpactProblem, SolverSettings, solve

# Reduced settings: 4 modes (6 in the "M + 2" twin), 10 steps per shortest period, a coarse
# dt_max (the step is 0.002 in every case, 0.001 in the half-step twins). The paper's
# snapshot times 0.20, 0.37, 0.39 stay below t_end; every run reaches a physical stop. (With
# dt_max = 0.004 the M = 6 twin ends in a numerical failure at t = 0.377: see the report.)
QUICK = {'solver.steps_per_period': '10', 'solver.dt_max': '0.002', 'solver.t_end': '0.45'}
MODES = 4
FIGURES = ('fig2a_pressure.png', 'fig2b_force.png', 'fig3a_penetration.png',
           'fig3b_angle.png', 'fig4a_contact_points.png', 'fig4b_mode_maxima.png',
           'fig5a_max_stress.png', 'fig5b_mid_stress.png', 'fig6_free_surface.png',
           'fig7_held_plate.png')


def _reproduce(directory, jobs):
    argv = ['reproduce', '--output', str(directory), '--elastic-modes', str(MODES),
            '--jobs', str(jobs)]
    for name, value in QUICK.items():
        argv += ['--set', f'{name}={value}']
    return main(argv)


@pytest.fixture(scope='module')
def report_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp('report')
    assert _reproduce(directory, jobs=2) == 0
    return directory


@pytest.fixture(scope='module')
def direct():
    """Solve the ventilated elastic 8 deg case here directly with the same settings."""
    overrides = dict(QUICK, **{'impact.angle_deg': 8.0, 'solver.modes': MODES,
                               'solver.ventilation': True})
    values = parameters.resolve(overrides)
    # the report's output times: its snapshots and the window's end 0.42, landed
    return solve(ImpactProblem.from_parameters(values), SolverSettings.from_parameters(values),
                 pressure_times=(0.20, 0.37, 0.39, 0.42))


def test_half_step_column_is_a_run_with_half_the_step(report_dir):
    # the "half step" value of t0 (elastic) from a direct solve with dt_max / 2, twice the
    # steps per period and half the contact's sweep (the solver's step is min(dt_max, T_2 /
    # steps_per_period), bounded by the contact's sweep)
    overrides = {'solver.t_end': QUICK['solver.t_end'], 'impact.angle_deg': 8.0,
                 'solver.dt_max': 0.001, 'solver.steps_per_period': 20.0,
                 'solver.contact_sweep': 0.25,
                 'solver.modes': MODES, 'solver.ventilation': True}
    values = parameters.resolve(overrides)
    half = solve(ImpactProblem.from_parameters(values), SolverSettings.from_parameters(values))
    rows = _table(report_dir)
    assert rows['t0_elastic']['package_half'] == pytest.approx(half.t0_separation, abs=1e-12)
    assert half.step_nominal == pytest.approx(0.001)
    # and the "M + 2" column is a run with two more modes
    values = parameters.resolve(dict(overrides, **{'solver.dt_max': 0.002,
                                                   'solver.steps_per_period': 10.0,
                                                   'solver.contact_sweep': 0.5,
                                                   'solver.modes': MODES + 2}))
    more = solve(ImpactProblem.from_parameters(values), SolverSettings.from_parameters(values))
    assert rows['t0_elastic']['package_more'] == pytest.approx(more.t0_separation, abs=1e-12)


def _table(report_dir):
    with open(report_dir / 'table.json', encoding='utf-8') as stream:
        return {row['key']: row for row in json.load(stream)}


def _body(directory):
    """Return the lines of ``report.md`` but its "Produced by" line (directory and commit)."""
    text = (directory / 'report.md').read_text(encoding='utf-8')
    return [line for line in text.splitlines() if not line.startswith('Produced by')]


def _markdown_row(text, quantity, case):
    for line in text.splitlines():
        cells = [cell.strip() for cell in line.strip().strip('|').split(' | ')]
        if len(cells) == 8 and cells[0] == quantity and cells[1] == case:
            return cells
    raise AssertionError(f'no table row {quantity!r} / {case!r} in report.md')


def test_every_figure_is_a_readable_png_embedded_in_the_report(report_dir):
    text = (report_dir / 'report.md').read_text(encoding='utf-8')
    embedded = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', text)
    assert sorted(embedded) == sorted(FIGURES)
    for name in FIGURES:
        with Image.open(report_dir / name) as image:
            assert image.format == 'PNG'
            assert image.size[0] >= 600 and image.size[1] >= 400
            pixels = np.asarray(image.convert('L'), dtype=float)
        # a drawn figure: a white background with dark lines, not a blank canvas
        assert pixels.max() == 255.0 and pixels.min() < 100.0
        assert np.mean(pixels < 200.0) > 0.005


def test_report_has_the_table_claims_and_parameters(report_dir):
    text = (report_dir / 'report.md').read_text(encoding='utf-8')
    for heading in ('## The paper\'s numbers and the package\'s',
                    '## The paper\'s qualitative statements', '## Parameters'):
        assert heading in text
    assert re.search(r'git commit `[0-9a-f]{40}`', text)
    # every solver setting that shapes the results is named, the rear rule among them
    for setting in ('integrator = etd4', 'event_refinement = 64', 'rear_rule = creep',
                    'dt_max_trailing_edge = 0', 'wake_compression = on'):
        assert setting in text, setting
    # uncommitted solver files, if any, are named by their paths in the repository
    dirty = re.search(r'with uncommitted changes to ([^)]*)\)', text)
    for path in (dirty.group(1).split(', ') if dirty else ()):
        assert path.startswith('plate_impact_ros/solver/'), path
    rows = _table(report_dir)
    for key in ('t0_rigid', 't0_elastic', 'switches', 'wetted_length', 'decay_exponent',
                'stress_8', 'stress_55'):
        assert key in rows
    # the paper's side and the differences
    assert rows['t0_rigid']['paper'] == 0.09 and rows['t0_elastic']['paper'] == 0.16
    assert rows['stress_55']['paper'] == 250.0
    assert rows['t0_elastic']['difference'] == pytest.approx(
        rows['t0_elastic']['package'] - 0.16, abs=1e-15)


def test_table_numbers_are_the_solvers(report_dir, direct):
    rows = _table(report_dir)
    text = (report_dir / 'report.md').read_text(encoding='utf-8')
    # t0 from an independent direct solve with the same reduced settings: the same
    # deterministic computation, so equal to round-off (1e-12)
    assert direct.t0_separation == pytest.approx(rows['t0_elastic']['package'], abs=1e-12)
    cells = _markdown_row(text, 'separation leaves the trailing edge, t0',
                          f'ventilated elastic (M = {MODES})')
    assert cells[3] == f'{direct.t0_separation:.4f}'
    # mode-decay exponent recomputed here from the direct solution: max over 0 < t <= 0.42
    # of |a_k| for k = 2..M-1, least-squares slope in log-log
    inside = direct.t <= 0.42 + 1e-12
    maxima = np.abs(direct.a[inside]).max(axis=0)
    ks = np.arange(2, MODES)
    slope = np.polyfit(np.log(ks), np.log(maxima[ks]), 1)[0]
    assert rows['decay_exponent']['package'] == pytest.approx(slope, rel=1e-12)
    # largest wetted length up to t = 0.42 (a sample landed there: it still grows)
    assert np.any(np.abs(direct.t - 0.42) < 1e-12)
    wetted = (direct.d2 - direct.d1)[inside].max()
    assert rows['wetted_length']['package'] == pytest.approx(wetted, rel=1e-12)
    # switches: entries into the rear Wagner condition after t0 up to 0.42
    entries = [s for s in direct.switches
               if direct.t0_separation < s['t'] <= 0.42 and s['to'] == 'wagner_rear']
    assert rows['switches']['package'] == len(entries)


def test_report_is_deterministic(report_dir, tmp_path):
    # one worker instead of two: the same bytes
    assert _reproduce(tmp_path, jobs=1) == 0
    for name in ('table.json',) + FIGURES:
        assert (tmp_path / name).read_bytes() == (report_dir / name).read_bytes(), name
    # report.md: the same apart from its "Produced by" line, which names the output directory
    # and the git commit (which may move on between the two runs in a shared checkout)
    assert _body(tmp_path) == _body(report_dir)
    assert len(_body(report_dir)) == len((report_dir / 'report.md').read_text().splitlines()) - 1


COMMITTED = Path(__file__).resolve().parent.parent / 'docs' / 'report'
#: the run-table row whose end is a draw of round-off (docs/validation.md, the 5.5 deg claim;
#: test_ventilation.py::test_creep_rule_at_5_5_degrees): the leading edge at 0.3260 or a
#: free-surface contact at 0.3250, with 491 or 463 samples, the same peak stress
ROUND_OFF_END = 'ventilated elastic, 5.5 deg (M = 10)'


def test_the_committed_report_is_the_codes(tmp_path):
    # docs/report as `plate-impact reproduce --output docs/report` makes it now (issue 21: the
    # report's numbers unchanged within their stated digits): its text the same to the
    # digits it prints, and table.json within 1e-6 relative (a hundredth of the printed
    # digits' resolution; between this machine's kernels and kernels compiled for a generic
    # CPU they differ by at most 1e-9). After a solver change that moves them, regenerate it.
    assert main(['reproduce', '--output', str(tmp_path), '--jobs', '2']) == 0
    new, committed = _body(tmp_path), _body(COMMITTED)
    assert len(new) == len(committed)
    for line, old in zip(new, committed):
        if line.startswith(f'| {ROUND_OFF_END} |') and line != old:
            cells, old_cells = line.split(' | '), old.split(' | ')
            assert cells[:-2] == old_cells[:-2], (line, old)
            for cell in (cells[-1], old_cells[-1]):
                reason, _, time = cell.rstrip(' |').partition(' at t = ')
                assert reason in ('leading_edge_wetted', 'free_surface_contact'), cell
                assert abs(float(time) - 0.32601) < 2e-3, cell
            continue
        assert line == old

    def close(a, b, where):
        if isinstance(a, dict):
            assert a.keys() == b.keys(), where
            for key in a:
                close(a[key], b[key], f'{where}/{key}')
        elif isinstance(a, list):
            assert len(a) == len(b), where
            for i, (u, v) in enumerate(zip(a, b)):
                close(u, v, f'{where}[{i}]')
        elif isinstance(a, float) and isinstance(b, float):
            both_nan = math.isnan(a) and math.isnan(b)
            assert both_nan or a == pytest.approx(b, rel=1e-6, abs=1e-12), where
        else:
            assert a == b, where
    close(_table(tmp_path), _table(COMMITTED), 'table.json')


@pytest.mark.parametrize('argv, words', [
    (['--set', 'impact.angle_deg=5'], ('impact.angle_deg', 'solver.t_end')),
    (['--set', 'solver.dt_max=1'], ('solver.dt_max', 'range')),
    (['--elastic-modes', '2'], ('elastic modes', '[4, 40]')),
    (['--jobs', '0'], ('--jobs', '[1, 64]')),
])
def test_bad_options_name_the_option(tmp_path, capsys, argv, words):
    out = tmp_path / 'out'
    assert main(['reproduce', '--output', str(out)] + argv) == 2
    error = capsys.readouterr().err
    assert error.count('\n') == 1
    for word in words:
        assert word in error
    assert not os.path.exists(out / 'report.md')


def test_the_rear_rule_is_an_adjustable_setting_of_every_case():
    cases = paper_cases({'solver.rear_rule': 'pin'}, elastic_modes=MODES)
    assert {case.values()['solver.rear_rule'] for case in cases} == {'pin'}
    with pytest.raises(parameters.ParameterError, match='creep, pin'):
        paper_cases({'solver.rear_rule': 'hold'}, elastic_modes=MODES)


def test_unknown_solver_outputs_are_reported_not_invented(report_dir):
    rows = _table(report_dir)
    for row in rows.values():
        # every number of the table is either computed (finite) or explicitly unavailable
        if row['package'] is None:
            assert row['note'].startswith('not available')
        else:
            assert math.isfinite(row['package'])


def test_held_plate_section_matches_direct_solves(report_dir):
    # beyond the paper: the steel plate free, and held by a hull (prescribed motion with free
    # ends, clamped, pinned); each row's peak force and stress against a direct solve of the
    # same case (same settings: the same numbers to the digits printed)
    text = (report_dir / 'report.md').read_text(encoding='utf-8')
    assert '## Beyond the paper: the plate held by a hull' in text
    section = text.split('## Beyond the paper: the plate held by a hull')[1].split('\n## ')[0]
    rows = [line for line in section.splitlines() if line.startswith('| ') and 'M = ' in line]
    assert len(rows) == 4
    values = {name: float(v) for name, v in QUICK.items()}
    kinds = (('free', 'free'), ('free', 'prescribed'), ('clamped', 'prescribed'),
             ('pinned', 'prescribed'))
    for row, (supports, motion) in zip(rows, kinds):
        cells = [cell.strip() for cell in row.strip('|').split('|')]
        problem = ImpactProblem(supports=supports, motion=motion)
        # the free plate is the report's first case, with its output times (landed on)
        times = {} if motion == 'prescribed' else dict(
            pressure_times=(0.20, 0.39), free_surface_times=(0.37,))
        solution = solve(problem, SolverSettings(
            modes=MODES, steps_per_period=values['solver.steps_per_period'],
            dt_max=values['solver.dt_max'], t_end=values['solver.t_end']), **times)
        assert float(cells[1]) == pytest.approx(
            np.max(np.abs(solution.force_per_span)) / 1e3, abs=0.051)
        assert float(cells[4]) == pytest.approx(solution.sigma_max.max() / 1e6, abs=0.051)
        assert cells[7].startswith(solution.stop_reason)
    # the clamped plate's largest stress is at a support, the free plate's inside it
    clamped = [cell.strip() for cell in rows[2].strip('|').split('|')]
    free = [cell.strip() for cell in rows[0].strip('|').split('|')]
    assert float(clamped[5]) in (0.0, 1.0) and 0.0 < float(free[5]) < 1.0


def test_reproduce_refuses_a_file_as_its_output_before_solving(tmp_path):
    # the report goes into a directory: a file there is refused at once, not after the runs
    import subprocess
    import sys
    target = tmp_path / 'out.json'
    target.write_text('{}')
    run = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'reproduce', '--output',
                          str(target)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and 'is a file: the report goes into a directory' in run.stderr
    assert 'reproduce:' not in run.stderr            # no case was run (no progress line)
