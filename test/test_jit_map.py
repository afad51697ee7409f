"""The perf map of the compiled kernels (``perf/jit_map.py``): addresses and names."""

import ctypes
import os

import numba

from plate_impact_ros.perf.jit_map import map_entries, shares, short_name, write_perf_map


def test_the_map_points_at_the_code_it_names(tmp_path):
    # a C-callable function compiled here: the map's entry for its wrapper, called through
    # ctypes at the mapped address, computes what the function computes
    def cubic(x):
        return x * x * x - 2.0 * x

    compiled = numba.cfunc('float64(float64)', cache=False)(cubic)
    entries = map_entries([compiled._library])
    assert len(entries) >= 2                   # the function and its C wrapper at least
    starts = [start for start, _size, _name in entries]
    assert starts == sorted(starts)
    wrapper = [entry for entry in entries if entry[0] == compiled.address]
    assert len(wrapper) == 1 and 'cubic' in wrapper[0][2]
    at_address = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double)(wrapper[0][0])
    assert at_address(3.0) == cubic(3.0) == 21.0
    # every entry ends at or before the next one starts
    assert all(start + size <= following
               for (start, size, _n), (following, _s, _m) in zip(entries, entries[1:]))
    path = write_perf_map(entries, pid=f'test-{tmp_path.name}')
    with open(path, encoding='ascii') as stream:
        first = stream.readline().split()
    os.remove(path)
    assert int(first[0], 16) == entries[0][0] and int(first[1], 16) == entries[0][1]


def test_kernel_symbols_and_libraries_are_grouped():
    mangled = ('_ZN16plate_impact_ros6solver6kernel10evaluation12_mass_systemB3v20B96c8tJTIeFIj'
               'xB2IKSgI4CrvQCk0Z4yRYcWsCAgXrKFt1X1erJ_2bXklRYnJJeo6Cu')
    assert short_name(mangled) == 'evaluation._mass_system'
    assert short_name('_ZN5numba2np6linalg9eigh_impl') is None
    report = [
        f'     6.82%  [JIT] tid 1858                  [.] {mangled}',
        '     1.68%  libscipy_openblas-6cdc3b4a.so   [.] scipy_dsteqr_',
        '     1.65%  libscipy_openblas-6cdc3b4a.so   [.] scipy_dgemv_',
        '     1.78%  libc.so.6                       [.] malloc',
        '     3.70%  [JIT] tid 1858                  [.] NRT_incref',
        '     2.66%  libpython3.11.so.1.0            [.] _PyEval_EvalFrameDefault',
        '# a comment line',
    ]
    totals = shares(report)
    assert totals['kernel evaluation._mass_system'] == 6.82
    assert abs(totals['OpenBLAS/LAPACK'] - 3.33) < 1e-12
    assert totals['allocation (malloc, free, NRT, memset)'] == 1.78
    assert totals['reference counts (NRT_incref, NRT_decref)'] == 3.70
    assert totals['Python interpreter'] == 2.66
    assert abs(sum(totals.values()) - 18.29) < 1e-12     # every sample line counted once
