"""``python -m plate_impact_ros`` is the ``plate-impact`` command."""

import sys

from plate_impact_ros.cli import main

sys.exit(main())
