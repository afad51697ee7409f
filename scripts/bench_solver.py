"""Wall time of the solver on the paper's steel plate, M = 2 and M = 10, both models.

Usage: ``python scripts/bench_solver.py [--repeat N]``. Prints one line per case.
"""

import argparse
import time

from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings


def main():
    """Run the benchmark cases and print their wall times."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--repeat', type=int, default=1)
    args = parser.parse_args()
    problem = ImpactProblem()
    for ventilation in (False, True):
        for modes in (2, 10):
            settings = SolverSettings(modes=modes, ventilation=ventilation)
            best = float('inf')
            for _ in range(args.repeat):
                start = time.perf_counter()
                solution = solve(problem, settings)
                best = min(best, time.perf_counter() - start)
            print(f'M={modes:2d} ventilation={str(ventilation):5s} wall {best * 1e3:8.1f} ms  '
                  f'steps {solution.steps:5d}  stop {solution.stop_reason} at '
                  f't={solution.stop_time:.4f}  peak F {solution.force_per_span.max() / 1e3:.1f}'
                  f' kN/m  peak sigma {solution.sigma_max.max() / 1e6:.1f} MPa')


if __name__ == '__main__':
    main()
