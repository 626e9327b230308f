"""Fast integration of the model, eq. (4), over zero-order-held voltage records: single and batched.

The linear part of eq. (4) (mass, p, eta0 and the rheological units) is integrated exactly through its
matrix exponential; what remains, the scalar force ``N(x) = U^2 (a x^2 + b x + c) - q x^2`` acting on
the velocity, enters through the fourth-order exponential Runge-Kutta scheme of Cox & Matthews
(ETDRK4, J. Comput. Phys. 176, 2002) with the voltage held over each sample. One step per sample is
exact for the stiff relaxations (DEA-MES unit 1 relaxes in 0.82 ms < Ts) and fourth-order in the small
nonlinear terms. Because N depends on x alone, the stages reduce to scalars and a step costs one
matrix-vector product: this is the hot loop of identification.

The coefficient matrices are computed once per parameter set with scipy's ``expm`` on an augmented
matrix (the phi-functions ``phi_k(hA) B`` of Al-Mohy & Higham).
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import AbstractContextManager
from functools import cache
from typing import Any

import numba
import numpy as np
from scipy.linalg import expm
from threadpoolctl import ThreadpoolController  # type: ignore[import-untyped]  # it ships no type information

from .kernels import actuation_gain, bouc_wen_advance, coupling_force
from .parameters import ModelParameters

__all__ = [
    "batch_coefficients",
    "etd_coefficients",
    "simulate_batch",
    "simulate_coupled",
    "simulate_records",
    "simulate_states",
    "zero_order_hold",
]


@cache
def _blas() -> ThreadpoolController:
    """The process's BLAS libraries, found once (finding them costs about 2 ms, more than the work it limits)."""
    return ThreadpoolController()


def one_blas_thread() -> AbstractContextManager[Any]:
    """expm of these tiny matrices is 10-20x slower when BLAS threads compete with numba's worker threads."""
    return _blas().limit(limits=1, user_api="blas")


def _augmented(X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The matrices (..., n + 3, n + 3) whose exponential holds ``expm(X)`` and ``[phi_1(X) w, phi_2(X) w,
    phi_3(X) w]`` (``X`` (..., n, n), ``w`` (..., n))."""
    n = X.shape[-1]
    M = np.zeros((*X.shape[:-2], n + 3, n + 3))
    M[..., :n, :n] = X
    M[..., :n, n] = w
    M[..., n, n + 1] = 1.0
    M[..., n + 1, n + 2] = 1.0
    return M


def zero_order_hold(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{hA}, h phi_1(hA) B)``: the exact map over one step h of ``y' = A y + B f`` with f held."""
    n = A.shape[0]
    E = expm(_augmented(A * h, B * h))
    return E[:n, :n], E[:n, n]


FORCE_ROW = ("a", "b", "c", "q", "cubic", "hysteresis_k", "hysteresis_yield")
"""The last entries of a coefficient set: what the force beyond the exact linear part needs, in this order
(``_etd_batch`` writes them, ``_held_force``, ``_advance`` and ``_flags`` read them at the offsets below)."""
_A, _B, _C, _Q, _CUBIC, _HK, _HY = range(-len(FORCE_ROW), 0)  # from the end of a set's row


def _force_row(mp: ModelParameters) -> list[float]:
    """``FORCE_ROW`` of one parameter set (without hysteresis its stiffness 0 and yield 1)."""
    hk, hy = mp.hysteresis or (0.0, 1.0)
    return [mp.a, mp.b, mp.c, mp.q, mp.cubic, hk, hy]


def etd_coefficients(params: ModelParameters, h: float) -> np.ndarray:
    """Flat ETDRK4 coefficients of one parameter set for step ``h`` (see ``_step`` for the layout)."""
    return _etd_batch([params], h)[0]


def _etd_batch(models: Sequence[ModelParameters], h: float) -> np.ndarray:
    """``etd_coefficients`` of many parameter sets with the same states, (sets, length): the augmented
    exponentials of every set at h and h / 2 in one stacked ``expm`` call (0.4-0.5x the time of one call per set
    for a Jacobian's 15 sets)."""
    A = np.stack([mp.linear_matrix() for mp in models])  # (S, n, n)
    S, n, _ = A.shape
    B = np.zeros((S, n))
    B[:, 1] = [1.0 / mp.m for mp in models]
    E = expm(np.concatenate([_augmented(A * h, B * h), _augmented(A * h / 2, B * h / 2)]))
    Ef, phi = E[:S, :n, :n], E[:S, :n, n : n + 3]  # phi[..., k-1] = h phi_k(hA) B
    E2, q2 = E[S:, :n, :n], E[S:, :n, n]  # q2 = (h/2) phi_1(hA/2) B
    F1 = phi[..., 0] - 3 * phi[..., 1] + 4 * phi[..., 2]
    F2 = phi[..., 1] - 2 * phi[..., 2]
    F3 = -phi[..., 1] + 4 * phi[..., 2]
    force = np.array([_force_row(mp) for mp in models])
    e2q = np.sum(E2[:, 0] * q2, axis=1)
    return np.concatenate([Ef.reshape(S, -1), E2[:, 0], q2[:, :1], e2q[:, None], F1, F2, F3, force], axis=1)


@numba.njit(cache=True, inline="always", fastmath=True)
def _force(g0, g1, g2, g3, x, cubic):  # pragma: no cover - compiled
    """``N(x) = g0 + x (g1 + g2 x)``, plus ``g3 x^3`` when ``cubic`` (a term beyond eq. (4))."""
    if cubic:
        return g0 + x * (g1 + x * (g2 + g3 * x))
    return g0 + x * (g1 + g2 * x)


@numba.njit(inline="always", fastmath=True)
def _held_force(u, co, f_held):  # pragma: no cover - compiled
    """``(g0, g1, g2, g3)`` of ``N(x) = g0 + x (g1 + x (g2 + g3 x))`` with U held over the step: ``U^2
    actuation_gain(x) - (spring_force(x) - p x)`` (``dea_cli.model.kernels``) plus the extra force ``f_held``,
    from the set's row ``co`` (``FORCE_ROW`` at its end)."""
    L = co.shape[0]
    u2 = u * u
    return u2 * co[L + _C] + f_held, u2 * co[L + _B], u2 * co[L + _A] - co[L + _Q], -co[L + _CUBIC]


@numba.njit(inline="always", fastmath=True)
def _linear(y, ey, co, ns):  # pragma: no cover - compiled
    """The exact linear map of a step: ``ey = E y`` in place, and returns row 0 of ``E2 y`` (the half step)."""
    o_e2 = ns * ns
    e2y = 0.0
    for i in range(ns):
        acc = 0.0
        for j in range(ns):
            acc += co[i * ns + j] * y[j]
        ey[i] = acc
        e2y += co[o_e2 + i] * y[i]
    return e2y


@numba.njit(inline="always", fastmath=True)
def _last_stage_x(ey, co, ns, nu, nb):  # pragma: no cover - compiled
    """x at the last ETDRK4 stage, from the first (``nu``) and third (``nb``) stage forces."""
    o_q = ns * ns + ns
    return ey[0] + co[o_q + 1] * nu + co[o_q] * (2.0 * nb - nu)


@numba.njit(inline="always", fastmath=True)
def _combine(y, ey, co, ns, nu, na, nb, nc):  # pragma: no cover - compiled
    """The step's end state in place, from the linear map ``ey`` and the four stage forces."""
    o_f = ns * ns + ns + 2
    for i in range(ns):
        y[i] = ey[i] + co[o_f + i] * nu + 2.0 * co[o_f + ns + i] * (na + nb) + co[o_f + 2 * ns + i] * nc


@numba.njit(cache=True, inline="always", fastmath=True)
def _step(y, ey, u, co, ns, cubic, f_held):  # pragma: no cover - compiled
    """One ETDRK4 step in place, with the extra force ``f_held`` held over it (the hysteresis term; 0.0 without).
    co = [E (ns*ns), E2 row 0 (ns), q2_0, r, F1, F2, F3 (ns each), then ``FORCE_ROW``].

    The force beyond the exact linear part, ``N(x)``, is in Horner form (a cubic with the cubic term, only when
    ``cubic``: the records' kernel is compiled once with it and once without, as a branch on it slowed the hot
    loop by a few percent): its coefficients are formed once per step (``_held_force``), which shortens the chain
    of dependent operations through the four stages (``actuation_gain`` and ``spring_force`` evaluated at each
    stage instead ran 15-25% slower on identification's records).
    """
    g0, g1, g2, g3 = _held_force(u, co, f_held)
    e2y = _linear(y, ey, co, ns)
    q2 = co[ns * ns + ns]
    nu = _force(g0, g1, g2, g3, y[0], cubic)
    na = _force(g0, g1, g2, g3, e2y + q2 * nu, cubic)
    nb = _force(g0, g1, g2, g3, e2y + q2 * na, cubic)
    nc = _force(g0, g1, g2, g3, _last_stage_x(ey, co, ns, nu, nb), cubic)
    _combine(y, ey, co, ns, nu, na, nb, nc)


@numba.njit(inline="always", fastmath=True)
def _held_hysteresis(co, hl):  # pragma: no cover - compiled
    """The hysteresis term's force ``k h`` held over a step, at h of the step's middle (extrapolated from the step
    before); ``hl`` = [h, last dx], ``co`` the set's row."""
    L = co.shape[0]
    return -co[L + _HK] * bouc_wen_advance(hl[0], 0.5 * hl[1], co[L + _HY])


@numba.njit(inline="always", fastmath=True)
def _move_hysteresis(co, hl, dx):  # pragma: no cover - compiled
    """h moved exactly over the step's ``dx`` (``bouc_wen_advance``), in ``hl`` = [h, last dx]."""
    hl[1] = dx
    hl[0] = bouc_wen_advance(hl[0], dx, co[co.shape[0] + _HY])


@numba.njit(cache=True, inline="always", fastmath=True)
def _advance(y, ey, u, co, ns, cubic, hysteresis, hl):  # pragma: no cover - compiled
    """One sample: an eq. (4) step, or with ``hysteresis`` the term's force held over the step
    (``_held_hysteresis``), then h moved over the step's dx (``_move_hysteresis``); ``hl`` = [h, last dx]."""
    if hysteresis:
        x0 = y[0]
        _step(y, ey, u, co, ns, cubic, _held_hysteresis(co, hl))
        _move_hysteresis(co, hl, y[0] - x0)
    else:
        _step(y, ey, u, co, ns, cubic, 0.0)


@numba.njit(cache=True, inline="always", fastmath=True)
def _run(cb, u, starts, y0, out, cubic, hysteresis):  # pragma: no cover - compiled
    """One coefficient set over records laid end to end, each from ``y0`` (its hysteresis from h = 0): row t of
    ``out`` (N, keep) the first ``keep`` states before ``u[t]`` is applied. The one loop of every integration here
    (``_kernels`` compiles it per flag pair)."""
    ns = y0.shape[0]
    y = y0.copy()
    ey = np.empty(ns)
    hl = np.zeros(2)
    r = 0
    for t in range(u.shape[0]):
        if r < starts.shape[0] and t == starts[r]:
            y[:] = y0
            hl[:] = 0.0
            r += 1
        for i in range(out.shape[1]):
            out[t, i] = y[i]
        _advance(y, ey, u[t], cb, ns, cubic, hysteresis, hl)


@cache
def _kernels(cubic: bool, hysteresis: bool) -> tuple[Any, Any]:
    """``_run`` compiled for one pair of flags (whether any set has the cubic term, the hysteresis term): the flags
    are constants of the compiled code, so a step without a term has no branch on it (a branch slowed the hot loop
    by a few percent). Returns ``(sets, states)``: x (sets, N) of every set in parallel, and every state (N, ns)
    of one set."""

    def sets(co, u, starts, y0):  # pragma: no cover - compiled
        x = np.empty((co.shape[0], u.shape[0], 1))
        for b in numba.prange(co.shape[0]):
            _run(co[b], u, starts, y0, x[b], cubic, hysteresis)
        return x[:, :, 0]

    def states(co, u, y0):  # pragma: no cover - compiled
        out = np.empty((u.shape[0], y0.shape[0]))
        _run(co, u, np.zeros(1, dtype=np.int64), y0, out, cubic, hysteresis)
        return out

    # each pair of flags its own name: compiled code of one variant, cached by one process, is never taken for
    # another's (same-named closures of one signature, compiled in two processes, share their symbols' names)
    for f in (sets, states):
        f.__name__ = f.__qualname__ = f"{f.__name__}_cubic{int(cubic)}_hysteresis{int(hysteresis)}"
    return (
        numba.njit(cache=True, parallel=True, fastmath=True)(sets),
        numba.njit(cache=True, fastmath=True)(states),
    )


def _flags(co: np.ndarray) -> tuple[bool, bool]:
    """Whether any coefficient set (rows of ``co``) has the cubic term and the hysteresis term (``FORCE_ROW``)."""
    co = np.atleast_2d(co)
    return bool(np.any(co[:, _CUBIC] != 0.0)), bool(np.any(co[:, _HK] != 0.0))


def _held(records: Sequence[np.ndarray], tail: bool) -> np.ndarray:
    """The voltage records end to end as one contiguous array, with one 0 kV sample after them when ``tail`` (the
    kernels record the state before each sample: the tail's row is the state after the last)."""
    parts = [np.asarray(r, dtype=float).ravel() for r in records]
    return np.ascontiguousarray(np.concatenate([*parts, np.zeros(int(tail))]))


def batch_coefficients(models: Sequence[ModelParameters], Ts: float) -> np.ndarray:
    """ETDRK4 coefficients of many parameter sets with the same states (units, second mode), (sets, length)."""
    states = {mp.n_states for mp in models}
    if len(states) != 1:
        raise ValueError(f"all parameter sets need the same states (units, second mode), got {sorted(states)}")
    with one_blas_thread():
        return np.ascontiguousarray(_etd_batch(models, Ts))


def simulate_records(co: np.ndarray, records: Sequence[np.ndarray], n_states: int) -> list[np.ndarray]:
    """Displacement at the rows of each voltage record (row k: before u[k] is applied), each from rest.

    ``co`` from ``batch_coefficients`` (models of ``n_states`` states); returns one array (sets, N_j) per
    record. This is the hot loop of identification: every parameter set and every record in one parallel call.
    """
    lengths = [len(r) for r in records]
    starts = np.cumsum([0, *lengths[:-1]]).astype(np.int64)
    x = _kernels(*_flags(co))[0](co, _held(records, False), starts, np.zeros(n_states))
    return np.split(x, np.cumsum(lengths)[:-1], axis=1)


def simulate_states(
    params: ModelParameters, u_kv: np.ndarray, Ts: float, state0: np.ndarray | None = None
) -> np.ndarray:
    """States ``[x, v, z_1..z_n]`` of eq. (4) (then y2, w2 of a second mode) at ``0, Ts, ..., N Ts`` under the held
    voltages ``u`` (N,).

    Returns an array (N + 1, n_states); row 0 is ``state0`` (rest by default).
    """
    ns = params.n_states
    y0 = np.zeros(ns) if state0 is None else np.asarray(state0, dtype=float).reshape(ns)
    with one_blas_thread():
        co = etd_coefficients(params, Ts)
    return _kernels(*_flags(co))[1](co, _held([u_kv], True), y0)


def simulate_batch(models: Sequence[ModelParameters], u_kv: np.ndarray, Ts: float) -> np.ndarray:
    """Displacement of many parameter sets (same number of units) under one voltage record, from rest.

    Returns ``x`` (sets, N + 1); the sets run in parallel threads.
    """
    co = batch_coefficients(models, Ts)
    starts = np.zeros(1, dtype=np.int64)
    ns = models[0].n_states
    return _kernels(*_flags(co))[0](co, _held([u_kv], True), starts, np.zeros(ns))


@numba.njit(cache=True, inline="always", fastmath=True)
def _coupled_forces(g, co, x, u, kappa, nu):  # pragma: no cover - compiled
    """Each axis's force beyond its exact linear part at the stage displacements ``x`` (axes,), into ``nu``: its own
    ``N(x)`` (``g`` (axes, 4) its Horner coefficients, ``_held_force``'s) plus the ``coupling_force`` of every
    other axis (``kappa`` (axes, axes, 2)), whose actuation force is eq. (3) at its own stage displacement."""
    n = x.shape[0]
    L = co.shape[1]
    for i in range(n):
        nu[i] = _force(g[i, 0], g[i, 1], g[i, 2], g[i, 3], x[i], True)
    for i in range(n):
        for j in range(n):
            if j != i:
                fa = u[j] * u[j] * actuation_gain(co[j, L + _A], co[j, L + _B], co[j, L + _C], x[j])
                nu[i] += coupling_force(kappa[i, j, 0], kappa[i, j, 1], fa, x[j])


@numba.njit(cache=True, fastmath=True)
def _run_coupled(co, ns, u, kappa):  # pragma: no cover - compiled
    """Every axis of a coupled model from rest over the held voltages ``u`` (N, axes): ``_step``'s ETDRK4 step per
    sample for all axes together, the coupling forces evaluated at every stage (so the scheme stays fourth-order in
    them), each axis's hysteresis held over the step as ``_advance`` holds it. Returns x (N + 1, axes)."""
    n = co.shape[0]
    nsm = 0
    for i in range(n):
        nsm = max(nsm, ns[i])
    y = np.zeros((n, nsm))
    ey = np.zeros((n, nsm))
    e2y = np.zeros(n)
    g = np.zeros((n, 4))
    hl = np.zeros((n, 2))
    x0 = np.zeros(n)
    xs = np.zeros(n)
    nu, na, nb, nc = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    L = co.shape[1]
    out = np.zeros((u.shape[0] + 1, n))
    for t in range(u.shape[0]):
        for i in range(n):
            m = ns[i]
            f_held = _held_hysteresis(co[i], hl[i]) if co[i, L + _HK] != 0.0 else 0.0
            g[i, 0], g[i, 1], g[i, 2], g[i, 3] = _held_force(u[t, i], co[i], f_held)
            e2y[i] = _linear(y[i, :m], ey[i, :m], co[i], m)
            x0[i] = y[i, 0]
            xs[i] = y[i, 0]
        _coupled_forces(g, co, xs, u[t], kappa, nu)
        for i in range(n):
            xs[i] = e2y[i] + co[i, ns[i] * ns[i] + ns[i]] * nu[i]
        _coupled_forces(g, co, xs, u[t], kappa, na)
        for i in range(n):
            xs[i] = e2y[i] + co[i, ns[i] * ns[i] + ns[i]] * na[i]
        _coupled_forces(g, co, xs, u[t], kappa, nb)
        for i in range(n):
            xs[i] = _last_stage_x(ey[i, : ns[i]], co[i], ns[i], nu[i], nb[i])
        _coupled_forces(g, co, xs, u[t], kappa, nc)
        for i in range(n):
            m = ns[i]
            _combine(y[i, :m], ey[i, :m], co[i], m, nu[i], na[i], nb[i], nc[i])
            if co[i, L + _HK] != 0.0:
                _move_hysteresis(co[i], hl[i], y[i, 0] - x0[i])
            out[t + 1, i] = y[i, 0]
    return out


def simulate_coupled(
    models: Sequence[ModelParameters], coupling: np.ndarray, u_kv: np.ndarray, Ts: float
) -> np.ndarray:
    """Displacement of the axes of one actuator (one model each) coupled by ``coupling`` (axes, axes, 2) (the
    ``coupling_force`` of axis j on axis i: ``(fraction, stiffness)``, zero on the diagonal) under the held voltages
    ``u_kv`` (N, axes), from rest; x (N + 1, axes) at ``0, Ts, ..., N Ts``. Without coupling each column is the
    axis's own eq. (4) response (``simulate_states``)."""
    u = np.ascontiguousarray(u_kv, dtype=float).reshape(len(u_kv), -1)
    n = len(models)
    if u.shape[1] != n:
        raise ValueError(f"voltage record has {u.shape[1]} columns for {n} axes")
    kap = np.ascontiguousarray(coupling, dtype=float).reshape(n, n, 2)
    with one_blas_thread():
        rows = [etd_coefficients(mp, Ts) for mp in models]
    ns = np.array([mp.n_states for mp in models], dtype=np.int64)
    width = max(len(r) for r in rows)
    co = np.zeros((n, width))
    for i, r in enumerate(rows):  # each row's FORCE_ROW at the end of the padded row, where the kernel reads it
        body = len(r) - len(FORCE_ROW)
        co[i, :body] = r[:body]
        co[i, width - len(FORCE_ROW) :] = r[body:]
    return _run_coupled(co, ns, u, kap)
