"""The reference Newmark step: the whole coupled system assembled and LU-solved at every step.

O((n_m + n_v)³) a step, against the solver's own step (:func:`core.simulation._jit.newmark_steps`),
which solves only the contacts' block; the tests check that the two agree. Compiled with numba
just in time (not built ahead of time: only tests run it).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ._jit import _forces, _newmark_coefficients, _release


@njit(cache=True)
def _assemble(s, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst, mv, cv, kv, M, C, K, f):
    """Coupled mass, damping, stiffness and load of ``[q; z]`` at sub-step ``s``."""
    n_m = omega2.size
    n_v = mv.shape[0]
    n_c = kc.size
    M[:, :] = 0.0
    C[:, :] = 0.0
    K[:, :] = 0.0
    f[:] = 0.0
    for j in range(n_m):
        M[j, j] = 1.0
        C[j, j] = c2[j]
        K[j, j] = omega2[j]
    for i in range(n_v):
        for l in range(n_v):
            M[n_m + i, n_m + l] = mv[i, l]
            C[n_m + i, n_m + l] = cv[i, l]
            K[n_m + i, n_m + l] = kv[i, l]
    for c in range(n_c):
        if sep[c]:
            for i in range(n_v):
                f[n_m + i] += A[c, i] * pst[c]
            continue
        k = kc[c]
        d = cc[c]
        road = k * r[s, c] + d * rd[s, c]
        for j in range(n_m):
            pj = phi[s, c, j]
            f[j] += pj * (pst[c] + road)
            for l in range(n_m):
                C[j, l] += d * pj * phi[s, c, l]
                K[j, l] += k * pj * phi[s, c, l] + d * pj * vdphi[s, c, l]
            for i in range(n_v):
                C[j, n_m + i] -= d * pj * A[c, i]
                K[j, n_m + i] -= k * pj * A[c, i]
        for i in range(n_v):
            ai = A[c, i]
            f[n_m + i] -= ai * road
            for l in range(n_v):
                C[n_m + i, n_m + l] += d * ai * A[c, l]
                K[n_m + i, n_m + l] += k * ai * A[c, l]
            for j in range(n_m):
                C[n_m + i, j] -= d * ai * phi[s, c, j]
                K[n_m + i, j] -= ai * (k * phi[s, c, j] + d * vdphi[s, c, j])


@njit(cache=True)
def newmark_steps_dense(n_start, n_end, dt, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst, mv, minv,
                        cv, kv, allow_release, q, qd, qdd, z, zd, zdd, P, released, stride=2):
    """Reference Newmark step: assembles and LU-solves the full coupled system, O((n_m+n_v)³) a step.

    Same arguments and results (to round-off) as :func:`newmark_steps`, which production code
    uses; this one is kept as the plain statement of the algorithm, to check the fast one against.
    """
    n_m = omega2.size
    n_v = mv.shape[0]
    n_c = kc.size
    n = n_m + n_v
    gamma, a0, a1, a2, a3, a4, a5 = _newmark_coefficients(dt)
    M = np.empty((n, n))
    C = np.empty((n, n))
    K = np.empty((n, n))
    f = np.empty(n)
    u = np.empty(n)
    ud = np.empty(n)
    udd = np.empty(n)
    fv = np.empty(n_v)
    sep = np.zeros(n_c, dtype=np.bool_)
    none = np.zeros(n_c, dtype=np.bool_)
    qt = np.empty((1, n_m))  # accelerations and forces of a trial state, as one-row arrays
    zt = np.empty((1, n_v))
    Pt = np.empty((1, n_c))
    for step in range(n_start, n_end):
        s1 = stride * (step + 1)
        u[:n_m] = q[step]
        u[n_m:] = z[step]
        ud[:n_m] = qd[step]
        ud[n_m:] = zd[step]
        udd[:n_m] = qdd[step]
        udd[n_m:] = zdd[step]
        sep[:] = False
        for _attempt in range(n_c + 1):
            _assemble(s1, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc, cc, pst, mv, cv, kv, M, C, K, f)
            rhs = f + M @ (a0 * u + a2 * ud + a3 * udd) + C @ (a1 * u + a4 * ud + a5 * udd)
            un = np.linalg.solve(K + a0 * M + a1 * C, rhs)
            uddn = a0 * (un - u) - a2 * ud - a3 * udd
            udn = ud + dt * ((1.0 - gamma) * udd + gamma * uddn)
            q[step + 1] = un[:n_m]
            z[step + 1] = un[n_m:]
            qd[step + 1] = udn[:n_m]
            zd[step + 1] = udn[n_m:]
            qdd[step + 1] = uddn[:n_m]
            zdd[step + 1] = uddn[n_m:]
            if not allow_release:
                break
            _forces(s1, n_m, q, qd, step + 1, z, zd, step + 1, none, omega2, c2, phi, vdphi, on, r, rd, A, kc,
                    cc, pst, minv, cv, kv, qt, zt, 0, Pt, 0, fv)
            if not _release(Pt, 0, kc, sep):
                break
        # Contact forces at the new state, consistent with the contacts released in this step.
        _forces(s1, n_m, q, qd, step + 1, z, zd, step + 1, sep, omega2, c2, phi, vdphi, on, r, rd, A, kc,
                cc, pst, minv, cv, kv, qt, zt, 0, P, step + 1, fv)
        released[step + 1, :] = sep
