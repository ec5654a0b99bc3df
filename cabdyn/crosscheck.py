"""Correlation of finite-element modes with the modes of the 6-DOF lumped model.

Every FE mode ``phi`` is projected M-orthogonally onto the six rigid-body
vectors ``Phi_r`` about the centroid,

    q = (Phi_r^T M Phi_r)^-1 Phi_r^T M phi = M_r^-1 Phi_r^T M phi,

which gives its rigid-body 6-vector ``q`` (comparable with a lumped mode) and
its rigid fraction ``q^T M_r q / phi^T M phi`` (the share of its kinetic
energy carried by rigid-body motion).  Lumped and projected FE modes are then
compared with the modal assurance criterion (MAC) and its mass-weighted
variant, and paired one-to-one by maximising the total MAC over the FE modes
whose rigid fraction exceeds a threshold; the others are structural modes.

Everything here is pure numpy/scipy.  The theory is in ``docs/crosscheck.md``.

References
----------
.. [1] Allemang, R. J., "The modal assurance criterion - twenty years of use
   and abuse", *Sound and Vibration* 37(8), 14-23, 2003.
.. [2] NASA-STD-5002, *Load analyses of spacecraft and payloads*, 1996
   (cross-orthogonality criteria 0.95 / 0.05 and 0.90 / 0.10).
.. [3] Kuhn, H. W., "The Hungarian method for the assignment problem",
   *Naval Research Logistics Quarterly* 2, 83-97, 1955.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linear_sum_assignment

#: Default rigid fraction above which an FE mode may be paired with a lumped mode.
#: A mount mode that couples with a panel or frame mode of nearby frequency splits
#: into two FE modes carrying roughly half of the rigid motion each; 0.3 keeps both
#: candidates while pure panel modes (rigid fraction of a few per cent) stay out.
RIGID_THRESHOLD = 0.3

#: Smallest MAC of an accepted pair: an assignment below it is no correlation.
MIN_PAIR_MAC = 0.5


@dataclass(frozen=True, eq=False)
class RigidProjection:
    """FE modes expressed in the 6 rigid-body DOF about the reference point.

    Attributes
    ----------
    q : (6, n) float
        Rigid-body coordinates ``[x, y, z, rx, ry, rz]`` of each mode [m, rad per
        unit modal amplitude].
    rigid_fraction : (n,) float
        ``q^T M_r q / phi^T M phi``, in [0, 1].
    M_r : (6, 6) float [kg, kg m, kg m^2]
        ``Phi_r^T M Phi_r``: the rigid-body mass matrix about the reference point.
    modal_mass : (n,) float
        ``phi^T M phi`` of each mode.
    """

    q: np.ndarray
    rigid_fraction: np.ndarray
    M_r: np.ndarray
    modal_mass: np.ndarray


def rigid_projection(shapes: np.ndarray, M: np.ndarray | sp.spmatrix,
                     rigid: np.ndarray) -> RigidProjection:
    """M-orthogonal projection of mode shapes onto the rigid-body vectors.

    Parameters
    ----------
    shapes : (ndof, n) float
        Mode shapes (any normalisation), in the same DOF space as ``M``.
    M : (ndof, ndof) array or scipy sparse matrix
        Mass matrix.
    rigid : (ndof, 6) float
        Rigid-body vectors about the reference point (unit x, y, z, rx, ry, rz).

    Returns
    -------
    RigidProjection
    """
    shapes = np.asarray(shapes, dtype=float)
    if shapes.ndim == 1:
        shapes = shapes[:, None]
    MR = np.asarray(M @ rigid)                       # (ndof, 6)
    M_r = rigid.T @ MR
    M_r = 0.5 * (M_r + M_r.T)                        # symmetric to rounding
    q = np.linalg.solve(M_r, MR.T @ shapes)          # (6, n)
    modal_mass = np.einsum("in,in->n", shapes, np.asarray(M @ shapes))
    rigid_mass = np.einsum("in,ij,jn->n", q, M_r, q)
    fraction = np.clip(rigid_mass / modal_mass, 0.0, 1.0)
    return RigidProjection(q=q, rigid_fraction=fraction, M_r=M_r, modal_mass=modal_mass)


def energy_share(lumped_shapes: np.ndarray, projection: RigidProjection) -> np.ndarray:
    """Share of each lumped mode's kinetic energy carried by each FE mode.

    The lumped mode ``q_l``, expanded on the mesh as the rigid motion
    ``Phi_r q_l``, is correlated with the full FE mode ``phi``:

        E_lj = (q_l^T Phi_r^T M phi_j)^2 / ((q_l^T M_r q_l)(phi_j^T M phi_j))
             = weighted_MAC(q_l, q_j) * rigid_fraction_j,

    the squared full-field cross-orthogonality.  Over a complete set of FE
    modes each row sums to 1, so ``E_lj`` tells how a mount mode is split
    among FE modes when the cab's flexibility couples it with structural modes.

    Parameters
    ----------
    lumped_shapes : (6, p) float
        Lumped modes ``[x, y, z, rx, ry, rz]`` about the projection's reference point.
    projection : RigidProjection
        Of ``n`` FE modes.

    Returns
    -------
    (p, n) float in [0, 1]
    """
    a = _columns(np.asarray(lumped_shapes, dtype=float))
    Wq = projection.M_r @ projection.q
    num = (a.T @ Wq) ** 2
    na = np.einsum("ip,ij,jp->p", a, projection.M_r, a)
    return np.clip(num / np.outer(na, projection.modal_mass), 0.0, 1.0)


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between two sets of vectors.

    ``MAC_ij = |a_i^H b_j|^2 / ((a_i^H a_i)(b_j^H b_j))``.

    Parameters
    ----------
    a : (m, p) float or complex
        Columns are the vectors of the first set.
    b : (m, n) float or complex

    Returns
    -------
    (p, n) float in [0, 1]
    """
    return weighted_mac(a, b, None)


def weighted_mac(a: np.ndarray, b: np.ndarray, W: np.ndarray | None) -> np.ndarray:
    """Mass-weighted MAC ``|a_i^H W b_j|^2 / ((a_i^H W a_i)(b_j^H W b_j))``.

    Parameters
    ----------
    a : (m, p) float or complex
    b : (m, n) float or complex
    W : (m, m) float, symmetric positive definite, or None for the identity

    Returns
    -------
    (p, n) float in [0, 1]
        Equal to the square of :func:`cross_orthogonality` for real vectors.
    """
    a, b = _columns(a), _columns(b)
    Wb = b if W is None else W @ b
    Wa = a if W is None else W @ a
    num = np.abs(a.conj().T @ Wb) ** 2
    na = np.real(np.einsum("ip,ip->p", a.conj(), Wa))
    nb = np.real(np.einsum("in,in->n", b.conj(), Wb))
    return np.clip(num / np.outer(na, nb), 0.0, 1.0)


def cross_orthogonality(a: np.ndarray, b: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Normalised cross-orthogonality ``X_ij = a_i^T W b_j / sqrt(a_i^T W a_i b_j^T W b_j)``.

    For mass-normalised modes this is ``Phi_a^T M Phi_b``; the sign shows the
    relative phase of the paired modes.

    Parameters
    ----------
    a : (m, p) float
    b : (m, n) float
    W : (m, m) float, symmetric positive definite

    Returns
    -------
    (p, n) float in [-1, 1]
    """
    a, b = _columns(a), _columns(b)
    X = a.T @ W @ b
    na = np.sqrt(np.einsum("ip,ij,jp->p", a, W, a))
    nb = np.sqrt(np.einsum("in,ij,jn->n", b, W, b))
    return np.clip(X / np.outer(na, nb), -1.0, 1.0)


@dataclass(frozen=True)
class Pair:
    """One lumped mode paired with one FE mode.

    Attributes
    ----------
    lumped, fe : int
        0-based indices into the lumped and FE frequency lists.
    mac : float
        MAC of the two 6-vectors.
    frequency_error_pct : float [%]
        ``100 (f_FE - f_lumped) / f_lumped``; NaN for a lumped mode at 0 Hz.
    """

    lumped: int
    fe: int
    mac: float
    frequency_error_pct: float


def pair_modes(
    mac_matrix: np.ndarray,
    lumped_frequencies_hz: np.ndarray,
    fe_frequencies_hz: np.ndarray,
    rigid_fraction: np.ndarray,
    threshold: float = RIGID_THRESHOLD,
    min_mac: float = MIN_PAIR_MAC,
) -> tuple[Pair, ...]:
    """One-to-one pairing of lumped and FE modes maximising the total MAC.

    Only FE modes with ``rigid_fraction > threshold`` take part; the
    assignment (Hungarian algorithm) maximises the sum of the MAC values of the
    pairs, and assigned pairs with a MAC below ``min_mac`` are dropped.  When
    fewer eligible FE modes than lumped modes exist, or the best partner is
    uncorrelated, some lumped modes stay unpaired.

    Parameters
    ----------
    mac_matrix : (p, n) float
        MAC of lumped mode i with FE mode j.
    lumped_frequencies_hz : (p,) float [Hz]
    fe_frequencies_hz : (n,) float [Hz]
    rigid_fraction : (n,) float
    threshold : float
    min_mac : float

    Returns
    -------
    tuple of Pair
        Sorted by lumped-mode index; the frequency error of a lumped mode at
        0 Hz is NaN (``None`` in JSON).
    """
    mac_matrix = np.asarray(mac_matrix, dtype=float)
    eligible = np.flatnonzero(np.asarray(rigid_fraction) > threshold)
    if eligible.size == 0:
        return ()
    rows, cols = linear_sum_assignment(-mac_matrix[:, eligible])
    pairs = []
    for i, jj in zip(rows, cols):
        j = int(eligible[jj])
        if mac_matrix[i, j] < min_mac:
            continue
        f_l, f_fe = float(lumped_frequencies_hz[i]), float(fe_frequencies_hz[j])
        error = 100.0 * (f_fe - f_l) / f_l if f_l > 0.0 else float("nan")
        pairs.append(Pair(lumped=int(i), fe=j, mac=float(mac_matrix[i, j]),
                          frequency_error_pct=error))
    return tuple(sorted(pairs, key=lambda p: p.lumped))


@dataclass(frozen=True, eq=False)
class Comparison:
    """The full cross-check of a lumped model against an FE model.

    Attributes
    ----------
    lumped_frequencies_hz : (p,) float [Hz]
    fe_frequencies_hz : (n,) float [Hz]
    lumped_shapes : (6, p) float
    projection : RigidProjection
        The FE modes projected on the rigid-body DOF (``q`` is (6, n)).
    mac : (p, n) float
        MAC of the lumped 6-vectors with the projected FE 6-vectors.
    weighted_mac : (p, n) float
        As ``mac`` with the rigid-body mass ``M_r`` as weight.
    cross_orthogonality : (p, n) float
        Signed, normalised ``q_lumped^T M_r q_fe``.
    energy_share : (p, n) float
        Share of each lumped mode's kinetic energy in each FE mode
        (:func:`energy_share`).
    pairs : tuple of Pair
    threshold : float
        Rigid fraction above which FE modes were eligible for pairing.
    min_mac : float
        Smallest MAC of an accepted pair.
    """

    lumped_frequencies_hz: np.ndarray
    fe_frequencies_hz: np.ndarray
    lumped_shapes: np.ndarray
    projection: RigidProjection
    mac: np.ndarray
    weighted_mac: np.ndarray
    cross_orthogonality: np.ndarray
    energy_share: np.ndarray
    pairs: tuple[Pair, ...]
    threshold: float
    min_mac: float = MIN_PAIR_MAC

    @property
    def rigid_fraction(self) -> np.ndarray:
        """(n,) float: rigid fraction of every FE mode."""
        return self.projection.rigid_fraction

    @property
    def paired_fe(self) -> np.ndarray:
        """Indices of the FE modes that were paired, in lumped-mode order."""
        return np.array([p.fe for p in self.pairs], dtype=int)

    @property
    def structural(self) -> np.ndarray:
        """Indices of the FE modes at or below the rigid-fraction threshold (never paired)."""
        return np.flatnonzero(self.rigid_fraction <= self.threshold)

    @property
    def unpaired_rigid(self) -> np.ndarray:
        """Indices of FE modes above the threshold that found no lumped partner."""
        high = np.flatnonzero(self.rigid_fraction > self.threshold)
        return np.setdiff1d(high, self.paired_fe)

    def as_dict(self) -> dict:
        """Plain data for JSON output (indices 0-based)."""
        return {
            "lumped_frequencies_hz": self.lumped_frequencies_hz,
            "fe_frequencies_hz": self.fe_frequencies_hz,
            "rigid_fraction": self.rigid_fraction,
            "rigid_coordinates": self.projection.q.T,
            "mac": self.mac,
            "weighted_mac": self.weighted_mac,
            "cross_orthogonality": self.cross_orthogonality,
            "energy_share": self.energy_share,
            "rigid_threshold": self.threshold,
            "min_pair_mac": self.min_mac,
            "pairs": [
                {"lumped": p.lumped, "fe": p.fe, "mac": p.mac,
                 "weighted_mac": float(self.weighted_mac[p.lumped, p.fe]),
                 "rigid_fraction": float(self.rigid_fraction[p.fe]),
                 "energy_share": float(self.energy_share[p.lumped, p.fe]),
                 "frequency_error_pct": (p.frequency_error_pct
                                         if np.isfinite(p.frequency_error_pct) else None)}
                for p in self.pairs
            ],
            "structural_modes": self.structural,
        }


def compare(
    lumped_frequencies_hz: np.ndarray,
    lumped_shapes: np.ndarray,
    fe_frequencies_hz: np.ndarray,
    fe_shapes: np.ndarray,
    M: np.ndarray | sp.spmatrix,
    rigid: np.ndarray,
    threshold: float = RIGID_THRESHOLD,
    min_mac: float = MIN_PAIR_MAC,
) -> Comparison:
    """Project, correlate and pair FE modes with lumped modes.

    Parameters
    ----------
    lumped_frequencies_hz : (p,) float [Hz]
    lumped_shapes : (6, p) float
        Lumped mode shapes about the same reference point as ``rigid``.
    fe_frequencies_hz : (n,) float [Hz]
    fe_shapes : (ndof, n) float
    M : (ndof, ndof) array or sparse
        FE mass matrix in the DOF space of ``fe_shapes``.
    rigid : (ndof, 6) float
        Rigid-body vectors about the reference point (the FE centroid).
    threshold : float
        Rigid fraction above which an FE mode may be paired.
    min_mac : float
        Smallest MAC of an accepted pair.

    Returns
    -------
    Comparison
    """
    lumped_shapes = np.asarray(lumped_shapes, dtype=float)
    proj = rigid_projection(fe_shapes, M, rigid)
    m = mac(lumped_shapes, proj.q)
    fl = np.asarray(lumped_frequencies_hz, dtype=float)
    ff = np.asarray(fe_frequencies_hz, dtype=float)
    return Comparison(
        lumped_frequencies_hz=fl,
        fe_frequencies_hz=ff,
        lumped_shapes=lumped_shapes,
        projection=proj,
        mac=m,
        weighted_mac=weighted_mac(lumped_shapes, proj.q, proj.M_r),
        cross_orthogonality=cross_orthogonality(lumped_shapes, proj.q, proj.M_r),
        energy_share=energy_share(lumped_shapes, proj),
        pairs=pair_modes(m, fl, ff, proj.rigid_fraction, threshold, min_mac),
        threshold=threshold,
        min_mac=min_mac,
    )


def _columns(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    return a[:, None] if a.ndim == 1 else a
