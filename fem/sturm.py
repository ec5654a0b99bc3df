"""Sturm-sequence check of a computed partial spectrum of ``K x = lam M x``.

By Sylvester's law of inertia the number of negative pivots of a symmetric
``L D L^T`` factor of ``K - tau M`` is the number of eigenvalues below ``tau``
(``M`` positive semi-definite, ``K`` positive definite on its null space; the
infinite eigenvalues of massless DOFs count as above).  A shift-invert
Lanczos solve returns the eigenvalues nearest its shift, which are the lowest
ones only if none was skipped (a copy of a repeated eigenvalue, a shift placed
inside the spectrum); :func:`sturm_check` counts the eigenvalues below a
checkpoint placed in a clear gap above the wanted modes and compares the count
with the number of computed eigenvalues below it.

References
----------
Grimes, R. G., Lewis, J. G., Simon, H. D., "A shifted block Lanczos algorithm
for solving sparse symmetric generalized eigenproblems", SIAM J. Matrix Anal.
Appl. 15 (1994) 228-272 (inertia counts as the guard of a shift-invert solver).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cabdyn.fem.linalg import FactorizationError, inertia
from cabdyn.fem.pencil import Shifted

#: A checkpoint needs a gap of at least this fraction of the eigenvalue on each side
#: (far above the ~1e-10 accuracy of the computed eigenvalues and the rounding of the
#: factor, so the count is not decided by rounding).
GAP_RTOL = 1e-6


@dataclass(frozen=True)
class SturmCheck:
    """Inertia count against the computed spectrum.

    Attributes
    ----------
    checkpoint : float [rad^2/s^2]
        ``tau``, in a gap above the highest wanted mode.
    below_checkpoint : int
        Eigenvalues below ``tau`` by the inertia of ``K - tau M``.
    computed_below_checkpoint : int
        Computed eigenvalues below ``tau``.
    below_shift : int
        Eigenvalues below the final shift by the inertia of ``K - sigma M``.
    solves : int
        Lanczos or dense solves made (more than one when a mismatch was repaired
        or the shift was refined).
    """

    checkpoint: float
    below_checkpoint: int
    computed_below_checkpoint: int
    below_shift: int
    solves: int

    @property
    def passed(self) -> bool:
        """The count agrees with the computed spectrum."""
        return self.below_checkpoint == self.computed_below_checkpoint

    def as_dict(self) -> dict:
        """Plain data for JSON (the ``sturm`` object of ``cabdyn fem modes --json``)."""
        return {"passed": self.passed, "checkpoint_rad2_s2": self.checkpoint,
                "checkpoint_hz": float(np.sqrt(max(self.checkpoint, 0.0)) / (2 * np.pi)),
                "below_checkpoint": self.below_checkpoint,
                "computed_below_checkpoint": self.computed_below_checkpoint,
                "below_shift": self.below_shift, "solves": self.solves}


def checkpoint(lam: np.ndarray, wanted: int, floor: float, complete: bool) -> float | None:
    """A point in the first clear gap of sorted ``lam`` at or above its ``wanted``-th value.

    Parameters
    ----------
    lam : (m,) float [rad^2/s^2]
        Computed eigenvalues, ascending, ``m >= wanted``.
    wanted : int
    floor : float [rad^2/s^2]
        Least half-gap (the zero-mode threshold: zero modes form one cluster).
    complete : bool
        ``lam`` holds every finite eigenvalue (a point above the last one is then valid).

    Returns
    -------
    float or None
        ``None`` when the computed values end inside a cluster.
    """
    for j in range(wanted - 1, lam.size - 1):
        half = 0.5 * (lam[j + 1] - lam[j])
        if half > max(GAP_RTOL * abs(lam[j + 1]), floor):
            return float(lam[j] + half)
    if complete:
        return float(lam[-1] + max(GAP_RTOL * abs(lam[-1]), floor, 1.0))
    return None


def count_below(shifted: Shifted, backend: str) -> int | None:
    """Eigenvalues below ``tau``, from the inertia of ``shifted = K - tau M``
    (:meth:`cabdyn.fem.pencil.Pencil.at`); ``None`` if it is numerically singular."""
    try:
        return inertia(shifted, backend).negative
    except FactorizationError:
        return None


#: Least distance of a decided count's inertia from zero: the eigenvalues of the small
#: matrices whose inertia :class:`StiffenedCount` takes must all lie at least this
#: fraction of ``|(c k)^-1|`` away from zero (both bounds on the same side).  The data
#: they are made of (computed modes and a refined static solution) carry relative errors
#: of 1e-7 and less; a thousand times that is left as margin.
STIFFENED_MARGIN = 1e-4
#: :class:`StiffenedCount` decides only at points ``t = tau / S`` below this fraction of
#: the verified count's ``tau0`` (the tail bound widens as ``1 / (1 - t / tau0)``) and at
#: least this far (relative) from every computed eigenvalue below ``tau0``.
STIFFENED_REACH = 0.9
STIFFENED_CLEARANCE = 1e-3


@dataclass(frozen=True, eq=False)
class StiffenedCount:
    """Sturm counts of a stiffened pencil from a verified spectrum of the original one.

    The original pencil is ``(K, M)``, ``K`` positive definite, with a low-rank part
    ``K_m = E k E^T`` (mounts and springs: ``E`` selects ``r`` unknowns, ``k`` positive
    semi-definite); the stiffened one is ``(K_s, M)``, ``K_s = S (K - K_m) + K_m`` (the
    rest of ``K`` times ``S``).  With ``t = tau / S`` and ``c = 1 - 1/S``,
    ``K_s - tau M = S (K - t M - c E k E^T)``, and the inertia of the bordered matrix
    ``[[K - t M, E W], [W^T E^T, (c d)^-1]]`` (``k = W diag(d) W^T`` on its range) taken
    through either Schur complement (Haynsworth) gives

        N_s(tau) = N(t) + neg((c d)^-1 - H(t)),   H(t) = W^T E^T (K - t M)^-1 E W,

    ``N`` the eigenvalues of ``(K, M)`` below a point, ``neg`` the negative eigenvalues
    of an ``r x r`` matrix.  ``N(t)`` and the part of ``H(t)`` from the modes below
    ``tau0`` come from the original solve, complete below ``tau0`` by its own Sturm
    check; every other mode has ``lambda >= tau0 > t``, so its part lies between
    ``R0 = W^T E^T K^-1 E W - sum_i g_i g_i^T / lambda_i`` and ``R0 / (1 - t / tau0)``
    (Loewner order; ``g_i = W^T E^T phi_i``; massless unknowns add the same positive
    semi-definite term to both).  When both bounds give the same inertia, with
    :data:`STIFFENED_MARGIN` to spare, that is the count; otherwise (``None``) the caller
    factorises ``K_s - tau M``.

    Attributes
    ----------
    scale : float
        ``S``.
    tau0 : float [rad^2/s^2]
        The original solve's checkpoint: it computed every eigenvalue below it.
    lam : (m,) float [rad^2/s^2]
        Those eigenvalues.
    g : (r, m) float
        ``W^T E^T phi_i`` of their M-normalised modes.
    flexibility : (r, r) float
        ``W^T E^T K^-1 E W``.
    stiffness : (r,) float
        ``d``, the positive eigenvalues of ``k``.
    """

    scale: float
    tau0: float
    lam: np.ndarray
    g: np.ndarray
    flexibility: np.ndarray
    stiffness: np.ndarray

    def bounds(self, tau: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Eigenvalues of the lower and upper bounds of ``(c d)^-1 - H(tau / S)``, or
        ``None`` where :data:`STIFFENED_REACH` and :data:`STIFFENED_CLEARANCE` rule out a
        decision."""
        s, t = self.scale, float(tau) / self.scale
        if not (s > 1.0 and 0.0 < t < STIFFENED_REACH * self.tau0):
            return None
        if np.any(np.abs(self.lam - t) < STIFFENED_CLEARANCE * t):
            return None
        c = 1.0 - 1.0 / s
        g = self.g
        modal = (g / (self.lam - t)) @ g.T
        tail = self.flexibility - (g / self.lam) @ g.T
        tail = 0.5 * (tail + tail.T)
        base = np.diag(1.0 / (c * self.stiffness)) - modal
        lower = base - tail / (1.0 - t / self.tau0)
        upper = base - tail
        return (np.linalg.eigvalsh(0.5 * (lower + lower.T)),
                np.linalg.eigvalsh(0.5 * (upper + upper.T)))

    def __call__(self, tau: float) -> int | None:
        """Eigenvalues of ``(K_s, M)`` below ``tau``, or ``None`` when undecided."""
        found = self.bounds(tau)
        if found is None:
            return None
        lower, upper = found
        c = 1.0 - 1.0 / self.scale
        margin = STIFFENED_MARGIN * float(np.max(1.0 / (c * self.stiffness), initial=0.0))
        if np.any(np.abs(lower) < margin) or np.any(np.abs(upper) < margin):
            return None
        neg_lower, neg_upper = int(np.sum(lower < 0)), int(np.sum(upper < 0))
        if neg_lower != neg_upper:
            return None
        t = float(tau) / self.scale
        return int(np.sum(self.lam < t)) + neg_upper


def stiffened_count(scale: float, tau0: float, lam: np.ndarray, shapes: np.ndarray,
                    flexibility: np.ndarray, k: np.ndarray) -> StiffenedCount:
    """A :class:`StiffenedCount` from the original solve.

    Parameters
    ----------
    scale : float
        ``S``.
    tau0 : float [rad^2/s^2]
        A point below which the solve computed every eigenvalue (its Sturm check).
    lam : (k,) float [rad^2/s^2]
        The computed eigenvalues (those below ``tau0`` are used).
    shapes : (r, k) float
        The M-normalised modes at the ``r`` unknowns of ``K_m`` (``E^T phi``).
    flexibility : (r, r) float
        ``E^T K^-1 E``.
    k : (r, r) float
        ``K_m`` on those unknowns.
    """
    lam = np.asarray(lam, dtype=float)
    use = lam < tau0
    W, d = stiffness_range(k)
    flex = np.asarray(flexibility, dtype=float)
    return StiffenedCount(float(scale), float(tau0), lam[use],
                          W.T @ np.asarray(shapes, dtype=float)[:, use],
                          W.T @ (0.5 * (flex + flex.T)) @ W, d)


def stiffness_range(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``k = W diag(d) W^T`` on its range (``k`` symmetrised, eigenvalues above 1e-12 of
    the largest): ``(W, d)``."""
    k = np.asarray(k, dtype=float)
    d, W = np.linalg.eigh(0.5 * (k + k.T))
    keep = d > 1e-12 * max(float(np.abs(d).max(initial=0.0)), 1e-300)
    return W[:, keep], d[keep]
