"""The kernels' disk cache (solver/kernel/cache.py) cannot run stale machine code.

numba stamps a cached function with the hash of its own file only; the kernel package stamps
every kernel with the hash of all its files. Checked with real processes on a temporary copy
of the package: compiled, loaded, then a callee in another file edited.
"""

import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

from plate_impact_ros.solver import kernel

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason='numba not installed')

# elevation.wake_elevation calls blocks._usable_blocks (another file). The wake's values are
# zero and one far block carries unit moments: the elevation at x = 2 is the block's moment
# sum while the block is usable, exactly 0 when it is not.
PROBE = """
import json
import numpy as np
from plate_impact_ros.solver import kernel
x = np.array([2.0])
wx = np.linspace(0.0, 1.0, 11)
cheb_y = np.cos(np.pi * (np.arange(4) + 0.5) / 4)
xq = 0.05 + 0.05 * cheb_y
value = kernel.wake_elevation(x, wx, np.zeros(11), 1.0, 1.5, np.array([0.5]), np.array([1.0]),
                              0.5, np.array([0.0]), np.array([0.1]), np.array([1]), xq,
                              np.ones((4, 4)), 2.0, np.zeros((0, 4, 4)), 0, 1, cheb_y)[0]
print(json.dumps({'file': kernel.__file__, 'value': value,
                  'compiled': kernel.compiled_in_process()}))
"""


def _environment():
    """Return the session's environment without numba's settings but its compilation target.

    ``NUMBA_CPU_NAME`` and ``NUMBA_CPU_FEATURES`` choose the code the session's cache holds
    (a cache shared across machines is often built for ``NUMBA_CPU_NAME=generic``): a child
    without them compiles for the host instead of loading that cache.
    """
    target = ('NUMBA_CPU_NAME', 'NUMBA_CPU_FEATURES')
    return {key: value for key, value in os.environ.items()
            if not key.startswith('NUMBA_') or key in target}


def _probe(copy):
    env = _environment()
    env['PYTHONPATH'] = str(copy)
    env['PYTHONDONTWRITEBYTECODE'] = '1'
    result = subprocess.run([sys.executable, '-c', PROBE], cwd=copy, env=env,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert Path(report['file']).is_relative_to(copy)       # the copy, not the checkout
    return report


def test_an_edit_of_a_callee_in_another_file_recompiles_its_callers(tmp_path):
    copy = tmp_path / 'src'
    shutil.copytree(ROOT / 'plate_impact_ros', copy / 'plate_impact_ros',
                    ignore=shutil.ignore_patterns('__pycache__'))
    first = _probe(copy)                 # an empty cache: compiled, saved beside the copy
    assert first['compiled'] > 0 and first['value'] != 0.0
    assert any((copy / 'plate_impact_ros/solver/kernel/__pycache__').glob('elevation.*.nbc'))
    second = _probe(copy)                # loaded from the cache: nothing compiled, same value
    assert second['compiled'] == 0 and second['value'] == first['value']
    # the callee edited in its own file (blocks.py): no far block is ever usable
    blocks = copy / 'plate_impact_ros/solver/kernel/blocks.py'
    source = blocks.read_text()
    assert source.count('usable += 1') == 1
    blocks.write_text(source.replace('usable += 1', 'usable += 0'))
    # wake_elevation (elevation.py, unchanged) holds the old _usable_blocks compiled in: with
    # numba's stamp of elevation.py alone it would load and give the old value
    edited = _probe(copy)
    assert edited['value'] == 0.0
    assert edited['compiled'] > 0
    again = _probe(copy)                 # the recompiled kernels are cached in turn
    assert again['compiled'] == 0 and again['value'] == 0.0


def test_the_fingerprint_covers_every_kernel_file(tmp_path):
    from plate_impact_ros.solver.kernel import cache
    copy = tmp_path / 'kernel'
    shutil.copytree(Path(cache.__file__).parent, copy,
                    ignore=shutil.ignore_patterns('__pycache__'))
    assert cache.source_fingerprint(copy) == cache.SOURCE_FINGERPRINT
    names = sorted(path.name for path in copy.glob('*.py'))
    assert len(names) >= 8
    for name in names:                   # one character more in any file changes it
        path = copy / name
        text = path.read_text()
        path.write_text(text + '\n')
        assert cache.source_fingerprint(copy) != cache.SOURCE_FINGERPRINT, name
        path.write_text(text)
    assert cache.source_fingerprint(copy) == cache.SOURCE_FINGERPRINT


LINK = """
import json
import numpy as np
from numba import njit
from plate_impact_ros.solver import kernel
from plate_impact_ros.solver.wake import LEAF_RULE
CHEB_Y, bary = LEAF_RULE[0], LEAF_RULE[1]
y = np.linspace(-0.9, 0.9, 7)
direct = kernel._lagrange_basis(y, CHEB_Y, bary)    # loaded from the session's cache
loaded = kernel.compiled_in_process() == 0
library = kernel._lagrange_basis.overloads[kernel._lagrange_basis.signatures[0]].library
parsed_before = library._parsed is not None


@njit
def through(y, cheb_y, bary):                       # compiled here, linking the cached one
    return kernel._lagrange_basis(y, cheb_y, bary)


linked = through(y, CHEB_Y, bary)
print(json.dumps({'loaded': loaded, 'library': type(library).__name__,
                  'parsed': [parsed_before, library._parsed is not None],
                  'equal': bool(np.array_equal(direct, linked)),
                  'sums': float(np.abs(direct.sum(axis=0) - 1.0).max())}))
"""


def test_a_kernel_loaded_from_the_cache_links_into_a_new_compilation():
    # the loader parses a cached kernel's bitcode only when a compilation in the process
    # links it: a function compiled after the load calls the loaded kernel and gets its values
    env = _environment()
    env['PYTHONPATH'] = str(ROOT)
    result = subprocess.run([sys.executable, '-c', LINK], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report['loaded'] and report['library'] == '_CachedLibrary'
    assert report['parsed'] == [False, True]        # parsed for the link, not at the load
    assert report['equal']
    assert report['sums'] <= 1e-14                  # a partition of unity: the real basis


def test_every_kernel_uses_the_fingerprinted_cache():
    # on the pinned numba the internals are there; a numba without them would compile every
    # kernel in every process (never stale, but slow): this test says so instead of the clock
    from numba.core.registry import CPUDispatcher
    from plate_impact_ros.solver.kernel import cache
    assert cache.CACHE_INTERNALS and cache.SOURCE_FINGERPRINT
    dispatchers = {id(value): value for module in kernel._MODULES
                   for value in vars(module).values() if isinstance(value, CPUDispatcher)}
    sources = Path(cache.__file__).parent.glob('*.py')
    assert len(dispatchers) == sum(path.read_text().count('\n@compiled(') for path in sources)
    assert all(isinstance(value._cache, cache.KernelCache) for value in dispatchers.values())
