"""Share files are found without AMENT_PREFIX_PATH (PyPI wheels) and with the source tree."""

import os

from plate_impact_ros import share


def test_message_definitions_found_without_ament_prefix(monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    directory = share.share_dir('geometry_msgs', 'msg/WrenchStamped.msg')
    assert (directory / 'msg' / 'WrenchStamped.json').is_file()


def test_own_config_found():
    path = share.package_file('config/steel_plate.yaml')
    assert path.is_file()
    assert 'ros__parameters' in path.read_text()


def test_missing_share_names_the_places(monkeypatch):
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.devnull)
    try:
        share.share_dir('no_such_package_xyz', 'msg/X.msg')
    except share.ShareNotFoundError as error:
        assert 'no_such_package_xyz/msg/X.msg' in str(error)
    else:
        raise AssertionError('a missing package must raise ShareNotFoundError')
