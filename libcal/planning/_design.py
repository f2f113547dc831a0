"""Optimal experimental design over candidate poses: greedy selection plus Fedorov exchange."""

from __future__ import annotations

from typing import Literal

import numpy as np

from libcal._validation import FloatArray

Criterion = Literal["i", "d"]


def _gain(Minv: FloatArray, Jc: FloatArray, S: FloatArray, criterion: Criterion) -> FloatArray:
    """Improvement ``(K,)`` of the criterion from adding each candidate block ``Jc`` (K, 3, P).

    D: increase of log det M, ``log det(I + J M⁻¹ Jᵀ)``. I: decrease of ``trace(M⁻¹ S)`` (the mean
    prediction variance over the poses summarised by S), by the Woodbury identity.
    """
    A = Jc @ Minv  # (K, 3, P)
    G = np.eye(3) + A @ np.swapaxes(Jc, 1, 2)
    if criterion == "d":
        return np.asarray(np.linalg.slogdet(G)[1])
    B = A @ S @ np.swapaxes(A, 1, 2)  # J M⁻¹ S M⁻¹ Jᵀ
    return np.asarray(np.trace(np.linalg.solve(G, B), axis1=1, axis2=2))


def _rank_update(Minv: FloatArray, J: FloatArray, sign: float) -> FloatArray:
    """``(M ± JᵀJ)⁻¹`` from ``M⁻¹`` for one 3-row block ``J`` (3, P)."""
    A = Minv @ J.T
    return np.asarray(Minv - sign * A @ np.linalg.solve(np.eye(3) + sign * J @ A, A.T))


def criterion_value(M: FloatArray, S: FloatArray, criterion: Criterion) -> float:
    """D: ``log det M``; I: ``trace(M⁻¹ S)`` (mean prediction variance per unit noise variance).

    A singular M (a design that cannot identify every parameter) gives −∞ (D) or +∞ (I).
    """
    eig = np.linalg.eigvalsh(M)
    if eig[0] <= 1e-12 * eig[-1]:
        return float("-inf") if criterion == "d" else float("inf")
    if criterion == "d":
        return float(np.linalg.slogdet(M)[1])
    return float(np.trace(np.linalg.solve(M, S)))


def select_design(
    Jc: FloatArray,
    n_select: int,
    S: FloatArray,
    criterion: Criterion,
    *,
    exchange_passes: int = 3,
    ridge: float = 1e-6,
) -> np.ndarray:
    """Indices ``(n_select,)`` of the candidate blocks ``Jc`` (K, 3, P) that optimise the criterion.

    Greedy forward selection on ``M = Σ JᵀJ + ridge·I`` (the ridge only starts the greedy pass
    while M is still singular and is removed by the exchange), then Fedorov exchange passes: each
    chosen pose is swapped for the best candidate while that improves the criterion.
    """
    K, _, P = Jc.shape
    sign = 1.0 if criterion == "d" else -1.0  # both expressed so that larger is better
    chosen: list[int] = []
    M: FloatArray = ridge * np.eye(P)
    Minv: FloatArray = np.eye(P) / ridge
    available = np.ones(K, dtype=bool)
    for _ in range(n_select):
        gain = _gain(Minv, Jc, S, criterion)
        gain[~available] = -np.inf
        k = int(np.argmax(gain))
        chosen.append(k)
        available[k] = False
        M = M + Jc[k].T @ Jc[k]
        Minv = _rank_update(Minv, Jc[k], +1.0)
    M -= ridge * np.eye(P)
    Minv = np.linalg.inv(M)
    best = sign * criterion_value(M, S, criterion)
    for _ in range(exchange_passes):
        improved = False
        for slot in range(n_select):
            k_out = chosen[slot]
            M_wo = M - Jc[k_out].T @ Jc[k_out]
            Minv_wo = _rank_update(Minv, Jc[k_out], -1.0)
            gain = _gain(Minv_wo, Jc, S, criterion)
            gain[~available] = -np.inf
            k_in = int(np.argmax(gain))
            M_new = M_wo + Jc[k_in].T @ Jc[k_in]
            value = sign * criterion_value(M_new, S, criterion)
            if value > best + 1e-9 * abs(best):
                chosen[slot] = k_in
                available[k_out], available[k_in] = True, False
                M, Minv, best = M_new, np.linalg.inv(M_new), value
                improved = True
        if not improved:
            break
    return np.array(chosen, dtype=int)


def travel_order(q: FloatArray) -> np.ndarray:
    """A short visiting order ``(N,)`` of joint configurations ``q`` ``(N, n)`` rad.

    Nearest neighbour from the first pose, then 2-opt, with the largest joint move as the distance
    (joints move together, so the slowest joint sets the time between poses).
    """
    D = np.abs(q[:, None, :] - q[None, :, :]).max(axis=2)
    N = len(q)
    order = [0]
    left = set(range(1, N))
    while left:
        last = order[-1]
        nxt = min(left, key=lambda j: D[last, j])
        order.append(nxt)
        left.remove(nxt)
    route = np.array(order)
    improved = True
    while improved:
        improved = False
        for i in range(1, N - 1):
            for j in range(i + 1, N):
                a, b = route[i - 1], route[i]
                c = route[j]
                d_next = route[j + 1] if j + 1 < N else None
                before = D[a, b] + (D[c, d_next] if d_next is not None else 0.0)
                after = D[a, c] + (D[b, d_next] if d_next is not None else 0.0)
                if after < before - 1e-12:
                    route[i : j + 1] = route[i : j + 1][::-1]
                    improved = True
    return route
