"""What numba's atomic reference counts cost a solve: two builds of the kernels, interleaved.

numba counts the references of every array its compiled code holds with ``NRT_incref`` and
``NRT_decref``, each an atomic read-modify-write (``nrt_atomic_add``, ``nrt_atomic_sub`` of
numba's runtime module). A sampling profile puts 8-20 % of a solve's samples in them
(``perf/jit_map.py``, by machine), but a serialising instruction also collects the samples of
the work that waits on it, so the share need not be their cost. This tool measures it: one
worker process compiles the kernels as numba does, another with the two atomic functions
replaced by a plain load, add and store (``plain_counts``: correct in a single thread, which a
solve is), each in a new cache directory of its own (about 2 minutes, both at once), and they
then solve the paper's case in turns, so that the machine's load falls on both alike::

    python -m plate_impact_ros.perf.refcounts --modes 10 --rounds 5 --solves 10

It prints the CPU time of each build (minimum and median) and their difference. It checks
that both builds give the same solution to the last bit (``fingerprint``: the hash of the
stop and of every numeric array of the solution) and that a solve frees every allocation
(numba's statistics, switched on for one solve after each round's timed ones: they are atomic
counters too). With ``--sites`` it counts instead where the counts are made: the kernels
compiled with ``NRT_incref`` and ``NRT_decref`` recording their return addresses
(``recorded_counts``), one solve, the operations by the kernel function that made them (named
by ``perf.jit_map``'s map of the compiled code). numba 0.68.1's own switch for this measurement
(``nrtdynmod._disable_atomicity``) returns the count before the decrement, so a count that
reaches zero is never seen and nothing is freed; it is not used. ``docs/performance.md``
("Measured and not kept") gives the figures.
"""

import argparse
import bisect
import collections
import ctypes
import functools
import hashlib
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time


def plain_counts():
    """Replace numba's atomic increment and decrement by a plain load, add and store.

    Must run before numba builds its runtime module (its first compilation in the process),
    with a cache directory whose kernels were compiled the same way: the code loaded from a
    disk cache keeps the counts it was compiled with. Like the atomic functions they replace,
    the new ones return the value after the operation (``NRT_decref`` frees at zero).
    Raises ``RuntimeError`` if numba's runtime module is not built as this expects.
    """
    from llvmlite import ir
    from numba.core.runtime import nrtdynmod
    if not (hasattr(nrtdynmod, '_define_atomic_inc_dec') and hasattr(nrtdynmod, '_word_type')):
        raise RuntimeError('numba.core.runtime.nrtdynmod has no _define_atomic_inc_dec: '
                           'this numba builds its reference counts otherwise')

    def define(module, op, ordering):
        """Define numba's ``nrt_atomic_<op>`` as a plain load, add and store."""
        word = nrtdynmod._word_type
        function = ir.Function(module, ir.FunctionType(word, [word.as_pointer()]),
                               name=f'nrt_atomic_{op}')
        [pointer] = function.args
        builder = ir.IRBuilder(function.append_basic_block())
        value = getattr(builder, op)(builder.load(pointer), ir.Constant(word, 1))
        builder.store(value, pointer)
        builder.ret(value)
        return function

    nrtdynmod._define_atomic_inc_dec = define


#: return addresses of the recorded counts: a ring of 2^22 (32 MB, made by ``recorded_counts``)
RECORD_SIZE = 1 << 22
_RECORD = None
_RECORDED = ctypes.c_int64(0)


def _address_of(variable, builder_type):
    """Return an LLVM constant pointer to the ctypes ``variable`` (its address is fixed)."""
    from llvmlite import ir
    return ir.Constant(ir.IntType(64), ctypes.addressof(variable)).inttoptr(
        builder_type.as_pointer())


def recorded_counts():
    """Make numba's ``NRT_incref`` and ``NRT_decref`` record their return addresses.

    The counts stay atomic; before each, the caller's return address goes into ``_RECORD``
    at ``_RECORDED`` (modulo ``RECORD_SIZE``). The same conditions as ``plain_counts``: before
    the process's first compilation, a new cache directory. Raises ``RuntimeError`` if
    numba's runtime module is not built as this expects.
    """
    from llvmlite import ir
    from numba.core import cgutils
    from numba.core.runtime import nrtdynmod
    global _RECORD
    names = ('_define_nrt_incref', '_define_nrt_decref', 'incref_decref_ty', '_pointer_type')
    if not all(hasattr(nrtdynmod, name) for name in names):
        raise RuntimeError('numba.core.runtime.nrtdynmod has no _define_nrt_incref: this '
                           'numba builds its reference counts otherwise')
    if len(nrtdynmod.incref_decref_ty.args) != 1:
        raise RuntimeError('numba traces its reference counts (NUMBA_DEBUG_NRT): unset it')
    if _RECORD is None:
        _RECORD = (ctypes.c_int64 * RECORD_SIZE)()
    word = ir.IntType(64)

    def begin(module, name):
        function = cgutils.get_or_insert_function(module, nrtdynmod.incref_decref_ty, name)
        function.attributes.add('noinline')
        builder = ir.IRBuilder(function.append_basic_block())
        [pointer] = function.args
        null = cgutils.get_null_value(pointer.type)
        with cgutils.if_unlikely(builder, builder.icmp_unsigned('==', pointer, null)):
            builder.ret_void()
        address = cgutils.get_or_insert_function(
            module, ir.FunctionType(ir.IntType(8).as_pointer(), [ir.IntType(32)]),
            'llvm.returnaddress')
        caller = builder.ptrtoint(builder.call(address, [ir.Constant(ir.IntType(32), 0)]), word)
        count = _address_of(_RECORDED, word)
        index = builder.load(count)
        slot = builder.and_(index, ir.Constant(word, RECORD_SIZE - 1))
        builder.store(caller, builder.gep(_address_of(_RECORD, word), [slot]))
        builder.store(builder.add(index, ir.Constant(word, 1)), count)
        return builder, pointer

    def define_incref(module, atomic_incr):
        builder, pointer = begin(module, 'NRT_incref')
        builder.call(atomic_incr, [builder.bitcast(pointer, atomic_incr.args[0].type)])
        builder.ret_void()

    def define_decref(module, atomic_decr):
        destructor = ir.Function(module, ir.FunctionType(ir.VoidType(),
                                                         [nrtdynmod._pointer_type]),
                                 name='NRT_MemInfo_call_dtor')
        builder, pointer = begin(module, 'NRT_decref')
        builder.fence('release')
        count = builder.call(atomic_decr, [builder.bitcast(pointer, atomic_decr.args[0].type)])
        with cgutils.if_unlikely(builder, builder.icmp_unsigned('==', count,
                                                                ir.Constant(count.type, 0))):
            builder.fence('acquire')
            builder.call(destructor, [pointer])
        builder.ret_void()

    nrtdynmod._define_nrt_incref = define_incref
    nrtdynmod._define_nrt_decref = define_decref


@functools.lru_cache(maxsize=None)
def readable(symbol):
    """Return ``module.function`` of a kernel's symbol, ``numba.a.b.c`` of numba's, else it.

    ``jit_map.short_name`` for the kernels; numba's own helpers (``_ZN5numba2np6linalg8dot_2_mv
    ...``) by their first four length-prefixed parts.
    """
    from plate_impact_ros.perf import jit_map
    kernel = jit_map.short_name(symbol)
    if kernel is not None or not symbol.startswith('_ZN'):
        return kernel or symbol
    parts, i = [], 3
    while len(parts) < 4:
        digits = len(symbol[i:]) - len(symbol[i:].lstrip('0123456789'))
        if digits == 0:
            break
        length = int(symbol[i:i + digits])
        parts.append(symbol[i + digits:i + digits + length])
        i += digits + length
    return '.'.join(parts) or symbol


def _in_new_cache(prefix, run, *args):
    """Call ``run(*args)`` with numba's cache in a new directory, removed afterwards.

    The kernels are then compiled in this process, with the counts patched before it.
    """
    cache = tempfile.mkdtemp(prefix=prefix)
    os.environ['NUMBA_CACHE_DIR'] = cache
    try:
        run(*args)
    finally:
        shutil.rmtree(cache, ignore_errors=True)


def sites(modes, top=25):
    """Print the reference-count operations of one solve by the kernel function making them."""
    _in_new_cache('refcounts_sites_', _sites, modes, top)


def _sites(modes, top):
    recorded_counts()
    from plate_impact_ros.perf import jit_map
    from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
    problem, settings = ImpactProblem(), SolverSettings(modes=modes)
    solve(problem, settings)
    entries = jit_map.kernel_entries()
    if not entries:
        raise RuntimeError('no compiled function to name (the kernels came from a disk cache)')
    starts = [start for start, _size, _name in entries]
    before = _RECORDED.value
    solution = solve(problem, settings)
    total = _RECORDED.value - before
    if total > RECORD_SIZE:
        raise RuntimeError(f'{total} counts overflow the record of {RECORD_SIZE}')
    by_function = collections.Counter()
    for k in range(before, before + total):
        address = _RECORD[k % RECORD_SIZE]
        i = bisect.bisect_right(starts, address) - 1
        inside = i >= 0 and address < entries[i][0] + entries[i][1]
        name = entries[i][2] if inside else 'outside the mapped kernel code'
        by_function[readable(name)] += 1
    print(f"the paper's case, M = {modes}: {total} reference-count operations in one solve, "
          f'{total / solution.evaluations:.1f} per evaluation ({solution.evaluations} '
          f'evaluations, {solution.steps} steps)')
    print('| function | operations | share |\n|---|---|---|')
    for name, count in by_function.most_common(top):
        print(f'| {name} | {count} | {count / total:.1%} |')


def fingerprint(solution):
    """Return the SHA-256 of a solution's stop and every numeric array it holds (bit for bit)."""
    import numpy as np
    digest = hashlib.sha256(repr((solution.stop_reason, solution.stop_time)).encode())
    for name in sorted(vars(solution)):
        value = getattr(solution, name)
        if isinstance(value, np.ndarray) and value.dtype.kind in 'fiub':
            digest.update(name.encode())
            digest.update(np.ascontiguousarray(value).tobytes())
    return digest.hexdigest()[:16]


def worker(build, modes):
    """Compile the kernels (``build`` 'atomic' or 'plain'), then solve on request.

    Reads a count ``n`` per line from stdin and answers with the CPU times of ``n`` solves
    (ms), the evaluations and the ``fingerprint`` of the last solution. Then one more solve
    with numba's allocation statistics switched on (they are atomic counters themselves, so
    the timed solves run without them): its allocations not freed, of memory and of
    meminfos, with the solution before it released (0 and 0 when nothing leaks).
    """
    _in_new_cache(f'refcounts_{build}_', _serve, build, modes)


def _serve(build, modes):
    if build == 'plain':
        plain_counts()
    from numba.core.runtime import _nrt_python, rtsys
    from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
    problem, settings = ImpactProblem(), SolverSettings(modes=modes)
    solution = solve(problem, settings)
    print('ready', flush=True)
    for line in sys.stdin:
        times = []
        for _ in range(int(line)):
            start = time.process_time()
            solution = solve(problem, settings)
            times.append((time.process_time() - start) * 1e3)
        _nrt_python.memsys_enable_stats()
        before = rtsys.get_allocation_stats()
        solution = solve(problem, settings)
        after = rtsys.get_allocation_stats()
        _nrt_python.memsys_disable_stats()
        leaked = ((after.alloc - after.free) - (before.alloc - before.free),
                  (after.mi_alloc - after.mi_free) - (before.mi_alloc - before.mi_free))
        print(' '.join(f'{value:.3f}' for value in times), solution.evaluations,
              fingerprint(solution), *leaked, flush=True)


def _positive(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'{text} is not a positive integer')
    return value


def main(argv=None):
    """Time the two builds in turns; print their CPU times and checks."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--modes', type=_positive, default=10)
    parser.add_argument('--rounds', type=_positive, default=5)
    parser.add_argument('--solves', type=_positive, default=10, help='solves per build a round')
    parser.add_argument('--sites', action='store_true',
                        help='count where the reference counts are made instead (one solve)')
    parser.add_argument('--worker', choices=('atomic', 'plain'), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.sites:
        sites(args.modes)
        return 0
    if args.worker:
        worker(args.worker, args.modes)
        return 0
    environment = dict(os.environ, OPENBLAS_NUM_THREADS='1')
    environment.pop('NUMBA_NRT_STATS', None)
    workers = {build: subprocess.Popen(
        [sys.executable, '-m', 'plate_impact_ros.perf.refcounts', '--worker', build,
         '--modes', str(args.modes)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        text=True, env=environment) for build in ('atomic', 'plain')}
    times = {build: [] for build in workers}
    answers = {}
    try:
        for build, process in workers.items():
            if process.stdout.readline().strip() != 'ready':
                parser.error(f'the {build} worker did not start')
        for _ in range(args.rounds):
            for build, process in workers.items():
                process.stdin.write(f'{args.solves}\n')
                process.stdin.flush()
                fields = process.stdout.readline().split()
                if len(fields) != args.solves + 4:
                    parser.error(f'the {build} worker stopped')
                times[build] += [float(value) for value in fields[:args.solves]]
                answers.setdefault(build, []).append(fields[args.solves:])
    finally:
        for process in workers.values():
            process.kill()
            process.wait(timeout=60)
    print(f"the paper's case, M = {args.modes}: {args.rounds} rounds of {args.solves} "
          'solves a build, in turns; CPU time (ms)')
    print('| build | minimum | median | evaluations | solution (SHA-256) | allocations not '
          'freed by a solve (memory / meminfos) |\n|---|---|---|---|---|---|')
    for build in workers:
        evaluations, digest = answers[build][-1][:2]
        leaks = sorted({f'{memory} / {meminfos}' for _e, _d, memory, meminfos in answers[build]})
        print(f'| {build} | {min(times[build]):.2f} | {statistics.median(times[build]):.2f} '
              f'| {evaluations} | {digest} | {", ".join(leaks)} |')
    atomic, plain = times['atomic'], times['plain']
    print(f'atomic counts cost {1 - min(plain) / min(atomic):+.1%} of the minimum, '
          f'{1 - statistics.median(plain) / statistics.median(atomic):+.1%} of the median')
    outcomes = {tuple(answer[:2]) for build in workers for answer in answers[build]}
    freed = all(answer[2:] == ['0', '0'] for build in workers for answer in answers[build])
    print('the same solution to the last bit' if len(outcomes) == 1 else
          'THE SOLUTIONS DIFFER')
    print('every allocation freed' if freed else 'ALLOCATIONS NOT FREED')
    return 0 if len(outcomes) == 1 and freed else 1


if __name__ == '__main__':
    sys.exit(main())
