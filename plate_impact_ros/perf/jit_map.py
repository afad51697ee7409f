"""Names for the compiled kernels in a sampling profile (``perf``): a perf map of their code.

``perf`` shows numba's machine code as unnamed ``[JIT]`` addresses, so a profile of a solve
says how much time the kernels take, not which of them. For code it cannot name, ``perf
report`` reads ``/tmp/perf-<pid>.map``: one line ``start size name`` (hexadecimal) per
function. ``map_entries`` lists every function defined in numba's code libraries (those of the
kernels' dispatchers, ``dispatcher_libraries``: the kernels' own code, the functions they call
without inlining and numba's helpers compiled into them) at the address where the library's
code was loaded; a function's size is taken up to the next listed start.

Only code compiled in this process can be listed: a library loaded from numba's disk cache
keeps its machine code but not the module that names its functions. ``main`` therefore
compiles the kernels in a cache directory of its own (``NUMBA_CACHE_DIR``, set before numba is
imported; 1.5-2 minutes), writes the map, records ``perf record -p <pid>`` while it solves, and
prints the samples' shares by kernel function and by library::

    python -m plate_impact_ros.perf.jit_map --modes 10 --solves 300

``docs/performance.md`` gives the shares it measured.
"""

import argparse
import collections
import importlib
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

KERNEL_MODULES = ('evaluation', 'elevation', 'blocks', 'stress', 'steps', 'runs', 'etd')
_LIBRARY_GROUPS = (('openblas', 'OpenBLAS/LAPACK'), ('libpython', 'Python interpreter'),
                   ('multiarray', 'numpy (C)'), ('libm.', 'libm'))
_ALLOCATION = {'malloc', '_int_malloc', '_int_free', 'free', 'cfree@GLIBC_2.2.5',
               'unlink_chunk.constprop.0', 'malloc_consolidate', 'NRT_MemInfo_alloc_aligned',
               'NRT_MemInfo_call_dtor', 'NRT_dealloc', '__memset_avx2_unaligned_erms'}


def dispatcher_libraries(dispatchers):
    """Return the code libraries of every overload of ``dispatchers``, each once."""
    libraries = {}
    for dispatcher in dispatchers:
        for result in dispatcher.overloads.values():
            libraries[id(result.library)] = result.library
    return list(libraries.values())


def map_entries(libraries):
    """Return ``[(address, size, name)]`` of the functions defined in numba's ``libraries``.

    Names as LLVM has them (numba's mangled ``_ZN...``, which ``short_name`` shortens).
    Libraries without their module (loaded from the disk cache) are skipped.
    """
    starts = set()
    for library in libraries:
        try:
            module = library._final_module
        except (AttributeError, RuntimeError):
            continue
        if module is None:
            continue
        for function in module.functions:
            if function.is_declaration:
                continue
            address = library.get_pointer_to_function(function.name)
            if address:
                starts.add((address, function.name))
    ordered = sorted(starts)
    entries = []
    for i, (address, name) in enumerate(ordered):
        following = ordered[i + 1][0] if i + 1 < len(ordered) else address + 4096
        entries.append((address, min(following - address, 1 << 20), name))
    return entries


def kernel_entries():
    """Return ``map_entries`` of the dispatchers of the kernel modules (``KERNEL_MODULES``)."""
    import numba
    dispatchers = []
    for name in KERNEL_MODULES:
        module = importlib.import_module(f'plate_impact_ros.solver.kernel.{name}')
        dispatchers += [value for value in vars(module).values()
                        if isinstance(value, numba.core.registry.CPUDispatcher)]
    return map_entries(dispatcher_libraries(dispatchers))


def write_perf_map(entries, pid=None):
    """Write ``entries`` as ``/tmp/perf-<pid>.map`` (this process by default); return its path."""
    path = f'/tmp/perf-{os.getpid() if pid is None else pid}.map'
    with open(path, 'w', encoding='ascii') as stream:
        for address, size, name in entries:
            stream.write(f'{address:x} {size:x} {name}\n')
    return path


def short_name(symbol):
    """Return ``module.function`` of numba's mangled name of a kernel function, else None.

    ``_ZN16plate_impact_ros6solver6kernel10evaluation12_mass_systemB3v20...`` gives
    ``evaluation._mass_system`` (Itanium-style length-prefixed parts after ``kernel``).
    """
    at = symbol.find('6kernel')
    if not symbol.startswith('_ZN') or at < 0:
        return None
    i = at + len('6kernel')
    parts = []
    for _ in range(2):
        match = re.match(r'\d+', symbol[i:])
        if match is None:
            return None
        length = int(match.group())
        i += len(match.group())
        parts.append(symbol[i:i + length])
        i += length
    return '.'.join(parts)


def shares(report_lines):
    """Return ``Counter({group: percent})`` of ``perf report --sort dso,sym`` lines."""
    totals = collections.Counter()
    for line in report_lines:
        match = re.match(r'\s*([\d.]+)%\s+(.+?)\s+\[.\]\s+(\S+)', line)
        if match is None:
            continue
        percent, library, symbol = float(match.group(1)), match.group(2), match.group(3)
        kernel = short_name(symbol)
        if kernel is not None:
            group = 'kernel ' + kernel
        elif symbol in _ALLOCATION:
            group = 'allocation (malloc, free, NRT, memset)'
        elif symbol.startswith('NRT_'):
            group = 'reference counts (NRT_incref, NRT_decref)'
        elif symbol.startswith('_ZN5numba'):
            group = 'numba helpers (linalg wrappers, array copies)'
        else:
            group = next((label for key, label in _LIBRARY_GROUPS if key in library), 'other')
        totals[group] += percent
    return totals


def main(argv=None):
    """Profile solves of the paper's case by kernel function; print the shares."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--modes', type=int, default=10)
    parser.add_argument('--solves', type=int, default=300)
    parser.add_argument('--frequency', type=int, default=2000, help='perf samples a second')
    parser.add_argument('--top', type=int, default=30)
    args = parser.parse_args(argv)
    if shutil.which('perf') is None:
        parser.error('perf (linux-tools) is not on PATH')
    if 'numba' in sys.modules:
        parser.error('numba is imported already: its cache directory cannot be set')
    cache = tempfile.mkdtemp(prefix='jit_map_cache_')
    os.environ['NUMBA_CACHE_DIR'] = cache       # compiled here: the map can name the code
    import numba
    from plate_impact_ros.solver import ImpactProblem, kernel, solve, SolverSettings
    from plate_impact_ros.solver.kernel import cache as kernel_cache
    kernel.warm_up()
    problem, settings = ImpactProblem(), SolverSettings(modes=args.modes)
    solve(problem, settings)
    entries = kernel_entries()
    if not entries:
        parser.error('no compiled function to name (the kernels came from a disk cache)')
    path = write_perf_map(entries)
    data = os.path.join(cache, 'perf.data')
    recorder = subprocess.Popen(['perf', 'record', '-F', str(args.frequency), '-o', data,
                                 '-p', str(os.getpid())], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    time.sleep(1.0)                              # perf attached before the solves
    clock = time.perf_counter()
    for _ in range(args.solves):
        solve(problem, settings)
    elapsed = time.perf_counter() - clock
    recorder.send_signal(signal.SIGINT)
    recorder.wait(timeout=60)
    report = subprocess.run(['perf', 'report', '-i', data, '--stdio', '--no-children',
                             '--sort', 'dso,sym', '-g', 'none'], capture_output=True,
                            text=True, check=True).stdout.splitlines()
    totals = shares(report)
    print(f'{args.solves} solves, M = {args.modes}: {elapsed / args.solves * 1e3:.1f} ms each '
          f'({len(entries)} functions in {path}; numba {numba.__version__}, kernels '
          f'{(kernel_cache.SOURCE_FINGERPRINT or "unknown")[:12]})')
    print('| part | share of the samples |\n|---|---|')
    for group, percent in totals.most_common(args.top):
        print(f'| {group} | {percent:.1f} % |')
    shutil.rmtree(cache, ignore_errors=True)
    os.remove(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
