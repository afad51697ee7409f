import math
import re
import subprocess
import sys

from plate_impact_ros.perf import bench

CASES = ('rigid M=2 non-vent', 'rigid M=2 vent', 'elastic M=10 non-vent', 'elastic M=10 vent',
         'elastic M=10 non-vent, dt_max_te 0.0029',
         'elastic M=20 vent', 'elastic M=10 vent, frozen_mass_steps 5',
         'elastic M=20 vent, frozen_mass_steps 5', 'free ends M=10 prescribed',
         'clamped M=10 prescribed',
         'pinned M=10 prescribed', 'clamped M=10 carrier x100', 'hull panel M=10',
         'hull panel, its file')


def _tables(text):
    """Return {first cell: [cells]} of every Markdown table row of the output."""
    rows = {}
    for line in text.splitlines():
        if line.startswith('| ') and not line.startswith('|---'):
            cells = [cell.strip() for cell in line.strip('|').split('|')]
            rows.setdefault(cells[0], []).append(cells)
    return rows


def test_bench_quick_prints_every_case_with_finite_numbers():
    # the real command line, as `make bench` runs it (quick mode: a smoke test, no timing
    # assertions: the machine is shared)
    done = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'bench', '--quick'],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = _tables(done.stdout)
    for case in CASES:
        timing, accuracy = rows[case]         # one row in the fixed table, one in accuracy
        runs, wall, wall_min, cpu, steps, evaluations, nodes, per_step, per_eval = timing[1:10]
        physical, factor = timing[11], timing[12]
        assert int(runs) == 3 and int(steps) > 0 and int(evaluations) >= 2 * int(steps)
        assert int(nodes) > 0
        for value in (wall, wall_min, cpu, per_step, per_eval, physical, factor):
            assert math.isfinite(float(value)) and float(value) > 0.0
        assert float(wall_min) <= float(wall)
        # wall / steps is the printed time per step, within the rounding of the printed
        # figures (wall to 0.005 ms, time per step to 0.05 us)
        assert abs(float(wall) * 1e3 / int(steps) - float(per_step)) <= \
            0.005e3 / int(steps) + 0.05 + 1e-9
        # real-time factor = physical duration / wall time (wall rounded to 0.005 ms,
        # the factor printed to 4 digits)
        assert math.isclose(float(physical) / float(wall), float(factor),
                            rel_tol=0.005 / float(wall) + 1e-3)
        assert math.isfinite(float(accuracy[1])) and float(accuracy[1]) > 0.0
        # a reference run with twice the steps exists and agrees to better than 1 % on the
        # peak force (observed order 2: the x2 run differs by ~1e-4 at these steps)
        assert abs(float(accuracy[2])) < 1e-2
        assert re.match(r'x2 steps \(\d+\)', accuracy[7])
    sweep = [row for name, row in rows.items() if name.startswith('sweep')]
    assert len(sweep) == 1 and int(sweep[0][0][1]) == 4
    assert all(math.isfinite(float(v)) for v in sweep[0][0][3:8])
    for header in ('Cost against the number of modes', 'quadrature points',
                   'length of the impact'):
        assert header in done.stdout
    for m in ('2', '10', '20'):
        assert all(math.isfinite(float(v)) for v in rows[m][0][1:])
    # the fitted exponent is printed; its value is a timing (in --quick, single runs of
    # 3-7 ms at two lengths 1.4x apart, so a busy moment can even make it negative: CI saw
    # -0.43), not something this test may assert
    assert re.search(r'wall time ~ steps\^-?\d+\.\d\d over these runs', done.stdout)


def test_reference_settings_refine_step():
    fine = bench.reference_settings({'modes': 10}, 2.0)
    assert fine.steps_per_period == 80.0 and fine.dt_max == 4.4e-4 and fine.modes == 10


def test_bench_sweep_quick_prints_every_case():
    # the real command line (quick: 8 short impacts; a smoke test of the table, no timing)
    done = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'bench', '--sweep',
                           '--quick'], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = [line.split('|')[1:-1] for line in done.stdout.splitlines()
            if line.startswith('| ') and not line.startswith('| case')]
    names = [row[0].strip() for row in rows]
    assert names == ['serial (this process)', 'process pool, 1 workers',
                     'process pool, 2 workers', 'Dask local cluster, 1 workers',
                     'Dask local cluster, 2 workers',
                     'Dask local cluster, 2 workers, no grouping']
    assert all(float(row[4]) > 0.0 for row in rows)           # impacts/s


def test_bench_startup_prints_the_table_of_new_processes():
    # the real command line, one new process (no timing assertions: the machine is shared);
    # the process loads every kernel of a solve from the cache the session warmed: nothing
    # is compiled at run time
    done = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'bench', '--startup',
                           '--repeat', '1'], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = _tables(done.stdout)
    values = {}
    for name in ('import plate_impact_ros.solver', 'first solve', 'warm solve',
                 'first - warm', 'first - warm, CPU time', 'import + first - warm'):
        (row,) = rows[name]
        median, low, high = (float(cell) for cell in row[1:4])
        assert low == median == high                   # one run
        values[name] = median
    assert values['import plate_impact_ros.solver'] > 0.0 and values['warm solve'] > 0.0
    assert values['first solve'] > 0.0
    assert math.isclose(values['first - warm'], values['first solve'] - values['warm solve'],
                        abs_tol=2e-3)                 # the printed rounding
    assert 'kernels compiled in the runs: [0]' in done.stdout


def test_bench_bound_reports_the_solves_of_its_settings():
    # the real command line (quick: M = 3, one timed solve a row; no timing assertions):
    # each row's steps, evaluations, switches and stop are those of the solver at the row's
    # step and event resolution, so the table of docs/performance.md ("What the factor of
    # ten needs") is what the solver does
    from plate_impact_ros.perf import speed_bound
    from plate_impact_ros.solver import ImpactProblem, SolverSettings, solve
    done = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'bench', '--bound',
                           '--quick'], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = [[cell.strip() for cell in line.strip('|').split('|')]
            for line in done.stdout.splitlines()
            if line.startswith('| 3 |')]
    expected = [(label, values, refinement) for label, values in speed_bound.STEPS
                for refinement in speed_bound.REFINEMENTS]
    assert len(rows) == len(expected) == 8
    steps_of = {}
    for row, (label, values, refinement) in zip(rows, expected):
        assert row[1] == label and row[3] == f'h/{refinement}'
        sol = solve(ImpactProblem(), SolverSettings(modes=3, event_refinement=refinement,
                                                    **values))
        assert (int(row[4]), int(row[5]), int(row[6]), row[7]) == (
            sol.steps, sol.evaluations, len(sol.switches), sol.stop_reason)
        assert math.isclose(float(row[2]), sol.step_nominal, rel_tol=1e-4)   # 5 digits
        assert float(row[8]) > 0.0 and float(row[9]) > 0.0
        steps_of[label] = sol.step_nominal
    assert steps_of['dt_max 8.8e-4 (the default)'] == 8.8e-4
    assert math.isclose(steps_of['T_2/40'], 2.0 * steps_of['T_2/80'], rel_tol=1e-12)


def test_bench_refuses_a_setting_its_tables_would_not_use():
    # --set reaches --convergence and --grid; the fixed cases of the other tables would
    # drop it unseen
    run = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'bench', '--quick',
                          '--set', 'solver.modes=3'], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2
    assert '--set applies to --convergence and --grid only' in run.stderr
