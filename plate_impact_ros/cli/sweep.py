"""``plate-impact sweep``: a grid of impacts across processes, one CSV row of peak loads each.

``sweep [--config FILE.yaml] [--set NAME=VALUE ...] [--angle-deg SPEC]
[--horizontal-speed SPEC] [--vertical-speed SPEC] [--vary NAME=SPEC ...] [--jobs N]
[--output FILE.csv] [--no-progress]``. ``SPEC`` is ``START:STOP:COUNT`` or ``V1,V2,...``; the
grid is the product of all axes. A progress bar goes to stderr; the CSV (columns of
``plate_impact_ros.batch``) to ``--output`` or stdout. Bad input exits with status 2 and one
line naming the option or parameter and its range, before anything is solved.
"""

import os
import sys

from plate_impact_ros import parameters

AXIS_OPTIONS = (
    ('angle_deg', 'impact.angle_deg', 'angle of attack [deg]'),
    ('horizontal_speed', 'impact.horizontal_speed', 'horizontal speed U [m/s]'),
    ('vertical_speed', 'impact.vertical_speed', 'vertical speed V [m/s]'),
)


def register(subparsers):
    """Add the ``sweep`` subcommand."""
    sweep = subparsers.add_parser(
        'sweep', help='solve a grid of impacts in parallel and write peak loads as CSV')
    sweep.add_argument('--config', metavar='FILE.yaml',
                       help='ROS 2 parameters file (config/steel_plate.yaml format)')
    sweep.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                       help='override one parameter for every impact (repeatable)')
    for dest, name, text in AXIS_OPTIONS:
        sweep.add_argument(f'--{dest.replace("_", "-")}', dest=dest, metavar='SPEC',
                           help=f'{text} ({name}): START:STOP:COUNT or V1,V2,...')
    sweep.add_argument('--vary', metavar='NAME=SPEC', action='append', default=[],
                       help='vary any parameter, e.g. plate.thickness=0.03:0.06:4 (repeatable)')
    sweep.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                       help='worker processes (default: the number of cores)')
    sweep.add_argument('--output', metavar='FILE.csv', help='write the CSV here, not stdout')
    sweep.add_argument('--no-progress', action='store_true', help='no progress bar on stderr')
    sweep.set_defaults(func=run_sweep)


def _fail(text):
    print(f'plate-impact: error: {text}', file=sys.stderr)
    return 2


def build_axes(args):
    """Return ``{parameter name: values}`` from the axis options and ``--vary``."""
    from plate_impact_ros import batch      # the solver (and numba) only for this command
    axes = {}
    for dest, name, _text in AXIS_OPTIONS:
        spec = getattr(args, dest)
        if spec is not None:
            axes[name] = batch.parse_axis(f'--{dest.replace("_", "-")}', spec)
    for item in args.vary:
        name, sep, spec = item.partition('=')
        name = name.strip()
        if not sep or not name:
            raise batch.SweepError(f'--vary expects NAME=SPEC, got {item!r}')
        if name not in parameters.IMPACT_PARAMETERS:
            raise batch.SweepError(f'--vary: unknown parameter {name!r}')
        if name in axes:
            raise batch.SweepError(f'--vary: {name} is already an axis')
        axes[name] = batch.parse_axis(name, spec)
    return axes


def run_sweep(args):
    """Run the sweep; write the CSV; return the exit code (1 if any impact failed)."""
    from plate_impact_ros import batch
    try:
        base = parameters.command_line_overrides(args.config, args.set)
        parameters.resolve(base)
        axes = build_axes(args)
        progress = None if args.no_progress else batch.ProgressBar()
        rows = batch.run_sweep(base, axes, jobs=args.jobs, progress=progress)
    except (OSError, ValueError) as error:   # SweepError, ParameterError, SolverInputError
        return _fail(str(error))
    if args.output:
        with open(args.output, 'w', encoding='utf-8', newline='') as stream:
            batch.write_csv(rows, stream)
    else:
        batch.write_csv(rows, sys.stdout)
    failed = sum(row['stop_reason'] == 'numerical_failure' for row in rows)
    if failed:
        print(f'plate-impact sweep: {failed} of {len(rows)} impacts ended in numerical_failure',
              file=sys.stderr)
    return 1 if failed else 0
