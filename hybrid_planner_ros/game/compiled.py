"""The projected gradient ascent on the potential network in one compiled call (AscentConfig.backend "compiled").

The same ascent as inference._projected_ascent over the same float32 network as NumpyPotential.ascent
(inference module doc): a1 = a1_base + W1u (u - u_start), three ReLU layers, the output, and the input
gradient by the chain rule. What makes it faster than the numpy backend's ~20 small numpy calls per
evaluation:

- one call for the whole ascent, no Python between the steps;
- the products as sums of columns (forward: a2 = b2 + sum_j h1_j W2[:, j], over the active units j only)
  and of rows (backward: sum_i g_i W[i, :], over the units i whose gradient is non-zero), so every inner loop
  is an independent per-lane multiply-add that the compiler vectorises without reordering a sum, and the
  ReLU's zeros (about half of each layer) are skipped;
- the backward pass only for a step that is accepted (a rejected step's gradient is never used).

The sums run in another order than BLAS's, so g and its gradient differ from the numpy backend's in the
float32 rounding only; test/test_game_irp.py checks theta* and Phi against the numpy backend on random
states. Compiled on first use and cached on disk (``cache=True``); ``warm_up()`` does it before timing.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _active(mask):
    """The indices j with mask[j], in order, in the first m entries of an array; (indices, m)."""
    idx = np.empty(mask.size, np.int64)
    m = 0
    for j in range(mask.size):
        if mask[j]:
            idx[m] = j
            m += 1
    return idx, m


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _add_rows(out, rows, coeff, mask):
    """out += sum over the j with mask[j] of coeff[j] * rows[j] (rows (m, n), out (n,)), four rows per pass so
    that out is loaded and stored once per four rows."""
    idx, m = _active(mask)
    n = out.size
    q = 0
    while q + 4 <= m:
        r0, r1, r2, r3 = rows[idx[q]], rows[idx[q + 1]], rows[idx[q + 2]], rows[idx[q + 3]]
        c0, c1, c2, c3 = coeff[idx[q]], coeff[idx[q + 1]], coeff[idx[q + 2]], coeff[idx[q + 3]]
        for i in range(n):
            out[i] += (r0[i] * c0 + r1[i] * c1) + (r2[i] * c2 + r3[i] * c3)
        q += 4
    while q < m:
        r, c = rows[idx[q]], coeff[idx[q]]
        for i in range(n):
            out[i] += r[i] * c
        q += 1


@njit(cache=True, nogil=True, error_model="numpy")
def _add_rows_to_each(outs, rows, coeffs, mask):
    """outs[o] += sum over the j with mask[j] of coeffs[o, j] * rows[j] for every o, in _add_rows's order (so the
    same bits as one _add_rows per o), reading each row once for all of them: the ascent's set-up (c2 and the k
    rows of M2) read about 300 KB of W2 five times."""
    idx, m = _active(mask)
    n = outs.shape[1]
    q = 0
    while q + 4 <= m:
        j0, j1, j2, j3 = idx[q], idx[q + 1], idx[q + 2], idx[q + 3]
        r0, r1, r2, r3 = rows[j0], rows[j1], rows[j2], rows[j3]
        for o in range(outs.shape[0]):
            out = outs[o]
            c0, c1, c2, c3 = coeffs[o, j0], coeffs[o, j1], coeffs[o, j2], coeffs[o, j3]
            for i in range(n):
                out[i] += (r0[i] * c0 + r1[i] * c1) + (r2[i] * c2 + r3[i] * c3)
        q += 4
    while q < m:
        j = idx[q]
        r = rows[j]
        for o in range(outs.shape[0]):
            out = outs[o]
            c = coeffs[o, j]
            for i in range(n):
                out[i] += r[i] * c
        q += 1


@njit(cache=True, nogil=True, error_model="numpy")
def _toggle_layer1(j, sign, a1_base, w1u, w2t, c2, m2t):
    """Unit j of layer 1 turned on (sign +1) or off (-1): c2 += sign a1_base[j] W2[:, j], M2 += sign W2[:, j] W1u[j]."""
    row = w2t[j]
    a = np.float32(sign) * a1_base[j]
    for i in range(c2.size):
        c2[i] += row[i] * a
    for c in range(m2t.shape[0]):
        w = np.float32(sign) * w1u[j, c]
        for i in range(c2.size):
            m2t[c, i] += row[i] * w


@njit(cache=True, nogil=True, error_model="numpy")
def compiled_ascent(u_start, a1_base, w1u, w2t, b2, w3, w3t, b3, w_out, b_out, max_iterations, step_size, tol, normalise_step):
    """The projected ascent of inference._projected_ascent from u_start (k,) [0, 1]; returns (u_best, g_best,
    steps). w2t, w3t: contiguous transposes of w2, w3.

    Layer 2 is kept in closed form (module doc): with D1 the layer-1 ReLU pattern, a2(u) = c2 + M2 du with
    c2 = b2 + W2 D1 a1_base and M2 = W2 D1 W1u (n2, k), updated by one column of W2 when a unit of D1 flips;
    the gradient is then ((w_out D3) W3 D2) M2."""
    n1, k = w1u.shape
    n2, n3 = b2.size, b3.size
    a1, a2, a3 = np.empty(n1, np.float32), np.empty(n2, np.float32), np.empty(n3, np.float32)
    du = np.empty(k, np.float32)
    on1 = a1_base > 0.0
    # Row 0: c2; rows 1 .. k: M2's transpose; one pass over W2's active rows for all of them.
    layer2 = np.zeros((k + 1, n2), np.float32)
    layer2[0] = b2
    coeffs = np.empty((k + 1, n1), np.float32)
    coeffs[0] = a1_base
    for c in range(k):
        coeffs[c + 1] = w1u[:, c]
    _add_rows_to_each(layer2, w2t, coeffs, on1)
    c2 = layer2[0]
    m2t = layer2[1:]

    # The sums over the k columns run with the column outermost, so the loop over units vectorises; each unit's
    # sum still adds its terms in column order, so the same bits as a loop over columns per unit.
    w1u_t = np.ascontiguousarray(w1u.T)
    acc1 = np.empty(n1, np.float32)

    def forward(u):
        for c in range(k):
            du[c] = np.float32(u[c] - u_start[c])
        acc1[:] = 0.0
        for c in range(k):
            col, step = w1u_t[c], du[c]
            for j in range(n1):
                acc1[j] += col[j] * step
        for j in range(n1):
            a1[j] = a1_base[j] + acc1[j]
        for j in range(n1):
            on = a1[j] > 0.0
            if on != on1[j]:
                _toggle_layer1(j, 1 if on else -1, a1_base, w1u, w2t, c2, m2t)
                on1[j] = on
        a2[:] = c2
        for c in range(k):
            row, step = m2t[c], du[c]
            for i in range(n2):
                a2[i] += row[i] * step
        a3[:] = b3
        _add_rows(a3, w3t, a2, a2 > 0.0)
        value = np.float32(0.0)
        for i in range(n3):
            if a3[i] > 0.0:
                value += w_out[i] * a3[i]
        return float(value) + b_out

    def gradient(grad):
        g2 = np.zeros(n2, np.float32)
        _add_rows(g2, w3, w_out, a3 > 0.0)
        # Units outermost: the k sums are independent chains that overlap, each still in unit order.
        grad[:] = 0.0
        for i in range(n2):
            if a2[i] > 0.0:
                g = g2[i]
                for c in range(k):
                    grad[c] += np.float64(g * m2t[c, i])

    u_best = np.minimum(np.maximum(u_start, 0.0), 1.0)
    g_best = forward(u_best)
    grad = np.zeros(k)
    if max_iterations > 0:
        gradient(grad)
    eta = step_size
    steps = 0
    u_new = np.empty(k)
    while steps < max_iterations:
        norm = np.sqrt(np.sum(grad * grad)) if normalise_step else 1.0
        moved = 0.0
        changed = False
        for c in range(k):
            step = (eta * grad[c] / norm if norm > 0.0 else 0.0) if normalise_step else eta * grad[c]
            u_new[c] = min(max(u_best[c] + step, 0.0), 1.0)
            moved += (u_new[c] - u_best[c]) ** 2
            changed = changed or u_new[c] != u_best[c]
        if np.sqrt(moved) < tol or not changed:
            break
        steps += 1
        g_new = forward(u_new)
        if g_new >= g_best:
            u_best[:] = u_new
            g_best = g_new
            if steps < max_iterations:
                gradient(grad)
        else:
            eta *= 0.5
    return u_best, g_best, steps


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel on a tiny network, so no real call pays for it."""
    f32 = np.float32
    w = np.ones((2, 2), f32)
    compiled_ascent(np.full(2, 0.5), np.ones(2, f32), w, w, np.zeros(2, f32), w, w, np.zeros(2, f32), np.ones(2, f32), 0.0, 2, 0.1, 0.0, True)
