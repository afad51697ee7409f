"""The wake ``0 < x < d1``: linear splines for ``phibar_x`` and ``A`` and product integration.

``phibar_x(x)`` (eq. 6) and the history term ``A(x)`` of the displacement potential
(``Phi_x = t phibar_x + A`` in the wake, eqs. 17-18) are linear splines with one node per time
step at the separation point (model.md 3.3). The wake integrals of eqs. (14), (17)-(19) and of
the contact-point derivatives have the form ``int_0^{d1} (d1-xi)^a (d2-xi)^b f(xi) dxi`` with
``a = +-1/2`` and ``b`` in {-3/2, -1/2, 1/2}. They are computed as ``sum_j W_j f_j`` with
"hat" weights ``W_j = int (d1-xi)^a (d2-xi)^b h_j(xi) dxi`` (``h_j`` the spline basis): on
each segment the substitution ``d1 - xi = v^2`` removes the square-root end singularity and
Gauss-Legendre in ``v`` integrates the rest (model.md 1.8).

The node arrays grow by one node per step; they are kept in preallocated buffers.

Far-field compression (cost of a step independent of the history): the kernels are smooth
away from ``d1`` (their singularities are at ``d1`` and ``d2 > d1``). The committed nodes far
behind ``d1`` are grouped into blocks ``[x_i0, x_i1]`` with ``d1 - x_i1 >= FAR_SEPARATION
(x_i1 - x_i0)``; on a block the kernel is replaced by its interpolant at ``FAR_POINTS``
Chebyshev points ``xi_q``, so ``int_block k f = sum_q k(xi_q) nu_q`` with the block's moments
``nu_q = int_block l_q f dxi`` (``l_q`` the Lagrange basis), computed once, exactly for the
linear spline ``f``. The interpolation error decays like ``rho^-FAR_POINTS`` with ``rho = 3 +
sqrt 8`` at the separation 1 (estimated below 1e-15 relative for 24 points;
``test_wake_compression.py`` checks 1e-12 against the product integration). Blocks start with
``FAR_BLOCK`` segments and merge pairwise (a binary counter: the moments of the union follow
exactly from the children's, ``nu^parent_q = sum_r l^parent_q(xi^child_r) nu^child_r``), so a
wake of ``n`` nodes costs ``O(log n)`` blocks plus at most ``2 FAR_BLOCK`` near segments.
"""

import functools

import numpy as np

from plate_impact_ros.solver import kernel

FAR_POINTS = 24           # Chebyshev points per far block
FAR_BLOCK = 32            # segments in the smallest block
FAR_SEPARATION = 1.0      # a block is used while d1 - x_end >= FAR_SEPARATION * width
_ANGLES = (2.0 * np.arange(FAR_POINTS) + 1.0) * np.pi / (2.0 * FAR_POINTS)
_CHEB_Y = np.cos(_ANGLES)
_CHEB_BARY = (-1.0) ** np.arange(FAR_POINTS) * np.sin(_ANGLES)     # barycentric weights
_LEAF_GAUSS = np.polynomial.legendre.leggauss(FAR_POINTS // 2 + 1)  # exact: degree 24
# l_q = sum_m CHEB_TO_VALUES[m, q] T_m: the Lagrange basis of the points in Chebyshev
# polynomials, (2/P) T_m(y_q) with the m = 0 row halved (discrete orthogonality of T_m on the
# points of the first kind); kernel.block_leaf sums the moments of T_m and converts them
CHEB_TO_VALUES = np.cos(np.outer(np.arange(FAR_POINTS), _ANGLES)) * (2.0 / FAR_POINTS)
CHEB_TO_VALUES[0] *= 0.5
LEAF_RULE = (_CHEB_Y, _CHEB_BARY, CHEB_TO_VALUES) + _LEAF_GAUSS  # the compiled compression
CHEB_Y = _CHEB_Y            # the blocks' Chebyshev points on [-1, 1] (free_surface.py)


class FarBlock:
    """One compressed block: nodes ``i0..i1``, Chebyshev points ``xq`` and moments ``nu``.

    ``nu`` has four rows, the moments ``int_block l_q f`` of ``f = phibar_x``, ``A`` and of
    their (piecewise constant) derivatives.
    """

    __slots__ = ('i0', 'i1', 'segments', 'low', 'high', 'xq', 'nu')

    def __init__(self, i0, i1, low, high, nu):
        self.i0, self.i1, self.segments = i0, i1, i1 - i0
        self.low, self.high = low, high
        self.xq = 0.5 * (low + high) + 0.5 * (high - low) * _CHEB_Y
        self.nu = nu

    @classmethod
    def leaf(cls, x, phi, big_a, i0, i1):
        """Block of the segments ``i0..i1`` with moments by Gauss-Legendre (exact).

        ``kernel.block_leaf``: the moments of the Chebyshev polynomials, converted to the
        Lagrange basis by ``CHEB_TO_VALUES``.
        """
        nu = kernel.block_leaf(x, phi, big_a, i0, i1, CHEB_TO_VALUES, *_LEAF_GAUSS)
        return cls(i0, i1, float(x[i0]), float(x[i1]), nu)

    @classmethod
    def merge(cls, first, second):
        """Block of two adjacent blocks; moments from the children's (``kernel.block_merge``)."""
        low, high = first.low, second.high
        nu = kernel.block_merge(first.nu, first.xq, second.nu, second.xq, low, high,
                                _CHEB_Y, _CHEB_BARY)
        return cls(first.i0, second.i1, low, high, nu)

    def usable(self, d1):
        """Return True if the block is far enough from ``d1`` for its interpolant."""
        return d1 - self.high >= FAR_SEPARATION * (self.high - self.low)


class Wake:
    """Spline nodes ``x_j`` with ``phibar_x`` and ``A`` values, in growable buffers."""

    def __init__(self, capacity=1024):
        self.x = np.empty(capacity)
        self.phi = np.empty(capacity)
        self.big_a = np.empty(capacity)
        self.count = 0
        self._blocks = []         # FarBlock list covering nodes 0..blocks[-1].i1 (None: not
        # built yet from set_blocks' arrays, which block_arrays() then holds)
        # the moments of every leaf (FAR_BLOCK segments, leaf l from node l FAR_BLOCK) of the
        # blocks: leaves tile 0..blocks[-1].i1, since blocks start and end on leaf bounds
        self.leaf_nu = np.empty((capacity // FAR_BLOCK + 2, 4, FAR_POINTS))
        self._blocks_changed()

    @property
    def blocks(self):
        """Return the far blocks, a ``FarBlock`` list (``set_blocks``' built when first used)."""
        if self._blocks is None:
            low, high, last, _xq, nu = self._arrays
            starts = [0] + [int(v) for v in last[:-1]]
            self._blocks = [
                FarBlock(i0, int(i1), float(lo), float(hi),
                         np.ascontiguousarray(nu[:, b * FAR_POINTS:(b + 1) * FAR_POINTS]))
                for b, (i0, i1, lo, hi) in enumerate(zip(starts, last, low, high))]
        return self._blocks

    @blocks.setter
    def blocks(self, blocks):
        self._blocks = blocks

    def _last_blocked(self):
        """Return the last node of the last block (0 without blocks)."""
        if self._blocks is None:
            last = self._arrays[2]
            return int(last[-1]) if last.size else 0
        return self._blocks[-1].i1 if self._blocks else 0

    def _blocks_changed(self):
        """Drop what is derived from the blocks (after a new leaf, a merge, a truncation)."""
        self._far = None          # cached concatenation of the blocks' points and moments
        self._checked = None      # (d1, leading usable blocks) of the last count (far_field)
        self._arrays = None       # the blocks as arrays (block_arrays)

    def _grow(self, needed):
        if needed <= self.x.size:
            return
        size = max(needed, 2 * self.x.size)
        for name in ('x', 'phi', 'big_a'):
            old = getattr(self, name)
            new = np.empty(size)
            new[:self.count] = old[:self.count]
            setattr(self, name, new)
        leaves = np.empty((size // FAR_BLOCK + 2, 4, FAR_POINTS))
        leaves[:self.leaf_nu.shape[0]] = self.leaf_nu
        self.leaf_nu = leaves

    def append(self, x, phi, big_a):
        """Commit a node (``x`` must exceed the last node)."""
        self._grow(self.count + 2)
        self.x[self.count] = x
        self.phi[self.count] = phi
        self.big_a[self.count] = big_a
        self.count += 1

    def set_last(self, phi, big_a):
        """Overwrite the values at the last node."""
        self.phi[self.count - 1] = phi
        self.big_a[self.count - 1] = big_a

    def view(self, extra=0):
        """Return ``(x, phi, A)`` views over the committed nodes plus ``extra`` free slots."""
        self._grow(self.count + extra + 1)
        end = self.count + extra
        return self.x[:end], self.phi[:end], self.big_a[:end]

    def values_at(self, x):
        """Linear-spline values ``(phibar_x, A)`` at ``x`` (end values beyond the last node)."""
        n = self.count
        return (float(np.interp(x, self.x[:n], self.phi[:n])),
                float(np.interp(x, self.x[:n], self.big_a[:n])))

    def truncate(self, x):
        """Drop the nodes at or beyond ``x`` and end the spline with an interpolated node at x.

        Used when the wetted region grows backwards (rear Wagner phase) and when a Kutta
        phase restarts from a separation point behind the last node.
        """
        n = self.count
        phi, big_a = self.values_at(x)
        keep = int(np.searchsorted(self.x[:n], x, side='left'))
        self.count = keep
        if keep > 0 and x - self.x[keep - 1] <= 1e-14:
            self.count = keep - 1
        self.append(x, phi, big_a)
        if self._last_blocked() > self.count - 2:
            self.blocks = [b for b in self.blocks if b.i1 <= self.count - 2]
            self._blocks_changed()

    def compress(self, d1):
        """Group far committed nodes into blocks (see the module docstring) for this ``d1``.

        Never includes the last node (its values may still be re-solved).
        """
        blocks = self.blocks
        start = blocks[-1].i1 if blocks else 0
        while start + FAR_BLOCK <= self.count - 2:
            end = start + FAR_BLOCK
            if d1 - self.x[end] < FAR_SEPARATION * (self.x[end] - self.x[start]):
                break
            blocks.append(FarBlock.leaf(self.x, self.phi, self.big_a, start, end))
            self.leaf_nu[start // FAR_BLOCK] = blocks[-1].nu
            self._blocks_changed()
            start = end
        # merge equal neighbours once their union is far enough (sizes fall towards d1)
        i = len(blocks) - 2
        while i >= 0:
            first, second = blocks[i], blocks[i + 1]
            if (first.segments == second.segments
                    and d1 - second.high >= FAR_SEPARATION * (second.high - first.low)):
                blocks[i:i + 2] = [FarBlock.merge(first, second)]
                self._blocks_changed()
                i = min(i, len(blocks) - 2)
            else:
                i -= 1

    def set_blocks(self, arrays):
        """Replace the blocks by those of ``kernel.kutta_run``'s compressions.

        ``arrays`` as ``block_arrays()`` gives them, kept as ``block_arrays``'s cache (the
        concatenation it would build again); the ``FarBlock`` objects are rebuilt from their
        ends and moments (the same points) only where the Python code uses them (``blocks``),
        not after every run.
        """
        self._blocks = None
        self._blocks_changed()
        self._arrays = tuple(arrays[:5])

    def far_field(self, d1):
        """Return the far wake usable at ``d1``, or None.

        A tuple ``(i_near, xq, nu, phi0, a0)``: the first node of the near part (integrated
        node by node), the blocks' points and moments (4 rows, see ``FarBlock``) and the
        values at the first node ``x = 0``.

        The leading usable blocks are counted once per change: a block usable at ``d1``
        stays usable for every larger ``d1`` (``usable`` is monotone, also in floating
        point), so the count found at ``d1_checked`` holds at ``d1 >= d1_checked`` while the
        next block is still unusable.
        """
        blocks = self.blocks
        if not blocks:
            return None
        checked = self._checked
        if (checked is not None and d1 >= checked[0]
                and (checked[1] == len(blocks) or not blocks[checked[1]].usable(d1))):
            usable = checked[1]
        else:
            usable = 0
            for block in blocks:
                if not block.usable(d1):
                    break
                usable += 1
            self._checked = (d1, usable)
        if usable == 0:
            return None
        far = self._far
        if far is None or far[0] != usable:
            _low, _high, last, xq, nu, phi0, a0 = self.block_arrays()[:7]
            points = usable * FAR_POINTS          # the leading blocks' points and moments
            far = (usable, int(last[usable - 1]), xq[:points],
                   np.ascontiguousarray(nu[:, :points]), phi0, a0)
            self._far = far
        return far[1:]

    def leaf_arrays(self):
        """Return ``(leaf_nu, leaf_count, FAR_BLOCK)`` for ``kernel.wake_elevation``.

        The moments of the leaves that tile the blocks (their first ``leaf_count``).
        """
        return self.leaf_nu, self._last_blocked() // FAR_BLOCK, FAR_BLOCK

    def block_arrays(self):
        """Return the far blocks as arrays for the compiled step (``kernel.kutta_step``).

        ``(low, high, i1, xq, nu, phi0, a0, FAR_SEPARATION, FAR_POINTS)``: the blocks' ends
        and last nodes, all their points and moments concatenated in block order (the
        leading ``k`` blocks are ``xq[:k P]``, ``nu[:, :k P]``, as ``far_field`` gives them),
        and the values at the first node. Rebuilt when the blocks change.
        """
        if self._arrays is None:
            blocks = self.blocks
            self._arrays = (np.array([b.low for b in blocks], dtype=float),
                            np.array([b.high for b in blocks], dtype=float),
                            np.array([b.i1 for b in blocks], dtype=np.int64),
                            np.concatenate([b.xq for b in blocks]) if blocks else np.zeros(0),
                            (np.concatenate([b.nu for b in blocks], axis=1) if blocks
                             else np.zeros((4, 0))))
        return self._arrays + (float(self.phi[0]), float(self.big_a[0]), FAR_SEPARATION,
                               FAR_POINTS)

    def copy(self):
        """Make an independent copy of the wake (used for trial steps)."""
        other = Wake(self.x.size)
        n = self.count
        other.x[:n] = self.x[:n]
        other.phi[:n] = self.phi[:n]
        other.big_a[:n] = self.big_a[:n]
        other.count = n
        other.blocks = list(self.blocks)
        other.leaf_nu = self.leaf_nu.copy()
        return other


@functools.lru_cache(maxsize=None)
def _gauss_legendre(points):
    """Return the Gauss-Legendre nodes and weights on [-1, 1], once a process (read-only)."""
    nodes, weights = np.polynomial.legendre.leggauss(points)
    nodes.flags.writeable = weights.flags.writeable = False
    return nodes, weights


class WakeQuadrature:
    """Hat and box weights of ``(d1-xi)^a (d2-xi)^b`` on a linear spline over ``[0, d1]``.

    Parameters
    ----------
    points : int
        Gauss-Legendre points per segment (in ``v = sqrt(d1 - xi)``).
    """

    def __init__(self, points=4):
        nodes, weights = _gauss_legendre(points)
        self.unit = 0.5 * (nodes + 1.0)      # on [0, 1]
        self.unit_weights = 0.5 * weights
        self.point_weights = 2.0 * self.unit_weights     # dxi = 2 v dv, one per point
        self.weights2 = self.point_weights[:, None]

    def prepare(self, x, d1, d2):
        """Return the per-segment sample data for nodes ``x`` (ascending, ``x[-1] <= d1``).

        Returns a tuple ``(tau, base_minus, base_plus, gap)`` of arrays of shape
        ``(points, segments)``: at each Gauss point of each segment, ``tau`` is the local
        spline coordinate, ``base_minus`` the factor ``(d1-xi)^{-1/2} dxi`` and ``base_plus``
        the factor ``(d1-xi)^{1/2} dxi`` (Gauss weights and Jacobian included), and
        ``gap = d2 - xi``.
        """
        root = np.sqrt(np.maximum(d1 - x, 0.0))
        va, vb = root[:-1], root[1:]
        span = va - vb
        v = vb + self.unit[:, None] * span
        v2 = v * v
        left = d1 - x[:-1]                          # xi - x_j = (d1 - x_j) - v^2
        tau = (left - v2) / (x[1:] - x[:-1])
        base_minus = self.weights2 * span           # dxi = 2 v dv; (d1-xi)^{-1/2} = 1/v
        base_plus = base_minus * v2
        gap = (d2 - d1) + v2
        return tau, base_minus, base_plus, gap

    @staticmethod
    def hat(tau, factor):
        """Hat weights (one per node) of the sampled integrand ``factor``."""
        total = factor.sum(axis=0)
        right = (factor * tau).sum(axis=0)
        out = np.empty(total.size + 1)
        out[:-1] = total - right
        out[-1] = 0.0
        out[1:] += right
        return out

    @staticmethod
    def sample(tau, values, out=None):
        """Return the linear spline of node ``values`` at the Gauss points (``f_j + tau df_j``)."""
        out = np.multiply(tau, values[1:] - values[:-1], out=out)
        out += values[:-1]
        return out

    @staticmethod
    def integral(factor, sampled):
        """Return ``sum_j W_j f_j`` for the hat weights ``W`` of ``factor`` (``hat @ f``).

        ``sampled`` is ``sample(tau, f)``: the sum over Gauss points of factor times the
        spline. ``einsum``, not a BLAS dot: OpenBLAS threads a long ``ddot``, and waking its
        threads between evaluations costs ~0.3 ms per call on a loaded 2-core machine.
        """
        return float(np.einsum('ij,ij->', factor, sampled))

    @staticmethod
    def box(factor):
        """Box weights (one per segment) of ``factor``: integrals of piecewise constants."""
        return factor.sum(axis=0)
