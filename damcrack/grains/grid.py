"""Uniform Cartesian MAC grid, boundary kinds, and the fast transform solvers on it.

The velocity is staggered (MAC: each component on the faces normal to it), the pressure is
cell-centred. This is a deviation from the report's cell-centred velocity (text after Eq. 42):
on the MAC grid the projection gives a velocity whose discrete divergence is zero to round-off,
which the issue asks for, and there are no spurious pressure modes.

Every array carries ``GHOSTS`` layers on each side in every direction so that kernels never
branch on boundaries; :func:`fill_ghosts` applies the boundary kind per side.

On a uniform grid with one boundary kind per side, the discrete Laplacian is diagonalised by
a real-to-real or Fourier transform along each axis (periodic: FFT; Neumann/Dirichlet in any
combination: DCT/DST types I, II, IV), so the pressure Poisson and the implicit viscous
Helmholtz problems are solved exactly in O(N log N). Geometric multigrid is only needed once
patches are refined; the data layout (one padded block) is what a patch would hold.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft

from ..errors import InputError

GHOSTS = 2

PERIODIC, WALL, INFLOW, OUTFLOW = 0, 1, 2, 3
BOUNDARY_NAMES = {"periodic": PERIODIC, "wall": WALL, "inflow": INFLOW, "outflow": OUTFLOW}
_KIND_NAME = {v: k for k, v in BOUNDARY_NAMES.items()}
_AXIS_NAME = ("x", "y", "z")


@dataclass
class Grid:
    """Cells ``shape = (nx, ny, nz)`` of side ``spacing`` [m]; ``nz == 1`` means a 2D run.

    ``boundaries[axis] = (low_kind, high_kind)``; ``inflow_velocity[axis][side]`` is the
    prescribed velocity vector [m/s] on an inflow side (zero on walls).
    ``inflow_profile[(axis, side)] = "parabolic"`` makes that side's velocity the vector times
    Π_b 4 s_b (1 − s_b) over the transverse axes b bounded by walls (s_b the coordinate across the
    box, 0 to 1): plane Poiseuille in 2D, the product profile of a square duct in 3D (Schäfer &
    Turek 1996), so the vector is the centre-line velocity. Default: uniform.
    """

    shape: tuple[int, int, int]
    spacing: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    boundaries: tuple = ((PERIODIC, PERIODIC),) * 3
    inflow_velocity: np.ndarray = field(default_factory=lambda: np.zeros((3, 2, 3)))
    inflow_profile: dict = field(default_factory=dict)

    def __post_init__(self):
        self.shape = tuple(int(n) for n in self.shape)
        self.boundaries = tuple(tuple(int(k) for k in b) for b in self.boundaries)
        self.inflow_velocity = np.asarray(self.inflow_velocity, dtype=float).reshape(3, 2, 3)
        for a in range(3):
            lo, hi = self.boundaries[a]
            if (lo == PERIODIC) != (hi == PERIODIC):
                raise InputError(f"grid.boundaries.{_AXIS_NAME[a]}", "periodic on one side only",
                                 "periodic on both sides, or neither")
        if self.shape[2] == 1 and self.boundaries[2] != (PERIODIC, PERIODIC):
            raise InputError("grid.boundaries.z", "a 2D grid (nz = 1) needs periodic z boundaries", "periodic")
        self.inflow_profile = {(int(a), int(sd)): str(v) for (a, sd), v in dict(self.inflow_profile).items()}
        for (a, sd), kind in self.inflow_profile.items():
            if kind not in ("uniform", "parabolic"):
                raise InputError("grid.inflow_profile", f"{kind!r}", "'uniform' or 'parabolic'")
            if self.boundaries[a][sd] != INFLOW:
                raise InputError(f"grid.inflow_profile.{_AXIS_NAME[a]}", f"side {sd} is not an inflow side",
                                 "a profile on inflow sides only")
        for a in range(3):
            for sd in range(2):
                if self.boundaries[a][sd] != INFLOW and np.any(self.inflow_velocity[a, sd] != 0.0):
                    # fill_line zeroes the boundary value of every side but an inflow side: a moving
                    # wall is an inflow side with zero normal velocity
                    raise InputError(f"grid.inflow_velocity_m_per_s.{_AXIS_NAME[a]}",
                                     f"side {sd}: a velocity is given for a {_KIND_NAME[self.boundaries[a][sd]]} side, "
                                     "which is at rest; make a moving wall an inflow side",
                                     "a velocity on inflow sides only")
        self._boundary_values = {}

    @property
    def ndim(self) -> int:
        return 2 if self.shape[2] == 1 else 3

    @property
    def cell_volume(self) -> float:
        # 2D runs are a slab one cell thick: forces per unit depth are F / spacing
        return self.spacing**3

    @property
    def lengths(self) -> np.ndarray:
        return np.array(self.shape, dtype=float) * self.spacing

    def periodic(self, axis: int) -> bool:
        return self.boundaries[axis][0] == PERIODIC

    def component_shape(self, c: int) -> tuple[int, int, int]:
        """Padded shape of velocity component ``c`` (n + 1 faces along its own axis)."""
        return tuple(n + (1 if a == c else 0) + 2 * GHOSTS for a, n in enumerate(self.shape))

    def cell_shape_padded(self) -> tuple[int, int, int]:
        return tuple(n + 2 * GHOSTS for n in self.shape)

    def unknown_face_range(self, c: int) -> tuple[int, int]:
        """Face indices ``[start, stop)`` of component ``c`` along its axis that are unknowns of
        the momentum equation (boundary faces with a prescribed velocity are not)."""
        n = self.shape[c]
        lo, hi = self.boundaries[c]
        if lo == PERIODIC:
            return 0, n
        start = 1 if lo in (WALL, INFLOW) else 0
        stop = n if hi in (WALL, INFLOW) else n + 1
        return start, stop

    def boundary_values(self, comp: int, axis: int, homogeneous: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Prescribed values of component ``comp`` on the low and high sides of ``axis``, as
        arrays over the padded extents of the two other axes (in the order of
        :func:`fill_ghosts`' transposed view); ``homogeneous``: the same arrays of zeros. Cached."""
        key = (comp, axis)
        if homogeneous:
            zkey = (comp, axis, "zero")
            if zkey not in self._boundary_values:
                self._boundary_values[zkey] = tuple(np.zeros_like(v) for v in self.boundary_values(comp, axis))
            return self._boundary_values[zkey]
        if key not in self._boundary_values:
            others = [b for b in range(3) if b != axis]
            pad = self.component_shape(comp)
            vals = []
            for side in range(2):
                v = np.full((pad[others[0]], pad[others[1]]), float(self.inflow_velocity[axis, side, comp]))
                if self.inflow_profile.get((axis, side), "uniform") == "parabolic":
                    for k, b in enumerate(others):
                        if self.shape[b] == 1 or self.periodic(b):
                            continue
                        # staggered positions: faces along comp's own axis, cell centres otherwise
                        idx = np.arange(pad[b]) - GHOSTS + (0.0 if b == comp else 0.5)
                        s = np.clip(idx / self.shape[b], 0.0, 1.0)
                        f = 4.0 * s * (1.0 - s)
                        v = v * (f[:, None] if k == 0 else f[None, :])
                vals.append(np.ascontiguousarray(v))
            self._boundary_values[key] = tuple(vals)
        return self._boundary_values[key]

    def describe(self) -> str:
        names = [f"{'xyz'[a]}: {_KIND_NAME[b[0]]}/{_KIND_NAME[b[1]]}" for a, b in enumerate(self.boundaries)]
        return f"{'x'.join(map(str, self.shape))} cells, h = {self.spacing:.4g} m, " + ", ".join(names)


def fill_ghosts(grid: Grid, comp: int, arr: np.ndarray, homogeneous: bool = False) -> None:
    """Fill the ghost layers (and the duplicated periodic face) of velocity component ``comp``.

    Walls and inflow sides impose the velocity on the boundary (normal component: the boundary
    face value; tangential: ghost = 2 V - interior, the second-order no-slip image); outflow
    sides extrapolate with zero gradient; periodic sides wrap. Axes are filled in turn over the
    full padded extent of the others, so edge and corner ghosts are consistent.
    ``homogeneous``: inflow values taken as zero (the linear part of an affine solve).
    """
    from .kernels import fill_line

    for a in range(3):
        if grid.shape[a] == 1:
            continue  # a 2D run: no kernel reads the z ghosts
        lo, hi = grid.boundaries[a]
        order = {0: (0, 1, 2), 1: (1, 0, 2), 2: (2, 0, 1)}[a]
        view = arr.transpose(order)
        vlo, vhi = grid.boundary_values(comp, a, homogeneous)
        fill_line(view, grid.shape[a], lo, hi, a == comp, vlo, vhi)


# --- transform solvers ------------------------------------------------------------------------

# 1D eigenvalues of (q[j+1] - 2 q[j] + q[j-1]) / h^2 under each transform
def _eigen_1d(kind: str, n: int, h: float) -> np.ndarray:
    k = np.arange(n, dtype=float)
    if kind == "fft":
        lam = np.sin(np.pi * k / n) ** 2
    elif kind == "dct2":  # cell-centred, Neumann both sides
        lam = np.sin(np.pi * k / (2 * n)) ** 2
    elif kind == "dst2":  # cell-centred, Dirichlet both sides
        lam = np.sin(np.pi * (k + 1) / (2 * n)) ** 2
    elif kind in ("dct4", "dst4"):  # cell-centred, Neumann/Dirichlet (or the reverse)
        lam = np.sin(np.pi * (2 * k + 1) / (4 * n)) ** 2
    elif kind == "dst1":  # node-centred interior points 1..n, Dirichlet at 0 and n+1
        lam = np.sin(np.pi * (k + 1) / (2 * (n + 1))) ** 2
    else:
        raise ValueError(kind)
    return -4.0 * lam / h**2


_REAL = {"dct2": ("dct", 2), "dst2": ("dst", 2), "dct4": ("dct", 4), "dst4": ("dst", 4), "dst1": ("dst", 1)}


def _fast_form(mat: np.ndarray):
    """``mat`` (square, L x L) as diag(out_scale) T diag(in_scale) with T one of scipy's
    unnormalised DCT or DST of types 1-4 and length L: (function, type, out_scale, in_scale),
    or None where no such form holds to 1e-12 of mat's largest entry. The scalings come from the
    ratio mat / T, which must be an outer product."""
    size = mat.shape[0]
    if mat.shape[1] != size or size < 2:
        return None
    big = float(np.abs(mat).max())
    eye = np.eye(size)
    for fn in (sfft.dct, sfft.dst):
        for typ in (1, 2, 3, 4):
            t = fn(eye, type=typ, axis=0)  # t[k, i]
            nonzero = np.abs(t) > 1e-9 * np.abs(t).max()
            if np.any(np.abs(mat[~nonzero]) > 1e-12 * big):
                continue
            ratio = np.where(nonzero, mat / np.where(nonzero, t, 1.0), np.nan)
            # each scale from the ratio at T's largest entries (a small entry's ratio carries the
            # round-off of mat over a small number)
            weight = np.abs(t)
            pick = np.argmax(weight * weight[:, :1], axis=0)  # per column: the row best at it and at column 0
            if not np.all(nonzero[pick, np.arange(size)] & nonzero[pick, 0]):
                continue
            best = np.argmax(weight, axis=1)  # per row: its largest entry
            with np.errstate(divide="ignore", invalid="ignore"):
                in_scale = ratio[pick, np.arange(size)] / ratio[pick, 0]
                out_scale = ratio[np.arange(size), best] / in_scale[best]
            if not (np.all(np.isfinite(in_scale)) and np.all(np.isfinite(out_scale))):
                continue
            if np.abs(out_scale[:, None] * t * in_scale[None, :] - mat).max() <= 1e-12 * big:
                return fn, typ, np.ascontiguousarray(out_scale), np.ascontiguousarray(in_scale)
    return None


class MirrorTransform:
    """The orthonormal DCT-II, DST-II or DST-I along axis 0, computed so that it commutes with
    the mirror i -> N - 1 - i to the bit.

    These three transforms T satisfy T[k, N-1-i] = (-1)^k T[k, i]: the even modes see only the
    mirror-symmetric part s_i = x_i + x_{N-1-i} of the data (and the middle entry when N is
    odd), the odd modes only the antisymmetric part a_i = x_i - x_{N-1-i}. Both parts come out
    of one addition each, so a mirrored input gives the same s and exactly -a; the half-size
    products (dense, N/2 x N/2, taken from the first half of the transform's matrix only)
    then give the same even modes and exactly the negated odd modes, and the inverse puts
    x_i = E_i + O_i and x_{N-1-i} = E_i - O_i back. A mirror-symmetric field thus stays
    symmetric to the last bit, and an antisymmetric one antisymmetric, which the fast
    transforms (scipy.fft) do not guarantee: their DST-I of odd length breaks the symmetry in
    the last bit (measured: 119 unknowns, 2e-22 on values of 1e-6).

    The half-size products are themselves fast transforms where the halves are standard ones
    (O(N log N)): for a DCT-II of even N the even modes are a DCT-II of s and the odd modes a
    DCT-IV of a (N/2 each); a DST-II of even N: a DST-IV of s and a DST-II of a; a DST-I of odd
    N = 2m + 1: a DST-III of (s, x_m) (m + 1) and a DST-I of a (m); and the inverse halves are
    the transposes, found the same way. Each is scipy's unnormalised transform between two
    diagonal scalings, found from the half matrices at construction and checked against them
    (1e-12). The transforms are sums and products only, so negated data give exactly negated
    modes, and the odd part keeps its exact sign. Other sizes (a DCT-II or DST-II of odd N, a
    DST-I of even N) use the dense half matrices, O(N^2) per line. Used only with
    ``Numerics.mirror_exact``.
    """

    def __init__(self, kind: str, n: int, workers: int = -1):
        fam, typ = _REAL[kind]
        mat = (sfft.dct if fam == "dct" else sfft.dst)(np.eye(n), type=typ, axis=0, norm="ortho")  # mat[k, i]
        self.n = n
        self.half = n // 2
        self.workers = workers
        cols = list(range(self.half)) + ([self.half] if n % 2 else [])
        self.even = np.ascontiguousarray(mat[0::2][:, cols])  # even modes: symmetric part (and the middle)
        self.odd = np.ascontiguousarray(mat[1::2][:, : self.half])  # odd modes: antisymmetric part
        self.even_t = np.ascontiguousarray(self.even.T)
        self.odd_t = np.ascontiguousarray(self.odd.T)
        # (matrix, its fast form or None) for the four half products
        self._ops = {name: (m, _fast_form(m)) for name, m in
                     (("even", self.even), ("odd", self.odd), ("even_t", self.even_t), ("odd_t", self.odd_t))}

    @property
    def fast(self) -> bool:
        """Whether all four half products are fast transforms."""
        return all(form is not None for _, form in self._ops.values())

    def _apply(self, name, x):
        mat, form = self._ops[name]
        if form is None:
            from .kernels import dense_product

            out = np.empty((mat.shape[0], x.shape[1]))
            dense_product(mat, np.ascontiguousarray(x), out)
            return out
        fn, typ, out_scale, in_scale = form
        return out_scale[:, None] * fn(in_scale[:, None] * x, type=typ, axis=0, workers=self.workers)

    def _parts(self, x):
        h, n = self.half, self.n
        lo, hi = x[:h], x[n - h:][::-1]
        sym = lo + hi
        if n % 2:
            sym = np.concatenate([sym, x[h:h + 1]])
        return sym, lo - hi

    def forward(self, x: np.ndarray) -> np.ndarray:
        shape = x.shape
        flat = x.reshape(shape[0], -1)
        sym, anti = self._parts(flat)
        out = np.empty_like(flat)
        out[0::2] = self._apply("even", sym)
        out[1::2] = self._apply("odd", anti)
        return out.reshape(shape)

    def inverse(self, y: np.ndarray) -> np.ndarray:
        shape = y.shape
        flat = y.reshape(shape[0], -1)
        h, n = self.half, self.n
        e = self._apply("even_t", flat[0::2])
        o = self._apply("odd_t", flat[1::2])
        out = np.empty_like(flat)
        out[:h] = e[:h] + o
        out[n - h:] = (e[:h] - o)[::-1]
        if n % 2:
            out[h] = e[h]
        return out.reshape(shape)


class TransformSolver:
    """Solve ``(alpha + beta * Laplacian_h) x = rhs`` exactly by per-axis transforms.

    ``kinds[a]`` is one of "fft", "dct2", "dst2", "dct4", "dst4", "dst1" and ``n[a]`` the number
    of unknowns on that axis. The singular mode (alpha = 0, all axes fft/dct2) is set to zero,
    which fixes the pressure's free constant. ``mirror_axis0``: axis 0's transform by
    :class:`MirrorTransform` (bitwise mirror symmetry in x; its kind must be dct2, dst2 or dst1).
    """

    def __init__(self, n: tuple[int, int, int], kinds: tuple[str, str, str], h: float, workers: int = -1,
                 mirror_axis0: bool = False):
        self.n = tuple(int(v) for v in n)
        self.kinds = tuple(kinds)
        self.workers = workers
        self.mirror = None
        if mirror_axis0:
            if kinds[0] not in ("dct2", "dst2", "dst1"):
                raise InputError("numerics.mirror_exact", f"the x transform is {kinds[0]}",
                                 "x sides of the same kind, walls or inflow (not periodic, not outflow)")
            self.mirror = MirrorTransform(kinds[0], self.n[0], workers)
        self.fft_axes = tuple(a for a in range(3) if kinds[a] == "fft" and self.n[a] > 1)
        self.real_axes = tuple(a for a in range(3) if kinds[a] != "fft")
        eig_axes = []
        for a in range(3):
            lam = _eigen_1d(kinds[a], self.n[a], h)
            if self.fft_axes and a == self.fft_axes[-1]:
                lam = lam[: self.n[a] // 2 + 1]  # rfftn halves the last transformed axis
            shape = [1, 1, 1]
            shape[a] = lam.size
            eig_axes.append(lam.reshape(shape))
        self.eigen = eig_axes[0] + eig_axes[1] + eig_axes[2]
        self._cache: dict = {}

    def _inverse_symbol(self, alpha: float, beta: float) -> np.ndarray:
        key = (alpha, beta)
        inv = self._cache.get(key)
        if inv is None:
            sym = alpha + beta * self.eigen
            with np.errstate(divide="ignore"):
                inv = np.where(np.abs(sym) > 1e-300, 1.0 / np.where(sym == 0, 1.0, sym), 0.0)
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = inv
        return inv

    def solve(self, rhs: np.ndarray, alpha: float, beta: float) -> np.ndarray:
        x = np.asarray(rhs, dtype=float)
        for a in self.real_axes:
            if self.n[a] == 1 and self.kinds[a] == "fft":
                continue
            if a == 0 and self.mirror is not None:
                x = self.mirror.forward(x)
                continue
            fam, typ = _REAL[self.kinds[a]]
            x = (sfft.dct if fam == "dct" else sfft.dst)(x, type=typ, axis=a, norm="ortho", workers=self.workers)
        if self.fft_axes:
            xh = sfft.rfftn(x, axes=self.fft_axes, workers=self.workers)
            xh *= self._inverse_symbol(alpha, beta)
            x = sfft.irfftn(xh, s=[self.n[a] for a in self.fft_axes], axes=self.fft_axes, workers=self.workers)
        else:
            x = x * self._inverse_symbol(alpha, beta)
        for a in reversed(self.real_axes):
            if a == 0 and self.mirror is not None:
                x = self.mirror.inverse(x)
                continue
            fam, typ = _REAL[self.kinds[a]]
            x = (sfft.idct if fam == "dct" else sfft.idst)(x, type=typ, axis=a, norm="ortho", workers=self.workers)
        return x


def pressure_kinds(grid: Grid) -> tuple[str, str, str]:
    """Transform per axis for the cell-centred pressure correction: walls and inflow are
    Neumann (the normal velocity is given), outflow is Dirichlet (p = 0 on the face)."""
    kinds = []
    for a in range(3):
        lo, hi = grid.boundaries[a]
        if lo == PERIODIC:
            kinds.append("fft")
            continue
        kinds.append(_cell_centred_kind(lo == OUTFLOW, hi == OUTFLOW))
    return tuple(kinds)


def _cell_centred_kind(dirichlet_low: bool, dirichlet_high: bool) -> str:
    """The real transform of cell-centred unknowns with a Dirichlet (ghost = -interior) or
    Neumann (ghost = interior) closure on each side."""
    return {(False, False): "dct2", (False, True): "dct4", (True, False): "dst4",
            (True, True): "dst2"}[(dirichlet_low, dirichlet_high)]


def velocity_kinds(grid: Grid, comp: int) -> tuple[tuple[str, str, str], tuple[int, int, int]]:
    """Transforms and unknown counts for the Helmholtz problem of component ``comp``.

    Along its own axis the unknowns are the interior faces 1..n-1 (dst1): the boundary faces
    hold the wall or inflow value, or on an outflow side the previous step's value (lagged; the
    face is reset to the zero-gradient value after the solve and the projection corrects it).
    Across the other axes the unknowns are cells: Dirichlet at the half-point on walls and inflow
    sides (ghost = 2 V - interior), Neumann on outflow sides (ghost = interior)."""
    kinds, n = [], []
    for a in range(3):
        na = grid.shape[a]
        if grid.periodic(a):
            kinds.append("fft")
            n.append(na)
        elif a == comp:
            kinds.append("dst1")  # faces 1..n-1 between two given boundary faces
            n.append(na - 1)
        else:
            lo, hi = grid.boundaries[a]
            kinds.append(_cell_centred_kind(lo != OUTFLOW, hi != OUTFLOW))
            n.append(na)
    return tuple(kinds), tuple(n)


def helmholtz_inner_slices(grid: Grid, comp: int) -> tuple[slice, slice, slice]:
    """Padded-array slices of the unknowns of :func:`velocity_kinds` for component ``comp``."""
    return tuple(slice(GHOSTS + (1 if b == comp and not grid.periodic(b) else 0), GHOSTS + grid.shape[b])
                 for b in range(3))


def helmholtz_lifting(grid: Grid, comp: int, u: np.ndarray, homogeneous: bool) -> np.ndarray | None:
    """The known boundary values of ``(I - beta Lap) u = rhs`` moved to the right-hand side, per
    unit beta = theta dt nu: an array over :func:`helmholtz_inner_slices` (None when all zero).

    Normal component: Lap at face 1 holds u_0 / h^2 (u_0 the wall, inflow or lagged outflow
    value). Tangential: the ghost 2 V - x_0 of a wall or inflow side leaves 2 V / h^2."""
    if homogeneous:
        return None
    inner = helmholtz_inner_slices(grid, comp)
    shape = tuple(sl.stop - sl.start for sl in inner)
    lift = None
    h2 = grid.spacing * grid.spacing
    for a in range(3):
        if grid.periodic(a) or grid.shape[a] == 1:
            continue
        others = [b for b in range(3) if b != a]
        for side in range(2):
            kind = grid.boundaries[a][side]
            if a == comp:
                if kind == INFLOW:
                    vals = grid.boundary_values(comp, a)[side][inner[others[0]], inner[others[1]]]
                elif kind == OUTFLOW:
                    face = GHOSTS if side == 0 else GHOSTS + grid.shape[a]
                    idx = [inner[0], inner[1], inner[2]]
                    idx[a] = face
                    vals = u[tuple(idx)]
                else:
                    continue
                weight = 1.0
            else:
                if kind != INFLOW:
                    continue
                vals = grid.boundary_values(comp, a)[side][inner[others[0]], inner[others[1]]]
                weight = 2.0
            if not np.any(vals):
                continue
            if lift is None:
                lift = np.zeros(shape)
            layer = [slice(None)] * 3
            layer[a] = 0 if side == 0 else -1
            lift[tuple(layer)] += weight * vals / h2
    return lift
