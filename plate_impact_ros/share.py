"""Locate share directories (this package's config and bags, message definitions).

Inside a sourced ROS 2 workspace the ament index (``AMENT_PREFIX_PATH``) answers. On a
machine that has ROS only from PyPI wheels that variable is unset, and the wheels put every
package's share files under ``<sys.prefix>/share/<package>``; this package's own files are
also found in its source checkout (editable install). The search order is:

1. the ament index, when ``AMENT_PREFIX_PATH`` is set and knows the package;
2. ``<sys.prefix>/share/<package>`` (PyPI wheels, ``pip install``);
3. for this package only, the source tree that holds ``package.xml``.
"""

import os
from pathlib import Path
import sys

PACKAGE_NAME = 'plate_impact_ros'
SOURCE_ROOT = Path(__file__).resolve().parent.parent


class ShareNotFoundError(LookupError):
    """No share directory for a package was found anywhere this module looks."""


def _ament_share(package):
    if not os.environ.get('AMENT_PREFIX_PATH'):
        return None
    try:
        from ament_index_python.packages import get_package_share_directory
        from ament_index_python.packages import PackageNotFoundError
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        return None


def candidate_share_dirs(package):
    """Return the directories searched for ``package``'s share files, in order."""
    found = []
    ament = _ament_share(package)
    if ament is not None:
        found.append(ament)
    for prefix in dict.fromkeys([sys.prefix, sys.base_prefix]):
        found.append(Path(prefix) / 'share' / package)
    if package == PACKAGE_NAME and (SOURCE_ROOT / 'package.xml').is_file():
        found.append(SOURCE_ROOT)
    return found


def share_dir(package, needed=None):
    """Return the share directory of ``package``.

    Parameters
    ----------
    package : str
        ROS package name, e.g. ``'geometry_msgs'``.
    needed : str, optional
        A relative path that must exist in the directory (``'msg/Wrench.msg'``,
        ``'config/steel_plate.yaml'``); directories without it are skipped.

    Raises
    ------
    ShareNotFoundError
        With the list of places looked at.
    """
    tried = candidate_share_dirs(package)
    for directory in tried:
        target = directory / needed if needed else directory
        if target.exists():
            return directory
    where = ', '.join(str(d) for d in tried) or '(nowhere)'
    what = f'{package}/{needed}' if needed else package
    raise ShareNotFoundError(f'share files of {what} not found; looked in {where}')


def package_file(relative):
    """Path of a file shipped in this package's share directory (``config/…``, ``bags/…``)."""
    return share_dir(PACKAGE_NAME, relative) / relative
