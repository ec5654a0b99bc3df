"""Correlation of finite-element modes with the modes of the 6-DOF lumped model.

Every FE mode ``phi`` is projected M-orthogonally onto the six rigid-body
vectors ``Phi_r`` about the centroid,

    q = (Phi_r^T M Phi_r)^-1 Phi_r^T M phi = M_r^-1 Phi_r^T M phi,

which gives its rigid-body 6-vector ``q`` (comparable with a lumped mode) and
its rigid fraction ``q^T M_r q / phi^T M phi`` (the share of its kinetic
energy carried by rigid-body motion).  Lumped and projected FE modes are then
compared with the modal assurance criterion (MAC) and its mass-weighted
variant, and paired one-to-one by maximising the total mass-weighted MAC
(independent of units and cab size) over the FE modes whose rigid fraction
exceeds a threshold; the others are structural modes.  The projection is
:func:`cabdyn.fem.rigid.rigid_projection`, the correlations are those of
:mod:`cabdyn.core.correlation`, both re-exported here.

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

import itertools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cabdyn.core.correlation import (
    columns,
    cross_orthogonality,
    mac,
    principal_angles,
    weighted_mac,
)
from cabdyn.fem.rigid import RigidProjection, rigid_projection

__all__ = ["CLOSE_MODES", "MIN_PAIR_MAC", "PAIRING_CRITERION", "RIGID_THRESHOLD", "Comparison",
           "Pair", "RigidProjection", "Subspace", "close_groups", "compare",
           "cross_orthogonality", "energy_share", "mac", "pair_modes", "principal_angles",
           "rigid_projection", "subspace_correlation", "weighted_mac"]

#: Default rigid fraction above which an FE mode may be paired with a lumped mode.
#: A mount mode that couples with a panel or frame mode of nearby frequency splits
#: into two FE modes carrying roughly half of the rigid motion each; 0.3 keeps both
#: candidates while pure panel modes (rigid fraction of a few per cent) stay out.
RIGID_THRESHOLD = 0.3

#: Smallest (weighted) MAC of an accepted pair: an assignment below it is no correlation.
MIN_PAIR_MAC = 0.5

#: Lumped modes whose frequencies differ by less than this fraction form a group of close
#: modes whose subspace is correlated as a whole (:func:`subspace_correlation`).
CLOSE_MODES = 0.15

#: The correlation the pairing maximises.  The mass-weighted MAC compares rigid-body
#: 6-vectors by kinetic energy, so it does not depend on units or on the size of the cab;
#: the plain MAC of ``[m, rad]`` vectors does (a roll mode's MAC can fall from 0.94 in
#: metres to 0.10 in millimetres) and is reported beside it.
PAIRING_CRITERION = "weighted_mac"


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
    a = columns(np.asarray(lumped_shapes, dtype=float))
    Wq = projection.M_r @ projection.q
    num = (a.T @ Wq) ** 2
    na = np.einsum("ip,ij,jp->p", a, projection.M_r, a)
    return np.clip(num / np.outer(na, projection.modal_mass), 0.0, 1.0)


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
    weighted_mac : float
        Their mass-weighted MAC (the pairing criterion of :func:`compare`).
    """

    lumped: int
    fe: int
    mac: float
    frequency_error_pct: float
    weighted_mac: float = float("nan")


def pair_modes(
    criterion: np.ndarray,
    lumped_frequencies_hz: np.ndarray,
    fe_frequencies_hz: np.ndarray,
    rigid_fraction: np.ndarray,
    threshold: float = RIGID_THRESHOLD,
    min_mac: float = MIN_PAIR_MAC,
    mac_matrix: np.ndarray | None = None,
) -> tuple[Pair, ...]:
    """One-to-one pairing of lumped and FE modes maximising the total correlation.

    Only FE modes with ``rigid_fraction > threshold`` take part; the
    assignment (Hungarian algorithm) maximises the sum of ``criterion`` over
    the pairs, and assigned pairs whose ``criterion`` is below ``min_mac`` are
    dropped.  When fewer eligible FE modes than lumped modes exist, or the best
    partner is uncorrelated, some lumped modes stay unpaired.

    Parameters
    ----------
    criterion : (p, n) float
        Correlation of lumped mode i with FE mode j: the mass-weighted MAC in
        :func:`compare` (any MAC-like matrix in [0, 1]).
    lumped_frequencies_hz : (p,) float [Hz]
    fe_frequencies_hz : (n,) float [Hz]
    rigid_fraction : (n,) float
    threshold : float
    min_mac : float
    mac_matrix : (p, n) float, optional
        The plain MAC, reported as :attr:`Pair.mac`; default ``criterion``.
        ``criterion`` is reported as :attr:`Pair.weighted_mac`.

    Returns
    -------
    tuple of Pair
        Sorted by lumped-mode index; the frequency error of a lumped mode at
        0 Hz is NaN (``None`` in JSON).
    """
    criterion = np.asarray(criterion, dtype=float)
    plain = criterion if mac_matrix is None else np.asarray(mac_matrix, dtype=float)
    eligible = np.flatnonzero(np.asarray(rigid_fraction) > threshold)
    if eligible.size == 0:
        return ()
    from scipy.optimize import linear_sum_assignment  # deferred: 0.3 s of import

    rows, cols = linear_sum_assignment(-criterion[:, eligible])
    pairs = []
    for i, jj in zip(rows, cols):
        j = int(eligible[jj])
        if criterion[i, j] < min_mac:
            continue
        f_l, f_fe = float(lumped_frequencies_hz[i]), float(fe_frequencies_hz[j])
        error = 100.0 * (f_fe - f_l) / f_l if f_l > 0.0 else float("nan")
        pairs.append(Pair(lumped=int(i), fe=j, mac=float(plain[i, j]),
                          frequency_error_pct=error, weighted_mac=float(criterion[i, j])))
    return tuple(sorted(pairs, key=lambda p: p.lumped))


@dataclass(frozen=True, eq=False)
class Subspace:
    """A group of close lumped modes against the span of their paired FE modes.

    Attributes
    ----------
    lumped, fe : tuple of int
        0-based mode indices (the FE modes paired with the group's lumped modes).
    angles_deg : (min(len(lumped), len(fe)),) float [deg]
        Principal angles between the lumped modes expanded as rigid motions of the mesh
        and the FE modes, in the mass inner product (ascending).
    cross_orthogonality : (len(lumped), len(fe)) float
        The normalised, mass-weighted ``q_lumped^T M_r q_fe`` of the group.
    """

    lumped: tuple[int, ...]
    fe: tuple[int, ...]
    angles_deg: np.ndarray
    cross_orthogonality: np.ndarray

    def as_dict(self) -> dict:
        """Plain data for JSON."""
        return {"lumped": list(self.lumped), "fe": list(self.fe),
                "angles_deg": self.angles_deg,
                "cross_orthogonality": self.cross_orthogonality}


def close_groups(frequencies_hz: np.ndarray, close: float = CLOSE_MODES) -> list[list[int]]:
    """Chains of modes (by ascending frequency) each within ``close`` of the next, size >= 2."""
    f = np.asarray(frequencies_hz, dtype=float)
    order = np.argsort(f)
    groups, current = [], [int(order[0])] if f.size else []
    for a, b in itertools.pairwise(order):
        if f[a] > 0 and f[b] <= f[a] * (1.0 + close):
            current.append(int(b))
        else:
            groups.append(current)
            current = [int(b)]
    groups.append(current)
    return [g for g in groups if len(g) > 1]


def subspace_correlation(lumped_shapes: np.ndarray, fe_shapes: np.ndarray, M, rigid: np.ndarray,
                         pairs: tuple[Pair, ...], cross: np.ndarray,
                         groups: list[list[int]]) -> tuple[Subspace, ...]:
    """Principal angles and cross-orthogonality of each group of close lumped modes and of
    all paired modes together (the last entry)."""
    by = {p.lumped: p.fe for p in pairs}
    out = []
    for group in [*groups, sorted(by)]:
        lumped = tuple(i for i in group if i in by)
        fe = tuple(by[i] for i in lumped)
        if not lumped:
            continue
        expanded = rigid @ np.asarray(lumped_shapes)[:, list(lumped)]
        angles = np.degrees(principal_angles(expanded, np.asarray(fe_shapes)[:, list(fe)], M))
        out.append(Subspace(lumped, fe, angles, cross[np.ix_(lumped, fe)]))
    return tuple(out)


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
        Smallest weighted MAC of an accepted pair.
    pairing_criterion : str
        Name of the matrix the pairing maximises (:data:`PAIRING_CRITERION`).
    subspaces : tuple of Subspace
        Each group of close lumped modes (:data:`CLOSE_MODES`) against its paired FE
        modes, then all paired modes together.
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
    pairing_criterion: str = PAIRING_CRITERION
    subspaces: tuple[Subspace, ...] = ()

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
            "pairing_criterion": self.pairing_criterion,
            "pairs": [
                {"lumped": p.lumped, "fe": p.fe, "mac": p.mac,
                 "weighted_mac": p.weighted_mac,
                 "rigid_fraction": float(self.rigid_fraction[p.fe]),
                 "energy_share": float(self.energy_share[p.lumped, p.fe]),
                 "frequency_error_pct": (p.frequency_error_pct
                                         if np.isfinite(p.frequency_error_pct) else None)}
                for p in self.pairs
            ],
            "structural_modes": self.structural,
            "subspaces": [s.as_dict() for s in self.subspaces],
            "close_modes": CLOSE_MODES,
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
        Smallest weighted MAC of an accepted pair.

    Returns
    -------
    Comparison
    """
    lumped_shapes = np.asarray(lumped_shapes, dtype=float)
    proj = rigid_projection(fe_shapes, M, rigid)
    m = mac(lumped_shapes, proj.q)
    w = weighted_mac(lumped_shapes, proj.q, proj.M_r)
    fl = np.asarray(lumped_frequencies_hz, dtype=float)
    ff = np.asarray(fe_frequencies_hz, dtype=float)
    pairs = pair_modes(w, fl, ff, proj.rigid_fraction, threshold, min_mac, mac_matrix=m)
    cross = cross_orthogonality(lumped_shapes, proj.q, proj.M_r)
    return Comparison(
        lumped_frequencies_hz=fl,
        fe_frequencies_hz=ff,
        lumped_shapes=lumped_shapes,
        projection=proj,
        mac=m,
        weighted_mac=w,
        cross_orthogonality=cross,
        energy_share=energy_share(lumped_shapes, proj),
        pairs=pairs,
        threshold=threshold,
        min_mac=min_mac,
        subspaces=subspace_correlation(lumped_shapes, fe_shapes, M, rigid, pairs, cross,
                                       close_groups(fl)),
    )

