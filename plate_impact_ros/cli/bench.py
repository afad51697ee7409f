"""``plate-impact bench``: the solver benchmark of ``plate_impact_ros.perf.bench``.

``bench [--quick] [--repeat N] [--reference-factor F] [--sweep-modes M] [--jobs N]
[--profile]`` prints Markdown tables: the fixed cases (wall time, steps, time per step,
real-time factor), their accuracy against a high-resolution run, a sweep of impacts, and the
growth of the cost with M, with the quadrature points and with the length of the impact.
``--profile`` instead prints the cProfile table of one M = 10 ventilated run; ``--sweep``
the sweep's impacts per second on a local Dask cluster of 1 to ``--jobs`` (at least 2)
workers against this process and a process pool, and the overhead per impact
(``plate_impact_ros.perf.sweep_bench``); ``--startup`` the import and the first solve of new
processes against a warm solve (``plate_impact_ros.perf.startup``, ``--repeat`` processes);
``--bound`` the paper's case at the default and longer steps with the events located as the
solver does and only to half the step (``plate_impact_ros.perf.speed_bound``).

``--convergence`` instead prints the convergence in the time step of one case
(``plate_impact_ros.perf.convergence``): ``--levels`` runs at the step halved each time from
the default, each quantity's relative error against the Richardson reference, the observed
orders and the reference with its uncertainty; the case by ``--modes`` and
``--no-ventilation``, the method by ``--set solver.NAME=VALUE`` (repeatable), its formal order
by ``--order``. ``--grid`` prints the 12-impact grid of ``docs/validation.md`` with the same
``--set`` overrides (``plate_impact_ros.perf.impact_grid``): which cases are resolved; with
``--ladder n`` also each case at 1/2 ... 1/2^n of its step: whether its regime sequence has
settled and whether the nominal run ends as the finest; with ``--perturb n`` also the grid
run ``n`` times with its inputs changed in their last bits: how often each case is resolved.
"""

import sys


def register(subparsers):
    """Add the ``bench`` subcommand."""
    bench = subparsers.add_parser('bench', help='benchmark the solver (wall time, accuracy)')
    bench.add_argument('--quick', action='store_true',
                       help='short runs: a smoke test in a few seconds')
    bench.add_argument('--repeat', type=int, default=None,
                       help='runs per fixed case, the median is printed (default 5, quick 3)')
    bench.add_argument('--reference-factor', type=float, default=2.0,
                       help='refinement of the reference runs (<= 1: no reference; default 2)')
    bench.add_argument('--sweep-modes', type=int, default=3,
                       help='modes of the 100 sweep impacts (default 3)')
    bench.add_argument('--jobs', type=int, default=1,
                       help='worker processes for the sweep (default 1: one core)')
    bench.add_argument('--profile', action='store_true',
                       help='print the cProfile table of one M = 10 ventilated run instead')
    bench.add_argument('--sim', action='store_true',
                       help='instead: the load stream\'s lead over the sim clock of a stand-in '
                            'simulator (1 kHz clock, 100 Hz odometry, a slam every 0.5 s) at '
                            '1x and 4x real time')
    bench.add_argument('--sweep', action='store_true',
                       help='instead: impacts/s of a 100-impact sweep (--sweep-modes) on Dask '
                            'with 1 to --jobs (at least 2) workers, against this process and a '
                            'process pool; the overhead per impact')
    bench.add_argument('--bound', action='store_true',
                       help='instead: the paper\'s case at the default and longer steps, its '
                            'events located as the solver does and only to half the step '
                            '(docs/performance.md, "What the factor of ten needs")')
    bench.add_argument('--startup', action='store_true',
                       help='instead: the import and the first solve in new processes against '
                            'a warm solve (--repeat processes, default 7)')
    bench.add_argument('--duration', type=float, default=5.0,
                       help='--sim: simulated seconds of each run (default 5)')
    bench.add_argument('--convergence', action='store_true',
                       help='instead: convergence in the time step of one case (--modes, '
                            '--no-ventilation, --levels, --set, --order)')
    bench.add_argument('--grid', action='store_true',
                       help='instead: the 12-impact grid of docs/validation.md with --set '
                            'overrides, each case resolved or not')
    bench.add_argument('--ladder', type=int, default=0,
                       help='--grid: also each case at 1/2 ... 1/2^LADDER of its step, '
                            'whether its regime sequence settled (default 0: the half step '
                            'only; at most 6)')
    bench.add_argument('--perturb', type=int, default=0,
                       help='--grid: also the grid with its vertical speeds scaled by 1 + r, '
                            'r = +-1e-15 ... +-1e-10, PERTURB times (at most 16): how the '
                            'verdicts spread under round-off (default 0)')
    bench.add_argument('--levels', type=int, default=6,
                       help='--convergence: runs, the step halved each time from the default '
                            '(default 6, at least 3)')
    bench.add_argument('--modes', type=int, default=10,
                       help='--convergence: modes M of the case (default 10)')
    bench.add_argument('--no-ventilation', action='store_true',
                       help='--convergence: the non-ventilated case (d1 = t)')
    bench.add_argument('--order', type=float, default=None,
                       help='--convergence: order of the method for the Richardson '
                            "extrapolation (default: the integrator's, 3 for etd4, its "
                            'global order uniform in the step)')
    bench.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                       help='--convergence, --grid: a solver setting (repeatable), e.g. '
                            '--set solver.chebyshev_nodes=64')
    bench.set_defaults(func=run_bench)


def _overrides(assignments):
    """Parse ``--set`` into typed solver overrides (known parameters by their spec)."""
    from plate_impact_ros import parameters
    out = {}
    for name, text in parameters.parse_assignments(assignments).items():
        spec = parameters.IMPACT_PARAMETERS.get(name)
        if spec is not None:
            out[name] = spec.coerce(text)
            continue
        value = text
        for kind in (int, float):
            try:
                value = kind(text)
                break
            except ValueError:
                continue
        if text.lower() in ('true', 'false'):
            value = text.lower() == 'true'
        out[name] = value
    return out


def run_convergence(args):
    """Print the convergence tables of one case; return the exit code."""
    from plate_impact_ros.perf import convergence
    order_ok = args.order is None or args.order > 0.0
    if args.levels < 3 or not 2 <= args.modes <= 40 or not order_ok:
        print('plate-impact: error: --levels must be >= 3, --modes in [2, 40], --order > 0',
              file=sys.stderr)
        return 2
    try:
        overrides = dict(_overrides(args.set), modes=args.modes,
                         ventilation=not args.no_ventilation)
        from plate_impact_ros.solver import SolverSettings
        settings = SolverSettings(**convergence.normalise_overrides(overrides))  # names, values
    except ValueError as error:
        print(f'plate-impact: error: {error}', file=sys.stderr)
        return 2
    order = convergence.ORDERS[settings.integrator] if args.order is None else args.order

    from plate_impact_ros.solver import kernel
    kernel.warm_up()   # the compilation or cache load is not in the first run's wall time

    def progress(run):
        print(f'level {run.level}: dt = {run.step:.4e}, {run.steps} steps, '
              f'{run.wall:.2f} s', file=sys.stderr, flush=True)
    result = convergence.run_convergence(overrides=overrides, levels=args.levels,
                                         order=order, progress=progress)
    case = (f'M = {args.modes}, ' + ('non-ventilated' if args.no_ventilation else 'ventilated')
            + ''.join(f', {item}' for item in args.set) + f', order {order:g}')
    print(f'## Convergence in the time step: {case}\n')
    print(convergence.runs_table(result) + '\n')
    print(convergence.reference_table(result))
    return 0


def run_grid(args):
    """Print the 12-impact grid with the ``--set`` overrides; return the exit code."""
    from plate_impact_ros.perf import impact_grid
    try:
        overrides = _overrides(args.set)
        impact_grid.normalise_overrides(overrides)
    except ValueError as error:
        print(f'plate-impact: error: {error}', file=sys.stderr)
        return 2
    if not 0 <= args.ladder <= 6:
        print('plate-impact: error: --ladder must be in [0, 6]', file=sys.stderr)
        return 2
    if not 0 <= args.perturb <= len(impact_grid.PERTURBATIONS):
        print(f'plate-impact: error: --perturb must be in [0, '
              f'{len(impact_grid.PERTURBATIONS)}]', file=sys.stderr)
        return 2
    cases = impact_grid.run_grid(overrides, ladder=args.ladder, progress=lambda c: print(
        f'{c.angle_deg:g} deg, {c.horizontal_speed:g}, {c.vertical_speed:g} m/s: '
        f'{"resolved" if c.resolved else "not resolved"}', file=sys.stderr, flush=True))
    print('## The 12-impact grid (M = 10 ventilated' + ''.join(
        f', {item}' for item in args.set) + ')\n')
    print(impact_grid.grid_table(cases))
    if args.perturb:
        result = impact_grid.run_perturbed(
            overrides, args.perturb, base=cases, progress=lambda r, run: print(
                f'r = {r:g}: resolved {sum(c.resolved for c in run)} of {len(run)}',
                file=sys.stderr, flush=True))
        print('\n## The grid with perturbed inputs\n')
        print(impact_grid.perturbed_table(result))
    return 0


def run_bench(args):
    """Run the benchmark (or the profile); return the exit code."""
    if args.repeat is not None and args.repeat < 1:
        print('plate-impact: error: --repeat must be >= 1', file=sys.stderr)
        return 2
    if args.jobs < 1 or not 2 <= args.sweep_modes <= 40:
        print('plate-impact: error: --jobs must be >= 1 and --sweep-modes in [2, 40]',
              file=sys.stderr)
        return 2
    if args.convergence:
        return run_convergence(args)
    if args.grid:
        return run_grid(args)
    if args.set:                 # the other tables run fixed cases: a setting would be lost
        print('plate-impact: error: --set applies to --convergence and --grid only (the '
              'other tables time fixed cases)', file=sys.stderr)
        return 2
    if args.sim:
        from plate_impact_ros.perf.sim_lead import run_sim_bench
        run_sim_bench(args.duration)
        return 0
    if args.bound:
        from plate_impact_ros.perf.speed_bound import run_bound_bench
        run_bound_bench(quick=args.quick, repeat=args.repeat,
                        out=lambda text: print(text, flush=True))
        return 0
    if args.startup:
        from plate_impact_ros.perf.startup import run_startup_bench
        run_startup_bench(runs=args.repeat or (3 if args.quick else 7),
                          out=lambda text: print(text, flush=True))
        return 0
    if args.sweep:
        from plate_impact_ros.perf.sweep_bench import run_sweep_bench
        run_sweep_bench(args.quick, args.sweep_modes, max(2, args.jobs),
                        out=lambda text: print(text, flush=True))
        return 0
    if args.profile:
        from plate_impact_ros.perf.profile import profile_solve
        values = {'solver.t_end': 0.1} if args.quick else {}
        solution, text = profile_solve(values)
        print(f'{solution.summary()}; {solution.steps} steps, {solution.evaluations} '
              f'evaluations')
        print(text)
        return 0
    from plate_impact_ros.perf.bench import run_bench as bench
    bench(quick=args.quick, repeat=args.repeat, reference_factor=args.reference_factor,
          sweep_modes=args.sweep_modes, jobs=args.jobs, out=lambda text: print(text, flush=True))
    return 0
