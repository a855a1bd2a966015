"""Numba kernels of the fines solver: conservative vertex-centred finite volumes on the seepage mesh.

Mobile phase (per unit width), for node i with storage s_i = V_i η_i R_i:

    d(s_i C_i)/dt = − Σ_j F_ij ω_ij C_f,ij + Σ_j a_ij (C_j − C_i) + b_i⁺ C_in,i − b_i⁻ C_i + S_i

* advection: water flux F_ij from the flow field times the particle-velocity factor ω (Eq. 12; 1
  for Type I); face value by MUSCL with the van Leer limiter on the upwind node (see :func:`rhs`),
  ∇C_u the area-weighted nodal gradient, the face value bounded so that each stage keeps
  0 ≤ C ≤ C_max under the step limit below;
* dispersion: P1 stiffness of η D (Bear: α_T|q| I + (α_L − α_T) q qᵀ/|q| + η D_m) written as edge
  coefficients a_ij ≥ 0; negative (anti-diffusive) edge coefficients, which anisotropic dispersion on
  obtuse pairs produces, are set to zero (Kuzmin's discrete diffusion) so the operator is an M-matrix;
* boundaries: inflow b⁺ with the inflow concentration, outflow b⁻ at the node value (washed out);
* time: SSP-RK2 (Heun) with dt ≤ CFL · s_i / (Σ_j |F_ij ω_ij| + b_i⁻ + Σ_j a_ij).

Deposit kinetics (operator split, Strang): per node and site, with M = η R C + Σσ conserved,
dσ/dt = a F(σ/σ_m) C − k_det σ, C = (M − Σσ)/(η R), η = η0 − β_f Σσ, solved by the trapezoidal rule
(falling back to backward Euler) with a bracketed Newton iteration, so σ stays in [0, min(σ_m, M)].
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kinetics import kinetic_value


@njit(cache=True)
def nodal_gradient(c, tri, xy, half_inv_area_sum, out):
    """Area-weighted average of the element gradients at each node,
    ∇C_i = Σ_e∋i A_e ∇C_e / Σ_e∋i A_e, with 2 A_e ∇φ_k = (z_l − z_m, x_m − x_l) for the edge (l, m)
    opposite node k (counter-clockwise), taken from the coordinates: reading three cached node
    coordinates costs less than streaming six precomputed weights per element (the weights array,
    48 bytes per element, was the kernel's largest memory stream)."""
    n = out.shape[0]
    for i in range(n):
        out[i, 0] = 0.0
        out[i, 1] = 0.0
    for e in range(tri.shape[0]):
        a, b, d = tri[e, 0], tri[e, 1], tri[e, 2]
        xa, za = xy[a, 0], xy[a, 1]
        xb, zb = xy[b, 0], xy[b, 1]
        xd, zd = xy[d, 0], xy[d, 1]
        ca, cb, cd = c[a], c[b], c[d]
        gx = ca * (zb - zd) + cb * (zd - za) + cd * (za - zb)
        gy = ca * (xd - xb) + cb * (xa - xd) + cd * (xb - xa)
        out[a, 0] += gx
        out[a, 1] += gy
        out[b, 0] += gx
        out[b, 1] += gy
        out[d, 0] += gx
        out[d, 1] += gy
    for i in range(n):
        out[i, 0] *= half_inv_area_sum[i]
        out[i, 1] *= half_inv_area_sum[i]


def orient_edges(edges, eflux, disp):
    """Edges oriented along the flow, computed once per flow field: upwind and downwind node
    (int32) and the packed per-edge data (|F|, a) as an (m, 2) array.

    The flux direction is fixed between flow re-solves, so the advection kernel need not branch on
    it in every stage, and one contiguous row per edge keeps its loop to a single stream (the edge
    vector comes from the cached coordinates, as in :func:`nodal_gradient`)."""
    forward = eflux >= 0.0
    upwind = np.where(forward, edges[:, 0], edges[:, 1]).astype(np.int32)
    downwind = np.where(forward, edges[:, 1], edges[:, 0]).astype(np.int32)
    data = np.empty((len(edges), 2))
    data[:, 0] = np.abs(eflux)
    data[:, 1] = disp
    return upwind, downwind, data


def boundary_arrays(bflux, c_in):
    """The nodes with a boundary flux (int32), their flux and inflow concentration: the boundary
    terms are applied on this short list instead of in a pass over every node."""
    nodes = np.nonzero(bflux != 0.0)[0].astype(np.int32)
    return nodes, np.ascontiguousarray(bflux[nodes]), np.ascontiguousarray(c_in[nodes])


@njit(cache=True)
def rhs(c, upwind, downwind, edge_data, xy, bnodes, bflux, c_in, snodes, source, grad, muscl, out, washed, cmax):
    """out = d(sC)/dt; washed[k] = outflow rate of fines through boundary node bnodes[k].

    Edges come oriented by :func:`orient_edges`: edge_data[k] = (F ≥ 0 from the upwind node u to
    the downwind d, dispersion coefficient a). Boundary terms on the list bnodes (flux bflux > 0
    in, < 0 out, inflow concentration c_in), sources on snodes (rates ``source``).
    Face value: C_f = C_u + ½ vl(Δ⁻, Δ⁺), Δ⁺ = C_d − C_u,
    Δ⁻ = 2 ∇C_u·(x_d − x_u) − Δ⁺, vl(a, b) = 2ab/(a + b) for ab > 0 else 0 (van Leer's limiter in its
    harmonic-mean form, one division). The face value is then kept in [2 C_u − C_max, 2 C_u]
    (C_max the largest value present or flowing in): on unstructured meshes the gradient-extrapolated
    upwind difference is not bounded by the data, and an empty node next to a front could otherwise
    export mass; with these bounds and the step limit CFL ≤ 1/2 each forward-Euler stage keeps
    0 ≤ C ≤ C_max (positivity and no overshoot)."""
    n = c.shape[0]
    for i in range(n):
        out[i] = 0.0
    for k in range(bnodes.shape[0]):
        i = bnodes[k]
        b = bflux[k]
        if b > 0.0:
            out[i] += b * c_in[k]
            washed[k] = 0.0
        else:
            out[i] += b * c[i]
            washed[k] = -b * c[i]
    for k in range(snodes.shape[0]):
        out[snodes[k]] += source[k]
    for k in range(upwind.shape[0]):
        u = upwind[k]
        d = downwind[k]
        cu = c[u]
        dp = c[d] - cu
        cf = cu
        if muscl:
            dm = 2.0 * (grad[u, 0] * (xy[d, 0] - xy[u, 0]) + grad[u, 1] * (xy[d, 1] - xy[u, 1])) - dp
            ab = dm * dp
            if ab > 0.0:
                cf = cu + ab / (dm + dp)
                if cf > 2.0 * cu:
                    cf = 2.0 * cu
                lower = 2.0 * cu - cmax
                if cf < lower:
                    cf = lower
        # advective minus dispersive flux from u to d
        net = edge_data[k, 0] * cf - edge_data[k, 1] * dp
        out[u] -= net
        out[d] += net


@njit(cache=True)
def stable_step(storage, edges, eflux, disp, bflux, cfl):
    n = storage.shape[0]
    rate = np.zeros(n)
    for i in range(n):
        if bflux[i] < 0.0:
            rate[i] = -bflux[i]
    for k in range(edges.shape[0]):
        i, j = edges[k, 0], edges[k, 1]
        f = eflux[k]
        if f > 0.0:
            rate[i] += f
        else:
            rate[j] -= f
        rate[i] += disp[k]
        rate[j] += disp[k]
    dt = 1e300
    for i in range(n):
        if rate[i] > 0.0 and storage[i] > 0.0:
            v = cfl * storage[i] / rate[i]
            if v < dt:
                dt = v
    return dt


@njit(cache=True)
def ssp_rk2(c, volume_retardation, eta, dt, upwind, downwind, edge_data, xy, bnodes, bflux, c_in, snodes, source,
            tri, half_inv_area_sum, muscl, k1, k2, c1, rate, grad, w1, w2, washed_total):
    """One SSP-RK2 step of the mobile phase in place (storage s_i = V_i R_i η_i, volume_retardation =
    V R); returns the minimum of the new C. Boundary and source terms on their node lists
    (:func:`rhs`); washed_total (n,) accumulates the outflow of the boundary nodes.

    k1, k2, c1, rate (n,), w1, w2 (boundary nodes): work arrays, separately allocated (as rows of one
    2-D array the kernel measured 25 % slower: the compiler cannot rule out their aliasing)."""
    n = c.shape[0]
    cmax = 0.0
    for i in range(n):
        rate[i] = dt / (volume_retardation[i] * eta[i])
        if c[i] > cmax:
            cmax = c[i]
    for k in range(bnodes.shape[0]):
        if bflux[k] > 0.0 and c_in[k] > cmax:
            cmax = c_in[k]
    if muscl:
        nodal_gradient(c, tri, xy, half_inv_area_sum, grad)
    rhs(c, upwind, downwind, edge_data, xy, bnodes, bflux, c_in, snodes, source, grad, muscl, k1, w1, cmax)
    for i in range(n):
        c1[i] = c[i] + rate[i] * k1[i]
    if muscl:
        nodal_gradient(c1, tri, xy, half_inv_area_sum, grad)
    rhs(c1, upwind, downwind, edge_data, xy, bnodes, bflux, c_in, snodes, source, grad, muscl, k2, w2, cmax)
    cmin = 1e300
    # concentrations below 1e-30 C_max are set to zero: they lie 15 orders of magnitude under the
    # round-off of any budget, and a front's tail would otherwise decay towards the underflow
    # range, where products of two such values take the processor's slow subnormal path
    floor = 1e-30 * cmax
    for i in range(n):
        ci = 0.5 * (c[i] + c1[i] + rate[i] * k2[i])
        if 0.0 < ci < floor:
            ci = 0.0
        c[i] = ci
        if ci < cmin:
            cmin = ci
    for k in range(bnodes.shape[0]):
        washed_total[bnodes[k]] += 0.5 * dt * (w1[k] + w2[k])
    return cmin


@njit(cache=True)
def _g(sig, m, others, eta0, beta_f, retard, a, inv_cap, code, alpha, kdet):
    """Deposition rate of one site and its derivative in σ (inv_cap = 1/σ_m, 0 for no capacity).

    C = (M − σ − others)/(η R), η = η0 − β_f (σ + others), so dC/dσ = (β_f R C − 1)/(η R): one
    division per evaluation (this is the innermost loop of the kinetics)."""
    tot = sig + others
    inv_store = 1.0 / ((eta0 - beta_f * tot) * retard)
    cc = (m - tot) * inv_store
    dcc = (beta_f * retard * cc - 1.0) * inv_store
    if inv_cap > 0.0:
        fv, df = kinetic_value(code, sig * inv_cap, alpha)
        df = df * inv_cap
    else:
        fv, df = 1.0, 0.0
    return a * fv * cc - kdet * sig, a * (df * cc + fv * dcc) - kdet


@njit(cache=True)
def kinetics_step(dt, conc, sigma, eta0, beta_f, retard, rate, cap, code, alpha, kdet, eta,
                  fallbacks):
    """Advance the deposit of every node and site by dt (in place): conc (n,), sigma (ns, n).

    eta is updated to η0 − β_f Σσ."""
    ns, n = sigma.shape
    for i in range(n):
        if conc[i] <= 0.0:
            has_deposit = False
            for s in range(ns):
                if sigma[s, i] > 0.0 and kdet[s] > 0.0:
                    has_deposit = True
            if not has_deposit:
                continue
        for s in range(ns):
            if (rate[s, i] <= 0.0 and kdet[s] <= 0.0) or (conc[i] <= 0.0 and (kdet[s] <= 0.0 or sigma[s, i] <= 0.0)):
                continue
            others = 0.0
            for q in range(ns):
                if q != s:
                    others += sigma[q, i]
            store0 = (eta0[i] - beta_f[i] * (sigma[s, i] + others)) * retard[i]
            m = store0 * conc[i] + sigma[s, i] + others
            s0 = sigma[s, i]
            capi = cap[s, i]
            inv_cap = 1.0 / capi if 0.0 < capi < 1e300 else 0.0
            up = m - others
            if capi > 0.0 and capi < up:
                up = capi
            if up < s0:
                up = s0
            g0, dg0 = _g(s0, m, others, eta0[i], beta_f[i], retard[i], rate[s, i], inv_cap, code[s], alpha[s], kdet[s])
            tol = 1e-13 * (m + 1e-300)
            # fast path: trapezoidal Newton from the first Newton iterate out of s0,
            # x = s0 + dt g0 / (1 − ½ dt g′(s0)) (the linearised trapezoidal rule, itself second order,
            # so for steps limited by the transport CFL it usually meets the tolerance at once and
            # costs one more evaluation); accepted if it converges inside [0, up]
            den = 1.0 - 0.5 * dt * dg0
            x = s0 + dt * g0 / den if den > 0.0 else s0 + dt * g0
            ok = False
            if 0.0 <= x <= up:
                for it in range(8):
                    gx, dgx = _g(x, m, others, eta0[i], beta_f[i], retard[i], rate[s, i], inv_cap, code[s], alpha[s],
                                 kdet[s])
                    h = x - s0 - 0.5 * dt * (g0 + gx)
                    if abs(h) <= tol:
                        ok = True
                        break
                    dh = 1.0 - 0.5 * dt * dgx
                    if dh <= 0.0:
                        break
                    x = x - h / dh
                    if not (0.0 <= x <= up):
                        break
            if not ok:
                # bracketed solve: trapezoidal rule if its root is bracketed in [0, up], else backward Euler
                lo, hi = 0.0, up
                theta = 0.5
                h_lo = lo - s0 - dt * 0.5 * (g0 + _g(lo, m, others, eta0[i], beta_f[i], retard[i], rate[s, i], inv_cap,
                                                   code[s], alpha[s], kdet[s])[0])
                h_hi = hi - s0 - dt * 0.5 * (g0 + _g(hi, m, others, eta0[i], beta_f[i], retard[i], rate[s, i], inv_cap,
                                                   code[s], alpha[s], kdet[s])[0])
                if not (h_lo <= 0.0 <= h_hi):
                    theta = 1.0
                    fallbacks[0] += 1
                g_old = g0 if theta < 1.0 else 0.0
                x = s0
                for it in range(60):
                    gx, dgx = _g(x, m, others, eta0[i], beta_f[i], retard[i], rate[s, i], inv_cap, code[s], alpha[s],
                                 kdet[s])
                    h = x - s0 - dt * ((1.0 - theta) * g_old + theta * gx)
                    if abs(h) <= tol:
                        break
                    if h > 0.0:
                        hi = x
                    else:
                        lo = x
                    dh = 1.0 - dt * theta * dgx
                    xn = x - h / dh if dh > 0.0 else 0.5 * (lo + hi)
                    if not (lo <= xn <= hi):
                        xn = 0.5 * (lo + hi)
                    x = xn
            sigma[s, i] = x
            tot = x + others
            eta[i] = eta0[i] - beta_f[i] * tot
            conc[i] = (m - tot) / (eta[i] * retard[i])
            if conc[i] < 0.0:
                conc[i] = 0.0


@njit(cache=True)
def _scatter(x, edges, weight, out):
    """out += dt L x, L the edge Laplacian (edge k joins i and j with weight[k] = dt a_k)."""
    for k in range(edges.shape[0]):
        i, j = edges[k, 0], edges[k, 1]
        f = weight[k] * (x[i] - x[j])
        out[i] += f
        out[j] -= f


@njit(cache=True)
def implicit_dispersion(c, storage, dt, edges, disp, tol, maxit):
    """Backward-Euler dispersion (S + dt L) C_new = S C by Jacobi-preconditioned CG (L the edge
    Laplacian, an M-matrix: the update is positive and, up to the CG residual, conservative; the
    residual's net mass is put back in proportion to S C_new so that the budget closes exactly).
    Returns (iterations, relative residual).

    Each iteration makes one pass over the edges and three over the nodes: the product's diagonal
    part rides on the direction update, the residual norm on the residual update. Every sum keeps
    its node order, so the iterates are the textbook loop's to the bit. (A gather of the product
    node by node, over each node's edges in order, gives the same bits but measured 1.6x slower
    than this scatter.)"""
    n = c.shape[0]
    m = edges.shape[0]
    b = storage * c
    weight = np.empty(m)
    diag = storage.copy()
    for k in range(m):
        weight[k] = dt * disp[k]
        diag[edges[k, 0]] += weight[k]
        diag[edges[k, 1]] += weight[k]
    x = c.copy()
    r = np.empty(n)
    for i in range(n):
        r[i] = storage[i] * x[i]
    _scatter(x, edges, weight, r)
    z = np.empty(n)
    p = np.empty(n)
    ap = np.empty(n)
    rz = 0.0
    bn = 0.0
    rr = 0.0
    for i in range(n):
        r[i] = b[i] - r[i]
        z[i] = r[i] / diag[i]
        p[i] = z[i]
        ap[i] = storage[i] * p[i]
        rz += r[i] * z[i]
        bn += b[i] * b[i]
        rr += r[i] * r[i]
    bn = np.sqrt(bn) + 1e-300
    it = 0
    res = 0.0
    for it in range(maxit):
        res = np.sqrt(rr) / bn
        if res <= tol:
            break
        _scatter(p, edges, weight, ap)  # ap = (S + dt L) p: its diagonal part is already in place
        pap = 0.0
        for i in range(n):
            pap += p[i] * ap[i]
        if pap <= 0.0:
            break
        a = rz / pap
        rz_new = 0.0
        rr = 0.0
        for i in range(n):
            x[i] += a * p[i]
            r[i] -= a * ap[i]
            z[i] = r[i] / diag[i]
            rz_new += r[i] * z[i]
            rr += r[i] * r[i]
        beta = rz_new / rz
        rz = rz_new
        for i in range(n):
            p[i] = z[i] + beta * p[i]
            ap[i] = storage[i] * p[i]
    total_old = 0.0
    total_new = 0.0
    for i in range(n):
        if x[i] < 0.0:
            x[i] = 0.0
        total_old += b[i]
        total_new += storage[i] * x[i]
    fac = total_old / total_new if total_new > 0.0 else 1.0
    for i in range(n):
        c[i] = x[i] * fac
    return it, res
