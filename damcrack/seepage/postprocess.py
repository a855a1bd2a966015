"""Derived seepage quantities: discharges, phreatic line, exit gradient, conservative fluxes.

* Boundary discharge: the nodal residual of the FE equations at a prescribed-head node is the
  consistent boundary inflow there (per unit width, m^2/s); the sum over all boundary nodes is
  the water balance, which closes to the solver tolerance.
* Section discharge: Darcy flux integrated along a vertical line x = x0 through each element it
  crosses, over the wetted part of the line only (psi > 0, exact for linear psi) plus the
  residual flow in the dry part — an independent check of the field, not the balance itself.
* Control-volume fluxes: on the median-dual cells of the P1 mesh, the flux from node i to node j
  across the dual faces inside element e is F_ij^e = k_r,e S^e_ij (H_j - H_i); for P1 triangles
  this equals the FE residual decomposition exactly, so the fluxes are locally conservative.
* Exit gradient: |grad H| in wetted elements touching a node where water leaves (seepage face,
  tailwater); factor of safety against heave/piping FS = i_c / i with
  i_c = (G_s - 1)/(1 + e), e = n/(1 - n) (Terzaghi).
"""

from __future__ import annotations

import numpy as np

from .assembly import SHARP_MODELS
from .solver import SteadySolution


def element_gradients(sol: SteadySolution) -> np.ndarray:
    pat = sol.problem.pattern
    return np.einsum("eik,ei->ek", pat.grads, sol.head[pat.triangles])


def darcy_velocity(sol: SteadySolution) -> np.ndarray:
    """Element Darcy velocity q = -k_r K grad H [m/s], (ne, 2)."""
    g = element_gradients(sol)
    k = sol.problem.effective_k()
    return -sol.kr[:, None] * np.einsum("eij,ej->ei", k, g)


def boundary_discharges(sol: SteadySolution) -> dict[str, float]:
    """Inflow (positive) or outflow (negative) per boundary, m^2/s per unit width."""
    prob = sol.problem
    out: dict[str, float] = {name: 0.0 for name in prob.boundary_names}
    for nodes, groups in ((prob.fixed_nodes, prob.fixed_group),
                          (prob.seepage_nodes[sol.active_seepage], prob.seepage_group[sol.active_seepage])):
        vals = sol.residual[nodes] + prob.nodal_inflow[nodes]
        for g in np.unique(groups):
            out[prob.boundary_names[g]] += float(vals[groups == g].sum())
    for g, name in enumerate(prob.boundary_names):
        e = prob.exterior_edges[prob.edge_group == g]
        if len(e) and prob.mesh.section.boundaries[g].kind == "flux":
            out[name] += float(prob.nodal_inflow[np.unique(e)].sum())
    return out


def water_balance(sol: SteadySolution) -> dict[str, float]:
    """Total inflow, outflow and relative imbalance |in - out| / in over all boundaries."""
    prob = sol.problem
    nodes = np.concatenate([prob.fixed_nodes, prob.seepage_nodes[sol.active_seepage]])
    q = sol.residual[nodes] + prob.nodal_inflow[nodes]
    q_flux = prob.nodal_inflow[np.setdiff1d(np.nonzero(prob.nodal_inflow)[0], nodes)]
    allq = np.concatenate([q, q_flux])
    q_in = allq[allq > 0].sum()
    q_out = -allq[allq < 0].sum()
    rel = abs(q_in - q_out) / max(q_in, 1e-300)
    return {"inflow_m2_per_s": float(q_in), "outflow_m2_per_s": float(q_out), "relative_error": float(rel)}


def section_discharge(sol: SteadySolution, x0: float) -> float:
    """Discharge through the vertical line x = x0 (positive in +x), m^2/s per unit width."""
    prob = sol.problem
    pts = prob.mesh.points
    t = prob.pattern.triangles
    x = pts[t, 0]
    hit = (x.min(axis=1) < x0) & (x.max(axis=1) > x0)
    te, xe, ze = t[hit], x[hit], pts[t[hit], 1]
    psi = (sol.head - prob.elevation)[te]
    # the line crosses exactly two edges of each hit triangle: intersection points
    zc, pc = [], []
    for i in range(3):  # local edges of a triangle, not elements
        j = (i + 1) % 3
        xa, xb = xe[:, i], xe[:, j]
        cross = (np.minimum(xa, xb) <= x0) & (np.maximum(xa, xb) > x0) & (xa != xb)
        s = np.where(cross, (x0 - xa) / np.where(xa != xb, xb - xa, 1.0), np.nan)
        zc.append(ze[:, i] + s * (ze[:, j] - ze[:, i]))
        pc.append(psi[:, i] + s * (psi[:, j] - psi[:, i]))
    zc, pc = np.array(zc).T, np.array(pc).T
    order = np.argsort(np.isnan(zc), axis=1, kind="stable")[:, :2]
    za, zb = np.take_along_axis(zc, order, 1).T
    pa, pb = np.take_along_axis(pc, order, 1).T
    length = np.abs(zb - za)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(pa * pb < 0, np.where(pa > 0, pa, pb) / np.abs(pa - pb), (pa + pb > 0).astype(float))
    frac = np.where((pa >= 0) & (pb >= 0), 1.0, np.where((pa <= 0) & (pb <= 0), 0.0, frac))
    eps = prob.eps[hit]
    kr_line = frac + eps * (1 - frac) if np.all(np.isin(prob.model[hit], SHARP_MODELS)) else sol.kr[hit]
    g = np.einsum("eik,ei->ek", prob.pattern.grads[hit], sol.head[te])
    qx = -np.einsum("ij,ej->ei", np.eye(2), np.einsum("eij,ej->ei", prob.effective_k()[hit], g))[:, 0]
    return float(np.sum(qx * kr_line * length))


def control_volume_fluxes(sol: SteadySolution) -> tuple[np.ndarray, np.ndarray]:
    """Unique mesh edges (m, 2) and the flux from edges[:, 0] to edges[:, 1] across their dual face."""
    prob = sol.problem
    pat = prob.pattern
    k = prob.effective_k()
    s = pat.areas[:, None, None] * np.einsum("eik,ekl,ejl->eij", pat.grads, k, pat.grads)
    s *= sol.kr[:, None, None]
    h = sol.head[pat.triangles]
    t = pat.triangles
    pairs = [(0, 1), (1, 2), (2, 0)]
    a = np.concatenate([t[:, i] for i, _ in pairs])
    b = np.concatenate([t[:, j] for _, j in pairs])
    f = np.concatenate([s[:, i, j] * (h[:, j] - h[:, i]) for i, j in pairs])
    swap = a > b
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    f = np.where(swap, -f, f)
    key = a * pat.n + b
    uniq, inv = np.unique(key, return_inverse=True)
    flux = np.bincount(inv, weights=f, minlength=len(uniq))
    return np.stack([uniq // pat.n, uniq % pat.n], axis=1), flux


def control_volume_imbalance(sol: SteadySolution) -> float:
    """Max over interior (free) nodes of |net CV outflow| relative to the throughflow."""
    prob = sol.problem
    edges, flux = control_volume_fluxes(sol)
    net = np.zeros(prob.n)
    np.add.at(net, edges[:, 0], flux)
    np.add.at(net, edges[:, 1], -flux)
    free = np.ones(prob.n, bool)
    free[prob.fixed_nodes] = False
    free[prob.seepage_nodes[sol.active_seepage]] = False
    free[np.nonzero(prob.nodal_inflow)[0]] = False
    q = water_balance(sol)["inflow_m2_per_s"]
    return float(np.abs(net[free]).max() / max(q, 1e-300)) if free.any() else 0.0


def contour_segments(points, triangles, values, level=0.0) -> np.ndarray:
    """Marching triangles: segments (m, 2, 2) of the contour values == level (P1 field)."""
    v = values[triangles] - level
    p = points[triangles]
    above = v > 0
    nabove = above.sum(axis=1)
    cut = (nabove == 1) | (nabove == 2)
    v, p, above = v[cut], p[cut], above[cut]
    ends = []
    for i in range(3):  # three local edges
        j = (i + 1) % 3
        crosses = above[:, i] != above[:, j]
        s = np.where(crosses, v[:, i] / np.where(crosses, v[:, i] - v[:, j], 1.0), np.nan)
        ends.append(p[:, i] + s[:, None] * (p[:, j] - p[:, i]))
    ends = np.stack(ends, axis=1)  # (m, 3, 2) with one nan row
    ok = ~np.isnan(ends[..., 0])
    order = np.argsort(~ok, axis=1, kind="stable")[:, :2]
    return np.take_along_axis(ends, order[..., None], axis=1)


def chain_segments(segs: np.ndarray, tol: float) -> list[np.ndarray]:
    """Join contour segments into polylines (end points matched by rounding to ``tol``)."""
    if len(segs) == 0:
        return []
    key = np.round(segs.reshape(-1, 2) / tol).astype(np.int64)
    _, vid = np.unique(key, axis=0, return_inverse=True)
    vid = vid.reshape(-1, 2)
    coords = np.zeros((vid.max() + 1, 2))
    coords[vid.ravel()] = segs.reshape(-1, 2)
    adj: dict[int, list[int]] = {}
    for a, b in vid:  # contour segments only (~sqrt of the element count)
        if a == b:
            continue
        adj.setdefault(int(a), []).append(int(b))
        adj.setdefault(int(b), []).append(int(a))
    seen: set[tuple[int, int]] = set()
    lines = []
    starts = [v for v, nb in adj.items() if len(nb) == 1] + list(adj)
    for s0 in starts:
        for nb in adj[s0]:
            if (s0, nb) in seen:
                continue
            path = [s0]
            prev, cur = s0, nb
            seen.add((s0, nb))
            seen.add((nb, s0))
            while True:
                path.append(cur)
                nxt = [w for w in adj[cur] if (cur, w) not in seen]
                if not nxt:
                    break
                prev, cur = cur, nxt[0]
                seen.add((prev, cur))
                seen.add((cur, prev))
            lines.append(coords[path])
    return lines


def phreatic_line(sol: SteadySolution) -> np.ndarray:
    """The phreatic surface psi = 0 as a polyline sorted by x (longest contour piece)."""
    prob = sol.problem
    pts = prob.mesh.points
    segs = contour_segments(pts, prob.pattern.triangles, sol.head - prob.elevation)
    x0, x1, z0, z1 = prob.mesh.section.bounds
    lines = chain_segments(segs, 1e-9 * max(x1 - x0, z1 - z0))
    if not lines:
        return np.zeros((0, 2))
    best = max(lines, key=lambda ln: np.abs(np.diff(ln[:, 0])).sum())
    return best if best[0, 0] <= best[-1, 0] else best[::-1]


def exit_point(sol: SteadySolution, line: np.ndarray | None = None) -> np.ndarray | None:
    """Top of the wetted seepage face, or the downstream end of the phreatic line."""
    prob = sol.problem
    act = prob.seepage_nodes[sol.active_seepage]
    if len(act):
        top = act[np.argmax(prob.elevation[act])]
        return prob.mesh.points[top].copy()
    line = phreatic_line(sol) if line is None else line
    return line[-1].copy() if len(line) else None


def exit_gradient(sol: SteadySolution) -> dict[str, float]:
    """Maximum hydraulic gradient at outflow nodes and the piping factor of safety i_c / i."""
    prob = sol.problem
    out_nodes = np.concatenate([prob.seepage_nodes[sol.active_seepage],
                                prob.fixed_nodes[sol.residual[prob.fixed_nodes] < 0]])
    if len(out_nodes) == 0:
        return {"max_exit_gradient": 0.0, "critical_gradient": float("nan"), "piping_factor_of_safety": float("inf"),
                "x_m": float("nan"), "z_m": float("nan")}
    mark = np.zeros(prob.n, bool)
    mark[out_nodes] = True
    elems = np.nonzero(mark[prob.pattern.triangles].any(axis=1) & (sol.kr > 0.5))[0]
    if len(elems) == 0:
        elems = np.nonzero(mark[prob.pattern.triangles].any(axis=1))[0]
    g = np.linalg.norm(element_gradients(sol)[elems], axis=1)
    n = prob.porosity[elems]
    ic = (prob.specific_gravity[elems] - 1.0) / (1.0 + n / (1.0 - n))
    k = int(np.argmax(g / ic))
    c = prob.mesh.centroids()[elems[k]]
    return {"max_exit_gradient": float(g.max()), "critical_gradient": float(ic[k]),
            "piping_factor_of_safety": float(ic[k] / g[k]) if g[k] > 0 else float("inf"),
            "x_m": float(c[0]), "z_m": float(c[1])}
