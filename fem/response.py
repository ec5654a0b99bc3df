"""Frequency response of an FE model on its mounts to motion of the mounts' base.

Each mount ``i`` (stiffness ``k``, viscous damping ``c``, loss factor ``eta``, local
axes ``R`` as rows, acting at its position, rigidly offset from its node by the
transform ``S``) pulls its node towards the base motion ``b`` along local axis ``d``
with the force ``S^T [R_d; 0] (k_d b + c_d b' + j eta k_d b)``: the columns of the
input matrices ``Kp, Cp, Hp`` (:func:`base_input_matrices`).  Harmonic base motion
then gives, on the unknowns left by rigid links and supports,

    (K - w^2 M + j (w C + H)) u = (Kp + j (w Cp + Hp)) b,

and ``H(w) = P u / b``, with ``P`` the output map (:func:`cabdyn.fem.points.point_output_matrix`),
is the transmissibility from base to point motions; as in the lumped model it is
also the acceleration transmissibility.  Two evaluations:

- :func:`direct_response`: the full sparse complex system factorised at every
  frequency (exact for the discretised model; the reference);
- :func:`modal_response` (modes solved for) or :func:`modal_superposition` (modes
  given, e.g. those of a modal analysis already done): modal superposition over the
  lowest ``k`` undamped modes
  ``Phi`` (``Phi^T M Phi = I``, ``Phi^T K Phi = Lambda``), with the mounts' damping
  projected on them (``Phi^T C Phi``, ``Phi^T H Phi``: all of it with
  ``damping = "coupled"``, its diagonal, classical modal damping, with
  ``damping = "modal"``), plus the residual (static) correction of the truncated
  modes,

      u_res = (K^-1 - Phi Lambda^-1 Phi^T) (Kp + j (w Cp + Hp)) b,

  exact at ``w = 0`` and accurate while the truncated modes lie well above the band
  (their dynamic amplification ``1 / (1 - w^2 / w_j^2)`` is taken as 1).

References
----------
.. [1] Craig, R. R., Kurdila, A. J., *Fundamentals of Structural Dynamics*, 2nd ed.,
   Wiley, 2006, sec. 14.6 (mode-acceleration / residual flexibility) and ch. 10
   (base excitation).
.. [2] Dickens, J. M., Nakagawa, J. M., Wittbrodt, M. J., "A critique of mode
   acceleration and modal truncation augmentation methods for modal response
   analysis", Computers & Structures 62 (1997) 985-998.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from threadpoolctl import threadpool_limits

from cabdyn.core.errors import ModelError
from cabdyn.fem.elements.spring import offset_transform
from cabdyn.fem.linalg import factorize
from cabdyn.fem.modal import ModalResult, solve_modes
from cabdyn.fem.model import FEModel
from cabdyn.fem.static import backward_error
from cabdyn.fem.system import FESystem

DAMPING = ("modal", "coupled")
_LOCAL = {"x": 0, "y": 1, "z": 2}


def base_input_matrices(model: FEModel, inputs: Sequence[tuple[str, str]]
                        ) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """``Kp, Cp, Hp``: nodal forces per unit base motion of each input.

    Parameters
    ----------
    model : FEModel
    inputs : sequence of (mount name, local direction "x" | "y" | "z"), length m

    Returns
    -------
    Kp, Cp, Hp : (ndof, m) csr_matrix [N/m, N s/m, N/m]

    Raises
    ------
    ModelError
        An input names no mount of ``model``.
    """
    by_name = {a.mount.name: a for a in model.mounts}
    ndof = 6 * model.n_nodes
    rows, cols, kv, cv, hv = [], [], [], [], []
    for j, (name, direction) in enumerate(inputs):
        if name not in by_name:
            raise ModelError(f"{model.source or model.mesh.source}: base input {j}: unknown "
                             f"mount {name!r}; expected one of {', '.join(by_name) or 'none'}")
        att = by_name[name]
        m, d = att.mount, _LOCAL[direction]
        S = offset_transform(m.position - model.coords[att.node])[0]
        col = S.T @ np.r_[m.axes[d], 0.0, 0.0, 0.0]
        rows.append(6 * att.node + np.arange(6))
        cols.append(np.full(6, j))
        kv.append(m.stiffness[d] * col)
        cv.append(m.damping[d] * col)
        hv.append(m.loss_factor * m.stiffness[d] * col)
    r, c = np.concatenate(rows), np.concatenate(cols)
    shape = (ndof, len(inputs))
    return tuple(sp.csr_matrix((np.concatenate(v), (r, c)), shape=shape) for v in (kv, cv, hv))


@dataclass(frozen=True, eq=False)
class FreeSystem:
    """The matrices of a base-excited model on its free unknowns.

    Attributes
    ----------
    K, M, C, H : (n, n) csr_matrix
        On the unknowns left by rigid links, supports and empty DOFs.
    Kp, Cp, Hp : (n, m) ndarray
    P : (n_out, n) csr_matrix
        Output map.
    dofs : (n,) int or None
        The full DOF number (six per node) of each free unknown: a vector ``u`` on the full
        numbering whose constrained DOFs follow the rigid links has ``u[dofs]`` as its free
        unknowns (the reduction keeps the masters' DOFs as they are).
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    C: sp.csr_matrix
    H: sp.csr_matrix
    Kp: np.ndarray
    Cp: np.ndarray
    Hp: np.ndarray
    P: sp.csr_matrix
    dofs: np.ndarray | None = None


def reduced_loads(system: FESystem, Kp: sp.spmatrix, Cp: sp.spmatrix, Hp: sp.spmatrix
                  ) -> np.ndarray:
    """``T^T [Kp, Cp, Hp]`` on the unknowns left by the rigid links, ``(n_r, 3 m)``: the
    loads whose static solution the residual correction needs, on the numbering of
    ``system.reduced()`` (the modal analysis's); :func:`free_system`'s ``Kp, Cp, Hp``
    are its rows of the free unknowns."""
    red = system.reduction
    B = sp.hstack([Kp, Cp, Hp], format="csr")
    return np.asarray((B if red.identity else red.T.T @ B).toarray())


def free_system(system: FESystem, Kp: sp.spmatrix, Cp: sp.spmatrix, Hp: sp.spmatrix,
                P: sp.spmatrix) -> FreeSystem:
    """Reduce by the rigid links (``T^T A T``) and keep the free unknowns with energy."""
    red = system.reduction
    K, M = red.reduce(system.K), red.reduce(system.M)
    C, H = red.reduce(system.C), red.reduce(system.H)
    T = sp.identity(system.ndof, format="csr") if red.identity else red.T
    empty = ~(_rows_with_entries(K) | _rows_with_entries(M))
    free = np.flatnonzero(~(red.fixed | empty))
    every = free.size == K.shape[0]

    def sub(A: sp.spmatrix) -> sp.csr_matrix:
        A = sp.csr_matrix(A)
        if every and A.has_canonical_format and np.all(A.data != 0):
            # what the copy below would give, entry for entry: no copy of a mesh-size
            # matrix (K and M: 0.07 s and 230 MB at 178 908 DOF); shares the arrays of
            # ``system``'s, which nothing here writes to
            return A
        A = A[free][:, free]
        A.eliminate_zeros()
        return A

    def inputs(B: sp.spmatrix) -> np.ndarray:
        return np.asarray((T.T @ B)[free].toarray())

    return FreeSystem(sub(K), sub(M), sub(C), sub(H), inputs(Kp), inputs(Cp), inputs(Hp),
                      sp.csr_matrix(P @ T)[:, free], red.kept[free])


@dataclass(frozen=True, eq=False)
class BaseResponse:
    """Transmissibility from base inputs to outputs.

    Attributes
    ----------
    frequencies : (n_f,) float [Hz]
    transmissibility : (n_f, n_out, m) complex
        Output motion per unit base motion [m/m, rad/m] (also per unit acceleration).
    method : {"modal", "direct"}
    modes : int
        Modes superposed (0 for the direct solve).
    mode_frequencies_hz : (k,) float [Hz]
        Their natural frequencies (empty for the direct solve).
    residual : bool
        Whether the residual (static) correction was added.
    damping : str
        ``"modal"`` or ``"coupled"`` (modal path), ``"full"`` (direct solve).
    notes : tuple of str
        How the solve departed from its usual path (e.g. a static solution given for the
        residual correction that failed its check and was made afresh).
    truncated_modes : int
        With ``truncate`` (:func:`modal_superposition`): the modes of the second,
        truncated superposition (0: none made).
    truncated : (n_f, n_out, m) complex or None
        Its transmissibility (the lowest ``truncated_modes`` modes, their own residual
        correction), for a convergence check against ``transmissibility``.
    """

    frequencies: np.ndarray
    transmissibility: np.ndarray
    method: str
    modes: int
    mode_frequencies_hz: np.ndarray
    residual: bool
    damping: str
    notes: tuple[str, ...] = ()
    truncated_modes: int = 0
    truncated: np.ndarray | None = None


def direct_response(fs: FreeSystem, frequencies: np.ndarray) -> BaseResponse:
    """``H(w)`` from the full sparse system, factorised at every frequency.

    The complex symmetric ``Z = A + j B`` (``A = K - w^2 M``, ``B = w C + H``) is solved
    as its real symmetric equivalent ``[[A, B], [B, -A]] [x; -y] = [r; s]`` for
    ``Z (x + j y) = r + j s``, so that the symmetric sparse factorisation of
    :func:`cabdyn.fem.linalg.factorize` applies (PARDISO's symmetric indefinite driver
    where available).

    Parameters
    ----------
    fs : FreeSystem
    frequencies : (n_f,) float [Hz]

    Returns
    -------
    BaseResponse
    """
    f = np.asarray(frequencies, dtype=float)
    n, m = fs.Kp.shape
    out = np.empty((f.size, fs.P.shape[0], m), dtype=complex)
    for i, w in enumerate(2.0 * np.pi * f):
        A, B = fs.K - w**2 * fs.M, w * fs.C + fs.H
        try:
            solve = factorize(sp.bmat([[A, B], [B, -A]], format="csr"))
        except RuntimeError as exc:
            raise ModelError(f"the dynamic stiffness is singular at {f[i]:g} Hz (an undamped "
                             "resonance on the grid, or a model not restrained by its "
                             "mounts)") from exc
        y = solve(np.vstack([fs.Kp, w * fs.Cp + fs.Hp]))
        out[i] = fs.P @ (y[:n] - 1j * y[n:])
    return BaseResponse(f, out, "direct", 0, np.zeros(0), False, "full")


def modal_response(fs: FreeSystem, frequencies: np.ndarray, count: int, *,
                   residual: bool = True, damping: str = "coupled",
                   zero_tol_hz: float = 1e-2) -> BaseResponse:
    """``H(w)`` by superposition of the lowest ``count`` modes (module docstring).

    Parameters
    ----------
    fs : FreeSystem
    frequencies : (n_f,) float [Hz]
    count : int
        Modes superposed.
    residual : bool
        Add the residual (static) correction of the truncated modes.
    damping : {"coupled", "modal"}
        All of ``Phi^T C Phi`` and ``Phi^T H Phi``, or their diagonals.
    zero_tol_hz : float [Hz]
        Modes below this are zero modes: the model is not restrained and has no
        base-excited steady state.

    Returns
    -------
    BaseResponse

    Raises
    ------
    ModelError
        A zero mode (no restraint), or a singular stiffness (residual correction).
    """
    if damping not in DAMPING:
        raise ValueError(f"damping must be one of {DAMPING}, found {damping!r}")
    res = restrained_modes(fs, count, zero_tol_hz)
    return modal_superposition(fs, frequencies, res.shapes, res.eigenvalues,
                               res.frequencies_hz, residual=residual, damping=damping)


def restrained_modes(fs: FreeSystem, count: int, zero_tol_hz: float = 1e-2) -> ModalResult:
    """The lowest ``count`` modes of ``fs`` for a base-excited response.

    Raises
    ------
    ModelError
        A zero mode: the model is not restrained by its mounts (no steady state).
    """
    res = solve_modes(fs.K, fs.M, count, zero_tol_hz=zero_tol_hz)
    require_restrained(res.zero_modes)
    return res


def require_restrained(zero_modes: int) -> None:
    """The error for modes with ``zero_modes`` zero-frequency modes among them."""
    if zero_modes:
        raise ModelError(f"the model has {zero_modes} zero-frequency mode(s) on its "
                         "mounts: base excitation needs a cab restrained by its mounts")


def modal_superposition(fs: FreeSystem, frequencies: np.ndarray, shapes: np.ndarray,
                        eigenvalues: np.ndarray, frequencies_hz: np.ndarray | None = None, *,
                        residual: bool = True, damping: str = "coupled",
                        static: np.ndarray | None = None,
                        truncate: int | None = None,
                        shape_rows: np.ndarray | None = None) -> BaseResponse:
    """``H(w)`` by superposition of given modes (module docstring), no eigen-solve.

    The modes enter only through their rows at the unknowns the inputs, the damping and
    the outputs touch (a few dozen): no product or copy of the ``(n, k)`` shapes.
    The modal system ``(diag(lam) - w^2 I + j (w Cm + Hm)) q = B(w)`` is solved at every
    frequency; on :data:`POLE_MIN_FREQUENCIES` or more (a resolved grid) through its poles
    and residues instead (one eigendecomposition of its balanced ``2 k`` first-order
    form, then a sum per frequency), kept when its eigenvectors are well-conditioned
    (:data:`POLE_CONDITION`) and the sum agrees with the solve at every
    :data:`POLE_CHECK_EVERY`-th frequency and each entry's peak within :data:`POLE_RTOL`.

    Parameters
    ----------
    fs : FreeSystem
    frequencies : (n_f,) float [Hz]
    shapes : (n, k) float, or (N, k) with ``shape_rows``
        Undamped modes on the free unknowns of ``fs``, mass-normalised
        (``shapes.T @ fs.M @ shapes = I``): the lowest ``k`` for the residual correction
        to be the static part of the others.
    eigenvalues : (k,) float [rad^2/s^2]
        Their ``omega^2``, all positive (a cab restrained by its mounts).
    frequencies_hz : (k,) float [Hz], optional
        Their natural frequencies, as reported (default ``sqrt(eigenvalues) / 2 pi``).
    residual : bool
        Add the residual (static) correction of the modes left out.
    damping : {"coupled", "modal"}
        All of ``Phi^T C Phi`` and ``Phi^T H Phi``, or their diagonals.
    static : (n, 3 m) float, optional
        ``K^-1 [Kp, Cp, Hp]`` on the free unknowns, made already (e.g. with the
        eigen-solve's factor, :mod:`cabdyn.fem.static`): used for the residual correction
        when its normwise backward error (:func:`cabdyn.fem.static.backward_error`) is
        at most :data:`STATIC_CHECK` in every column, else ``K`` is factorised here and
        the response's ``notes`` say so.
    truncate : int, optional
        Also superpose the lowest ``truncate`` modes alone (with their own residual
        correction) into ``truncated``: the same projections, a second set of small
        solves.
    shape_rows : (n,) int, optional
        The row of ``shapes`` of each free unknown of ``fs`` (``fs.dofs`` for modes on the
        full DOF numbering, as :class:`cabdyn.fem.analysis.FEModes` has them), instead of
        ``shapes`` on the free unknowns: ``shapes[shape_rows]`` without making it.

    Returns
    -------
    BaseResponse

    Raises
    ------
    ModelError
        A zero or negative eigenvalue, or a singular stiffness (residual correction).
    """
    if damping not in DAMPING:
        raise ValueError(f"damping must be one of {DAMPING}, found {damping!r}")
    f = np.asarray(frequencies, dtype=float)
    shapes, lam = np.asarray(shapes), np.asarray(eigenvalues, dtype=float)
    n = fs.K.shape[0]
    if shape_rows is None:
        if shapes.shape != (n, lam.size):
            raise ValueError(f"shapes must be ({n}, {lam.size}) on the free unknowns, "
                             f"found {shapes.shape}")
    else:
        shape_rows = np.asarray(shape_rows)
        if shape_rows.shape != (n,) or shapes.ndim != 2 or shapes.shape[1] != lam.size:
            raise ValueError(f"shape_rows must be ({n},) and shapes (N, {lam.size}), found "
                             f"{shape_rows.shape} and {shapes.shape}")
    if lam.size and not lam.min() > 0.0:
        raise ModelError(f"a mode of eigenvalue {lam.min():.3g} rad^2/s^2 in the superposition: "
                         "base excitation needs a cab restrained by its mounts")
    if frequencies_hz is None:
        frequencies_hz = np.sqrt(lam) / (2.0 * np.pi)
    rows, phi, Cm, Hm = _modal_damping(fs, shapes, damping, shape_rows)
    w = 2.0 * np.pi * f[:, None, None]
    phiKp, phiCp, phiHp = phi.T @ fs.Kp[rows], phi.T @ fs.Cp[rows], phi.T @ fs.Hp[rows]
    Pphi = np.asarray(sp.csr_matrix(fs.P)[:, rows] @ phi)
    notes: tuple[str, ...] = ()
    if residual:
        PKinvB, notes = _static_part(fs, static)
        phiB = np.hstack([phiKp, phiCp, phiHp])
    k_t = 0 if truncate is None else max(0, min(int(truncate), lam.size))
    residual_part = {}
    if residual:
        for k in {lam.size, k_t} - {0}:
            residual_part[k] = _split(PKinvB - Pphi[:, :k] @ (phiB[:k] / lam[:k, None]), fs)

    def with_residual(sub: np.ndarray, k: int, wk: np.ndarray) -> np.ndarray:
        if residual:
            Rk, Rc, Rh = residual_part[k]
            sub += Rk + 1j * (wk * Rc + Rh)
        return sub

    def solved(k: int, wk: np.ndarray) -> np.ndarray:
        """The lowest ``k`` modes by a solve at each of the frequencies ``wk``
        ((c, 1, 1) [rad/s]), a chunk at a time: the (n_f, k, k) dynamic stiffnesses of
        a resolved grid (10^4 points, 99 modes) would be 1.6 GB at once."""
        out = np.empty((wk.shape[0], Pphi.shape[0], fs.Kp.shape[1]), dtype=complex)
        for start in range(0, wk.shape[0], FREQUENCY_CHUNK):
            part = slice(start, start + FREQUENCY_CHUNK)
            wp = wk[part]
            Z = _dynamic_stiffness(lam[:k], Cm[:k, :k], Hm[:k, :k], wp)          # (c, k, k)
            B = phiKp[:k] + 1j * (wp * phiCp[:k] + phiHp[:k])                   # (c, k, m)
            out[part] = with_residual(Pphi[:, :k] @ np.linalg.solve(Z, B), k, wp)
        return out

    def by_poles(k: int, form) -> np.ndarray:
        d, U, W = form
        L = Pphi[:, :k] @ U                                                    # (n_out, 2k)
        G = 1.0 / (1j * w[:, 0, :] - d[None, :])                               # (n_f, 2k)
        sub = (L @ (G[:, :, None] * (W @ (phiKp[:k] + 1j * phiHp[:k])))
               + 1j * w * (L @ (G[:, :, None] * (W @ phiCp[:k]))))
        return with_residual(sub, k, w)

    def evaluated(k: int) -> np.ndarray:
        """Poles and residues where they agree with the solve at the checked frequencies
        (every :data:`POLE_CHECK_EVERY`-th and each entry's peak) within
        :data:`POLE_RTOL` of the entry's largest value there; the solve otherwise."""
        if f.size < POLE_MIN_FREQUENCIES:
            return solved(k, w)
        form = _pole_residue(lam, Cm, Hm, k)
        if form is None:
            return solved(k, w)
        out = by_poles(k, form)
        peaks = np.argmax(np.abs(out).reshape(f.size, -1), axis=0)
        idx = np.union1d(np.arange(0, f.size, POLE_CHECK_EVERY), peaks)
        exact = solved(k, w[idx])
        scale = np.abs(exact).max(axis=0)
        if np.all(np.abs(out[idx] - exact) <= POLE_RTOL * scale):
            return out
        return solved(k, w)

    with threadpool_limits(1, user_api="blas"):
        # n_f small systems (k x k): a second OpenBLAS thread gains nothing, and on a
        # busy machine its hand-offs between the n_f LAPACK calls cost more than the
        # work (measured: 10-118 s instead of 1.2 s for 320 systems of 120 with two
        # other processes busy; 14 s of a 512 k DOF run's response)
        out = evaluated(lam.size)
        truncated = evaluated(k_t) if k_t else None
    return BaseResponse(f, out, "modal", lam.size, np.asarray(frequencies_hz, dtype=float),
                        residual, damping, notes, k_t, truncated)


def modal_poles(fs: FreeSystem, shapes: np.ndarray, eigenvalues: np.ndarray, *,
                damping: str = "coupled", shape_rows: np.ndarray | None = None) -> np.ndarray:
    """The poles of :func:`modal_superposition`'s modal system (same arguments).

    The roots of ``det(s^2 I + s Cm + diag(lam) + j Hm) = 0``, ``Cm`` and ``Hm`` the
    mounts' damping projected on the modes as the superposition takes it: the peaks of
    ``H(w)`` lie at ``Im(s)`` with half-width ``-Re(s)`` for the roots with ``Im(s) > 0``
    (with a loss factor the hysteretic term is taken at every ``w`` alike, as in the
    response, so the roots locate its peaks as well).  The residual correction adds
    no pole.

    Returns
    -------
    (2 k,) complex [rad/s]
        All roots, from the eigenvalues of the ``(2 k, 2 k)`` first-order form
        (:func:`_first_order`).
    """
    if damping not in DAMPING:
        raise ValueError(f"damping must be one of {DAMPING}, found {damping!r}")
    lam = np.asarray(eigenvalues, dtype=float)
    _, _, Cm, Hm = _modal_damping(fs, np.asarray(shapes), damping, shape_rows)
    return np.linalg.eigvals(_first_order(lam, Cm, Hm, lam.size))


def _modal_damping(fs: FreeSystem, shapes: np.ndarray, damping: str,
                   shape_rows: np.ndarray | None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The unknowns the inputs, damping and outputs touch (:func:`_touched`), the modes'
    rows there and the projected damping ``Cm = Phi^T C Phi``, ``Hm = Phi^T H Phi`` (their
    diagonals with ``damping = "modal"``)."""
    rows = _touched(fs)
    phi = shapes[rows if shape_rows is None else shape_rows[rows]]             # (r, k)

    def on_rows(A: sp.spmatrix) -> sp.csr_matrix:
        return sp.csr_matrix(A)[rows][:, rows]

    Cm, Hm = _projected(on_rows(fs.C), phi), _projected(on_rows(fs.H), phi)
    if damping == "modal":
        Cm, Hm = np.diag(np.diag(Cm)), np.diag(np.diag(Hm))
    return rows, phi, Cm, Hm


#: Frequencies whose dynamic stiffnesses :func:`modal_superposition` forms at a time.
FREQUENCY_CHUNK = 512
#: Largest condition number of the modal system's eigenvectors for which
#: :func:`modal_superposition` sums poles and residues; beyond it (nearly defective
#: modes, e.g. two close modes strongly coupled by the damping) it solves the ``k x k``
#: system at every frequency.
POLE_CONDITION = 1e6
#: Fewest frequencies for which :func:`modal_superposition` sums poles and residues:
#: below, the solves cost little (320 frequencies of 60 modes: 0.18 s against 0.17 s)
#: and are kept for their accuracy; a resolved grid has 4 000-20 000 (8 000 of 60 modes:
#: 1.68 s against 0.51 s).
POLE_MIN_FREQUENCIES = 2000
#: The pole-residue sum is checked against the solve at every this many frequencies
#: (and at each entry's peak) ...
POLE_CHECK_EVERY = 32
#: ... and kept when it agrees within this fraction of each entry's largest value there
#: (measured on the BR-400, 60 modes: 3e-10, where the solve is within 1e-15 of a
#: 40-digit one: the partial fractions lose digits to cancellation that the solve does
#: not); else the solve is made at every frequency.
POLE_RTOL = 1e-8


def _first_order(lam: np.ndarray, Cm: np.ndarray, Hm: np.ndarray, k: int) -> np.ndarray:
    """The lowest ``k`` modes' system ``q'' + Cm q' + (diag(lam) + j Hm) q`` in first order,
    balanced: in the state ``[Omega q, q']`` (``Omega = diag(sqrt(lam))``) the matrix is
    ``[[0, Omega], [-Omega - j Hm Omega^-1, -Cm]]``, skew-symmetric but for the damping,
    so its eigenvectors are nearly orthogonal (in ``[q, q']`` they are scaled by the
    frequencies: ``cond(V)`` 620 on the BR-400's 60 modes, and :func:`_pole_residue`'s
    sum was 8e-10 off the solve instead of 3e-10)."""
    om = np.sqrt(lam[:k])
    A = np.zeros((2 * k, 2 * k), dtype=complex)
    A[:k, k:] = np.diag(om)
    A[k:, :k] = -np.diag(om) - 1j * Hm[:k, :k] / om[None, :]
    A[k:, k:] = -Cm[:k, :k]
    return A


def _pole_residue(lam: np.ndarray, Cm: np.ndarray, Hm: np.ndarray, k: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(d, U, W)`` of the lowest ``k`` modes' first-order form, balanced,
    ``A = V diag(d) V^-1``, ``U = Omega^-1 V[:k]``, ``W = V^-1[:, k:]``, so that
    ``(diag(lam) - w^2 I + j (w Cm + Hm))^-1 = U diag(1 / (j w - d)) W`` at every ``w``;
    ``None`` when ``cond(V)`` exceeds :data:`POLE_CONDITION`."""
    om = np.sqrt(lam[:k])
    d, V = np.linalg.eig(_first_order(lam, Cm, Hm, k))
    cond = np.linalg.cond(V)
    if not np.isfinite(cond) or cond > POLE_CONDITION:
        return None
    W = np.linalg.solve(V, np.eye(2 * k)[:, k:])
    return d, V[:k] / om[:, None], W


#: Largest normwise backward error (:func:`cabdyn.fem.static.backward_error`) of a given
#: static solution (``modal_superposition(static=...)``) that the residual correction
#: accepts: ten times the solver's own criterion (:data:`cabdyn.fem.static.STATIC_BACKWARD`).
STATIC_CHECK = 1e-13


def _split(R: np.ndarray, fs: FreeSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = fs.Kp.shape[1]
    return R[:, :m], R[:, m:2 * m], R[:, 2 * m:]


def _static_part(fs: FreeSystem, static: np.ndarray | None
                 ) -> tuple[np.ndarray, tuple[str, ...]]:
    """``P K^-1 [Kp, Cp, Hp]`` from the given static solution when it passes its check,
    else from a factor of ``K`` (with a note when a given one was rejected)."""
    B = np.hstack([fs.Kp, fs.Cp, fs.Hp])
    notes: tuple[str, ...] = ()
    if static is not None:
        x = np.asarray(static, dtype=float)
        if x.shape == B.shape:
            worst = backward_error(fs.K, x, B)
            if worst <= STATIC_CHECK:
                return np.asarray(fs.P @ x), ()
            found = f"its backward error is {worst:.2g}, more than {STATIC_CHECK:g}"
        else:
            found = f"it has shape {x.shape}, not {B.shape}"
        notes = (f"the static solution of the eigen-solve for the residual correction was "
                 f"rejected ({found}): K was factorised afresh",)
    try:
        solve = factorize(fs.K)
    except RuntimeError as exc:
        raise ModelError("the stiffness matrix on the mounts is singular: the residual "
                         "correction needs a cab restrained by its mounts") from exc
    return np.asarray(fs.P @ solve(B)), notes


def _rows_with_entries(A: sp.spmatrix) -> np.ndarray:
    """``(n,)`` bool: the rows of ``A`` (duplicates summed) with an entry that is not zero
    (a NaN counts), those whose absolute sum is not zero, without a copy of a canonical
    ``A`` (an assembled matrix) and without changing one that is not."""
    A = sp.csr_matrix(A)
    if not A.has_canonical_format:
        A = A.copy()
        A.sum_duplicates()
    found = np.zeros(A.shape[0], dtype=bool)
    rows = np.flatnonzero(np.diff(A.indptr))
    if rows.size:
        found[rows] = np.logical_or.reduceat(A.data != 0, A.indptr[rows])
    return found


def _touched(fs: FreeSystem) -> np.ndarray:
    """The free unknowns of ``fs`` at which the superposition reads the modes, sorted: the
    rows of the inputs ``Kp, Cp, Hp`` that are not zero, the rows and columns of ``C`` and
    ``H`` with entries and the columns of ``P`` with entries. Every product of the modes
    with these matrices sums over them alone (the other terms are zeros)."""
    inputs = (fs.Kp != 0).any(axis=1) | (fs.Cp != 0).any(axis=1) | (fs.Hp != 0).any(axis=1)
    parts = [np.flatnonzero(inputs)]
    for A in (fs.C, fs.H):
        A = sp.csr_matrix(A)
        parts += [np.flatnonzero(np.diff(A.indptr)), A.indices]
    parts.append(sp.csr_matrix(fs.P).indices)
    return np.unique(np.concatenate(parts).astype(np.intp, copy=False))


def _dynamic_stiffness(lam: np.ndarray, Cm: np.ndarray, Hm: np.ndarray, w: np.ndarray
                       ) -> np.ndarray:
    """``diag(lam) - w^2 I + j (w Cm + Hm)`` at every ``w`` ((n_f, 1, 1)): (n_f, k, k)
    complex, filled in place (the same numbers as the expression, without its five
    temporaries of that size)."""
    k = lam.size
    Z = np.zeros((w.shape[0], k, k), dtype=complex)
    np.multiply(w, Cm, out=Z.imag)
    Z.imag += Hm
    d = np.arange(k)
    Z.real[:, d, d] = lam - w[:, :, 0] ** 2
    return Z


def _projected(A: sp.spmatrix, phi: np.ndarray) -> np.ndarray:
    """``phi^T A phi`` over the rows and columns where sparse ``A`` has entries.

    The mounts' damping touches a few DOFs: the product is taken on those, not through
    an ``(n, k)`` array ``A phi`` that is zero nearly everywhere (1 GB for 120 modes of a
    1 M DOF cab).
    """
    A = sp.csr_matrix(A)
    rows = np.flatnonzero(np.diff(A.indptr))
    cols = np.unique(A.indices)
    return phi[rows].T @ np.asarray(A[rows][:, cols] @ phi[cols])
