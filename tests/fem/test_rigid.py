"""Rigid-body vectors, participation factors and effective masses."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from fem.rigid import participation, rigid_body_vectors, rigid_projection, skew


def test_rigid_vectors_are_small_rotation_kinematics() -> None:
    rng = np.random.default_rng(0)
    coords = rng.uniform(-2, 2, (7, 3))
    ref = np.array([0.3, -0.1, 0.5])
    q = rng.standard_normal(6)
    u = (rigid_body_vectors(coords, ref) @ q).reshape(7, 6)
    # u(p) = t + theta x (p - c), rotation theta at every node (docs/conventions.md)
    np.testing.assert_allclose(u[:, :3], q[:3] + np.cross(q[3:], coords - ref), atol=1e-14)
    np.testing.assert_allclose(u[:, 3:], np.broadcast_to(q[3:], (7, 3)), atol=1e-14)


def test_skew_is_cross_product() -> None:
    rng = np.random.default_rng(1)
    a, b = rng.standard_normal((2, 5, 3))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", skew(a), b), np.cross(a, b), atol=1e-14)


def test_point_masses_effective_mass_and_projection() -> None:
    # n point masses (no rotary inertia), M diagonal: the 3n translational DOFs
    # with unit vectors as "modes" form a complete basis of the massive DOFs,
    # so the effective masses sum to m in translation and to the inertia about
    # the reference axes in rotation: I_xx = sum m (y^2 + z^2), etc.
    rng = np.random.default_rng(2)
    n = 6
    coords = rng.uniform(-1, 1, (n, 3))
    m = rng.uniform(1, 3, n)
    ref = np.array([0.1, 0.2, -0.3])
    diag = np.zeros((n, 6))
    diag[:, :3] = m[:, None]
    M = sp.diags(diag.ravel(), format="csr")
    trans = np.flatnonzero(diag.ravel() > 0)
    shapes = np.zeros((6 * n, trans.size))
    shapes[trans, np.arange(trans.size)] = 1.0
    R = rigid_body_vectors(coords, ref)
    _, eff = participation(shapes, M, R)
    d = coords - ref
    inertia = np.array([(m * (d[:, 1] ** 2 + d[:, 2] ** 2)).sum(),
                        (m * (d[:, 0] ** 2 + d[:, 2] ** 2)).sum(),
                        (m * (d[:, 0] ** 2 + d[:, 1] ** 2)).sum()])
    np.testing.assert_allclose(eff.sum(axis=0), np.r_[np.full(3, m.sum()), inertia], rtol=1e-12)
    # a rigid motion is entirely rigid and projects onto its own coordinates
    qr = rng.standard_normal(6)
    q, frac = rigid_projection((R @ qr)[:, None], M, R)
    np.testing.assert_allclose(q[0], qr, rtol=1e-10)
    np.testing.assert_allclose(frac, [1.0], rtol=1e-12)
