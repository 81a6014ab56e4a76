"""Stability of explicit time integration of the coupled vehicle–bridge system.

Classical RK4 multiplies each eigen-component of a linear system ``ẏ = A y`` per step by
``R(λ·dt) = 1 + z + z²/2 + z³/6 + z⁴/24`` (``z = λ·dt``); it diverges when ``|R| > 1`` for any
eigenvalue ``λ``. Checking the bridge modes and the vehicle on a rigid road separately is not
enough: a stiff tyre on a light bridge raises the coupled frequency far above both (a 10 m beam of
100 kg/m under a 5 t SDOF vehicle on a 2e7 N/m tyre couples at ≈ 200 rad/s, against 31 and
63 rad/s apart). This module checks the coupled system.

Two stages, so the common case costs almost nothing:

1. a rigorous bound on every eigenvalue modulus over the whole crossing, from Rayleigh quotients of
   the quadratic eigenproblem ``λ² M + λ C + K`` (``|λ| ≤ c_b + √k_b``, with ``c_b`` and ``k_b`` bounds
   of ``‖M^-½ C M^-½‖`` and ``‖M^-½ K M^-½‖``; each tyre adds a rank-one term bounded by its
   worst position on the deck). If ``bound · dt`` lies inside the disc that RK4's stability region
   contains in the left half-plane (radius 2.6), the step is stable;
2. otherwise the exact eigenvalues of the frozen coupled system at sampled instants of the crossing
   (every wheel at its worst position among them), and ``max |R(λ·dt)|``.
"""
from __future__ import annotations

import numpy as np

from . import _kernels

#: Radius of the largest half-disc about 0 in the left half-plane inside RK4's stability region
#: (the boundary comes closest, ≈ 2.62, near 126°; 2.83 on the imaginary axis, 2.785 on the real one).
RK4_SAFE_RADIUS = 2.6
#: Amplification allowed before a component counts as growing (round-off margin).
RK4_GROWTH_TOLERANCE = 1e-9


def rk4_amplification(z: np.ndarray) -> np.ndarray:
    """|R(z)| of classical RK4 for ``z = λ·dt`` (complex)."""
    z = np.asarray(z, dtype=complex)
    return np.abs(1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0)


def _weighted_norm(matrix: np.ndarray, chol_inv: np.ndarray) -> float:
    """2-norm of ``L⁻¹ X L⁻ᵀ`` with ``M = L Lᵀ`` (the matrix in mass-normalised coordinates).

    ``chol_inv`` is ``L⁻¹``: vehicle matrices are a few DOFs, where two small products cost less
    than triangular solves.
    """
    if matrix.size == 0:
        return 0.0
    if matrix.shape == (1, 1):  # one DOF (an SDOF vehicle): the number itself
        return abs(float(matrix[0, 0])) * float(chol_inv[0, 0]) ** 2
    return float(np.linalg.norm(chol_inv @ matrix @ chol_inv.T, 2))


def contact_maxima(a: np.ndarray, stride: int) -> np.ndarray:
    """(n_c, n_m) largest |a[s, c, j]| over every ``stride``-th sub-step (zeros when there is none)."""
    out = np.zeros(a.shape[1:])
    if a.size:
        _kernels.max_abs_over_steps(a, stride, out)
    return out


def vehicle_terms(A, mass, damping, stiffness) -> tuple[np.ndarray, float, float]:
    """The vehicles' part of :func:`eigenvalue_bound`, which depends on nothing else: per contact
    ``A_cᵀ M⁻¹ A_c`` (1/kg), and the norms of ``M⁻¹ᐟ² K M⁻¹ᐟ²`` (rad²/s²) and ``M⁻¹ᐟ² C M⁻¹ᐟ²`` (1/s)."""
    if not mass.shape[0]:
        return np.zeros(A.shape[0]), 0.0, 0.0
    chol_inv = np.linalg.inv(np.linalg.cholesky(mass))
    a = np.sum((A @ chol_inv.T) ** 2, axis=1)  # A_cᵀ M⁻¹ A_c = |L⁻¹ A_c|²
    return a, _weighted_norm(stiffness, chol_inv), _weighted_norm(damping, chol_inv)


def eigenvalue_bound(omega2, c2, phi, vdphi, A, kc, cc, mass, damping, stiffness, vehicle=None) -> float:
    """Upper bound (rad/s) on |λ| of the coupled system at every instant of the crossing.

    Parameters
    ----------
    omega2, c2 : ndarray (n_m,)
        Bridge ω_j² (rad²/s²) and 2ξ_jω_j (1/s).
    phi, vdphi : ndarray (n_sub, n_c, n_m)
        Mode shapes and speed × slopes under each contact at every sub-step (0 off the deck).
    A : ndarray (n_c, n_v)
        Vehicle DOFs → top of each contact spring.
    kc, cc : ndarray (n_c,)
        Contact stiffness (N/m) and damping (N·s/m).
    mass, damping, stiffness : ndarray (n_v, n_v)
        The vehicles' internal matrices (block diagonal over vehicles).
    vehicle : tuple, optional
        :func:`vehicle_terms` of these, when already known.
    """
    # Contacts move smoothly: ~500 instants of the crossing bound it (the 2.6 radius leaves margin),
    # and Σ_j max_t φ_cj² ≥ max_t |φ_c(t)|² needs one cheap pass over them.
    stride = max(1, phi.shape[0] // 512)
    phi2 = np.sum(contact_maxima(phi, stride)**2, axis=1)
    slope = np.sqrt(np.sum(contact_maxima(vdphi, stride)**2, axis=1))
    a, k_vehicle, c_vehicle = vehicle_terms(A, mass, damping, stiffness) if vehicle is None else vehicle
    k_bridge = float(np.max(omega2)) if omega2.size else 0.0
    c_bridge = float(np.max(c2)) if c2.size else 0.0
    reach = phi2 + a
    k_b = max(k_bridge, k_vehicle) + float(np.sum(kc * reach)) + float(np.sum(cc * np.sqrt(reach) * slope))
    c_b = max(c_bridge, c_vehicle) + float(np.sum(cc * reach))
    return c_b + float(np.sqrt(k_b))


def _frozen_matrix(s, omega2, c2, phi, vdphi, A, kc, cc, minv, damping, stiffness) -> np.ndarray:
    """First-order system matrix of ``[q, z, q̇, ż]`` with the contacts frozen at sub-step ``s``."""
    n_m, n_v = omega2.size, minv.shape[0]
    n = n_m + n_v
    ph, vp = phi[s], vdphi[s]  # (n_c, n_m)
    # Tyre spring and damper strain: g·[q; z] with g_c = [−φ_c, A_c]; the convective term −vφ'·q.
    g = np.hstack([-ph, A])
    gd = np.hstack([-vp, np.zeros_like(A)])
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    K[:n_m, :n_m] = np.diag(omega2)
    C[:n_m, :n_m] = np.diag(c2)
    K[n_m:, n_m:] = stiffness
    C[n_m:, n_m:] = damping
    K += g.T @ (kc[:, None] * g) + g.T @ (cc[:, None] * gd)
    C += g.T @ (cc[:, None] * g)
    m_inv = np.zeros((n, n))
    m_inv[:n_m, :n_m] = np.eye(n_m)
    m_inv[n_m:, n_m:] = minv
    top = np.hstack([np.zeros((n, n)), np.eye(n)])
    bottom = np.hstack([-m_inv @ K, -m_inv @ C])
    return np.vstack([top, bottom])


def _sample_steps(phi: np.ndarray, n_samples: int) -> np.ndarray:
    """Sub-steps to analyse: evenly spread over the crossing, plus each contact's worst position."""
    n_sub = phi.shape[0]
    weight = np.sum(phi**2, axis=2)  # (n_sub, n_c)
    worst = np.argmax(weight, axis=0)
    spread = np.linspace(0, n_sub - 1, min(n_samples, n_sub)).astype(int)
    return np.unique(np.concatenate([spread, worst]))


def coupled_eigenvalues(omega2, c2, phi, vdphi, A, kc, cc, minv, damping, stiffness,
                        n_samples: int = 24) -> np.ndarray:
    """Eigenvalues (1/s, complex) of the frozen coupled system at sampled instants, all together."""
    out = [np.linalg.eigvals(_frozen_matrix(s, omega2, c2, phi, vdphi, A, kc, cc, minv, damping, stiffness))
           for s in _sample_steps(phi, n_samples)]
    return np.concatenate(out) if out else np.zeros(0, complex)


def largest_stable_rk4_step(eigenvalues: np.ndarray) -> float:
    """The largest dt (s) with ``|R(λ·dt)| ≤ 1`` for every given eigenvalue (bisection on dt)."""
    lam = np.asarray(eigenvalues, complex)
    lam = lam[np.abs(lam) > 0]
    if lam.size == 0:
        return float("inf")
    lo, hi = 0.0, 3.0 / float(np.max(np.abs(lam)))  # |z| ≥ 3 is outside the region everywhere
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.max(rk4_amplification(lam * mid)) <= 1.0 + RK4_GROWTH_TOLERANCE:
            lo = mid
        else:
            hi = mid
    return lo


def substeps_for(z_dt: float, limit: float) -> int:
    """Sub-steps ``n`` that bring ``|λ|·dt = z_dt`` within ``limit`` (``z_dt / n ≤ limit``); 1 when it is."""
    if not z_dt > limit:
        return 1
    n = int(np.ceil(z_dt / limit))
    return n + 1 if z_dt / n > limit else n


def rk4_coupled_check(dt: float, omega2, c2, phi, vdphi, A, kc, cc, mass, minv, damping, stiffness, vehicle=None):
    """None if RK4 at step ``dt`` (s) is stable for the coupled system, else ``(|λ|·dt, dt_max)``.

    ``|λ|·dt`` is for the most amplified eigenvalue found, ``dt_max`` the largest stable step for
    the instants analysed.
    """
    if eigenvalue_bound(omega2, c2, phi, vdphi, A, kc, cc, mass, damping, stiffness, vehicle) * dt <= RK4_SAFE_RADIUS:
        return None
    lam = coupled_eigenvalues(omega2, c2, phi, vdphi, A, kc, cc, minv, damping, stiffness)
    growth = rk4_amplification(lam * dt)
    if growth.size == 0 or np.max(growth) <= 1.0 + RK4_GROWTH_TOLERANCE:
        return None
    worst = lam[int(np.argmax(growth))]
    return float(abs(worst) * dt), largest_stable_rk4_step(lam)
