import csv
import io
import math
import subprocess
import sys

import numpy as np
import pytest

from plate_impact_ros import batch, parameters
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings

# a tiny, coarse grid: rigid plate, short runs (each solve ~0.05 s)
COARSE = ['solver.modes=2', 'solver.t_end=0.08', 'solver.dt_max=0.002']


def _direct(angle, vertical):
    values = parameters.resolve({'solver.modes': 2, 'solver.t_end': 0.08,
                                 'solver.dt_max': 0.002, 'impact.angle_deg': angle,
                                 'impact.vertical_speed': vertical})
    return solve(ImpactProblem.from_parameters(values), SolverSettings.from_parameters(values))


def test_sweep_cli_rows_equal_direct_solves(tmp_path):
    out = tmp_path / 'loads.csv'
    command = [sys.executable, '-m', 'plate_impact_ros', 'sweep', '--angle-deg', '6:10:2',
               '--vertical-speed', '4,8', '--jobs', '2', '--output', str(out)]
    for item in COARSE:
        command += ['--set', item]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert '4/4 impacts' in done.stderr           # the progress bar reached the end
    with open(out, newline='', encoding='utf-8') as stream:
        rows = list(csv.DictReader(stream))
    # grid order: angle outer, vertical speed inner, whatever the worker finishing order
    assert [(float(r['angle_deg']), float(r['vertical_speed_m_per_s'])) for r in rows] \
        == [(6.0, 4.0), (6.0, 8.0), (10.0, 4.0), (10.0, 8.0)]
    assert all(float(r['horizontal_speed_m_per_s']) == 25.0 for r in rows)
    for row in rows:
        sol = _direct(float(row['angle_deg']), float(row['vertical_speed_m_per_s']))
        force, t_force = sol.peak('force_per_span')
        # the same deterministic computation in another process: equal to round-off
        # (floats are written with repr, i.e. exactly)
        assert float(row['peak_force_N_per_m']) == pytest.approx(force, rel=1e-12)
        assert float(row['peak_force_time_s']) == pytest.approx(t_force * sol.time_scale,
                                                                rel=1e-12)
        assert row['stop_reason'] == sol.stop_reason
        assert float(row['stop_time_s']) == pytest.approx(sol.stop_time * sol.time_scale,
                                                          rel=1e-12)
        assert int(row['steps']) == sol.steps and int(row['switches']) == len(sol.switches)
        # rigid plate: no bending stress, so no time or position of its peak
        assert float(row['peak_stress_Pa']) == sol.peak('sigma_max')[0] == 0.0
        assert math.isnan(float(row['peak_stress_time_s']))
        assert float(row['yield_ratio']) == pytest.approx(
            float(row['peak_stress_Pa']) / 250e6, rel=1e-12)
        assert int(row['modes']) == 2 and row['ventilation'] == 'True'
        assert float(row['wall_time_s']) > 0.0
        t0 = float(row['t0'])
        assert (math.isnan(t0) and math.isnan(sol.t0_separation)) or \
            t0 == pytest.approx(sol.t0_separation, rel=1e-12)


def test_sweep_api_in_process_matches_elastic_solve():
    # M = 3 elastic plate: the peak stress and its position come from the modal solution
    rows = batch.run_sweep({'solver.modes': 3, 'solver.t_end': 0.05},
                           {'impact.horizontal_speed': [20.0, 25.0]}, jobs=1)
    assert len(rows) == 2
    for row in rows:
        values = parameters.resolve({'solver.modes': 3, 'solver.t_end': 0.05,
                                     'impact.horizontal_speed': row['horizontal_speed_m_per_s']})
        sol = solve(ImpactProblem.from_parameters(values), SolverSettings.from_parameters(values))
        stress, t_stress = sol.peak('sigma_max')
        assert stress > 1e6 and row['peak_stress_Pa'] == stress   # same process: identical
        assert row['peak_stress_time_s'] == t_stress * sol.time_scale
        i = int(sol.sigma_max.argmax())
        assert row['peak_stress_s'] == sol.sigma_max_position[i]
        assert row['peak_stress_position_m'] == sol.sigma_max_position[i] * 2.5


def test_other_varied_parameter_gets_its_column():
    rows = batch.run_sweep({'solver.modes': 2, 'solver.t_end': 0.02},
                           {'plate.thickness': [0.04, 0.05]})
    assert [row['plate.thickness'] for row in rows] == [0.04, 0.05]
    assert 'impact.angle_deg' not in rows[0] and rows[0]['angle_deg'] == 8.0


def test_axis_parsing_and_errors():
    assert batch.parse_axis('x', '5:10:6') == [5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
    assert batch.parse_axis('x', '20,25') == [20.0, 25.0]
    assert batch.parse_axis('x', '3') == [3.0]
    for bad in ('5:10', '5:10:0', 'a,b', ''):
        with pytest.raises(batch.SweepError, match='x = .*START:STOP:COUNT'):
            batch.parse_axis('x', bad)


def test_sweep_bad_point_fails_before_solving():
    # 25 deg is outside impact.angle_deg's range: the whole sweep is refused with its name
    with pytest.raises(batch.SweepError, match=r'impact\.angle_deg = 25.*impact\.angle_deg'):
        batch.run_sweep({'solver.modes': 2}, {'impact.angle_deg': [8.0, 25.0]})
    done = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'sweep', '--vary',
                           'plate.nonsense=1,2'], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and 'plate.nonsense' in done.stderr


def test_csv_cells_are_plain_numbers_for_numpy_floats():
    # numpy 2 writes repr(np.float64(x)) as 'np.float64(x)': every float cell must parse back
    stream = io.StringIO()
    batch.write_csv([{'angle_deg': np.float64(8.0), **{name: np.float64(0.25)
                                                       for name in batch.COLUMNS}}], stream)
    rows = list(csv.DictReader(io.StringIO(stream.getvalue())))
    assert rows and all(float(value) in (0.25, 8.0) for value in rows[0].values())
