"""Block-layout transformation of shell element matrices against the node-major path."""

from __future__ import annotations

import numpy as np
import pytest

from cabdyn.fem.elements.shell_frame import (
    blocks_to_global,
    local_blocks,
    node_blocks,
    scatter_local,
    to_global,
    warp_blocks,
    warp_correction,
)


def _symmetric(rng: np.random.Generator, n: int, size: int) -> np.ndarray:
    a = rng.standard_normal((n, size, size))
    return a + a.transpose(0, 2, 1)


@pytest.mark.parametrize("nodes", [3, 4])
def test_blocks_equal_scatter_warp_rotate(nodes: int) -> None:
    rng = np.random.default_rng(nodes)
    n = 17
    membrane, plate = _symmetric(rng, n, 3 * nodes), _symmetric(rng, n, 3 * nodes)
    rot = np.linalg.qr(rng.standard_normal((n, 3, 3)))[0]
    height = 0.1 * rng.standard_normal((n, nodes))
    # reference: explicit T^T (W^T A W) T with the node-major functions, each written
    # with its own products (3 x 3 matmuls per block row and column)
    ref = to_global(warp_correction(scatter_local(membrane, plate, nodes), height), rot)
    new = blocks_to_global(warp_blocks(local_blocks(membrane, plate, nodes), height), rot)
    # O(1) entries summed over at most 9 + 9 terms: rounding only
    np.testing.assert_allclose(new, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    # the same arithmetic per entry in the warping step: identity rotation gives it exactly
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    warped = warp_correction(scatter_local(membrane, plate, nodes), height)
    np.testing.assert_array_equal(
        blocks_to_global(warp_blocks(local_blocks(membrane, plate, nodes), height), eye),
        warped)
    # node_blocks is the inverse of the node-major layout
    np.testing.assert_array_equal(blocks_to_global(node_blocks(warped), eye), warped)
