"""Sparse assembly from element matrices, with the index work done once.

:class:`Assembler` takes the element DOF map once, sorts the COO triplet
coordinates into CSR order and remembers the permutation and the run
boundaries of duplicate entries.  Each later :meth:`Assembler.matrix` call is
then a gather plus one ``np.add.reduceat``: no sorting, no ``np.add.at``, no
COO-to-CSR conversion.  This is what a parametric study re-assembling the same
mesh with new thicknesses or moduli needs.

When the DOF map is the usual node-major 6-per-node map
(:func:`cabdyn.fem.dofs.element_dofs`), the sort runs over node pairs (36 times fewer
keys), and each assembly is one product of a precomputed sparse 0/1 operator with the
element matrices viewed as rows of 6 (one element row against one node's 6 columns,
contiguous in memory and in the CSR row alike): no copy of the element matrices, and
the product's rows are the CSR data in order.  Duplicates are summed in element order,
as before.  Any other DOF map uses the scalar path (sort of all triplets, then
``np.add.reduceat``).  Timings: docs/performance.md.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from cabdyn.fem.dofs import NDOF_PER_NODE

_BLOCK = NDOF_PER_NODE


def _index_dtype(n: int) -> type:
    return np.int32 if n < np.iinfo(np.int32).max else np.int64


def _sorted_runs(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sort flat ``keys``; return (permutation, run starts, unique keys)."""
    perm = np.argsort(keys, kind="stable")
    perm = perm.astype(_index_dtype(keys.size), copy=False)
    sorted_keys = keys[perm]
    new = np.empty(sorted_keys.size, dtype=bool)
    new[:1] = True
    np.not_equal(sorted_keys[1:], sorted_keys[:-1], out=new[1:])
    starts = np.flatnonzero(new).astype(_index_dtype(keys.size), copy=False)
    return perm, starts, sorted_keys[starts]


def _node_map(dofs: np.ndarray) -> np.ndarray | None:
    """Element node indices if ``dofs`` is node-major 6 per node, else None."""
    n_el, nd = dofs.shape
    if nd % _BLOCK or n_el == 0:
        return None
    blocks = dofs.reshape(n_el, nd // _BLOCK, _BLOCK)
    first = blocks[:, :, 0]
    if np.any(first % _BLOCK) or np.any(blocks != first[:, :, None] + np.arange(_BLOCK)):
        return None
    return first // _BLOCK


def _add_lanes(base: np.ndarray) -> np.ndarray:
    """``(base[:, None] + arange(6)).ravel()`` written once in ``base``'s dtype."""
    out = np.empty((base.size, _BLOCK), dtype=base.dtype)
    np.add(base[:, None], np.arange(_BLOCK, dtype=base.dtype), out=out)
    return out.reshape(-1)


class Assembler:
    """Repeated assembly of ``(n_el, nd, nd)`` element matrices into one CSR matrix.

    Parameters
    ----------
    element_dofs : (n_el, nd) int
        Global DOF numbers of each element's local DOFs.
    ndof : int
        Size of the global matrix.

    Notes
    -----
    Index arrays are 32-bit while the triplet count allows.  Memory held:
    one permutation of the triplets (4 bytes each, or 4/36 on the block path)
    plus the CSR (or BSR) structure.
    """

    def __init__(self, element_dofs: np.ndarray, ndof: int) -> None:
        dofs = np.asarray(element_dofs, dtype=np.int64)
        if dofs.ndim != 2:
            raise ValueError(f"element_dofs must be (n_el, nd), got shape {dofs.shape}")
        if dofs.size and (dofs.min() < 0 or dofs.max() >= ndof):
            raise ValueError(
                f"element_dofs must lie in [0, {ndof}), found [{dofs.min()}, {dofs.max()}]"
            )
        self.n_elements, self.n_local = dofs.shape
        self.ndof = int(ndof)
        nodes = _node_map(dofs) if self.ndof % _BLOCK == 0 else None
        self.blocked = nodes is not None
        if self.blocked:
            self._init_structure(nodes, self.ndof // _BLOCK)
        else:
            self._init_structure(dofs, self.ndof)

    def _init_structure(self, items: np.ndarray, n: int) -> None:
        keys = (items[:, :, None] * n + items[:, None, :]).ravel()
        self._perm, self._starts, unique = _sorted_runs(keys)
        rows, cols = np.divmod(unique, n)
        counts = np.bincount(rows, minlength=n)
        if self.blocked:
            self._init_blocked(rows, cols, counts)
            return
        idx = _index_dtype(max(unique.size, n + 1))
        self._indices = cols.astype(idx)
        self._indptr = np.zeros(n + 1, dtype=idx)
        np.cumsum(counts, out=self._indptr[1:])

    def _init_blocked(self, rows: np.ndarray, cols: np.ndarray, counts: np.ndarray) -> None:
        """The segment summation operator and the CSR index arrays.

        A *segment* is one local DOF row of an element restricted to one of its nodes'
        6 columns: ``values[e, 6 a + p, 6 b : 6 b + 6]``, contiguous in memory, so the
        element matrices are a ``(n_el * 6k * k, 6)`` array of segments without a copy.
        In the CSR matrix the 6 columns of one node are contiguous too: CSR row
        ``6 i + p`` holds, for each block ``(i, j)`` of block row ``i`` (sorted ``j``),
        the 6 entries of columns ``6 j .. 6 j + 5``.  So the CSR data is a
        ``(6 n_blocks, 6)`` array of target segments, ordered by block row ``i``, then
        ``p``, then the block's rank ``r`` in its row: target ``6 ptr_i + p count_i + r``.
        ``self._sum`` is the 0/1 matrix that adds each element segment into its target;
        its rows list the sources in element order (the stable sort), the order the
        duplicates were always summed in.
        """
        b = _BLOCK
        n_blocks = rows.size
        n_pairs = self._perm.size  # (element, node a, node b) triplets of node pairs
        k = self.n_local // b
        block_ptr = np.zeros(counts.size + 1, dtype=np.int64)
        np.cumsum(counts, out=block_ptr[1:])
        rank = np.arange(n_blocks) - block_ptr[rows]
        # target segment of block u, lane p: (n_blocks, 6)
        target = (b * block_ptr[rows] + rank)[:, None] + counts[rows][:, None] * np.arange(b)
        run_len = np.diff(np.append(self._starts, n_pairs))
        seg_ptr = np.zeros(b * n_blocks + 1, dtype=np.int64)
        seg_ptr[1:][target] = run_len[:, None]
        np.cumsum(seg_ptr, out=seg_ptr)
        # sorted pair s (run u, offset o in the run) with lane p sits at seg_ptr[t(u, p)] + o
        idx = _index_dtype(max(self.n_elements * self.n_local * k, n_pairs * b) + 1)
        run = np.repeat(np.arange(n_blocks, dtype=idx), run_len)
        position = seg_ptr.astype(idx)[target][run]
        position += (np.arange(n_pairs, dtype=idx) - self._starts[run])[:, None]
        # its source segment (e, 6 a + p, b) in the (n_el * 6k * k, 6) view of the values:
        # (e * 6k + 6 a + p) * k + b = pair_base + p k with pair_base from (e, a, b)
        element, pair = np.divmod(self._perm.astype(idx), k * k)
        node_a, node_b = np.divmod(pair, k)
        pair_base = (element * k + node_a) * (b * k) + node_b
        src = np.empty(n_pairs * b, dtype=idx)
        src[position.reshape(-1)] = (pair_base[:, None] + k * np.arange(b, dtype=idx)).reshape(-1)
        self._sum = sp.csr_matrix(
            (np.ones(src.size), src, seg_ptr.astype(idx)),
            shape=(b * n_blocks, self.n_elements * self.n_local * k),
        )
        nnz_idx = _index_dtype(b * b * n_blocks + 1)
        seg_col = np.empty(b * n_blocks, dtype=nnz_idx)
        seg_col[target] = (b * cols)[:, None]
        self._indices = _add_lanes(seg_col)
        row_len = np.repeat(b * counts, b)
        self._indptr = np.zeros(row_len.size + 1, dtype=nnz_idx)
        np.cumsum(row_len, out=self._indptr[1:])
        del self._perm, self._starts

    @property
    def nnz(self) -> int:
        """Stored entries of the assembled CSR matrix."""
        return int(self._indices.size)

    def matrix(self, values: np.ndarray) -> sp.csr_matrix:
        """Sum the element matrices into the global CSR matrix.

        Parameters
        ----------
        values : (n_el, nd, nd) float
            Element matrices in the local DOF order of ``element_dofs``.

        Returns
        -------
        (ndof, ndof) scipy.sparse.csr_matrix
            Duplicates summed; canonical (sorted indices, no duplicates).  It owns
            its index arrays, so in-place operations on it (``eliminate_zeros``,
            ``sort_indices``) cannot change another matrix of the same assembler.
        """
        values = np.asarray(values, dtype=float)
        expected = (self.n_elements, self.n_local, self.n_local)
        if values.shape != expected:
            raise ValueError(f"values must have shape {expected}, got {values.shape}")
        shape = (self.ndof, self.ndof)
        if self.n_elements == 0:
            return sp.csr_matrix(shape)
        if not self.blocked:
            data = np.add.reduceat(values.reshape(-1)[self._perm], self._starts)
            return self._csr(data, shape)
        segments = values.reshape(-1, _BLOCK)  # (n_el * nd * nd / 6, 6), a view
        data = (self._sum @ segments).reshape(-1)
        return self._csr(data, shape)

    def _csr(self, data: np.ndarray, shape: tuple[int, int]) -> sp.csr_matrix:
        """A CSR matrix on copies of the shared structure (the values are already new)."""
        return sp.csr_matrix(
            (data, self._indices.copy(), self._indptr.copy()), shape=shape, copy=False
        )


def assemble(element_dofs: np.ndarray, values: np.ndarray, ndof: int) -> sp.csr_matrix:
    """One-off assembly: ``Assembler(element_dofs, ndof).matrix(values)``."""
    return Assembler(element_dofs, ndof).matrix(values)
