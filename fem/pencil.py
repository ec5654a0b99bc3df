"""The free-DOF eigenproblem's sparse matrices, built once per solve.

An eigen-solve factorises ``K - s M`` at several shifts ``s`` (the shift-invert
factor, the Sturm checkpoint, a re-estimated shift, a deflated repair).  Each
factorisation used to form ``K - s M`` by a sparse sum and then the upper
triangle that PARDISO takes by a COO round trip (sort, duplicate sums).
:class:`Pencil` builds that upper-triangular pattern once, with the values of
``K`` and of ``M`` aligned on it, so a shift costs one vector operation
(``k - s m`` on the stored entries: the same floating-point operations as the
sparse sum, hence bitwise the same matrix).

:func:`principal_submatrix` takes the rows and columns of the free DOFs of a CSR
matrix in one vectorised pass over its entries (no double fancy indexing, stored
zeros dropped on the way).

:func:`dof_groups` finds the DOFs of one node (rows of the assembled matrices with
the same stored pattern) split by the connected components of the free-DOF graph
(a flat plate's membrane and bending DOFs are uncoupled); a :class:`Pencil` given
those groups offers the quotient graph on them, on which the fill-reducing ordering
is computed (:mod:`cabdyn.fem.pardiso`) at a fraction of the cost on the DOF graph.

:func:`free_pencil` makes the whole free-DOF problem of an eigen-solve (the unknowns
kept, ``K`` and ``M`` on them, their :class:`Pencil`) as a :class:`FreePencil` that a
Sturm count and the solve after it can share (:func:`cabdyn.fem.modal.sturm_count`,
:func:`cabdyn.fem.modal.solve_modes`) instead of making it twice.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


def _row_counts(indptr: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """Number of set ``flags`` (one per stored entry) in each CSR row, ``(n,)`` int64."""
    total = np.zeros(flags.size + 1, dtype=np.int64)
    np.cumsum(flags, out=total[1:])
    return total[indptr[1:]] - total[indptr[:-1]]


def nonzero_rows(a: sp.csr_matrix) -> np.ndarray:
    """Rows of CSR ``a`` holding at least one nonzero value, ``(n,)`` bool."""
    return _row_counts(a.indptr, a.data != 0) > 0


def principal_submatrix(a: sp.csr_matrix, keep: np.ndarray) -> sp.csr_matrix:
    """``a[keep][:, keep]`` with stored zeros dropped, in canonical CSR.

    Parameters
    ----------
    a : (n, n) csr_matrix
        Canonical (sorted indices, no duplicates).
    keep : (n,) bool
        DOFs kept, in their order.

    Returns
    -------
    (m, m) csr_matrix
        ``m = keep.sum()``; row and column ``j`` are the ``j``-th kept DOF.
    """
    keep = np.asarray(keep, dtype=bool)
    lengths = np.diff(a.indptr)
    selected = np.repeat(keep, lengths)
    selected &= keep[a.indices]
    selected &= a.data != 0
    new = np.cumsum(keep) - 1
    index = np.int32 if max(int(selected.sum()), keep.size) < 2**31 - 1 else np.int64
    counts = _row_counts(a.indptr, selected)[keep]
    indptr = np.zeros(counts.size + 1, dtype=index)
    np.cumsum(counts, out=indptr[1:])
    indices = new[a.indices[selected]].astype(index)
    m = counts.size
    return sp.csr_matrix((a.data[selected], indices, indptr), shape=(m, m))


def pattern_groups(a: sp.csr_matrix, b: sp.csr_matrix | None = None) -> np.ndarray:
    """Rows of canonical CSR ``a`` (and ``b``) with the same stored pattern, ``(n,)`` labels.

    The stored pattern, exact zeros included: an assembler stores whole node blocks,
    so the DOFs of one node share it.  Rows are told apart by a random 64-bit
    weighted sum of their column indices and their length; a hash collision only
    merges two groups, which makes the ordering built on them
    (:meth:`Pencil.quotient`) somewhat worse, never invalid.
    """
    n = a.shape[0]
    rng = np.random.default_rng(0x5EED)
    weights = rng.integers(1, 2**62, size=n, dtype=np.int64)
    key = np.zeros(n, dtype=np.int64)
    for m, odd in ((a, 0x9E3779B97F4A7C15 - 2**64), (b, 0x632BE59BD9B4E019)):
        if m is None or (m is not a and np.array_equal(m.indptr, a.indptr)
                         and np.array_equal(m.indices, a.indices)):
            continue
        lengths = np.diff(m.indptr)
        rows = lengths > 0
        sums = np.zeros(n, dtype=np.int64)
        sums[rows] = np.add.reduceat(weights[m.indices], m.indptr[:-1][rows])  # wraps mod 2^64
        key = key * 31 + sums + lengths.astype(np.int64) * np.int64(odd)  # wraps as well
    _, labels = np.unique(key, return_inverse=True)
    return labels.ravel()


def upper_triangle(a: sp.csr_matrix) -> sp.csr_matrix:
    """The upper triangle (diagonal included) of canonical CSR ``a``, canonical CSR."""
    n = a.shape[0]
    rows = np.repeat(np.arange(n, dtype=a.indices.dtype), np.diff(a.indptr))
    keep = a.indices >= rows
    indptr = np.zeros(n + 1, dtype=a.indptr.dtype)
    np.cumsum(_row_counts(a.indptr, keep), out=indptr[1:])
    return sp.csr_matrix((a.data[keep], a.indices[keep], indptr), shape=a.shape)


class Pencil:
    """``K - s M`` for any shift ``s`` on one upper-triangular sparsity pattern.

    Parameters
    ----------
    K, M : (n, n) csr_matrix
        Symmetric stiffness and mass (only their upper triangles are read).

    Notes
    -----
    The pattern is the union of the upper triangles of ``K`` and ``M`` plus every
    diagonal entry (PARDISO needs the diagonal stored), built on the first
    :meth:`upper` call.  Memory: two value arrays and one index array of the upper
    triangle's entries.
    """

    def __init__(self, K: sp.csr_matrix, M: sp.csr_matrix,
                 nodes: np.ndarray | None = None) -> None:
        self.K, self.M, self.nodes = K, M, nodes
        self.groups: np.ndarray | None = None  # set by quotient()
        self.shape = K.shape
        self._pattern: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._key: bytes | None = None

    def _build(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if self.K.has_canonical_format and self.M.has_canonical_format:
            # K in the real part, M in the imaginary part of one sparse sum: the union of
            # the patterns with both value sets unchanged (stored zeros are dropped)
            z = upper_triangle(self.K) + 1j * upper_triangle(self.M)
            if np.all(z.diagonal() != 0):  # every diagonal entry stored
                z.sort_indices()
                return z.indptr, z.indices, np.ascontiguousarray(z.data.real), \
                    np.ascontiguousarray(z.data.imag)
        return self._build_general()

    def _build_general(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = self.shape[0]
        ku = sp.triu(self.K, format="coo")
        mu = sp.triu(self.M, format="coo")
        diag = np.arange(n)
        rows = np.concatenate([ku.row, mu.row, diag])
        cols = np.concatenate([ku.col, mu.col, diag])
        # K in the real part, M in the imaginary part: summing duplicates adds exact
        # zeros to the other part, so both are carried over unchanged
        data = np.concatenate([ku.data.astype(complex), 1j * mu.data, np.zeros(n, complex)])
        z = sp.csr_matrix((data, (rows, cols)), shape=self.shape)  # explicit zeros kept
        z.sort_indices()
        return z.indptr, z.indices, np.ascontiguousarray(z.data.real), \
            np.ascontiguousarray(z.data.imag)

    def _ensure(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if self._pattern is None:
            self._pattern = self._build()
        return self._pattern

    def upper(self, shift: float) -> sp.csr_matrix:
        """Canonical upper triangle of ``K - shift M``, every diagonal entry stored.

        The index arrays are shared between shifts: do not modify them.
        """
        indptr, indices, k, m = self._ensure()
        return sp.csr_matrix((k - shift * m, indices, indptr), shape=self.shape, copy=False)

    @property
    def key(self) -> bytes:
        """A digest of the upper-triangular pattern (the same for every shift)."""
        if self._key is None:
            indptr, indices, _, _ = self._ensure()
            self._key = (hashlib.sha1(np.ascontiguousarray(indptr)).digest()
                         + hashlib.sha1(np.ascontiguousarray(indices)).digest())
        return self._key

    def quotient(self) -> sp.csr_matrix | None:
        """The pattern's graph on groups of unknowns, for a fill-reducing ordering.

        A group is the unknowns of one node (``nodes``) that are connected in the
        pattern's graph (a flat plate's membrane and bending unknowns are not: kept
        together, their elimination would interleave two independent trees).  Sets
        :attr:`groups` (``(n,)`` labels) and returns the groups' graph, ``(g, g)``
        canonical CSR upper triangle of ones with the diagonal stored; ``None``
        without ``nodes`` or when grouping would not halve the graph's order.
        """
        from scipy.sparse.csgraph import connected_components

        if self.nodes is None or self.shape[0] == 0:
            return None
        indptr, indices, _, _ = self._ensure()
        n = self.shape[0]
        graph = sp.csr_matrix((np.ones(indices.size, dtype=np.int8), indices, indptr),
                              shape=self.shape)
        _, component = connected_components(graph, directed=False)
        _, g = np.unique(self.nodes.astype(np.int64) * n + component, return_inverse=True)
        g = g.ravel()
        count = int(g.max()) + 1
        if 2 * count > n:
            return None
        rows = np.repeat(g, np.diff(indptr))
        cols = g[indices]
        lo, hi = np.minimum(rows, cols), np.maximum(rows, cols)
        ones = np.ones(lo.size)
        q = sp.csr_matrix((ones, (lo, hi)), shape=(count, count))
        q.sum_duplicates()  # also sorts the indices
        q.data[:] = 1.0
        self.groups = g
        return q

    def at(self, shift: float) -> Shifted:
        """``K - shift M``, formed only in the layout the factorisation asks for."""
        return Shifted(self, float(shift))


class Shifted:
    """``K - shift M`` of a :class:`Pencil`, accepted by :func:`cabdyn.fem.linalg.factorize`."""

    def __init__(self, pencil: Pencil, shift: float) -> None:
        self.pencil, self.shift = pencil, shift
        self.shape = pencil.shape

    def upper(self) -> sp.csr_matrix:
        """Canonical upper triangle with the diagonal stored (:meth:`Pencil.upper`)."""
        return self.pencil.upper(self.shift)

    def tocsr(self) -> sp.csr_matrix:
        """The full matrix."""
        return sp.csr_matrix(self.pencil.K - self.shift * self.pencil.M)


@dataclass(frozen=True, eq=False)
class FreePencil:
    """The free-DOF problem of an eigen-solve of ``K``, ``M`` with ``fixed`` DOFs.

    Attributes
    ----------
    K, M : (n, n) sparse
        The matrices it is made of (:func:`free_pencil`'s arguments, kept to check that a
        solve given this pencil solves them).
    fixed : (n,) bool or (m,) int or None
        The fixed DOFs it was made with, as given.
    free : (n,) bool
        The unknowns kept: neither fixed nor empty (no stored nonzero in ``K`` or ``M``).
    kf, mf : (f, f) csr_matrix
        ``K`` and ``M`` on the kept unknowns, stored zeros dropped.
    pencil : Pencil
        ``kf - s mf``, with the node groups of its fill-reducing ordering; its pattern is
        built by the first factorisation and kept for the next.
    source : object or None
        What ``K`` and ``M`` are the matrices of (a caller's check that the pencil is of
        the system it solves; :func:`cabdyn.fem.analysis.modal_analysis`).
    """

    K: sp.spmatrix
    M: sp.spmatrix
    fixed: np.ndarray | None
    free: np.ndarray
    kf: sp.csr_matrix
    mf: sp.csr_matrix
    pencil: Pencil
    source: object = None

    def check(self, K: sp.spmatrix, M: sp.spmatrix, fixed: np.ndarray | None) -> None:
        """Raise ``ValueError`` unless the pencil was made of these very matrices and DOFs."""
        n = K.shape[0]
        if not (K is self.K and M is self.M and (
                fixed is self.fixed
                or np.array_equal(fixed_mask(fixed, n), fixed_mask(self.fixed, n)))):
            raise ValueError("pencil: made of other matrices or fixed DOFs than those solved "
                             "(expected free_pencil(K, M, fixed) of these)")


def fixed_mask(fixed: np.ndarray | None, n: int) -> np.ndarray:
    """``fixed`` (a ``(n,)`` bool mask, DOF indices or ``None``) as a new ``(n,)`` bool mask."""
    mask = np.zeros(n, dtype=bool)
    if fixed is None:
        return mask
    fixed = np.asarray(fixed)
    if fixed.dtype == bool:
        if fixed.shape != (n,):
            raise ValueError(f"fixed mask must have shape ({n},), got {fixed.shape}")
        return fixed.copy()
    mask[fixed.astype(np.int64)] = True
    return mask


def canonical(a: sp.spmatrix) -> sp.csr_matrix:
    """CSR with sorted indices and no duplicates (a copy only when needed)."""
    a = sp.csr_matrix(a)
    if not a.has_canonical_format:
        a = a.copy()
        a.sum_duplicates()
    return a


def free_pencil(K: sp.spmatrix, M: sp.spmatrix, fixed: np.ndarray | None = None, *,
                source: object = None) -> FreePencil:
    """The unknowns an eigen-solve keeps (neither ``fixed`` nor empty), ``K`` and ``M`` on
    them and their pencil.

    Parameters
    ----------
    K, M : (n, n) sparse, symmetric
    fixed : (n,) bool or (m,) int, optional
    source : object, optional
        Kept as :attr:`FreePencil.source`.

    Returns
    -------
    FreePencil
    """
    Kc, Mc = canonical(K), canonical(M)
    empty = ~(nonzero_rows(Kc) | nonzero_rows(Mc))  # no stored nonzero: no energy
    free = ~(fixed_mask(fixed, Kc.shape[0]) | empty)
    # assembled matrices store exact zeros (M ~6x its nonzeros on shells): dropped here
    kf = principal_submatrix(Kc, free)
    mf = principal_submatrix(Mc, free)
    return FreePencil(K, M, fixed, free, kf, mf, Pencil(kf, mf, pattern_groups(Kc, Mc)[free]),
                      source)
