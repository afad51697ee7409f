"""The package builds as an ordinary ament_python package, and package.xml tells the truth."""

import ast
import os
from pathlib import Path
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parent.parent
# Python modules that come from the ROS message/client packages, by their rosdep key.
ROS_MODULE_KEYS = {'rclpy': 'rclpy', 'ament_index_python': 'ament_index_python',
                   'rosgraph_msgs': 'rosgraph_msgs', 'rcl_interfaces': 'rcl_interfaces',
                   'builtin_interfaces': 'builtin_interfaces'}
PYTHON_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'mcap': 'python3-mcap-pip', 'zstandard': 'python3-zstandard',
               'matplotlib': 'python3-matplotlib', 'numba': 'python3-numba',
               'llvmlite': 'python3-numba'}          # numba's compiler, installed with it
#: imported but without a rosdep key: package.xml says so and how to install them
WITHOUT_KEY = ('distributed', 'pyarrow')


def _package_xml():
    return ET.parse(ROOT / 'package.xml').getroot()


def _imported_top_modules():
    modules = set()
    for path in (ROOT / 'plate_impact_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                modules.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                modules.add(node.module.split('.')[0])
    return modules


def test_package_xml_is_format_3_and_declares_every_ros_import():
    root = _package_xml()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'plate_impact_ros'
    assert root.find('export/build_type').text == 'ament_python'
    declared = {e.text for e in root if e.tag in ('depend', 'exec_depend')}
    tests = {e.text for e in root if e.tag == 'test_depend'}
    assert 'python3-pytest' in tests
    missing = []
    text = (ROOT / 'package.xml').read_text()
    for module in sorted(_imported_top_modules()):
        if module in sys.stdlib_module_names or module == 'plate_impact_ros':
            continue
        key = (ROS_MODULE_KEYS.get(module) or PYTHON_KEYS.get(module)
               or (module if module.endswith(('_msgs', '_srvs')) else None))
        if module in WITHOUT_KEY:
            assert module in text, f'{module}: package.xml does not say how to install it'
        elif key is None:            # a new third-party import: map it, or declare why not
            missing.append(f'{module} (no rosdep key known to this test)')
        elif key not in declared:
            missing.append(f'{module} (rosdep key {key})')
    assert not missing, 'imported but not declared in package.xml: ' + ', '.join(missing)


def test_package_xml_version_matches_setup_and_module():
    from plate_impact_ros import __version__
    assert _package_xml().findtext('version') == __version__
    assert f"version='{__version__}'" in (ROOT / 'setup.py').read_text()


COLCON = Path(sys.executable).parent / 'colcon'
needs_colcon = pytest.mark.skipif(shutil.which('colcon', path=str(COLCON.parent)) is None,
                                  reason='colcon is not installed in this environment')
KERNEL = Path('plate_impact_ros') / 'solver' / 'kernel'
#: what the installed copy prints after its first solve: its kernel, how many compiled
FIRST_SOLVE = ('from plate_impact_ros.solver import ImpactProblem, kernel, solve, '
               'SolverSettings; solution = solve(ImpactProblem(), SolverSettings()); '
               'print(kernel.__file__, kernel.compiled_in_process(), solution.stop_reason)')


def _workspace(tmp_path, warm_cache):
    """Return a workspace of the tracked files in ``src``, with the kernels' cache if warm."""
    tracked = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    source = tmp_path / 'src' / 'plate_impact_ros'
    for relative in tracked:
        target = source / relative
        if (ROOT / relative).is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / relative, target)
    if warm_cache:        # a source tree whose kernels have run (the test session's warm-up)
        (source / KERNEL / '__pycache__').mkdir()
        for entry in (ROOT / KERNEL / '__pycache__').glob('*.nb[ic]'):
            shutil.copy2(entry, source / KERNEL / '__pycache__' / entry.name)
    return tmp_path


def _colcon_build(workspace, *options, **env):
    build = subprocess.run(
        [str(COLCON), 'build', '--packages-select', 'plate_impact_ros', '--event-handlers',
         'console_direct+', *options], cwd=workspace, capture_output=True, text=True,
        timeout=900, env=dict(os.environ, **env))
    assert build.returncode == 0, build.stdout + build.stderr
    return build.stdout + build.stderr


def _first_solve(workspace):
    """Return ``(kernel file, kernels compiled, stop reason)`` of the installed copy's solve."""
    run = subprocess.run(['bash', '-c', f'. install/setup.sh && cd / && {sys.executable} -c '
                          f'"{FIRST_SOLVE}"'], cwd=workspace, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    kernel_file, compiled, stop = run.stdout.split()[-3:]
    return kernel_file, int(compiled), stop


@needs_colcon
def test_colcon_build_installs_share_files_and_executables(tmp_path):
    workspace = _workspace(tmp_path, warm_cache=True)
    # the kernels' compilation left to the first run, then the build that prepares them
    log = _colcon_build(workspace, PLATE_IMPACT_BUILD_KERNELS='0')
    assert 'the solver kernels compile at the first run' in log
    install = workspace / 'install' / 'plate_impact_ros'
    site = next(install.glob('lib/python3*/site-packages'))
    assert not list((site / KERNEL).glob('__pycache__/*.nbi'))
    share = install / 'share' / 'plate_impact_ros'
    assert (share / 'package.xml').is_file()
    assert (share / 'config' / 'steel_plate.yaml').is_file()
    assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'plate_impact_ros').is_file()
    for script in ('plate-impact', 'slamming_node', 'recorder', 'replay', 'demo', 'load_sum'):
        assert (install / 'lib' / 'plate_impact_ros' / script).is_file(), script
    # The installed command runs from the workspace overlay (what `ros2 run` executes).
    run = subprocess.run(
        ['bash', '-c', '. install/setup.sh && install/plate_impact_ros/lib/plate_impact_ros/'
         'plate-impact --version'], cwd=workspace, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and '0.1.0' in run.stdout, run.stdout + run.stderr
    # the default build: the source tree's cache of the same kernel sources is taken into
    # the install space, so that the installed copy's first solve compiles nothing (issue 21)
    log = _colcon_build(workspace)
    assert 'plate_impact_ros: solver kernels ready in' in log, log
    kernel_file, compiled, stop = _first_solve(workspace)
    assert kernel_file.startswith(str(site)), kernel_file
    assert compiled == 0
    assert stop == 'alpha_negative'


@needs_colcon
def test_colcon_symlink_install_prepares_the_kernels_beside_the_sources(tmp_path):
    # `--symlink-install` runs `setup.py develop`: the installed package is the source tree
    # (through the build space's links), whose kernels the build loads or compiles
    workspace = _workspace(tmp_path, warm_cache=True)
    log = _colcon_build(workspace, '--symlink-install')
    ready = [line for line in log.splitlines() if 'solver kernels ready in' in line]
    assert ready and '(0 compiled)' in ready[0], log
    kernel_file, compiled, stop = _first_solve(workspace)
    assert Path(kernel_file).resolve().is_relative_to(workspace / 'src'), kernel_file
    assert compiled == 0 and stop == 'alpha_negative'


@pytest.mark.slow
@needs_colcon
def test_colcon_build_compiles_the_kernels_of_a_fresh_source_tree(tmp_path):
    # no cache anywhere near the sources (a fresh clone): the build compiles the installed
    # copy's kernels (1.5-3 minutes on a 2-core machine), and its first solve compiles none
    workspace = _workspace(tmp_path, warm_cache=False)
    log = _colcon_build(workspace, NUMBA_CACHE_DIR='')
    ready = [line for line in log.splitlines() if 'solver kernels ready in' in line]
    assert ready and ' 0 compiled' not in ready[0], log
    kernel_file, compiled, stop = _first_solve(workspace)
    assert '/install/' in kernel_file and compiled == 0, (kernel_file, compiled)
    assert stop == 'alpha_negative'
