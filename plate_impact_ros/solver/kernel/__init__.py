"""The compiled parts of the solver: the right-hand side, the steps, eqs. (13)-(23) and (30)-(31).

``evaluate_compiled`` is ``HydroModel.evaluate`` (``hydro.py`` holds the model's constants and
states the equations) as one loop kernel compiled by numba, the solver's one implementation
of the right-hand side (plain Python under ``NUMBA_DISABLE_JIT=1``): the modes (eqs.
25-26), the plate functions, the wake integrals of eqs. (14), (17)-(19) (product integration
near ``d1``, the compressed far blocks of ``wake.py`` behind it), the Kutta node of (19) and
(17) - t (19), ``K(d1)``, ``K(d2)``, ``d2'`` (18)', ``d1'`` (17)', the pressure's modal
projection (30), the mass system (31) and ``E`` of eq. (21). It is checked against what is
known independently (``K`` of eq. 14 by QUADPACK in ``test_hydro.py``, the self-similar
solution and the pressure of eq. 15 integrated by QUADPACK in ``test_integrator.py``, eq. 22
in ``test_ventilation.py``); until the numpy twin was retired it agreed with it to 1e-11
relative at the states of every phase.

``etd_kutta_step`` and ``etd_rear_step`` (``etd.py``, ``docs/integrator2.md``) are the steps,
on the wake's buffers and its far blocks as arrays, with the solves of ``E(d1) = 0`` (eq. 23)
of ``steps.py``, so that no Python runs between a step's evaluations; ``kutta_run`` and
``rear_run`` take the driver's plain steps, and ``test_stepkernel.py`` checks them against the
driver's Python loop (equal solves). Failures come back as codes and
``Stepper`` raises the Python methods' exceptions with their messages.

Why compiled: numpy spends ~1 us per array operation whatever its size on ~100 operations on
32-element arrays per evaluation, and the Python around the evaluations cost as much again
(``docs/performance.md``); here they are loops.

Savings of arithmetic, by exact identities:

* the elastic modes need ``e^{l(s-1)}``, ``e^{-l s}``, ``cos l s``, ``sin l s`` at ``s_i =
  c + r y_i`` (``c = m - t``). With the Chebyshev nodes symmetric, ``y_{N-1-i} = -y_i``, the
  angle-addition and exponent-addition formulas give them from ``e^{l r y_i}`` (``e^{-l r
  y_i}`` as its inverse), ``cos l r y_i``, ``sin l r y_i`` on half the nodes and four values
  at ``c``. Over the modes the free-free eigenvalues are ``pi`` apart up to ``delta_j = l_j -
  l_{j-1} - pi`` (``|delta_j| <= 0.0185``, falling like ``e^{-l}``: eq. 27 gives ``cos l =
  1/cosh l``): the values of mode ``j`` are those of mode ``j - 1`` times the ones of ``(pi +
  delta_j) u``, the ``pi`` part from library calls once per node and the ``delta_j`` part from
  its Taylor series (``_small_exp_cis``). Library calls (a ``cos`` and a ``sin`` of the same
  argument are one ``sincos``): 4 per node pair and 6 at ``c`` instead of 2 per node pair
  and mode and 3 at ``c`` per mode; the values agree with the direct formulas to ~1e-14 of
  the largest (``test_kernel.py``);
* in the far wake ``(d1-xi)^{-1/2} (d2-xi)^{-1/2}`` is computed first (one square root, one
  division) and the other kernels from it;
* ``M_add = -r^2 P^T W P`` (``W`` the weighted pressure operator) is formed as ``projector @
  P`` with ``projector = r^2 P^T W`` reused for ``f0``; ``W`` is
  symmetric and ``-W`` positive definite, so ``M_add`` is formed on and above its diagonal
  only and ``mu I + M_add`` is solved by Cholesky's factorisation (half the work of LU with
  pivoting).

``wake_elevation`` and ``plate_elevation`` are the wake and plate sums of the free-surface
elevation (``free_surface.py``) for the along-the-way checks of eq. (11): the wake node by
node near ``d1`` and near the point, by the far blocks' moments elsewhere;
``surface_elevation`` makes η of both in one call, ``contact_gaps`` the check's points and
gaps (the check's one implementation: ``free_surface.contact_check`` calls it, and
``_run_check`` inside the runs).

The kernels are split by concern over the modules of this package, and every name is
importable from ``kernel`` itself: ``evaluation`` (the right-hand side: ``evaluate_compiled``,
``_modes``, ``_near_wake``, ``_far_wake``, ``_mass_system``), ``elevation`` (the free surface:
``wake_elevation``, ``plate_elevation``, ``surface_elevation``), ``blocks`` (the far blocks'
moments and the wake compression: ``block_leaf``, ``block_merge``, ``_compress``), ``stress``
(``stress_peaks``), ``steps`` (a stage's evaluations and the root solves: ``_kutta_eval``,
``_rear_eval``, ``resolve_kutta``, the codes and ``LAYOUT_FIELDS``), ``runs`` (the driver's
plain steps: ``kutta_run``, ``rear_run``, ``contact_gaps``, ``_run_check``), ``etd`` (the
exponential integrator's steps, ``docs/integrator2.md``: ``etd_kutta_step``, ``etd_rear_step``,
``phi_table``, ``frozen_memo``) and ``cache`` (``compiled``).

The disk cache (``cache.py``) is safe for the split: numba's ``cache=True`` stamps a
function's machine code with the hash of the file that defines it, not of the files of the
functions it calls (compiled into it, inlined or linked), so after an edit of a callee in
another file the caller would load stale machine code. ``compiled`` keeps numba's cache
(``__pycache__`` beside these modules, ``NUMBA_CACHE_DIR`` or the user cache directory;
none writable: compiled in every process) with another stamp, ``cache.SOURCE_FINGERPRINT``:
the SHA-256 of the names and contents of every module of this package. An edit of any
kernel file invalidates every kernel's entries; the next process compiles them all again and
saves them under the new stamp (``test_kernel_cache.py``: real processes on a copy, a callee
edited in another file). The kernels call no compiled function from outside this package
(only ``math`` and numpy), whose edits the stamp would not see. Loading from the cache skips
two costs of numba's own loader that cached machine code does not need (``cache.py``): a
solve's kernels load in ~0.15 s in a new process instead of ~0.45 s.

The entry points release the GIL (``nogil``): in the slamming node the executor thread keeps
serving callbacks while the solver thread is inside a kernel.

Without numba (``AVAILABLE`` False) the solver refuses to run (``checks.check_settings``):
numba is pinned in ``requirements.txt``.
"""

import math

import numpy as np

from plate_impact_ros.solver.kernel import (blocks, cache, elevation, etd, evaluation, runs,
                                            steps, stress)
from plate_impact_ros.solver.kernel.cache import AVAILABLE, compiled, njit
from plate_impact_ros.solver.kernel.evaluation import (evaluate_compiled, _far_wake, _gauss_point,
                                                       KUTTA_CODE, _mass_system, _modes,
                                                       _near_wake, PINNED_CODE, REAR_CODE, SCALARS,
                                                       _small_exp_cis, _solve, SQRT3)
from plate_impact_ros.solver.kernel.elevation import (_omega_at, plate_elevation, _segment_sum,
                                                      surface_elevation, wake_elevation)
from plate_impact_ros.solver.kernel.blocks import (block_leaf, block_merge, _block_points,
                                                   _compress, _compress_due, _lagrange_basis,
                                                   _usable_blocks)
from plate_impact_ros.solver.kernel.stress import stress_peaks, STRESS_STRIDE
from plate_impact_ros.solver.kernel.steps import (ABANDONED_CODE, BRACKET_SCAN,
                                                  BRILLOUIN_VILLAT_CODE,
                                                  _brillouin_villat_root, _evaluate_on,
                                                  _first_trial, _kutta_eval,
                                                  LAYOUT_FIELDS, MIXED_CODE, NO_INTERVAL, NO_ROOT,
                                                  NOT_CONVERGED, OK, OUT_OF_DOMAIN, _rear_eval,
                                                  resolve_kutta, _resolve_kutta,
                                                  _secant, SINGULAR, TRAILING_EDGE_CODE, _unpack,
                                                  WAGNER_REAR_CODE)
from plate_impact_ros.solver.kernel.runs import (ALPHA_END, contact_gaps, EDGE_END, _end_bound,
                                                 _end_of_impact, EXIT_END, _first_argmin,
                                                 kutta_run, _plain_after, _plain_step_size,
                                                 rear_run, _record_sample, _run_check,
                                                 _step_bounds)
from plate_impact_ros.solver.kernel.etd import (etd_kutta_step, etd_rear_step, frozen_memo,
                                                MEMO_DECOMPOSITIONS, phi_table)

__all__ = ['AVAILABLE', 'compiled', 'njit', 'evaluate_compiled', '_far_wake', '_gauss_point',
           'KUTTA_CODE', '_mass_system', '_modes', '_near_wake', 'PINNED_CODE', 'REAR_CODE',
           'SCALARS', '_small_exp_cis', '_solve', 'SQRT3', '_omega_at', 'plate_elevation',
           '_segment_sum', 'surface_elevation', 'wake_elevation', 'block_leaf', 'block_merge',
           '_block_points', '_compress', '_compress_due', '_lagrange_basis', '_usable_blocks',
           'stress_peaks', 'STRESS_STRIDE', 'ABANDONED_CODE', 'BRACKET_SCAN',
           'BRILLOUIN_VILLAT_CODE',
           '_brillouin_villat_root', '_evaluate_on', '_first_trial', '_kutta_eval',
           'LAYOUT_FIELDS', 'MIXED_CODE', 'NO_INTERVAL', 'NO_ROOT', 'NOT_CONVERGED', 'OK',
           'OUT_OF_DOMAIN', '_rear_eval', 'resolve_kutta', '_resolve_kutta',
           '_secant', 'SINGULAR', 'TRAILING_EDGE_CODE', '_unpack', 'WAGNER_REAR_CODE',
           'ALPHA_END', 'contact_gaps', 'EDGE_END', '_end_bound', '_end_of_impact', 'EXIT_END',
           '_first_argmin', 'kutta_run', '_plain_after',
           '_plain_step_size', 'rear_run', '_record_sample', '_run_check', '_step_bounds',
           'etd_kutta_step',
           'etd_rear_step', 'frozen_memo', 'MEMO_DECOMPOSITIONS', 'phi_table']

_MODULES = (cache, evaluation, elevation, blocks, stress, steps, runs, etd)


def compiled_in_process():
    """Return how many kernels numba compiled in this process (not loaded from its cache).

    The misses of the on-disk cache counted by the dispatchers called from Python (their
    ``stats``): 0 after a ``warm_up`` that loaded everything from the cache, above 0 after
    one that compiled (an empty or stale cache). 0 without numba.
    """
    if not AVAILABLE:
        return 0
    from numba.core.registry import CPUDispatcher
    dispatchers = {id(value): value for module in _MODULES for value in vars(module).values()
                   if isinstance(value, CPUDispatcher)}
    return sum(sum(value.stats.cache_misses.values()) for value in dispatchers.values())


def warm_up():
    """Compile the kernels, or load them from numba's cache; return the seconds it took.

    numba compiles on the first call in a process unless its on-disk cache (``__pycache__``
    beside these modules, or the user cache directory) holds the machine code: 20-170 s on
    the 2-core machine of ``docs/performance.md`` when cold (by its load), about 0.2 s from
    the cache. ``make env``, the slamming node's solver thread and the sweep call this once, so
    that no impact pays it.
    Returns 0.0 without numba.
    """
    if not AVAILABLE:
        return 0.0
    import time
    from plate_impact_ros.solver.hydro import HydroModel, KUTTA, REAR
    clock = time.perf_counter()
    model = HydroModel(0.16, 0.24, 0.28, 3)
    a, ad = model.modes.initial_coordinates(), np.zeros(3)
    x = np.array([0.0, 0.01, 0.02])
    far = (1, x[:1] - 0.5, np.zeros((4, 1)), 0.0, 0.0)     # same argument types as a run
    for kind in (KUTTA, REAR):
        for use_far in (None, far):
            model.evaluate(0.02, a, ad, 0.02, 0.05, x.copy(), np.ones(3), np.zeros(3), kind,
                           use_far)
    from plate_impact_ros.solver.wake import Wake
    blocks = Wake()
    for node in np.linspace(0.0, 1.0, 129):
        blocks.append(node, node, 1.0 - node)
    blocks.compress(3.0)                                    # block_leaf and block_merge
    empty = np.zeros(0)
    from plate_impact_ros.solver.wake import CHEB_Y, FAR_BLOCK, FAR_POINTS
    surface_elevation(np.array([0.03, 0.06]), 0.02, a, 0.02, 0.05, model.rules[0].y,
                      model.rules[0].w_root * model.rules[0].root, model.modes.lam,
                      model.modes.by_mode, x, x, x, model.quad.unit, model.quad.point_weights,
                      (empty, empty, np.zeros(0, dtype=np.int64), empty, np.zeros((4, 0)), 1.0),
                      (np.zeros((0, 4, FAR_POINTS)), 0, FAR_BLOCK), CHEB_Y)
    # the steps (etd.py) through a short solve, the rear step directly
    from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings
    from plate_impact_ros.solver.integrator import Stepper
    problem, settings = ImpactProblem(), SolverSettings(modes=3, t_end=0.002)
    solve(problem, settings)
    stepper = Stepper(problem, settings, 1e-4)
    for node in x:
        stepper.wake.append(node, 1.0, 0.0)
    stepper.resolve_kutta(0.02, a, ad, 0.05)              # the driver's single stages
    ev_rear = stepper.rear_eval(0.02, a, ad, 0.05, 0.015)
    stepper.call_compiled(etd_rear_step, REAR, 0.02, a, ad, ad, 0.015, 0.05, 0.1, 1.0,
                          np.ascontiguousarray(ev_rear.wet_mass), stepper.memo, 1e-4, REAR_CODE)
    # the compiled loop of the rear phase: one step, returned pending (steps_left = 1)
    from plate_impact_ros.solver.driver import RUN_RULES
    from plate_impact_ros.solver.integrator import END_LANDING
    from plate_impact_ros.solver.samples import SampleRecorder
    ev = stepper.rear_eval(0.02, a, ad, 0.05, 0.015)
    limits = np.array([1e-4, 0.05, 1.0, 1.0, 1.0, 1.0, math.nan, math.nan, 1e-4, -math.inf])
    # the leading-edge and alpha fractions (none), END_LANDING and d2's advance (none): the
    # driver's tuple, the same element types (numba compiles a new signature for an int in
    # place of a float)
    rules = RUN_RULES + (0.0, 0.0, END_LANDING, 0.0)
    _step_bounds(0.02, 0.015, 0.05, 2.0, 0.1, -0.1, 1e-4, 0.3, 1e-4, rules)   # the driver's
    _end_of_impact(0.02, 0.015, 0.05, 0.1, 1.0, 1e-4, rules)                   # calls
    stepper.rear_run(0.02, ev, ev.dd1, limits, SampleRecorder(3), rules)
    return time.perf_counter() - clock
