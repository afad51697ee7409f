"""``plate-impact replay`` and ``plate-impact bag info|reindex|export``: bags on the command line.

* ``replay NAME [--rate R] [--loop] [--topics T ...] [--start-offset SEC] [--clock [HZ]]``:
  publish a bag with its recorded timing and QoS (the ``replay`` node, ``ros2 bag play``);
* ``bag info NAME``: what ``ros2 bag info NAME`` prints;
* ``bag reindex NAME``: recover a bag whose recorder was killed and write ``metadata.yaml``
  (``ros2 bag reindex``);
* ``bag export NAME --csv DIR``: one CSV file per topic.

Errors (missing, foreign or corrupted bag) are printed as one sentence; exit code 1.
"""

import sys

from plate_impact_ros.io.bag_reader import BagFormatError
from plate_impact_ros.io.metadata import MetadataError


def _fail(action, name, error):
    print(f'error: cannot {action} {name}: {error}', file=sys.stderr)
    return 1


def _replay(args):
    from plate_impact_ros.replay_node import run  # imports rclpy only when needed
    return run(args)


def _info(args):
    from plate_impact_ros.io.info import bag_info
    try:
        print(bag_info(args.bag))
    except (FileNotFoundError, BagFormatError, MetadataError) as error:
        return _fail('read', args.bag, error)
    return 0


def _reindex(args):
    from plate_impact_ros.io.reindex import reindex
    try:
        result = reindex(args.bag)
    except (OSError, BagFormatError, MetadataError) as error:
        return _fail('reindex', args.bag, error)
    for name, count in result.recovered.items():
        print(f'{name}: {count} messages')
    for original in result.kept_originals:
        print(f'damaged original kept as {original}')
    print(f'wrote {args.bag}/metadata.yaml ({result.metadata.message_count} messages)')
    return 0


def _export(args):
    from plate_impact_ros.io.export import export_csv, ExportError
    try:
        written = export_csv(args.bag, args.csv, topics=args.topics)
    except (OSError, BagFormatError, MetadataError, ExportError) as error:
        return _fail('export', args.bag, error)
    for topic, (path, rows) in written.items():
        print(f'{topic}: {rows} rows -> {path}')
    return 0


def register(subparsers):
    """Add ``replay`` and ``bag`` (with ``info``, ``reindex``, ``export``)."""
    from plate_impact_ros.replay_node import add_arguments
    replay = subparsers.add_parser(
        'replay', help='play a bag into the ROS graph (ros2 bag play)',
        description='Publish a bag with its recorded relative timing and QoS.')
    add_arguments(replay)
    replay.set_defaults(func=_replay)

    bag = subparsers.add_parser('bag', help='inspect, recover and export bags')
    commands = bag.add_subparsers(dest='bag_command', metavar='COMMAND', required=True)
    info = commands.add_parser('info', help='what ros2 bag info prints')
    info.add_argument('bag', metavar='NAME', help='bag directory or .mcap file')
    info.set_defaults(func=_info)
    reindex = commands.add_parser(
        'reindex', help='recover a killed recording, write metadata.yaml (ros2 bag reindex)')
    reindex.add_argument('bag', metavar='NAME', help='bag directory')
    reindex.set_defaults(func=_reindex)
    export = commands.add_parser('export', help='one CSV file per topic')
    export.add_argument('bag', metavar='NAME', help='bag directory or .mcap file')
    export.add_argument('--csv', required=True, metavar='DIR', help='output directory')
    export.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    export.set_defaults(func=_export)
