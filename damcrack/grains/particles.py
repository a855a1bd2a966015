"""Particle state as a structure of arrays, shared by the fluid coupling and (next) DEM contacts.

Every per-particle quantity is one flat NumPy array indexed by particle number, so kernels
(Numba) loop over them without Python objects and the contact module can add its own arrays
(contact history, neighbour lists) beside these.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SPHERE = 0  # a disk when the grid is 2D
ELLIPSE = 1  # 2D: semi-axes (a, b) along the body axes
POLYGON = 2  # 2D: convex polygon, half-planes n . x <= d in the body frame (centroid at the origin)


@dataclass
class Particles:
    position: np.ndarray  # (N, 3) centroid [m], unwrapped (periodic images by index wrapping)
    radius: np.ndarray  # (N,) [m]
    density: np.ndarray  # (N,) [kg/m^3]
    fixed: np.ndarray  # (N,) bool: held in place (packed beds)
    velocity: np.ndarray = None  # (N, 3) [m/s]
    omega: np.ndarray = None  # (N, 3) angular velocity [rad/s]
    orientation: np.ndarray = None  # (N, 4) unit quaternion (w, x, y, z): body frame -> world
    shape_id: np.ndarray = None  # (N,) SPHERE, ELLIPSE or POLYGON
    force_hydro: np.ndarray = None  # (N, 3) [N] (2D: per cell-thick slab)
    torque_hydro: np.ndarray = None  # (N, 3) [N m]
    force_external: np.ndarray = None  # (N, 3) contact forces from DEM land here
    torque_external: np.ndarray = None
    ndim: int = 3
    depth: float = 1.0  # slab thickness of a 2D run [m] (one cell)
    extra: dict = field(default_factory=dict)
    # non-spherical shapes (2D). ``radius`` is then the circumscribed radius (bounding boxes,
    # domain checks); ``inner_radius`` the inscribed one (resolution check, solid cells)
    semi_axes: np.ndarray = None  # (N, 2) ELLIPSE semi-axes [m]
    planes: np.ndarray = None  # (N, M, 3) POLYGON edges (n_x, n_y, d), body frame, unit n
    n_planes: np.ndarray = None  # (N,) edges used per particle
    inner_radius: np.ndarray = None  # (N,) [m]
    section_area: np.ndarray = None  # (N,) 2D cross-section area [m^2]
    section_polar: np.ndarray = None  # (N,) 2D polar second moment of area about the centroid [m^4]

    def __post_init__(self):
        self.position = np.ascontiguousarray(np.asarray(self.position, dtype=float).reshape(-1, 3))
        n = self.position.shape[0]
        self.radius = np.ascontiguousarray(np.broadcast_to(np.asarray(self.radius, float), (n,)).copy())
        self.density = np.ascontiguousarray(np.broadcast_to(np.asarray(self.density, float), (n,)).copy())
        self.fixed = np.ascontiguousarray(np.broadcast_to(np.asarray(self.fixed, bool), (n,)).copy())
        for name, width in (("velocity", 3), ("omega", 3), ("force_hydro", 3), ("torque_hydro", 3),
                            ("force_external", 3), ("torque_external", 3)):
            v = getattr(self, name)
            setattr(self, name, np.zeros((n, width)) if v is None else np.ascontiguousarray(np.asarray(v, float).reshape(n, width)))
        if self.orientation is None:
            self.orientation = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        if self.shape_id is None:
            self.shape_id = np.full(n, SPHERE, dtype=np.int64)
        self.shape_id = np.ascontiguousarray(np.broadcast_to(np.asarray(self.shape_id, np.int64), (n,)).copy())
        self.orientation = np.ascontiguousarray(np.asarray(self.orientation, float).reshape(n, 4))
        if self.semi_axes is None:
            self.semi_axes = np.zeros((n, 2))
        if self.planes is None:
            self.planes = np.zeros((n, 1, 3))
            self.n_planes = np.zeros(n, np.int64)
        sphere = self.shape_id == SPHERE
        if self.inner_radius is None:
            self.inner_radius = self.radius.copy()
        if self.section_area is None:
            self.section_area = np.where(sphere, np.pi * self.radius**2, 0.0)
            self.section_polar = np.where(sphere, 0.5 * np.pi * self.radius**4, 0.0)

    @classmethod
    def ellipses(cls, position, semi_axes, density, fixed=False, angle=0.0, **kw) -> "Particles":
        """2D ellipses with semi-axes (a, b) [m] along the body x and y axes, the body x axis at
        ``angle`` [rad] from the world x axis. Area pi a b, polar moment pi a b (a^2 + b^2) / 4."""
        pos = np.asarray(position, float).reshape(-1, 3)
        n = len(pos)
        ab = np.ascontiguousarray(np.broadcast_to(np.asarray(semi_axes, float), (n, 2)).copy())
        if (ab <= 0).any():
            raise ValueError("ellipse semi-axes must be positive")
        return cls(pos, ab.max(axis=1), density, fixed, orientation=_z_quaternions(angle, n),
                   shape_id=np.full(n, ELLIPSE), semi_axes=ab, inner_radius=ab.min(axis=1),
                   section_area=np.pi * ab[:, 0] * ab[:, 1],
                   section_polar=0.25 * np.pi * ab[:, 0] * ab[:, 1] * (ab**2).sum(axis=1), **kw)

    @classmethod
    def polygons(cls, position, vertices, density, fixed=False, angle=0.0, **kw) -> "Particles":
        """2D convex polygons. ``vertices``: one (V, 2) array [m] per particle (or one for all), in
        the body frame; they are shifted so that the centroid is the body origin, which is placed
        at ``position``. Area, centroid and polar moment by the shoelace formulas."""
        pos = np.asarray(position, float).reshape(-1, 3)
        n = len(pos)
        try:
            one = np.ndim(vertices) == 2
        except ValueError:  # ragged: one vertex list per particle
            one = False
        verts = [np.asarray(vertices, float)] * n if one else [np.asarray(v, float) for v in vertices]
        if len(verts) != n:
            raise ValueError(f"{len(verts)} vertex lists for {n} particles")
        props = [polygon_properties(v) for v in verts]
        m = max(len(pr[0]) for pr in props)
        planes = np.zeros((n, m, 3))
        count = np.zeros(n, np.int64)
        for i, (pl, _, _, _, _) in enumerate(props):
            planes[i, : len(pl)] = pl
            count[i] = len(pl)
        return cls(pos, np.array([pr[3] for pr in props]), density, fixed, orientation=_z_quaternions(angle, n),
                   shape_id=np.full(n, POLYGON), planes=planes, n_planes=count,
                   inner_radius=np.array([pr[4] for pr in props]), section_area=np.array([pr[1] for pr in props]),
                   section_polar=np.array([pr[2] for pr in props]), **kw)

    @classmethod
    def concatenate(cls, parts: list["Particles"]) -> "Particles":
        """One particle set from several (mixed shapes); polygon edge tables are padded."""
        m = max(pp.planes.shape[1] for pp in parts)
        planes = np.concatenate([np.pad(pp.planes, ((0, 0), (0, m - pp.planes.shape[1]), (0, 0))) for pp in parts])

        def cat(name):
            return np.concatenate([getattr(pp, name) for pp in parts])

        return cls(cat("position"), cat("radius"), cat("density"), cat("fixed"), velocity=cat("velocity"),
                   omega=cat("omega"), orientation=cat("orientation"), shape_id=cat("shape_id"),
                   semi_axes=cat("semi_axes"), planes=planes, n_planes=cat("n_planes"), inner_radius=cat("inner_radius"),
                   section_area=cat("section_area"), section_polar=cat("section_polar"))

    @property
    def spherical(self) -> bool:
        return bool(np.all(self.shape_id == SPHERE))

    def angle(self) -> np.ndarray:
        """2D orientation: angle [rad] of the body x axis from the world x axis (rotation about z)."""
        return z_angle(self.orientation)

    @property
    def count(self) -> int:
        return self.position.shape[0]

    @property
    def volume(self) -> np.ndarray:
        if self.ndim == 2:
            return self.section_area * self.depth
        return 4.0 / 3.0 * np.pi * self.radius**3

    @property
    def mass(self) -> np.ndarray:
        return self.density * self.volume

    @property
    def inertia(self) -> np.ndarray:
        """Scalar moment of inertia about the centroid: sphere 2 m r^2 / 5; 2D: rho depth times the
        polar moment of the section (disk m r^2 / 2)."""
        if self.ndim == 2:
            disk = 0.5 * self.mass * self.radius**2
            return disk if self.spherical else np.where(self.shape_id == SPHERE, disk,
                                                        self.density * self.depth * self.section_polar)
        return 0.4 * self.mass * self.radius**2

    def copy(self) -> "Particles":
        return Particles(self.position.copy(), self.radius.copy(), self.density.copy(), self.fixed.copy(),
                         self.velocity.copy(), self.omega.copy(), self.orientation.copy(), self.shape_id.copy(),
                         self.force_hydro.copy(), self.torque_hydro.copy(), self.force_external.copy(),
                         self.torque_external.copy(), self.ndim, self.depth, {}, self.semi_axes.copy(),
                         self.planes.copy(), self.n_planes.copy(), self.inner_radius.copy(), self.section_area.copy(),
                         self.section_polar.copy())

    def state_arrays(self) -> dict:
        return {k: getattr(self, k) for k in ("position", "radius", "density", "fixed", "velocity", "omega",
                                               "orientation", "shape_id", "force_hydro", "torque_hydro")}


def z_angle(orientation: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] about z of unit quaternions (..., 4) = (w, x, y, z) that rotate about z."""
    return 2.0 * np.arctan2(orientation[..., 3], orientation[..., 0])


def _z_quaternions(angle, n: int) -> np.ndarray:
    a = np.broadcast_to(np.asarray(angle, float), (n,))
    return np.column_stack([np.cos(a / 2), np.zeros(n), np.zeros(n), np.sin(a / 2)])


def polygon_properties(vertices: np.ndarray):
    """Convex polygon -> (half-planes (V, 3) as (n_x, n_y, d) with unit outward n, about the
    centroid; area; polar second moment of area about the centroid; circumscribed and inscribed
    radius about the centroid). Vertices in either orientation; raises ValueError if the polygon
    is degenerate or not convex."""
    v = np.asarray(vertices, float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise ValueError("a polygon needs at least 3 vertices [x, y]")
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    if abs(area) <= 1e-12 * float(np.ptp(v, axis=0).max()) ** 2:
        raise ValueError("the polygon has zero area")
    if area < 0:  # clockwise: reverse to counter-clockwise
        v = v[::-1].copy()
        return polygon_properties(v)
    cx = ((x + xn) * cross).sum() / (6 * area)
    cy = ((y + yn) * cross).sum() / (6 * area)
    v = v - [cx, cy]
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    polar = ((x * x + x * xn + xn * xn + y * y + y * yn + yn * yn) * cross).sum() / 12.0
    edge = np.column_stack([xn - x, yn - y])
    length = np.linalg.norm(edge, axis=1)
    if (length <= 0).any():
        raise ValueError("the polygon has repeated vertices")
    normal = np.column_stack([edge[:, 1], -edge[:, 0]]) / length[:, None]  # outward for counter-clockwise
    d = (normal * v).sum(axis=1)
    turn = edge[:, 0] * np.roll(edge[:, 1], -1) - edge[:, 1] * np.roll(edge[:, 0], -1)
    if (turn < -1e-12 * length.max() ** 2).any() or (d <= 0).any():
        raise ValueError("the polygon is not convex")
    planes = np.column_stack([normal, d])
    return planes, float(area), float(polar), float(np.linalg.norm(v, axis=1).max()), float(d.min())


def quaternion_step(q: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """Rotate unit quaternions q by the angular velocity omega over dt (exact for constant omega)."""
    angle = np.linalg.norm(omega, axis=1) * dt
    axis = np.divide(omega, np.linalg.norm(omega, axis=1, keepdims=True), out=np.zeros_like(omega),
                     where=np.linalg.norm(omega, axis=1, keepdims=True) > 0)
    dq = np.column_stack([np.cos(angle / 2), axis * np.sin(angle / 2)[:, None]])
    w1, x1, y1, z1 = dq.T
    w2, x2, y2, z2 = q.T
    out = np.column_stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                           w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def polygon_vertices(planes: np.ndarray) -> np.ndarray:
    """Vertices (V, 2) of a convex polygon from its half-planes (n_x, n_y, d) in order: vertex k
    is where the lines of edges k - 1 and k meet (the inverse of :func:`polygon_properties`)."""
    n0, d0 = np.roll(planes[:, :2], 1, axis=0), np.roll(planes[:, 2], 1)
    n1, d1 = planes[:, :2], planes[:, 2]
    det = n0[:, 0] * n1[:, 1] - n0[:, 1] * n1[:, 0]
    return np.column_stack([(d0 * n1[:, 1] - d1 * n0[:, 1]) / det, (n0[:, 0] * d1 - n1[:, 0] * d0) / det])
