"""``plate-impact selfsimilar`` and ``plate-impact solve`` as subprocesses, output read back."""

from dataclasses import asdict
import json
from pathlib import Path
import subprocess
import sys

from plate_impact_ros.solver import SolverSettings

ROOT = Path(__file__).resolve().parent.parent


def run(*args):
    return subprocess.run([sys.executable, '-m', 'plate_impact_ros', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_selfsimilar_prints_json():
    result = run('selfsimilar', '--chi', '1')
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    # model.md table, chi = 1: c = 2.5750185370, P = 3 exactly
    assert abs(data['c'] - 2.5750185370) < 1e-9
    assert abs(data['pressure_coefficient'] - 3.0) < 1e-12
    for key in ('B', 'a', 'force_per_t'):
        assert key in data


def test_solve_writes_contract_json(tmp_path):
    out = tmp_path / 'solution.json'
    config = ROOT / 'config' / 'steel_plate.yaml'
    result = run('solve', '--config', str(config), '--set', 'solver.modes=2',
                 '--set', 'solver.ventilation=false', '--output', str(out))
    assert result.returncode == 0, result.stderr
    assert 'peak force' in result.stderr and 'MPa' in result.stderr
    data = json.loads(out.read_text())
    for name in ('t', 'd1', 'd2', 'c1', 'c2', 'force', 'force_per_span', 'moment', 'alpha',
                 'trailing_edge_depth', 'a', 'sigma_mid', 'sigma_max', 'sigma_max_position'):
        assert name in data and len(data[name]) == len(data['t'])
    assert data['stop_reason'] in ('alpha_negative', 'leading_edge_wetted')
    assert data['parameters']['solver.modes'] == 2
    assert data['parameters']['plate.length'] == 2.5
    # the parameters name every numerical setting: they give back the settings solved with
    assert asdict(SolverSettings.from_parameters(data['parameters'])) == data['settings']
    assert abs(data['groups']['mu'] - 0.16) < 1e-12
    assert len(data['a'][0]) == 2
    # the peaks the summaries report (between the samples): the largest |force| sample or
    # above it, at a time within the run; a rigid plate has no bending stress
    assert data['peak_force_per_span'] >= max(abs(f) for f in data['force_per_span'])
    assert data['t'][0] <= data['peak_force_time'] <= data['t'][-1]
    assert f"{data['peak_force_per_span'] / 1e3:.1f} kN/m" in result.stderr
    assert data['peak_stress'] == 0.0 and data['peak_stress_time'] is None   # NaN: null


def test_bad_parameter_is_one_line_error_and_nothing_written(tmp_path):
    out = tmp_path / 'never.json'
    result = run('solve', '--set', 'plate.thickness=-0.1', '--output', str(out))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'plate.thickness' in lines[0] and 'range' in lines[0]
    assert not out.exists()
    # a fixed step beyond a tenth of the period the step resolves: T_2 = 0.02315 of a plate
    # 100 times stiffer
    result = run('solve', '--set', 'solver.dt=0.005', '--set', 'plate.flexural_rigidity=2.3e8',
                 '--output', str(out))
    assert result.returncode == 2 and 'solver.dt' in result.stderr
    assert 'T_2' in result.stderr and not out.exists()
    # the retired integrator: one line with the reason
    result = run('solve', '--set', 'solver.integrator=heun', '--output', str(out))
    assert result.returncode == 2 and 'retired' in result.stderr and not out.exists()


def test_solve_ventilated_outputs_and_free_surface(tmp_path):
    out = tmp_path / 'vent.json'
    result = run('solve', '--set', 'solver.modes=2', '--free-surface-times', '0.3',
                 '--output', str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert len(data['regime']) == len(data['t'])
    assert set(data['regime']) == {'trailing_edge', 'brillouin_villat'}
    assert abs(data['t0_separation'] - 0.0931) < 1e-3        # rigid plate, see validation.md
    assert [(s['from'], s['to']) for s in data['switches']] == [
        ('trailing_edge', 'brillouin_villat')]
    assert 0.0 < data['wetted_length_max'] < 1.0
    surface, = data['free_surface']
    assert surface['t'] == 0.3 and len(surface['x']) == len(surface['eta'])
    # NaN (omega off the plate) is written as null, so the file is strict JSON
    assert None in surface['omega']


def test_solve_output_directories_and_output_times(tmp_path):
    # the JSON's directory is created (as sweep does), a directory given as the file is
    # refused before the solve; pressure times asked for beyond solver.t_end are refused as
    # free-surface times are, and times after the stop are warned of (no snapshot there)
    out = tmp_path / 'new' / 'dir' / 'x.json'
    result = run('solve', '--set', 'solver.modes=2', '--output', str(out))
    assert result.returncode == 0, result.stderr
    assert json.loads(out.read_text())['stop_reason'] == 'alpha_negative'
    result = run('solve', '--set', 'solver.modes=2', '--output', str(tmp_path))
    assert result.returncode == 2 and 'is a directory' in result.stderr
    assert 'stop:' not in result.stderr                       # nothing was solved
    result = run('solve', '--set', 'solver.modes=2', '--pressure-times', '5')
    assert result.returncode == 2
    assert 'output time 5.0 (pressure or free surface): valid range' in result.stderr
    result = run('solve', '--set', 'solver.modes=2', '--pressure-times', '0.2', '0.9',
                 '--free-surface-times', '0.95')
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data['stop_time'] < 0.9 and len(data['pressure_snapshots']) == 1
    assert 'warning: output times 0.9, 0.95 after the stop at t = ' in result.stderr
    # the default snapshots (0.20, 0.39) within a shorter solver.t_end, without a word
    result = run('solve', '--set', 'solver.modes=2', '--set', 'solver.t_end=0.3')
    assert result.returncode == 0 and 'output time' not in result.stderr
    assert len(json.loads(result.stdout)['pressure_snapshots']) == 1
