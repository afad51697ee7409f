"""The parameter table: defaults, ranges, ROS parameters-file reading, --set parsing."""

import pytest

from plate_impact_ros import parameters as P
from plate_impact_ros.share import package_file


def test_steel_plate_file_matches_paper_case():
    values = P.resolve(P.read_parameters_file(package_file('config/steel_plate.yaml')))
    assert values['plate.length'] == 2.5
    assert values['plate.flexural_rigidity'] == 2.3e6
    assert values['impact.angle_deg'] == 8.0
    assert values['solver.modes'] == 10
    assert values['solver.ventilation'] is True


@pytest.mark.parametrize('name, value', [
    ('plate.length', '-1'), ('plate.thickness', '0'), ('impact.vertical_speed', '0'),
    ('solver.modes', '1'), ('impact.angle_deg', '45'), ('water.density', 'nan'),
])
def test_out_of_range_names_parameter_and_range(name, value):
    with pytest.raises(P.ParameterError) as error:
        P.resolve({name: value})
    assert name in str(error.value) and ('range' in str(error.value)
                                         or 'finite' in str(error.value))


def test_unknown_and_malformed():
    with pytest.raises(P.ParameterError, match='unknown parameter'):
        P.resolve({'plate.lenght': '2'})
    with pytest.raises(P.ParameterError, match='NAME=VALUE'):
        P.parse_assignments(['plate.length'])
    with pytest.raises(P.ParameterError, match='integer'):
        P.resolve({'solver.modes': '2.5'})
    assert P.resolve(P.parse_assignments(['solver.ventilation=false']))[
        'solver.ventilation'] is False


def test_command_line_overrides_set_wins_over_config():
    values = P.command_line_overrides(package_file('config/steel_plate.yaml'),
                                      ['solver.modes=3', 'impact.angle_deg=5.5'])
    assert values['solver.modes'] == '3' and values['impact.angle_deg'] == '5.5'
    assert values['plate.length'] == 2.5
    assert P.command_line_overrides(None, []) == {}
