"""The material at the quadrature points: incompressible, elastic (shear modulus mu),
perfectly plastic with the yield condition sqrt(J2) <= c + k p (zero dilatancy).

Tensors in axisymmetry, Mandel 4-vectors [rr, zz, tt, sqrt(2) rz] (tt = hoop), so that the
tensor contraction is the dot product. The displacement-increment gradient of a step is the
"g-vector" g = [G_rr, G_rz, G_zr, G_zz, G_tt] with G = grad_n du (G_tt = du_r / r).

Update of a step (Hughes & Winget 1980, incrementally objective):
    F = I + G,  F_half = I + G / 2,  L = G F_half^-1,
    de = sym(L)  (strain increment),  w = skew(L)_rz  (spin),
    Q = (I - W/2)^-1 (I + W/2)  (a rotation in the rz plane),
    s_trial = Q s_n Q^T + 2 mu dev(de),
    radial return:  s = s_trial * min(1, tau_y / tau_trial),
    tau_trial = |s_trial| / sqrt(2) = sqrt(J2(s_trial)),  tau_y = max(c + k p, 0),
at the current pressure p (compression positive; the mixed formulation's pressure unknown).
The Cauchy stress is sigma = s - p I; the first Piola stress on the configuration at the
start of the step, P = J sigma F^-T, is what the momentum balance integrates.

Consistent tangent: d(de) = sym(F_half^-1 dG F_half^-1) exactly (G and F_half commute); the
radial return
gives ds = D_alg d(de) + (ds/dp) dp with D_alg = 2 mu P_dev (elastic) or
2 mu beta (P_dev - n n) (plastic, beta = tau_y / tau_trial, n = s_trial / |s_trial|) and
ds/dp = sqrt(2) k n (plastic, tau_y > 0). The rotation of s_n is left out of the tangent
(it is second order in a step).

Two switches of fem2d.solve (fem2d.switches) change the return map:
- deviator = "ray-shear" (`mode` = e_s, a unit deviatoric Mandel vector at each point): only
  that mode carries stress, s = sigma_s e_s, sigma_s_trial = s_rot : e_s + 2 mu de : e_s, the
  same yield test |sigma_s| / sqrt 2 <= tau_y, D_alg = 2 mu beta (1 - plastic) e_s e_s^T,
  ds/dp = sqrt(2) k n with n = sign(sigma_s_trial) e_s (the formulas above with P_dev replaced
  by the projector e_s e_s^T);
- overburden = False (`p_lith`, the lithostatic part rho g depth0 at each point): the yield
  pressure is p - p_lith (yield_limit).
"""
from __future__ import annotations

import numpy as np

S2 = np.sqrt(2.0)
M_VEC = np.array([1.0, 1.0, 1.0, 0.0])            # identity in Mandel form
P_DEV = np.eye(4) - np.outer(M_VEC, M_VEC) / 3.0   # deviatoric projector


def split_g(g):
    """F components from the g-vector (..., 5): Frr, Frz, Fzr, Fzz, Ftt."""
    return 1.0 + g[0], g[1], g[2], 1.0 + g[3], 1.0 + g[4]


def jacobian(g):
    """J = det F for the axisymmetric F (incremental volume ratio) and dJ/dg (5, ...)."""
    Frr, Frz, Fzr, Fzz, Ftt = split_g(g)
    det2 = Frr * Fzz - Frz * Fzr
    J = det2 * Ftt
    dJ = np.array([Ftt * Fzz, -Ftt * Fzr, -Ftt * Frz, Ftt * Frr, det2])
    return J, dJ


def strain_increment(g, derivative=True):
    """Hughes-Winget strain increment de (Mandel 4, ...), spin w (rz), and E = d(de)/dg (4, 5, ...)
    (None when not asked for)."""
    Grr, Grz, Gzr, Gzz, Gtt = g
    a, b, c, d = 1.0 + 0.5 * Grr, 0.5 * Grz, 0.5 * Gzr, 1.0 + 0.5 * Gzz       # F_half (rz block)
    det = a * d - b * c
    ia, ib, ic, id_ = d / det, -b / det, -c / det, a / det                    # F_half^-1
    # L = G F_half^-1 (rz block), hoop: Gtt / (1 + Gtt / 2)
    Lrr = Grr * ia + Grz * ic
    Lrz = Grr * ib + Grz * id_
    Lzr = Gzr * ia + Gzz * ic
    Lzz = Gzr * ib + Gzz * id_
    ftt = 1.0 + 0.5 * Gtt
    Ltt = Gtt / ftt
    de = np.array([Lrr, Lzz, Ltt, (Lrz + Lzr) / S2])
    w = 0.5 * (Lrz - Lzr)
    if not derivative:
        return de, w, None
    # d(de) = sym(F_half^-1 dG F_half^-1) (G and F_half commute); g order (rr, rz, zr, zz, tt)
    z = np.zeros_like(Grr)
    dLrr = np.array([ia * ia, ia * ic, ib * ia, ib * ic, z])
    dLrz = np.array([ia * ib, ia * id_, ib * ib, ib * id_, z])
    dLzr = np.array([ic * ia, ic * ic, id_ * ia, id_ * ic, z])
    dLzz = np.array([ic * ib, ic * id_, id_ * ib, id_ * id_, z])
    dLtt = np.array([z, z, z, z, 1.0 / (ftt * ftt)])
    E = np.array([dLrr, dLzz, dLtt, (dLrz + dLzr) / S2])
    return de, w, E


def rotate(s, w):
    """Q s Q^T for the rz rotation of the Hughes-Winget spin w (the hoop part is unchanged)."""
    # Q = (I - W/2)^-1 (I + W/2), W = [[0, w], [-w, 0]]: a rotation with cos, sin below
    q = 1.0 + 0.25 * w * w
    cs = (1.0 - 0.25 * w * w) / q
    sn = w / q
    srr, szz, stt, srz = s[0], s[1], s[2], s[3] / S2
    # R = [[cs, sn], [-sn, cs]]: s' = R s R^T
    rr = cs * cs * srr + 2 * cs * sn * srz + sn * sn * szz
    zz = sn * sn * srr - 2 * cs * sn * srz + cs * cs * szz
    rz = -cs * sn * srr + (cs * cs - sn * sn) * srz + cs * sn * szz
    return np.array([rr, zz, stt, S2 * rz])


def yield_limit(c, k, p, p_lith=None):
    """The yield stress tau_y = max(c + k p_y, 0) and where it is above the tension cut-off
    (c + k p_y > 0, where tau_y depends on p), p_y the yield pressure: p, or with the switch
    overburden = False p - p_lith, p_lith = rho g depth0 the lithostatic part at the point's
    initial depth (the radial model's p0, (3.5) and (3.8) of Guzhov & Korotkov, is linear
    between p1 and p2 without it)."""
    t = c + k * (p if p_lith is None else p - p_lith)
    return np.maximum(t, 0.0), t > 0


def return_map(s_old, g, p, mu, c, k, tangent=True, *, mode=None, p_lith=None):
    """One step of the material: returns s, sigma, plastic flag, D_alg (4,4,...), ds/dp (4,...),
    E = d(de)/dg (4,5,...), the plastic strain increment (equivalent shear) and tau_y. Without
    `tangent`, D, ds/dp and E are left out (a residual alone does not need them). `mode`: the
    unit Mandel vector e_s of deviator = "ray-shear" at each point (4, ...), the one mode that
    carries deviatoric stress (None: the full deviator); `p_lith`: the lithostatic part left out
    of the yield pressure (overburden = False; None: p itself), yield_limit.

    "s_trial" is the stress the plastic strain of the step is measured from: (s_trial - s) /
    (2 mu) is the plastic strain increment. With `mode` it is the rotated old stress plus the
    elastic increment of the mode, s_rot + 2 mu (de : e_s) e_s: the part of s_rot outside the
    mode, which the projection onto e_s drops (it appears when the rays turn against the
    material, or after a remesh), counts with the plastic strain, so that the energy it held
    is booked as dissipated (Simulation._budget) and the energy budget still closes."""
    de, w, E = strain_increment(g, derivative=tangent)
    s_rot = rotate(s_old, w)
    if mode is None:
        s_tr = s_rot + 2.0 * mu * np.einsum("ij,j...->i...", P_DEV, de)
        s_book = s_tr
    else:
        # deviator = "ray-shear": sigma_s_trial = s_rot : e_s + 2 mu de : e_s (e_s is deviatoric,
        # so de : e_s = dev(de) : e_s)
        de_s = np.einsum("i...,i...->...", mode, de)
        sig_tr = np.einsum("i...,i...->...", mode, s_rot) + 2.0 * mu * de_s
        s_tr = sig_tr * mode
        s_book = s_rot + (2.0 * mu * de_s) * mode
    ntr = np.sqrt(np.einsum("i...,i...->...", s_tr, s_tr))
    tau_tr = ntr / S2
    tau_y, above = yield_limit(c, k, p, p_lith)
    plastic = tau_tr > tau_y
    safe = np.where(ntr > 0, ntr, 1.0)
    n = s_tr / safe
    beta = np.where(plastic, tau_y / np.where(tau_tr > 0, tau_tr, 1.0), 1.0)
    s = beta * s_tr
    shape = p.shape
    dgamma = np.where(plastic, (tau_tr - tau_y) / mu, 0.0)     # plastic shear strain increment
    sigma = s - p * M_VEC.reshape(4, *([1] * len(shape)))
    out = dict(s=s, sigma=sigma, plastic=plastic, dgamma=dgamma, tau_y=tau_y, s_trial=s_book, s_rot=s_rot)
    if not tangent:
        return out
    proj = P_DEV.reshape(4, 4, *([1] * len(shape))) if mode is None else np.einsum("i...,j...->ij...", mode, mode)
    D = 2.0 * mu * (beta[None, None] * proj
                    - (plastic * beta)[None, None] * np.einsum("i...,j...->ij...", n, n))
    dsdp = np.where(plastic & above, S2 * k, 0.0) * n
    out.update(D=D, dsdp=dsdp, E=E)
    return out


def piola(sigma, g, derivatives=True):
    """P = J sigma F^-T as a g-vector (5, ...), and dP/dsigma (5, 4, ...), dP/dg (5, 5, ...) at fixed
    sigma (None, None without `derivatives`)."""
    Frr, Frz, Fzr, Fzz, Ftt = split_g(g)
    srr, szz, stt, srz = sigma[0], sigma[1], sigma[2], sigma[3] / S2
    det2 = Frr * Fzz - Frz * Fzr
    shape = Frr.shape
    # P2 = Ftt sigma2 cof(F2), cof = [[Fzz, -Fzr], [-Frz, Frr]];  P_tt = det2 sigma_tt
    P = np.empty((5,) + shape)
    P[0] = Ftt * (srr * Fzz - srz * Frz)
    P[1] = Ftt * (-srr * Fzr + srz * Frr)
    P[2] = Ftt * (srz * Fzz - szz * Frz)
    P[3] = Ftt * (-srz * Fzr + szz * Frr)
    P[4] = det2 * stt
    if not derivatives:
        return P, None, None
    # d/d sigma (Mandel: rr, zz, tt, sqrt2 rz); the entries not set are zero
    dPds = np.zeros((5, 4) + shape)
    dPds[0, 0], dPds[0, 3] = Ftt * Fzz, -Ftt * Frz / S2
    dPds[1, 0], dPds[1, 3] = -Ftt * Fzr, Ftt * Frr / S2
    dPds[2, 1], dPds[2, 3] = -Ftt * Frz, Ftt * Fzz / S2
    dPds[3, 1], dPds[3, 3] = Ftt * Frr, -Ftt * Fzr / S2
    dPds[4, 2] = det2
    # d/dg at fixed sigma, g = (Grr, Grz, Gzr, Gzz, Gtt)
    dPdg = np.zeros((5, 5) + shape)
    dPdg[0, 1], dPdg[0, 3], dPdg[0, 4] = -Ftt * srz, Ftt * srr, srr * Fzz - srz * Frz
    dPdg[1, 0], dPdg[1, 2], dPdg[1, 4] = Ftt * srz, -Ftt * srr, -srr * Fzr + srz * Frr
    dPdg[2, 1], dPdg[2, 3], dPdg[2, 4] = -Ftt * szz, Ftt * srz, srz * Fzz - szz * Frz
    dPdg[3, 0], dPdg[3, 2], dPdg[3, 4] = Ftt * szz, -Ftt * srz, -srz * Fzr + szz * Frr
    dPdg[4, 0], dPdg[4, 1], dPdg[4, 2], dPdg[4, 3] = Fzz * stt, -Fzr * stt, -Frz * stt, Frr * stt
    return P, dPds, dPdg
