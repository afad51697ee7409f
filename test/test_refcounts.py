"""The measurement builds of ``perf/refcounts.py``: plain and recorded reference counts.

Each check runs in a new process with a new numba cache directory: the counts are fixed when
numba builds its runtime module, at the first compilation of a process.
"""

import json
import os
import subprocess
import sys
import textwrap

# compiled in the child: arrays allocated, sliced and dropped in a loop (counts up and down to
# zero), the runtime module's atomic instructions, numba's allocation statistics
_CHILD = textwrap.dedent('''
    import json, sys
    from plate_impact_ros.perf import refcounts
    if sys.argv[1] == 'plain':
        refcounts.plain_counts()
    elif sys.argv[1] == 'recorded':
        refcounts.recorded_counts()
    import numba
    import numpy as np
    from numba.core.runtime import rtsys

    @numba.njit
    def churn(n):
        total = 0.0
        for i in range(n):
            values = np.arange(6.0) + i
            view = values[1:4]
            total += view.sum()
        return total

    churn(1)
    before = refcounts._RECORDED.value
    result = churn(1000)
    recorded = [refcounts._RECORD[k] for k in range(before, refcounts._RECORDED.value)]
    from plate_impact_ros.perf.jit_map import map_entries
    entries = map_entries([churn.overloads[churn.signatures[0]].library])
    inside = sum(any(start <= a < start + size for start, size, _n in entries)
                 for a in recorded)
    stats = rtsys.get_allocation_stats()
    print(json.dumps({'result': result, 'atomic': 'atomicrmw' in rtsys.library.get_llvm_str(),
                      'alloc': stats.alloc, 'free': stats.free, 'mi_alloc': stats.mi_alloc,
                      'mi_free': stats.mi_free, 'recorded': len(recorded),
                      'inside': inside}))
''')


def _child(build, tmp_path):
    environment = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / build), NUMBA_NRT_STATS='1')
    result = subprocess.run([sys.executable, '-c', _CHILD, build], capture_output=True,
                            text=True, timeout=300, env=environment, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def test_measurement_builds_free_what_they_allocate_and_compute_the_same(tmp_path):
    # sum over i of (1 + 2 + 3 + 3 i) = 6 n + 3 n (n - 1) / 2, exact in binary for n = 1000
    expected = 6.0 * 1000 + 3.0 * 1000 * 999 / 2
    atomic, plain = _child('atomic', tmp_path), _child('plain', tmp_path)
    recorded = _child('recorded', tmp_path)
    assert atomic['atomic'] and not plain['atomic']     # the runtime's counts, replaced
    assert recorded['atomic'] and atomic['recorded'] == plain['recorded'] == 0
    # the recording build: at least the decrement that frees each of the 1000 arrays, every
    # one made from the code of the compiled function (its library: it and what it inlines)
    assert recorded['recorded'] >= 1000 and recorded['inside'] == recorded['recorded']
    for build in (atomic, plain, recorded):
        assert build['result'] == expected
        # every array freed (numba's own _disable_atomicity frees none: its decrement
        # returns the count before it, never zero)
        assert build['alloc'] == build['free'] >= 1000
        assert build['mi_alloc'] == build['mi_free'] >= 1000


def test_symbols_read_as_their_functions():
    from plate_impact_ros.perf.refcounts import readable
    assert readable('_ZN5numba2np6linalg8dot_2_mv12_3clocals_3e8dot_implB4v137B42') == \
        'numba.np.linalg.dot_2_mv'
    assert readable('_ZN16plate_impact_ros6solver6kernel10evaluation12_mass_systemB3v20B9') \
        == 'evaluation._mass_system'
    assert readable('NRT_MemInfo_alloc') == 'NRT_MemInfo_alloc'


def test_the_fingerprint_sees_one_bit_of_any_array():
    import types

    import numpy as np
    from plate_impact_ros.perf.refcounts import fingerprint

    def solution(force):
        return types.SimpleNamespace(stop_reason='alpha_negative', stop_time=0.42,
                                     t=np.linspace(0.0, 0.42, 5), force=force, label='x')

    force = np.array([1.0, 2.0, 3.0])
    nudged = force.copy()
    nudged[1] = np.nextafter(nudged[1], 3.0)        # one bit of one value
    assert fingerprint(solution(force)) == fingerprint(solution(force.copy()))
    assert fingerprint(solution(force)) != fingerprint(solution(nudged))
