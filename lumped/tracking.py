"""Modes followed across design variants by their shapes, not by their frequency order.

Sorting each variant's frequencies pairs the k-th lowest mode of every variant with the
k-th of the baseline, which is wrong wherever two modes cross: a stiffer rear mount can
lift pitch above bounce.  Here each variant's modes are matched one to one with the
baseline's by the mass-weighted MAC ``(phi_b^T M phi_v)^2 / ((phi_b^T M phi_b)(phi_v^T M
phi_v))`` (the variant's mass matrix), the best total by ``linear_sum_assignment``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Below this weighted MAC with its baseline mode a tracked mode has changed shape.
MIN_TRACK_MAC = 0.5


def mode_shapes(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (n, 6) [Hz], ascending, and mass-normalised shapes (n, 6, 6)."""
    Li = np.linalg.inv(np.linalg.cholesky(M))
    A = Li @ K @ np.swapaxes(Li, -1, -2)
    lam, Y = np.linalg.eigh(0.5 * (A + np.swapaxes(A, -1, -2)))
    return np.sqrt(np.clip(lam, 0.0, None)) / (2.0 * np.pi), np.swapaxes(Li, -1, -2) @ Y


@dataclass(frozen=True, eq=False)
class Tracking:
    """Each baseline mode followed through the variants.

    Attributes
    ----------
    order : (n_var, 6) int
        ``order[v, k]``: the index (ascending frequency) of variant ``v``'s mode that
        continues baseline mode ``k``.
    frequencies_hz : (n_var, 6) float [Hz]
        Its frequency.
    mac : (n_var, 6) float
        Its weighted MAC with baseline mode ``k``.
    """

    order: np.ndarray
    frequencies_hz: np.ndarray
    mac: np.ndarray

    @property
    def swapped(self) -> np.ndarray:
        """(n_var,) bool: the variant's modes are not in the baseline's frequency order."""
        return np.any(self.order != np.arange(self.order.shape[1]), axis=1)


def track(M: np.ndarray, shapes: np.ndarray, frequencies_hz: np.ndarray,
          baseline: int = 0) -> Tracking:
    """Follow the modes of variant ``baseline`` through every variant.

    Parameters
    ----------
    M : (n_var, 6, 6) float
        Mass matrices.
    shapes : (n_var, 6, 6) float
        Mode shapes (columns) of each variant, ascending frequency.
    frequencies_hz : (n_var, 6) float [Hz]
    baseline : int

    Returns
    -------
    Tracking
    """
    base = shapes[baseline]
    Mphi = M @ shapes                                            # (n, 6, 6)
    num = np.einsum("ik,vij->vkj", base, Mphi) ** 2              # (n, base k, variant j)
    nb = np.einsum("ik,vij,jk->vk", base, M, base)
    nv = np.einsum("vij,vij->vj", shapes, Mphi)
    mac = num / (nb[:, :, None] * nv[:, None, :])
    from scipy.optimize import linear_sum_assignment  # deferred: 0.3 s of import

    order = np.empty(frequencies_hz.shape, dtype=int)
    for v in range(len(mac)):
        rows, cols = linear_sum_assignment(-mac[v])
        order[v, rows] = cols
    picked = np.take_along_axis(mac, order[:, :, None], axis=2)[:, :, 0]
    return Tracking(order, np.take_along_axis(frequencies_hz, order, axis=1), picked)
