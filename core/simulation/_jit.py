"""Compiled time-stepping kernels of the coupled vehicle–bridge solver: the numba source.

The solver calls them through :mod:`core.simulation._kernels`, which loads their ahead-of-time
build when it is current (:mod:`core._compiled`; ``AHEAD_OF_TIME`` below lists its signatures)
and this module otherwise.

Everything that does not depend on the state (contact positions, mode-shape values and slopes
under every contact, road elevation and its rate, at every step and half step) is precomputed by
:mod:`core.simulation.solver`; these loops only do the state-dependent arithmetic, compiled with numba
because a Python step loop costs ~100× more than the arithmetic itself.

Shared notation (n_m modes, n_c contacts, n_v vehicle DOFs, sub-step index s, t_s = s·dt/2):

* ``phi[s, c, j]``   mode shape j under contact c (0 when the contact is off the deck)
* ``vdphi[s, c, j]`` contact speed × ∂φ_j/∂x under contact c (1/s)
* ``on[s, c]``       contact c on the deck (where it is not, ``phi`` and ``vdphi`` are zero)
* ``r[s, c]``, ``rd[s, c]`` road elevation (m, up) and its time rate (m/s) under contact c
* ``A[c, :]``        vehicle DOFs → displacement at the top of contact c's spring
* ``kc, cc, pst``    contact spring (N/m), damper (N·s/m), static load (N)

The contact force (compression positive) is
``P = pst + kc (A z − φ·q + r) + cc (A ż − φ·q̇ − vφ'·q + ṙ)``; a contact that would pull
(P < 0) is released (P = 0) and the step repeated, as in the paper.
"""
from __future__ import annotations

import numpy as np
from numba import njit

# Argument types as the solver passes them (float64, C-contiguous unless said; ``_F``: the
# Fortran-ordered tables of several contacts, which the solver's column indexing produces).
_V, _M, _T = "f8[::1]", "f8[:, ::1]", "f8[:, :, ::1]"
_ON, _ON_F, _M_F = "b1[:, ::1]", "b1[::1, :]", "f8[::1, :]"


def _tables(on, road):
    """The arguments common to every step loop, ``omega2`` to ``pst``, with the given layouts of
    ``on`` and of ``r, rd``."""
    return f"{_V}, {_V}, {_T}, {_T}, {on}, {road}, {road}, {_M}, {_V}, {_V}, {_V}"


_STATE = ", ".join([_M] * 7 + [_ON])  # q, qd, qdd, z, zd, zdd, P, released

#: Signatures of the ahead-of-time build (:mod:`core._compiled`): what the solver passes, one
#: contact (C-ordered tables) and several (Fortran-ordered ``on``, ``r``, ``rd``).
AHEAD_OF_TIME = {
    "rk4_steps": tuple(f"void(i8, i8, f8, {_tables(on, road)}, {_M}, {_M}, {_M}, b1, {_STATE})"
                       for on, road in ((_ON, _M), (_ON_F, _M_F))),
    "initial_accelerations": tuple(f"void({_tables(on, road)}, {_M}, {_M}, {_M}, {_STATE})"
                                   for on, road in ((_ON, _M), (_ON_F, _M_F))),
    "newmark_steps": tuple(f"void(i8, i8, f8, {_tables(on, road)}, {_M}, {_M}, {_M}, {_M}, b1, {_STATE}, i8)"
                           for on, road in ((_ON, _M), (_ON_F, _M_F))),
    "max_abs_over_steps": f"void({_T}, i8, {_M})",
}


@njit(cache=True, inline="always")
def _forces(s, m, q, qd, iq, z, zd, iz, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst,
            minv, cv, kv, qdd, zdd, io, P, ip, fv):
    """Accelerations of the coupled system and the contact forces at sub-step ``s``.

    The state is row ``iq`` of ``q, qd`` (its first ``m`` modes) and row ``iz`` of ``z, zd``; the
    accelerations go to row ``io`` of ``qdd, zdd`` and the forces to row ``ip`` of ``P``. Rows are
    addressed by index, not passed as slices: a slice is an array view whose reference count numba
    updates atomically, which cost more than this function's arithmetic when done a dozen times a step.
    """
    n_v = zd.shape[1]
    n_c = kc.size
    for j in range(m):
        qdd[io, j] = -c2[j] * qd[iq, j] - omega2[j] * q[iq, j]
    for i in range(n_v):
        acc = 0.0
        for l in range(n_v):
            acc -= cv[i, l] * zd[iz, l] + kv[i, l] * z[iz, l]
        fv[i] = acc
    for c in range(n_c):
        on_deck = on[s, c] and m > 0  # off the deck φ = vφ' = 0: the bridge terms are exactly zero, skip them
        if sep[c]:
            pdyn = -pst[c]
        else:
            w = 0.0
            wd = 0.0
            if on_deck:
                for j in range(m):
                    w += phi[s, c, j] * q[iq, j]
                    wd += phi[s, c, j] * qd[iq, j] + vdphi[s, c, j] * q[iq, j]
            az = 0.0
            azd = 0.0
            for i in range(n_v):
                az += A[c, i] * z[iz, i]
                azd += A[c, i] * zd[iz, i]
            pdyn = kc[c] * (az - w + r[s, c]) + cc[c] * (azd - wd + rd[s, c])
        P[ip, c] = pst[c] + pdyn
        if on_deck:
            pc = P[ip, c]
            for j in range(m):
                qdd[io, j] += phi[s, c, j] * pc
        for i in range(n_v):
            fv[i] -= A[c, i] * pdyn
    for i in range(n_v):
        acc = 0.0
        for l in range(n_v):
            acc += minv[i, l] * fv[l]
        zdd[io, i] = acc


@njit(cache=True, inline="always")
def _release(P, ip, kc, sep):
    """Mark contacts that pull (row ``ip`` of ``P`` < 0) as released; True if any was newly released."""
    changed = False
    for c in range(kc.size):
        if kc[c] > 0.0 and P[ip, c] < 0.0 and not sep[c]:
            sep[c] = True
            changed = True
    return changed


#: State components smaller than this are set to zero (every _FLUSH_EVERY steps). A mode the wheels
#: barely excite decays through the subnormal range (below ~2e-308), where every operation on it is
#: tens of times slower: left alone, long free-vibration tails and many modes cost several times
#: more per step. No displacement (m) or velocity (m/s) this small means anything.
TINY_STATE = 1e-250
#: Steps between two flushes: a component needs hundreds of steps to decay from TINY_STATE into the
#: subnormal range (a factor 1e-58), so checking every 16th step keeps it out at 1/16 of the cost.
_FLUSH_EVERY = 16


@njit(cache=True, inline="always")
def _flush_tiny(a, i, m):
    """Set the components of row ``i`` of ``a`` (its first ``m``) smaller than TINY_STATE to zero."""
    for j in range(m):
        if abs(a[i, j]) < TINY_STATE:
            a[i, j] = 0.0


@njit(cache=True, inline="always")
def _copy_row(src, i, dst, k, m):
    """``dst[k, :m] = src[i, :m]`` as a plain loop on indices (see :func:`_forces` on views)."""
    for j in range(m):
        dst[k, j] = src[i, j]


@njit(cache=True)
def rk4_steps(n_start, n_end, dt, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst, minv, cv, kv,
              allow_release, q, qd, qdd, z, zd, zdd, P, released):
    """Advance steps ``n_start → n_end`` with classical fourth-order Runge–Kutta.

    State histories ``q, qd, qdd`` (n_t, n_m), ``z, zd, zdd`` (n_t, n_v), ``P`` (n_t, n_c) and
    ``released`` (n_t, n_c) are filled in place; row ``n_start`` must hold the current state.
    """
    n_m = omega2.size
    n_v = minv.shape[0]
    n_c = kc.size
    fv = np.empty(n_v)
    sep = np.zeros(n_c, dtype=np.bool_)
    none = np.zeros(n_c, dtype=np.bool_)
    # Stage k's state is (qt[k], kq[k]) and (zt[k], kz[k]): its velocity is also its slope kq[k],
    # and kqd[k], kzd[k] are its accelerations. Rows are addressed by index throughout, and copies
    # are plain loops: a slice, or an inlined helper taking small arrays, has numba update reference
    # counts atomically at every use, which cost more than a step's arithmetic at 20 modes.
    kq = np.empty((4, n_m))
    kqd = np.empty((4, n_m))
    kz = np.empty((4, n_v))
    kzd = np.empty((4, n_v))
    qt = np.empty((4, n_m))
    zt = np.empty((4, n_v))
    Pt = np.empty((1, n_c))
    half = 0.5 * dt
    # A bridge at rest with no wheel on it stays exactly at rest: until a wheel arrives, only the
    # vehicles are integrated (m = 0 modes; the skipped modal arithmetic would give exact zeros).
    at_rest = True
    for j in range(n_m):
        if q[n_start, j] != 0.0 or qd[n_start, j] != 0.0:
            at_rest = False
    for n in range(n_start, n_end):
        s0 = 2 * n
        if at_rest:
            for c in range(n_c):
                if on[s0, c] or on[s0 + 1, c] or on[s0 + 2, c]:
                    at_rest = False
        m = 0 if at_rest else n_m
        for c in range(n_c):
            sep[c] = False
        # Row n's accelerations were computed at this state with every contact on (unless some were
        # released there): stage 1 of the first attempt is exactly that computation.
        reuse = True
        for c in range(n_c):
            if released[n, c]:
                reuse = False
        for _attempt in range(n_c + 1):
            # stage 1
            if reuse:
                for j in range(m):
                    kqd[0, j] = qdd[n, j]
                for j in range(n_v):
                    kzd[0, j] = zdd[n, j]
                reuse = False
            else:
                _forces(s0, m, q, qd, n, z, zd, n, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst,
                        minv, cv, kv, kqd, kzd, 0, Pt, 0, fv)
            for j in range(m):
                kq[0, j] = qd[n, j]
            for j in range(n_v):
                kz[0, j] = zd[n, j]
            for stage in range(1, 4):
                h = half if stage < 3 else dt
                s = s0 + 1 if stage < 3 else s0 + 2
                for j in range(m):
                    qt[stage, j] = q[n, j] + h * kq[stage - 1, j]
                    kq[stage, j] = qd[n, j] + h * kqd[stage - 1, j]
                for i in range(n_v):
                    zt[stage, i] = z[n, i] + h * kz[stage - 1, i]
                    kz[stage, i] = zd[n, i] + h * kzd[stage - 1, i]
                _forces(s, m, qt, kq, stage, zt, kz, stage, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc,
                        pst, minv, cv, kv, kqd, kzd, stage, Pt, 0, fv)
            w6 = dt / 6.0
            for j in range(m):
                q[n + 1, j] = q[n, j] + w6 * (kq[0, j] + 2.0 * kq[1, j] + 2.0 * kq[2, j] + kq[3, j])
                qd[n + 1, j] = qd[n, j] + w6 * (kqd[0, j] + 2.0 * kqd[1, j] + 2.0 * kqd[2, j] + kqd[3, j])
            for i in range(n_v):
                z[n + 1, i] = z[n, i] + w6 * (kz[0, i] + 2.0 * kz[1, i] + 2.0 * kz[2, i] + kz[3, i])
                zd[n + 1, i] = zd[n, i] + w6 * (kzd[0, i] + 2.0 * kzd[1, i] + 2.0 * kzd[2, i] + kzd[3, i])
            if n % _FLUSH_EVERY == 0:
                _flush_tiny(q, n + 1, m)
                _flush_tiny(qd, n + 1, m)
            if not allow_release:
                break
            # Written straight into row n + 1: on the last attempt these are the accelerations and
            # forces at the new state with every contact on, which is what is recorded below.
            _forces(s0 + 2, m, q, qd, n + 1, z, zd, n + 1, none, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc,
                    pst, minv, cv, kv, qdd, zdd, n + 1, P, n + 1, fv)
            if not _release(P, n + 1, kc, sep):
                break
        # Record accelerations and forces at the new state; contacts that pull there are released.
        for c in range(n_c):
            sep[c] = False
        if not allow_release:
            _forces(s0 + 2, m, q, qd, n + 1, z, zd, n + 1, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc,
                    pst, minv, cv, kv, qdd, zdd, n + 1, P, n + 1, fv)
        if allow_release and _release(P, n + 1, kc, sep):
            _forces(s0 + 2, m, q, qd, n + 1, z, zd, n + 1, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc,
                    pst, minv, cv, kv, qdd, zdd, n + 1, P, n + 1, fv)
        for c in range(n_c):
            released[n + 1, c] = sep[c]


@njit(cache=True)
def initial_accelerations(omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst, minv, cv, kv,
                          q, qd, qdd, z, zd, zdd, P, released):
    """Fill row 0 of the accelerations and forces from the initial state."""
    n_v = minv.shape[0]
    n_c = kc.size
    sep = np.zeros(n_c, dtype=np.bool_)
    fv = np.empty(n_v)
    _forces(0, omega2.size, q, qd, 0, z, zd, 0, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst,
            minv, cv, kv, qdd, zdd, 0, P, 0, fv)
    released[0, :] = sep


@njit(cache=True)
def max_abs_over_steps(a, stride, out):
    """``out[c, j] = max_s |a[s, c, j]|`` over every ``stride``-th sub-step ``s`` of ``a`` (n_sub, n_c, n_m):
    one pass where ``np.max(np.abs(a[::stride]), axis=0)`` makes two and a temporary."""
    for c in range(a.shape[1]):
        for j in range(a.shape[2]):
            out[c, j] = 0.0
    for s in range(0, a.shape[0], stride):
        for c in range(a.shape[1]):
            for j in range(a.shape[2]):
                v = abs(a[s, c, j])
                if v > out[c, j]:
                    out[c, j] = v


@njit(cache=True)
def _newmark_coefficients(dt):
    """γ and the usual a0..a5 of Newmark's average-acceleration rule (β = ¼, γ = ½) for step ``dt`` (s)."""
    beta = 0.25
    gamma = 0.5
    return (gamma, 1.0 / (beta * dt * dt), gamma / (beta * dt), 1.0 / (beta * dt), 1.0 / (2.0 * beta) - 1.0,
            gamma / beta - 1.0, 0.5 * dt * (gamma / beta - 2.0))


@njit(cache=True)
def _lu_solve_inplace(T, g, piv):
    """Solve ``T x = g`` (small, dense) by Gaussian elimination with partial pivoting; x → g.

    T and g are overwritten. A hand loop because the contact block is tiny (1–40 rows) and LAPACK's
    call overhead and allocations would cost more than the arithmetic.
    """
    m = g.size
    for k in range(m):
        p = k
        big = abs(T[k, k])
        for i in range(k + 1, m):
            if abs(T[i, k]) > big:
                big = abs(T[i, k])
                p = i
        piv[k] = p
        if p != k:
            for l in range(m):
                tmp = T[k, l]
                T[k, l] = T[p, l]
                T[p, l] = tmp
            tmp = g[k]
            g[k] = g[p]
            g[p] = tmp
        inv = 1.0 / T[k, k]
        for i in range(k + 1, m):
            f = T[i, k] * inv
            if f != 0.0:
                for l in range(k + 1, m):
                    T[i, l] -= f * T[k, l]
                g[i] -= f * g[k]
    for k in range(m - 1, -1, -1):
        acc = g[k]
        for l in range(k + 1, m):
            acc -= T[k, l] * g[l]
        g[k] = acc / T[k, k]


@njit(cache=True)
def newmark_steps(n_start, n_end, dt, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst, mv, minv,
                  cv, kv, allow_release, q, qd, qdd, z, zd, zdd, P, released, stride=2):
    """Advance steps ``n_start → n_end`` with Newmark's average-acceleration rule (β=¼, γ=½).

    Unconditionally stable, so many modes (ω·dt ≫ 1) are allowed. The sub-step of step ``n`` is
    ``stride · n`` (2 when the kinematics are tabulated at half steps too, 1 when only at steps).

    The effective matrix of a step, ``S = K + a0 M + a1 C``, is a constant part ``D`` (diagonal in
    the modes; the vehicles' own block, n_v × n_v) plus one rank-one term per wheel in contact,
    ``b_c w_cᵀ`` with ``b_c = [φ_c; −A_c]`` and ``w_c = (k_c + a1 c_c) b_c + c_c [v φ'_c; 0]``. So
    ``S⁻¹`` follows from ``D⁻¹`` and the contacts' small block (Woodbury identity):
    ``S⁻¹ f = y − Y T⁻¹ Wᵀ y`` with ``y = D⁻¹ f``, ``Y = D⁻¹ B``, ``T = I + Wᵀ Y``: a step costs
    O(n_m·n_c² + n_v²·n_c + n_c³) instead of O((n_m + n_v)³), with the same result to round-off
    as assembling and solving ``S`` (:func:`core.simulation._jit_dense.newmark_steps_dense`).
    """
    n_m = omega2.size
    n_v = mv.shape[0]
    n_c = kc.size
    gamma, a0, a1, a2, a3, a4, a5 = _newmark_coefficients(dt)
    # Constant part of S and the vehicle block's inverse applied to every contact's dof row.
    inv_dq = np.empty(n_m)
    for j in range(n_m):
        inv_dq[j] = 1.0 / (omega2[j] + a0 + a1 * c2[j])
    gv_inv = np.linalg.inv(kv + a0 * mv + a1 * cv) if n_v else np.zeros((0, 0))
    ga = np.zeros((n_c, n_v))  # row c: D_v⁻¹ A_cᵀ
    for c in range(n_c):
        for i in range(n_v):
            acc = 0.0
            for l in range(n_v):
                acc += gv_inv[i, l] * A[c, l]
            ga[c, i] = acc
    mvec = np.empty(n_m + n_v)
    vvec = np.empty(n_m + n_v)
    yq = np.empty(n_m)
    yz = np.empty(n_v)
    rz = np.empty(n_v)
    yb_q = np.empty((n_c, n_m))  # row a: modal part of D⁻¹ b_a (the vehicle part is −ga)
    T = np.empty((n_c, n_c))
    g = np.empty(n_c)
    piv = np.empty(n_c, dtype=np.int64)
    act = np.empty(n_c, dtype=np.int64)
    alpha = np.empty(n_c)
    fv = np.empty(n_v)
    sep = np.zeros(n_c, dtype=np.bool_)
    none = np.zeros(n_c, dtype=np.bool_)
    qt = np.empty((1, n_m))  # accelerations and forces of a trial state, as one-row arrays
    zt = np.empty((1, n_v))
    Pt = np.empty((1, n_c))
    for step in range(n_start, n_end):
        s1 = stride * (step + 1)
        for j in range(n_m):
            mvec[j] = a0 * q[step, j] + a2 * qd[step, j] + a3 * qdd[step, j]
            vvec[j] = a1 * q[step, j] + a4 * qd[step, j] + a5 * qdd[step, j]
        for i in range(n_v):
            mvec[n_m + i] = a0 * z[step, i] + a2 * zd[step, i] + a3 * zdd[step, i]
            vvec[n_m + i] = a1 * z[step, i] + a4 * zd[step, i] + a5 * zdd[step, i]
        for c in range(n_c):
            sep[c] = False
        any_released = False
        for _attempt in range(n_c + 1):
            # Right-hand side f + M m + C v, with C's contact terms d_c b_c (b_c · v).
            for j in range(n_m):
                yq[j] = mvec[j] + c2[j] * vvec[j]
            for i in range(n_v):
                acc = 0.0
                for l in range(n_v):
                    acc += mv[i, l] * mvec[n_m + l] + cv[i, l] * vvec[n_m + l]
                rz[i] = acc
            na = 0
            for c in range(n_c):
                if sep[c]:
                    for i in range(n_v):
                        rz[i] += A[c, i] * pst[c]
                    continue
                k = kc[c]
                d = cc[c]
                bv = 0.0
                for j in range(n_m):
                    bv += phi[s1, c, j] * vvec[j]
                for i in range(n_v):
                    bv -= A[c, i] * vvec[n_m + i]
                road = k * r[s1, c] + d * rd[s1, c]
                fq = pst[c] + road + d * bv
                for j in range(n_m):
                    yq[j] += phi[s1, c, j] * fq
                fz = road + d * bv
                for i in range(n_v):
                    rz[i] -= A[c, i] * fz
                if k != 0.0 or d != 0.0:  # a wheel without spring or damper adds no coupling
                    act[na] = c
                    alpha[na] = k + a1 * d
                    na += 1
            # y = D⁻¹ (right-hand side)
            for j in range(n_m):
                yq[j] *= inv_dq[j]
            for i in range(n_v):
                acc = 0.0
                for l in range(n_v):
                    acc += gv_inv[i, l] * rz[l]
                yz[i] = acc
            # Y = D⁻¹ B, T = I + Wᵀ Y, g = Wᵀ y; then un = y − Y T⁻¹ g.
            for a in range(na):
                c = act[a]
                for j in range(n_m):
                    yb_q[a, j] = phi[s1, c, j] * inv_dq[j]
            for a in range(na):
                c = act[a]
                d = cc[c]
                # w_a · x = alpha (φ·x_q − A·x_z) + d (vφ'·x_q)
                bq = 0.0
                eq = 0.0
                for j in range(n_m):
                    bq += phi[s1, c, j] * yq[j]
                    eq += vdphi[s1, c, j] * yq[j]
                bz = 0.0
                for i in range(n_v):
                    bz += A[c, i] * yz[i]
                g[a] = alpha[a] * (bq - bz) + d * eq
                for b in range(na):
                    cb = act[b]
                    bq = 0.0
                    eq = 0.0
                    for j in range(n_m):
                        bq += phi[s1, c, j] * yb_q[b, j]
                        eq += vdphi[s1, c, j] * yb_q[b, j]
                    bz = 0.0
                    for i in range(n_v):
                        bz -= A[c, i] * ga[cb, i]
                    T[a, b] = alpha[a] * (bq - bz) + d * eq + (1.0 if a == b else 0.0)
            if na:
                _lu_solve_inplace(T[:na, :na], g[:na], piv[:na])
            for a in range(na):
                beta_a = g[a]
                cb = act[a]
                for j in range(n_m):
                    yq[j] -= yb_q[a, j] * beta_a
                for i in range(n_v):
                    yz[i] += ga[cb, i] * beta_a
            # New state from the new displacements (Newmark's update).
            for j in range(n_m):
                uddn = a0 * (yq[j] - q[step, j]) - a2 * qd[step, j] - a3 * qdd[step, j]
                q[step + 1, j] = yq[j]
                qd[step + 1, j] = qd[step, j] + dt * ((1.0 - gamma) * qdd[step, j] + gamma * uddn)
                qdd[step + 1, j] = uddn
            for i in range(n_v):
                uddn = a0 * (yz[i] - z[step, i]) - a2 * zd[step, i] - a3 * zdd[step, i]
                z[step + 1, i] = yz[i]
                zd[step + 1, i] = zd[step, i] + dt * ((1.0 - gamma) * zdd[step, i] + gamma * uddn)
                zdd[step + 1, i] = uddn
            if step % _FLUSH_EVERY == 0:
                _flush_tiny(q, step + 1, n_m)
                _flush_tiny(qd, step + 1, n_m)
                _flush_tiny(qdd, step + 1, n_m)
            if not allow_release:
                break
            _forces(s1, n_m, q, qd, step + 1, z, zd, step + 1, none, omega2, c2, phi, vdphi, on, r, rd, A, kc,
                    cc, pst, minv, cv, kv, qt, zt, 0, Pt, 0, fv)
            if not _release(Pt, 0, kc, sep):
                break
            any_released = True
        # Contact forces at the new state, consistent with the contacts released in this step (when
        # none was, the check above has just computed them).
        if allow_release and not any_released:
            _copy_row(Pt, 0, P, step + 1, n_c)
        else:
            _forces(s1, n_m, q, qd, step + 1, z, zd, step + 1, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc,
                    cc, pst, minv, cv, kv, qt, zt, 0, P, step + 1, fv)
        for c in range(n_c):
            released[step + 1, c] = sep[c]


def warm_up() -> None:
    """Compile (and cache on disk) the step loops by running them on a one-mode, one-contact problem.

    :func:`core.warm_up` runs this and the other packages' warm-ups once at install time, so that a
    simulation without the ahead-of-time build does not pay the compilation (~10 s).
    """
    n_sub, n_c, n_m, n_v, n_t = 5, 1, 1, 1, 3
    omega2, c2 = np.ones(n_m), np.zeros(n_m)
    phi, vdphi = np.zeros((n_sub, n_c, n_m)), np.zeros((n_sub, n_c, n_m))
    on = np.ones((n_sub, n_c), dtype=np.bool_)
    r, rd = np.zeros((n_sub, n_c)), np.zeros((n_sub, n_c))
    A = np.ones((n_c, n_v))
    kc, cc, pst = np.ones(n_c), np.zeros(n_c), np.ones(n_c)
    mv, minv, cv, kv = np.eye(n_v), np.eye(n_v), np.zeros((n_v, n_v)), np.zeros((n_v, n_v))

    def state():
        return (np.zeros((n_t, n_m)), np.zeros((n_t, n_m)), np.zeros((n_t, n_m)), np.zeros((n_t, n_v)),
                np.zeros((n_t, n_v)), np.zeros((n_t, n_v)), np.zeros((n_t, n_c)), np.zeros((n_t, n_c), dtype=bool))

    args = (omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst)
    s = state()
    initial_accelerations(*args, minv, cv, kv, *s)
    rk4_steps(0, 2, 0.01, *args, minv, cv, kv, True, *s)
    max_abs_over_steps(phi, 1, np.empty((n_c, n_m)))
    newmark_steps(0, 2, 0.01, *args, mv, minv, cv, kv, True, *state(), 1)  # stride passed as the solver does
