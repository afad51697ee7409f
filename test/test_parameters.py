"""The parameter table: defaults, ranges, ROS parameters-file reading, --set parsing."""

import subprocess
import sys
import time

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


def test_the_dataclasses_defaults_are_the_parameters_defaults():
    # ImpactProblem and SolverSettings repeat the table's defaults as their field defaults:
    # a run without parameters and a node with none set solve the same impact
    from plate_impact_ros.solver.nondim import (ImpactProblem, PROBLEM_NAMES, SETTINGS_NAMES,
                                                SolverSettings)
    for instance, names in ((ImpactProblem(), PROBLEM_NAMES), (SolverSettings(), SETTINGS_NAMES)):
        for field, name in names.items():
            if name in P.IMPACT_PARAMETERS:
                assert getattr(instance, field) == P.IMPACT_PARAMETERS[name].default, name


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


# -- malformed parameters files: one line naming the file (and the line), quickly ------------

BOMB = '\n'.join(['a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]'] + [
    f'{chr(97 + i)}: &{chr(97 + i)} [' + ', '.join([f'*{chr(96 + i)}'] * 9) + ']'
    for i in range(1, 9)]) + '\n'   # ~600 bytes; 9**9 = 387 million strings if expanded


@pytest.mark.parametrize('name, text, cause', [
    ('syntax.yaml', '/**:\n  ros__parameters:\n    plate: {length: [1, 2\n',
     r'syntax\.yaml:4:1: expected .*flow sequence'),
    ('list.yaml', '/**:\n  ros__parameters:\n    - 1\n    - 2\n',
     r"list\.yaml: ros__parameters of section '/\*\*' is a list, not a map"),
    ('python.yaml', '/**:\n  ros__parameters:\n    x: !!python/object/apply:os.system [ls]\n',
     r'python\.yaml:3:8: could not determine a constructor .*python/object/apply'),
    ('bomb.yaml', BOMB, r'bomb\.yaml:2:\d+: YAML alias \*a is not allowed'),
    ('empty.yaml', '', r'empty\.yaml is empty: it sets no parameters'),
    ('comments.yaml', '# nothing here\n', r'comments\.yaml is empty'),
    ('binary.yaml', b'\x89PNG\r\n\x1a\n\x00\xff', r'binary\.yaml: not UTF-8 text'),
    ('scalar.yaml', '42\n', r'scalar\.yaml: not a ROS 2 parameters file .*int'),
    ('big.yaml', '/**:\n  ros__parameters:\n    x: "' + 'a' * 300_000 + '"\n',
     r'big\.yaml: larger than the 262144 bytes accepted'),
])
def test_malformed_parameters_file_is_one_line_naming_file(tmp_path, name, text, cause):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    started = time.monotonic()
    with pytest.raises(P.ParameterError, match=cause) as error:
        P.read_parameters_file(path)
    assert time.monotonic() - started < 2.0      # the alias bomb took 26 s and 900 MB
    message = str(error.value)
    assert '\n' not in message and str(tmp_path) in message


def test_missing_parameters_file_and_cli_exit(tmp_path):
    with pytest.raises(P.ParameterError, match='cannot read parameters file .*nope.yaml'):
        P.read_parameters_file(tmp_path / 'nope.yaml')
    bad = tmp_path / 'list.yaml'
    bad.write_text('/**:\n  ros__parameters: [1, 2]\n')
    result = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'solve', '--config',
                             str(bad)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert 'Traceback' not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and 'is a list' in lines[0]
