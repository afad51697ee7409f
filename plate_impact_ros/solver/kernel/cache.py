"""The ``compiled`` decorator of every kernel: ``njit`` with a disk cache keyed on all kernels.

numba's own cache (``cache=True``) stamps a function's entries with the hash of the file that
defines it: an edit of a callee in another file leaves the caller's entry valid, and the
caller's machine code, which holds the callee compiled in, would run stale. ``KernelCache``
is numba's ``FunctionCache`` with the stamp replaced by ``SOURCE_FINGERPRINT``, the hash of
every module of this package (names and contents): an edit of any kernel file invalidates
every kernel's entries, and the next call compiles them again (see the package docstring).
"""

import hashlib
import os

try:                                  # numba is a dependency (the solver refuses without it)
    from numba import njit
    AVAILABLE = True
except ImportError:                   # pragma: no cover - exercised only without numba
    AVAILABLE = False

    def njit(*_args, **_kwargs):
        """Stand-in decorator: leave the function as plain Python (not used for solves)."""
        return lambda function: function

KERNEL_DIR = os.path.dirname(os.path.abspath(__file__))


def source_fingerprint(directory=KERNEL_DIR):
    """Return the SHA-256 of the names and contents of the ``.py`` files in ``directory``."""
    digest = hashlib.sha256()
    for name in sorted(os.listdir(directory)):
        if name.endswith('.py'):
            with open(os.path.join(directory, name), 'rb') as source:
                content = source.read()
            digest.update(b'%d:%s:%d:' % (len(name), name.encode(), len(content)))
            digest.update(content)
    return digest.hexdigest()


def _imported_fingerprint():
    try:
        return source_fingerprint()
    except OSError:                   # pragma: no cover - sources not files (a zipped install)
        return None


#: the stamp of every kernel's cache index: the kernel sources as this process imported them
#: (None where they cannot be read as files: then no disk cache, compiled in every process)
SOURCE_FINGERPRINT = _imported_fingerprint()


def _has_cache_internals():
    """Return True if numba has the classes ``KernelCache`` builds on (numba 0.68.1 pinned)."""
    try:
        from numba.core import caching, codegen, compiler
        from numba.core.runtime import rtsys
    except ImportError:
        return False
    return all(hasattr(module, name) for module, name in (
        (caching, 'UserProvidedCacheLocator'), (caching, 'InTreeCacheLocator'),
        (caching, 'UserWideCacheLocator'), (caching, 'CompileResultCacheImpl'),
        (caching, 'FunctionCache'), (codegen, 'JITCodeLibrary'),
        (compiler.CompileResult, '_rebuild'), (rtsys, 'initialize')))


#: False without numba or with a numba whose internals differ: then no disk cache at all
#: (compiled in every process) rather than numba's own, which could run stale machine code
CACHE_INTERNALS = AVAILABLE and _has_cache_internals()

if CACHE_INTERNALS:
    from llvmlite import binding as llvm
    from numba.core import caching, codegen, compiler
    from numba.core.runtime import rtsys

    class _FingerprintStamp:
        """The locators' source stamp: ``SOURCE_FINGERPRINT`` instead of the own file's hash."""

        def get_source_stamp(self):
            """Return ``SOURCE_FINGERPRINT`` (numba: the hash of the function's own file)."""
            return SOURCE_FINGERPRINT

    class _UserProvidedLocator(_FingerprintStamp, caching.UserProvidedCacheLocator):
        """``NUMBA_CACHE_DIR``, when set."""

    class _InTreeLocator(_FingerprintStamp, caching.InTreeCacheLocator):
        """``__pycache__`` beside the kernel modules, when writable."""

    class _UserWideLocator(_FingerprintStamp, caching.UserWideCacheLocator):
        """The user's cache directory (``~/.cache/numba``)."""

    class _CachedLibrary(codegen.JITCodeLibrary):
        """A library loaded from the cache whose bitcode for linking is parsed when needed.

        numba's ``_unserialize`` parses the library's whole LLVM bitcode (kept for linking
        it into a function compiled later) and walks it for the names it defines, on every
        load: ~40 % of the load. Here the names come with the cache entry (``reduce``) and
        the bitcode is parsed only if a compilation in this process links the library.
        """

        _bitcode = None
        _parsed = None

        @property
        def _shared_module(self):
            if self._parsed is None and self._bitcode is not None:
                self._parsed, self._bitcode = llvm.parse_bitcode(self._bitcode), None
            return self._parsed

        @_shared_module.setter
        def _shared_module(self, module):
            self._parsed = module

        @classmethod
        def _unserialize(cls, jit, state):
            name, kind, (object_code, bitcode, symbols) = state
            self = cls(jit, name)
            self.enable_object_caching()
            self._set_compiled_object(object_code)
            self._bitcode = bitcode
            self._finalize_final_module()              # the machine code, linked by LLVM
            jit._engine._defined_symbols |= symbols   # as _load_defined_symbols would
            return self

    class _KernelCacheImpl(caching.CompileResultCacheImpl):
        """numba's cache of compile results, with the locators above (numba's order).

        The entries hold numba's payload (``CompileResult._reduce``) with the names the
        library defines added to its object code, for ``_CachedLibrary``.
        """

        _locator_classes = [_UserProvidedLocator, _InTreeLocator, _UserWideLocator]

        def reduce(self, cres):
            """Return numba's payload, the library's defined names beside its object code."""
            payload = cres._reduce()
            name, kind, data = payload[0]
            if kind != 'object':              # pragma: no cover - numba caches object code
                return payload
            module = llvm.parse_bitcode(data[1])
            symbols = frozenset(value.name for values in (module.functions,
                                                          module.global_variables)
                                for value in values if not value.is_declaration)
            return ((name, kind, (data[0], data[1], symbols)),) + tuple(payload[1:])

        def rebuild(self, target_context, payload):
            """Return the ``CompileResult`` of an entry, its library a ``_CachedLibrary``."""
            name, kind, data = payload[0]
            jit = target_context.codegen()
            if kind != 'object' or len(data) != 3:     # pragma: no cover - numba's own form
                return compiler.CompileResult._rebuild(target_context, *payload)
            jit._library_class = _CachedLibrary        # under numba's compiler lock
            try:
                return compiler.CompileResult._rebuild(target_context, *payload)
            finally:
                del jit._library_class

    class KernelCache(caching.FunctionCache):
        """numba's per-function disk cache, stamped with ``SOURCE_FINGERPRINT``."""

        _impl_class = _KernelCacheImpl

        def load_overload(self, sig, target_context):
            """Load the entry of ``sig``, as numba does but for the target context's refresh.

            numba refreshes the target context before it looks in the cache: it imports and
            installs every typing and lowering registry, ~0.4 s in a new process, which
            machine code loaded from the cache does not use; a compilation refreshes the
            context itself (``numba.core.compiler.CompilerBase``). Of the refresh only the
            start of numba's runtime (NRT: the allocator the machine code calls) is needed.
            """
            rtsys.initialize(target_context)        # once per process, as in the refresh
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)


def compiled(**options):
    """``njit`` with ``KernelCache``, or without a disk cache where no directory is writable.

    Loading from the cache is numba's, less its refresh of the compiler's registries and its
    parse of the libraries' bitcode (``KernelCache``, ``_CachedLibrary``): ~0.15 s for the
    kernels of a solve in a new process instead of ~0.45 s (``docs/performance.md``).

    No locator finds a writable directory when neither ``NUMBA_CACHE_DIR``, ``__pycache__``
    beside the source nor the user cache directory can be written (a read-only install run by
    a user without a writable home): the kernels are then compiled in every process instead
    of making the solver unimportable. So they are too where ``CACHE_INTERNALS`` is False.
    """
    options.setdefault('error_model', 'numpy')

    def decorate(function):
        dispatcher = njit(**options)(function)
        if CACHE_INTERNALS and SOURCE_FINGERPRINT is not None:
            try:
                dispatcher._cache = KernelCache(function)    # as Dispatcher.enable_caching
            except RuntimeError:    # "cannot cache function ...: no locator available"
                pass
        return dispatcher
    return decorate
