"""Code style as a test: flake8 (pycodestyle, pyflakes) with pydocstyle docstrings."""

from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.linter
def test_flake8_and_docstrings():
    result = subprocess.run(
        [sys.executable, '-m', 'flake8'],  # the whole tree; exclusions in setup.cfg
        cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, 'flake8 found problems:\n' + result.stdout + result.stderr


@pytest.mark.linter
def test_solver_has_no_ros_import():
    offenders = []
    for path in (ROOT / 'plate_impact_ros' / 'solver').rglob('*.py'):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            stripped = line.strip()
            code = stripped.split('#')[0]
            if code.startswith(('import', 'from')) and (
                    'rclpy' in code or 'rosidl' in code or '_msgs' in code):
                offenders.append(f'{path.relative_to(ROOT)}:{number}: {stripped}')
    assert not offenders, 'the solver must stay free of ROS imports:\n' + '\n'.join(offenders)
