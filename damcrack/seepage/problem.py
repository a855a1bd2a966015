"""Assemble a seepage problem from a meshed section: element properties and boundary node sets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..section.mesh import SectionMesh
from ..soils.materials import conductivity_tensor
from .assembly import MODEL_CUT, MODEL_CUT_LINEAR, MODEL_STEP, MODEL_VG, P1Pattern, build_pattern


@dataclass
class SeepageProblem:
    mesh: SectionMesh
    pattern: P1Pattern
    elevation: np.ndarray        # (n,) z of nodes
    ktensor: np.ndarray          # (ne, 2, 2) saturated conductivity [m/s]
    multiplier: np.ndarray       # (ne,) overlay multiplier
    model: np.ndarray            # (ne,) MODEL_*
    alpha: np.ndarray
    n_vg: np.ndarray
    eps: np.ndarray              # residual relative conductivity
    delta: np.ndarray            # step width [m]
    porosity: np.ndarray         # (ne,)
    specific_storage: np.ndarray  # (ne,)
    specific_gravity: np.ndarray  # (ne,)
    theta_r: np.ndarray          # (ne,) residual water content
    fixed_nodes: np.ndarray      # Dirichlet nodes (int)
    fixed_values: np.ndarray
    fixed_group: np.ndarray      # boundary index of each fixed node
    seepage_nodes: np.ndarray    # potential seepage-face nodes (int)
    seepage_group: np.ndarray
    nodal_inflow: np.ndarray     # (n,) prescribed boundary inflow [m^2/s per unit width]
    boundary_names: list[str]
    edge_group: np.ndarray       # (n_ext,) boundary index of each exterior edge (-1: none)
    exterior_edges: np.ndarray

    @property
    def n(self) -> int:
        return self.pattern.n

    def effective_k(self) -> np.ndarray:
        return self.ktensor * self.multiplier[:, None, None]

    def head_range(self) -> float:
        """Scale of the heads: spread of the prescribed heads and seepage-face elevations, or of the
        section's elevations where that is zero (a single prescribed head)."""
        vals = np.concatenate([self.fixed_values, self.elevation[self.seepage_nodes]])
        spread = float(np.ptp(vals)) if len(vals) else 0.0
        return spread if spread > 0 else max(float(np.ptp(self.elevation)), 1.0)


def _point_segment_distance(pts, a, b):
    d = b - a
    ll = np.maximum((d * d).sum(-1), 1e-300)
    t = np.clip(((pts[:, None, :] - a[None]) * d[None]).sum(-1) / ll[None], 0.0, 1.0)
    proj = a[None] + t[..., None] * d[None]
    return np.sqrt(((pts[:, None, :] - proj) ** 2).sum(-1))


def classify_exterior_edges(mesh: SectionMesh) -> tuple[np.ndarray, np.ndarray]:
    """Exterior edges and the boundary polyline each lies on (-1 for none: no-flow)."""
    ext = mesh.exterior_edges()
    sec = mesh.section
    x0, x1, z0, z1 = sec.bounds
    tol = 1e-7 * max(x1 - x0, z1 - z0)
    group = np.full(len(ext), -1, np.int64)
    pa, pb = mesh.points[ext[:, 0]], mesh.points[ext[:, 1]]
    for k, b in enumerate(sec.boundaries):  # a handful of boundary lines
        a, c = b.polyline[:-1], b.polyline[1:]
        da = _point_segment_distance(pa, a, c).min(axis=1)
        db = _point_segment_distance(pb, a, c).min(axis=1)
        on = (da < tol) & (db < tol) & (group < 0)
        group[on] = k
    return ext, group


def build_problem(mesh: SectionMesh, materials: dict, settings) -> SeepageProblem:
    """Element arrays and boundary sets for :func:`~damcrack.seepage.solver.solve_steady`.

    ``materials`` maps a material name to a :class:`~damcrack.scenario.Material`; ``settings`` is
    a :class:`~damcrack.scenario.SeepageSettings`.
    """
    sec = mesh.section
    ne = mesh.n_elements
    zone_mat = [materials[z.material] for z in sec.zones]
    kt = np.empty((len(zone_mat), 2, 2))
    for i, m in enumerate(zone_mat):
        # impervious zones are not meshed; their entry is never indexed
        kt[i] = 0.0 if m.impervious else conductivity_tensor(
            m.hydraulic_conductivity_m_per_s, m.anisotropy_ratio, m.anisotropy_angle_deg)
    mult = np.ones(ne)
    has = mesh.overlay >= 0
    mult[has] = np.array([o.conductivity_multiplier for o in sec.overlays])[mesh.overlay[has]]

    def per_zone(fn):
        return np.array([fn(m) for m in zone_mat], float)[mesh.zone]

    if settings.model == "sharp":
        model = np.full(ne, MODEL_CUT if settings.surface_ramp == "smooth" else MODEL_CUT_LINEAR, np.int64)
        # dry conductivity = eps * (smallest saturated K in the section), the same in every zone:
        # far below the least permeable saturated zone, and no 1e15 spread across a 1e6 contrast
        kscale = np.sqrt(np.abs(np.linalg.det(kt[mesh.zone]))) * mult
        eps = np.minimum(settings.residual_relative_conductivity * kscale.min() / kscale, 1e-2)
    else:
        model = np.array([MODEL_VG if m.retention.model == "van_genuchten" else MODEL_STEP for m in zone_mat],
                         np.int64)[mesh.zone]
        eps = per_zone(lambda m: m.retention.residual_relative_conductivity)
    prob_ext, group = classify_exterior_edges(mesh)
    z = mesh.points[:, 1]
    n = mesh.n_nodes
    fixed = np.full(n, np.nan)
    fixed_grp = np.full(n, -1, np.int64)
    seep = np.zeros(n, bool)
    seep_grp = np.full(n, -1, np.int64)
    inflow = np.zeros(n)
    res_level, tw_level = sec.reservoir_level, sec.tailwater_level
    for k, b in enumerate(sec.boundaries):
        e = prob_ext[group == k]
        if len(e) == 0:
            continue
        nodes = np.unique(e.ravel())
        if b.kind == "reservoir":
            if res_level is None:
                raise InputError(f"boundaries[{k}]", "a reservoir boundary needs hydraulics.reservoir_level_m")
            wet = nodes[z[nodes] <= res_level + 1e-12]
            fixed[wet], fixed_grp[wet] = res_level, k
        elif b.kind == "tailwater":
            lvl = tw_level if tw_level is not None else -np.inf
            wet = nodes[z[nodes] <= lvl + 1e-12]
            fixed[wet], fixed_grp[wet] = lvl, k
            dry = nodes[z[nodes] > lvl + 1e-12]
            seep[dry], seep_grp[dry] = True, k
        elif b.kind in ("seepage_face", "drain"):
            seep[nodes], seep_grp[nodes] = True, k
        elif b.kind == "head":
            fixed[nodes], fixed_grp[nodes] = b.head, k
        elif b.kind == "flux":
            length = np.linalg.norm(mesh.points[e[:, 1]] - mesh.points[e[:, 0]], axis=1)
            np.add.at(inflow, e.ravel(), np.repeat(0.5 * b.flux * length, 2))
    is_fixed = ~np.isnan(fixed)
    if settings.model == "sharp":
        hr = float(np.nanmax(fixed) - min(np.nanmin(fixed), z.min())) if np.any(~np.isnan(fixed)) else 1.0
        # ramp width: resolved by the element (kappa x its vertical extent) but never below a
        # fraction of the head range; it shrinks as refinement concentrates at the surface
        zt = mesh.points[mesh.triangles, 1]
        delta_arr = np.maximum(settings.surface_transition_fraction * max(hr, 1e-12),
                               settings.surface_transition_elements * np.ptp(zt, axis=1))
    else:
        delta_arr = None
    seep &= ~is_fixed
    if not np.any(is_fixed):
        raise InputError("boundaries", "no node has a prescribed head: the problem has no unique solution "
                                       "(check reservoir level and boundary polylines)")
    fixed_nodes = np.nonzero(is_fixed)[0]
    seep_nodes = np.nonzero(seep)[0]
    return SeepageProblem(
        mesh=mesh, pattern=build_pattern(mesh.points, mesh.triangles), elevation=z.copy(),
        ktensor=kt[mesh.zone], multiplier=mult, model=model,
        alpha=per_zone(lambda m: m.retention.alpha_per_m), n_vg=per_zone(lambda m: m.retention.n),
        eps=eps, delta=delta_arr if delta_arr is not None else per_zone(lambda m: m.retention.transition_head_m),
        porosity=per_zone(lambda m: m.porosity), specific_storage=per_zone(lambda m: m.specific_storage_per_m),
        specific_gravity=per_zone(lambda m: m.specific_gravity),
        theta_r=per_zone(lambda m: m.retention.residual_water_content),
        fixed_nodes=fixed_nodes, fixed_values=fixed[fixed_nodes], fixed_group=fixed_grp[fixed_nodes],
        seepage_nodes=seep_nodes, seepage_group=seep_grp[seep_nodes], nodal_inflow=inflow,
        boundary_names=[b.name for b in sec.boundaries], edge_group=group, exterior_edges=prob_ext,
    )
