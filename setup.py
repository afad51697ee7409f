"""ament_python build of plate_impact_ros (also a plain pip-installable package)."""

from glob import glob
import os
import shutil
import subprocess
import sys

from setuptools import find_packages, setup
from setuptools.command.develop import develop
from setuptools.command.install import install

package_name = 'plate_impact_ros'
HERE = os.path.dirname(os.path.abspath(__file__))
KERNEL = os.path.join('plate_impact_ros', 'solver', 'kernel')
#: '0' leaves the kernels' compilation to the first run instead of the install
BUILD_KERNELS = 'PLATE_IMPACT_BUILD_KERNELS'
#: run in the installed copy: its kernels compiled, or loaded, into numba's cache beside it
_WARM_UP = ('import sys; from plate_impact_ros.solver import kernel; '
            'sys.exit(f"imported {kernel.__file__}, not the installed copy") '
            'if not kernel.__file__.startswith(sys.argv[1]) else None; '
            'sys.exit("numba cannot be imported") if not kernel.AVAILABLE else None; '
            'seconds = kernel.warm_up(); '
            'print(f"plate_impact_ros: solver kernels ready in {seconds:.1f} s '
            '({kernel.compiled_in_process()} compiled) in {kernel.__file__}")')


def build_kernels(lib_dir):
    """Compile the solver's numba kernels into the cache of the copy installed in ``lib_dir``.

    So that nothing is compiled when the installed package first runs (issue 21): a warm
    cache of the same sources beside the source tree's kernels is copied first (numba checks
    every entry's stamp, the SHA-256 of the kernel sources, and compiles what does not match),
    then ``kernel.warm_up()`` runs in a new process on the installed copy. A failure (numba
    not importable where the build runs, no writable cache) is reported, not fatal: the
    kernels are then compiled at the first run, as without this step.
    """
    if os.environ.get(BUILD_KERNELS, '1') == '0':
        print(f'plate_impact_ros: {BUILD_KERNELS}=0, the solver kernels compile at the first run')
        return
    lib_dir = os.path.abspath(lib_dir)
    installed = os.path.join(lib_dir, KERNEL)
    if not os.path.isdir(installed):
        return
    warm = os.path.join(HERE, KERNEL, '__pycache__')
    target = os.path.join(installed, '__pycache__')
    if os.path.isdir(warm) and os.path.realpath(warm) != os.path.realpath(target):
        os.makedirs(target, exist_ok=True)
        for name in os.listdir(warm):
            if name.endswith(('.nbi', '.nbc')):
                shutil.copy2(os.path.join(warm, name), os.path.join(target, name))
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [lib_dir] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    result = subprocess.run([sys.executable, '-c', _WARM_UP, lib_dir], env=env, cwd=lib_dir)
    if result.returncode != 0:
        print(f'plate_impact_ros: the solver kernels were not compiled at the install (exit '
              f'code {result.returncode}); they compile at the first run', file=sys.stderr)


class InstallWithKernels(install):
    """``setup.py install`` (colcon's ament_python build), then ``build_kernels``."""

    def run(self):
        """Install, then compile the kernels of the installed copy."""
        super().run()
        build_kernels(self.install_lib)


class DevelopWithKernels(develop):
    """``setup.py develop`` (``colcon build --symlink-install``), then ``build_kernels``."""

    def run(self):
        """Link the sources, then compile their kernels (the cache beside the sources)."""
        super().run()
        if not self.uninstall:
            build_kernels(HERE)


def _tree(directory):
    """(share destination, files) pairs for every file below ``directory``."""
    pairs = []
    for root, _dirs, files in os.walk(directory):
        paths = [os.path.join(root, f) for f in files]
        if paths:
            pairs.append((os.path.join('share', package_name, root), paths))
    return pairs


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
    ] + _tree('bags'),
    install_requires=['setuptools'],
    zip_safe=False,
    cmdclass={'install': InstallWithKernels, 'develop': DevelopWithKernels},
    maintainer='plate_impact_ros maintainers',
    maintainer_email='maintainers@plate-impact-ros.invalid',
    description='Elastic plate slamming loads (Reinhard, Korobkin & Cooker 2012) as a ROS 2 node',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'plate-impact = plate_impact_ros.cli:main',
            'slamming_node = plate_impact_ros.slamming_node:main',
            'recorder = plate_impact_ros.recorder_node:main',
            'replay = plate_impact_ros.replay_node:main',
            'demo = plate_impact_ros.demo:main',
            'load_sum = plate_impact_ros.load_sum_node:main',
        ],
    },
)
