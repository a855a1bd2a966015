"""Grain-scale solver: transforms, boundary images, volume fractions, coupling, errors, I/O."""
import numpy as np
import pytest

from damcrack.errors import InputError, SimulationError
from damcrack.grains.cases import build_case
from damcrack.grains.grid import (GHOSTS, INFLOW, OUTFLOW, PERIODIC, WALL, Grid, TransformSolver, fill_ghosts,
                                  pressure_kinds)
from damcrack.grains.particles import Particles
from damcrack.grains.run import make_solver, run_case
from damcrack.grains.solver import FlowSolver, FluidProperties, Numerics

G = GHOSTS


def _laplacian_1d(kind, n, h):
    """Dense 1D operator matching each transform's boundary rule."""
    m = n if kind != "dst1" else n
    A = np.zeros((m, m))
    for i in range(m):
        A[i, i] = -2
        if i > 0:
            A[i, i - 1] = 1
        if i < m - 1:
            A[i, i + 1] = 1
    if kind == "fft":
        A[0, -1] = A[-1, 0] = 1
    if kind in ("dct2", "dct4"):
        A[0, 0] = -1  # Neumann low: ghost = interior
    if kind in ("dct2", "dst4"):
        A[-1, -1] = -1  # Neumann high
    if kind in ("dst2", "dst4"):
        A[0, 0] = -3  # Dirichlet low on the face: ghost = -interior
    if kind in ("dst2", "dct4"):
        A[-1, -1] = -3
    return A / h**2


def _helmholtz_problem(kinds, n, h, alpha, beta, rng):
    """A random x and rhs = (alpha + beta L) x with L the dense 3D operator of the transforms."""
    ops = [_laplacian_1d(k, m, h) for k, m in zip(kinds, n)]
    eye = [np.eye(m) for m in n]
    L = (np.kron(np.kron(ops[0], eye[1]), eye[2]) + np.kron(np.kron(eye[0], ops[1]), eye[2])
         + np.kron(np.kron(eye[0], eye[1]), ops[2]))
    x = rng.standard_normal(n)
    return x, (alpha * x.ravel() + beta * L @ x.ravel()).reshape(n)


@pytest.mark.parametrize("kinds", [("fft", "dct2", "fft"), ("dst2", "dct4", "fft"), ("dst4", "dst1", "dct2")])
def test_transform_solver_inverts_the_discrete_operator(kinds):
    n = (6, 5, 4)
    h = 0.3
    alpha, beta = 1.0, -0.7
    x, rhs = _helmholtz_problem(kinds, n, h, alpha, beta, np.random.default_rng(0))
    got = TransformSolver(n, kinds, h).solve(rhs, alpha, beta)
    assert np.allclose(got, x, atol=1e-10)


@pytest.mark.parametrize("kinds", [("dct2", "dst1", "fft"), ("dst2", "dct2", "fft"), ("dst1", "dst2", "dct2")])
@pytest.mark.parametrize("nx", [6, 7])
def test_mirror_transform_inverts_the_operator_and_keeps_mirror_symmetry_to_the_bit(kinds, nx):
    n = (nx, 5, 4)
    h = 0.3
    alpha, beta = 1.0, -0.7
    rng = np.random.default_rng(1)
    x, rhs = _helmholtz_problem(kinds, n, h, alpha, beta, rng)
    solver = TransformSolver(n, kinds, h, mirror_axis0=True)
    assert np.allclose(solver.solve(rhs, alpha, beta), x, atol=1e-10)
    for sign in (1.0, -1.0):  # symmetric and antisymmetric data in x stay so, to the last bit
        r = rng.standard_normal(n)
        r = r + sign * r[::-1]
        y = solver.solve(r, alpha, beta)
        assert np.array_equal(y, sign * y[::-1])
    with pytest.raises(InputError, match="mirror_exact"):
        TransformSolver(n, ("fft", "dct2", "fft"), h, mirror_axis0=True)


@pytest.mark.parametrize("kind", ["dct2", "dst2", "dst1"])
def test_mirror_transform_halves_are_fast_transforms_where_standard(kind):
    """A DCT-II or DST-II of even length and a DST-I of odd length split into two standard
    half-length transforms (O(N log N)); the other parities keep the dense halves. Both match
    scipy's orthonormal transform and commute with the mirror to the bit."""
    import scipy.fft as sfft

    from damcrack.grains.grid import MirrorTransform

    rng = np.random.default_rng(3)
    fn, typ = (sfft.dst, 1) if kind == "dst1" else ((sfft.dct, 2) if kind == "dct2" else (sfft.dst, 2))
    for n in (119, 120, 480, 481):
        t = MirrorTransform(kind, n)
        assert t.fast == ((n % 2 == 1) if kind == "dst1" else (n % 2 == 0)), (kind, n)
        x = rng.standard_normal((n, 6))
        y = t.forward(x)
        assert np.abs(y - fn(x, type=typ, axis=0, norm="ortho")).max() < 1e-13
        assert np.abs(t.inverse(y) - x).max() < 1e-13
        assert np.array_equal(t.forward(x[::-1]), (-1.0) ** np.arange(n)[:, None] * y)
        assert np.array_equal(t.inverse(y * (-1.0) ** np.arange(n)[:, None]), t.inverse(y)[::-1])


def test_exact_sum_is_correctly_rounded_and_independent_of_the_order():
    import math

    from damcrack.grains.kernels import exact_sum

    rng = np.random.default_rng(2)
    for trial in range(200):
        v = rng.standard_normal(40) * 10.0 ** rng.integers(-20, 20, size=40)
        v = np.concatenate([v, -v[:15], [1.0, 1e100, 1.0, -1e100]])
        total = exact_sum(v, v.size)
        assert total == math.fsum(v)
        assert exact_sum(v[rng.permutation(v.size)], v.size) == total
        assert exact_sum(-v, v.size) == -total
    pairs = rng.standard_normal(30)
    assert exact_sum(np.concatenate([pairs, -pairs[::-1]]), 60) == 0.0  # a plain sum is not 0 here
    assert exact_sum(np.zeros(0), 0) == 0.0


def _mirror_gaps(s):
    p = s.particles
    return (float(np.abs(s.u[0] + s.u[0][::-1]).max()), float(np.abs(s.u[1] - s.u[1][::-1]).max()),
            float(np.abs(p.velocity[:, 0]).max()), float(np.abs(p.omega[:, 2]).max()))


def test_in_line_dkt_release_stays_mirror_symmetric_to_the_bit():
    """Two disks released in line on the channel's mid-plane (issue 7's grains.dkt): with
    ``mirror_exact`` (the case's default) the flow and the disks stay mirror-symmetric to the
    last bit; with the plain arithmetic the same steps break the symmetry at round-off (the
    seed the tumbling instability amplifies to millimetres by 6 s)."""
    plain = None
    for mirror in (1, 0):
        s = make_solver(build_case("dkt", {"offset_m": 0.0, "cells_per_diameter": 11, "mirror_exact": mirror}))
        assert s.particles.position[0, 0] == 0.5 * s.grid.shape[0] * s.grid.spacing
        for _ in range(25):
            s.step()
        assert s.particles.velocity[:, 1].min() < -1e-4  # falling
        if mirror:
            assert _mirror_gaps(s) == (0.0, 0.0, 0.0, 0.0)
            assert np.all(s.particles.position[:, 0] == 0.5 * s.grid.shape[0] * s.grid.spacing)
        else:
            plain = _mirror_gaps(s)
    assert max(plain) > 0.0
    with pytest.raises(InputError, match="mirror_exact"):
        FlowSolver(Grid((8, 8, 1), 0.1, boundaries=((WALL, WALL), (WALL, WALL), (PERIODIC, PERIODIC))),
                   FluidProperties(1000.0, 1e-3), Particles([[0.4, 0.4, 0.0]], 0.25, 1100.0, True),
                   numerics=Numerics(constraint="exact", viscous="backward-euler", mirror_exact=True))


def test_mirror_exact_keeps_two_spheres_in_a_closed_box_symmetric_in_3d():
    """The same in 3D: two spheres on the box's x mid-plane, one above the other, falling with
    contacts; u_x antisymmetric, u_y and u_z symmetric, no sideways motion and no spin about y
    or z, to the bit (and not so with the plain arithmetic)."""
    from damcrack.grains.contacts import ContactMaterial

    h = 1e-4
    g = Grid((20, 20, 40), h, boundaries=((WALL, WALL), (WALL, WALL), (WALL, WALL)))
    mid = 0.5 * 20 * h
    gaps = {}
    for mirror in (True, False):
        parts = Particles([[mid, 0.00093, 0.0025], [mid, 0.00107, 0.0031]], 0.0003, 1100.0, False)
        s = FlowSolver(g, FluidProperties(1000.0, 1e-3), parts, gravity=(0.0, 0.0, -9.81),
                       numerics=Numerics(constraint="blend", mirror_exact=mirror),
                       contacts=ContactMaterial(model="linear", normal_stiffness=10.0, restitution=0.5, friction=0.1))
        for _ in range(30):
            s.step()
        p = s.particles
        assert p.velocity[:, 2].max() < -0.01
        gaps[mirror] = (float(np.abs(s.u[0] + s.u[0][::-1]).max()), float(np.abs(s.u[1] - s.u[1][::-1]).max()),
                        float(np.abs(s.u[2] - s.u[2][::-1]).max()), float(np.abs(p.velocity[:, 0]).max()),
                        float(np.abs(p.omega[:, 1:]).max()))
    assert gaps[True] == (0.0,) * 5
    assert max(gaps[False]) > 0.0


def test_pressure_kinds_follow_the_boundaries():
    g = Grid((8, 8, 8), 1.0, boundaries=((INFLOW, OUTFLOW), (WALL, WALL), (PERIODIC, PERIODIC)))
    assert pressure_kinds(g) == ("dct4", "dct2", "fft")


def test_wall_image_gives_zero_velocity_on_the_wall():
    g = Grid((6, 5, 1), 0.1, boundaries=((PERIODIC, PERIODIC), (WALL, WALL), (PERIODIC, PERIODIC)))
    u = np.zeros(g.component_shape(0))
    u[G:G + 7, G:G + 5, G] = np.random.default_rng(1).random((7, 5))
    fill_ghosts(g, 0, u)
    assert np.allclose(0.5 * (u[:, G - 1] + u[:, G]), 0.0)  # tangential u on the low wall
    v = np.zeros(g.component_shape(1))
    v[G:G + 6, G + 1:G + 5, G] = 1.0
    fill_ghosts(g, 1, v)
    assert np.all(v[:, G] == 0.0) and np.all(v[:, G + 5] == 0.0)  # normal v on both walls
    assert np.allclose(u[G + 6], u[G])  # periodic duplicate face


@pytest.mark.parametrize("ndim", [2, 3])
def test_volume_fractions_integrate_to_the_particle_volume(ndim):
    n = 32
    h = 1.0 / n
    g = Grid((n, n, n if ndim == 3 else 1), h)
    p = Particles([[0.43, 0.51, 0.47]], 0.2, 2000.0, True)
    s = FlowSolver(g, FluidProperties(1000.0, 1e-3), p)
    s._update_boxes()
    for c in range(ndim):
        k0, m = s.face_starts[c], s.face_counts[c]
        vol = s.face_frac[k0:k0 + m].sum() * g.cell_volume
        assert vol == pytest.approx(p.volume[0], rel=2e-3)


def test_bad_inputs_name_their_field():
    g = Grid((16, 16, 1), 0.01, boundaries=((WALL, WALL), (WALL, WALL), (PERIODIC, PERIODIC)))
    fl = FluidProperties(1000.0, 1e-3)
    with pytest.raises(InputError, match=r"particles\[0\].position"):
        FlowSolver(g, fl, Particles([[0.005, 0.08, 0]], 0.02, 2000.0, False))
    with pytest.raises(InputError, match="cells per diameter"):
        FlowSolver(g, fl, Particles([[0.08, 0.08, 0]], 0.015, 2000.0, False))
    with pytest.raises(InputError, match="overlap"):
        FlowSolver(g, fl, Particles([[0.06, 0.08, 0], [0.09, 0.08, 0]], 0.02, 2000.0, False))
    with pytest.raises(InputError, match="numerics.cfl"):
        FlowSolver(g, fl, numerics=Numerics(cfl=0.9))
    with pytest.raises(InputError, match="numerics.constraint"):  # the exact multiplier needs implicit viscosity
        FlowSolver(Grid((8, 8, 1), 0.1, boundaries=((INFLOW, OUTFLOW), (WALL, WALL), (PERIODIC, PERIODIC))), fl,
                   numerics=Numerics(constraint="exact", viscous="explicit"))
    with pytest.raises(InputError, match="parameters.solid_fraction"):
        build_case("cubic-array", {"solid_fraction": 0.9})
    with pytest.raises(InputError, match="parameters.bogus"):
        build_case("settling", {"bogus": 1})


def test_divergence_is_reported_with_the_last_good_time_and_state(tmp_path):
    g = Grid((8, 8, 1), 0.1)
    s = FlowSolver(g, FluidProperties(1.0, 0.01))
    s.failure_state_path = tmp_path / "failed.npz"
    for _ in range(3):
        s.step(0.01)
    s.u[0][G + 2, G + 2, G] = np.nan
    with pytest.raises(SimulationError, match="NaN") as exc:
        s.step()
    assert exc.value.time == pytest.approx(0.0)  # the snapshot before the corrupted steps
    assert (tmp_path / "failed.npz").is_file()
    with np.load(tmp_path / "failed.npz") as d:
        assert np.isfinite(d["u0"]).all()


def _settling_solver():
    case = build_case("settling", {"cells_per_diameter": 8, "end_time_s": 0.05})
    return case, make_solver(case)


def test_checkpoint_resume_reproduces_the_continuous_run(tmp_path):
    case, a = _settling_solver()
    for _ in range(12):
        a.step()
    _, b = _settling_solver()
    for _ in range(6):
        b.step()
    b.save_state(tmp_path / "c.npz")
    _, c = _settling_solver()
    c.load_state(tmp_path / "c.npz")
    for _ in range(6):
        c.step()
    assert np.allclose(c.particles.position, a.particles.position, rtol=0, atol=1e-15)
    assert np.allclose(c.u[1], a.u[1], rtol=0, atol=1e-15)


def test_disk_starts_to_fall_with_buoyant_weight_and_added_mass_bounds():
    case, s = _settling_solver()
    s.step(1e-4)
    s.step(1e-4)
    a = -s.particles.velocity[0, 1] / 2e-4
    g = 9.81
    # between the added-mass value (rho_s - rho_f) g / (rho_s + rho_f) and the bare (1 - rho_f/rho_s) g
    assert 0.25 * g / 2.25 * 0.95 <= a <= 0.2 * g * 1.001
    assert abs(s.particles.velocity[0, 0]) < 1e-12  # symmetric release: no sideways drift


def test_neutrally_buoyant_fixed_bed_drag_balances_the_driving_force():
    case = build_case("cubic-array", {"solid_fraction": 0.125, "cells_per_diameter": 8})
    s, sm = run_case(case)
    assert sm["drag_balance_relative_error"] < 1e-6
    assert sm["max_divergence_per_s"] * s.grid.spacing / max(sm["superficial_velocity_m_per_s"][0], 1e-300) < 1e-10


@pytest.mark.parametrize("mode", ["blend", "exact"])
def test_free_disk_accelerates_within_the_added_mass_bounds(mode):
    """After 5 ms from rest: below the bare buoyant acceleration (1 - rho_f/rho_s) g, and not
    below half the potential-flow added-mass value (rho_s - rho_f) g / (rho_s + rho_f) (the
    Basset drag slows it further)."""
    case = build_case("settling", {"cells_per_diameter": 8, "constraint": mode})
    s = make_solver(case)
    for _ in range(5):
        s.step(1e-3)
    v = -s.particles.velocity[0, 1]
    assert 0.5 * 0.25 * 9.81 / 2.25 * 5e-3 < v < 0.2 * 9.81 * 5e-3
    assert abs(s.particles.velocity[0, 0]) < 1e-5 * v  # symmetric release: (almost) no sideways drift


def test_parabolic_inflow_profile_is_the_discrete_poiseuille_profile():
    """The inflow face values are U 4 s (1 - s) at the cell centres across the channel, zero
    transverse velocity on the walls, and the inflow flux is the midpoint sum
    U H (2/3 + 1/(3 n^2))."""
    n, h, U = 10, 0.1, 0.3
    inflow = np.zeros((3, 2, 3))
    inflow[0, 0, 0] = U
    g = Grid((6, n, 1), h, boundaries=((INFLOW, OUTFLOW), (WALL, WALL), (PERIODIC, PERIODIC)), inflow_velocity=inflow,
             inflow_profile={(0, 0): "parabolic"})
    u = np.full(g.component_shape(0), 7.0)
    fill_ghosts(g, 0, u)
    s = (np.arange(n) + 0.5) / n
    assert np.allclose(u[G, G:G + n, G], U * 4 * s * (1 - s), rtol=0, atol=1e-15)
    assert u[G, G:G + n, G].sum() * h == pytest.approx(U * n * h * (2 / 3 + 1 / (3 * n * n)), rel=1e-13)
    v = np.full(g.component_shape(1), 7.0)
    fill_ghosts(g, 1, v)
    assert np.all(v[:, G, G] == 0.0) and np.all(v[:, G + n, G] == 0.0)  # the walls
    with pytest.raises(ValueError, match="not an inflow side"):
        Grid((6, n, 1), h, boundaries=((INFLOW, OUTFLOW), (WALL, WALL), (PERIODIC, PERIODIC)),
             inflow_profile={(1, 0): "parabolic"})
    moving = np.zeros((3, 2, 3))
    moving[1, 0, 0] = U  # a velocity on a wall side would be ignored: it is refused
    with pytest.raises(ValueError, match="wall side, which is at rest"):
        Grid((6, n, 1), h, boundaries=((INFLOW, OUTFLOW), (WALL, WALL), (PERIODIC, PERIODIC)), inflow_velocity=moving)


def _channel_steady_state(viscous, dt, pressure_correction="auto", steps=1000):
    """Plane Poiseuille flow through a parabolic inflow and an outflow side (32 x 8 cells):
    the x-velocity on the faces after ``steps`` steps of ``dt``."""
    nx, ny, U = 32, 8, 1.0
    inflow = np.zeros((3, 2, 3))
    inflow[0, 0, 0] = U
    g = Grid((nx, ny, 1), 1.0 / ny, boundaries=((INFLOW, OUTFLOW), (WALL, WALL), (PERIODIC, PERIODIC)),
             inflow_velocity=inflow, inflow_profile={(0, 0): "parabolic"})
    s = FlowSolver(g, FluidProperties(1.0, 0.2), numerics=Numerics(viscous=viscous, dt_max=dt,
                                                                    pressure_correction=pressure_correction))
    for _ in range(steps):
        s.step(dt)
    return s.u[0][G:G + nx + 1, G:G + ny, G].copy()


def test_implicit_viscosity_on_open_sides_has_the_explicit_steady_state():
    """The transform solve with lifted inflow/wall/outflow values and the incremental pressure
    correction reaches the steady state of forward Euler whatever the step; the non-incremental
    form misses it by its splitting error theta dt nu Lap grad(p)."""
    # 15 s is 30 decay times of the slowest viscous mode, H^2 / (pi^2 nu)
    explicit = _channel_steady_state("explicit", 0.009, steps=1667)
    for viscous, dt in (("crank-nicolson", 0.06), ("backward-euler", 0.1)):  # 3 and 6.7 x the explicit step
        implicit = _channel_steady_state(viscous, dt, steps=int(15 / dt))
        assert np.abs(implicit - explicit).max() < 1e-8  # measured 2e-13 (CN) and 1.6e-9 (BE, still settling)
    lagged = _channel_steady_state("crank-nicolson", 0.06, "non-incremental", steps=250)
    assert np.abs(lagged - explicit).max() > 1e-4


def test_schafer_turek_cylinder_drag_at_20_cells_per_diameter():
    """Benchmark 2D-1 (Re = 20) at D/h = 20 with the report's correction and Crank-Nicolson
    viscosity: the drag coefficient averaged over the last second within 3 % of the reference
    5.5795 (measured 5.488, -1.6 %), a steady mean (two windows agree to 1 %) and a lift far below
    the drag."""
    _, sm = run_case(build_case("cylinder-channel", {"cells_per_diameter": 20, "end_time_s": 3.0}))
    assert sm["drag_coefficient"] == pytest.approx(5.5795, rel=0.03)
    assert sm["drag_coefficient_previous_window"] == pytest.approx(sm["drag_coefficient"], rel=0.01)
    assert abs(sm["lift_coefficient"]) < 0.02


def test_fixed_sphere_in_a_stream_is_steady_symmetric_and_confined():
    """``sphere-stream`` at Re = 10 with the exact multiplier, d/h = 4 in a 4 d box: the drag is
    steady (two windows of 2 d/U agree to 0.1 %), has no lift, and exceeds the unbounded value of
    Clift, Grace & Weber (4.258) by the box's confinement, by less than 30 % (measured 5.153,
    +21 %; the validation case corrects the 6 d box at d/h = 8 for it)."""
    _, sm = run_case(build_case("sphere-stream", {"reynolds": 10, "cells_per_diameter": 4, "width": 4, "length": 8,
                                                  "end_time_s": 0.8, "window_s": 0.2}))
    cd, ref = sm["drag_coefficient"], sm["clift_grace_weber_drag_coefficient"]
    assert ref == pytest.approx(4.2584, rel=1e-4)
    assert sm["drag_coefficient_previous_window"] == pytest.approx(cd, rel=1e-3)
    assert abs(sm["lift_coefficient"]) < 1e-3 * cd
    assert 1.0 < cd / ref < 1.3


def test_domain_extrapolation_recovers_a_power_law():
    from damcrack.grains.diagnostics import domain_extrapolation

    fit = domain_extrapolation([6, 9, 12], [4 + 3 * w**-2.4 for w in (6, 9, 12)])
    assert fit["order"] == pytest.approx(2.4, rel=1e-9) and fit["limit"] == pytest.approx(4.0, rel=1e-12)
    assert np.isnan(domain_extrapolation([6, 9, 12], [1.0, 2.0, 3.0])["order"])  # not converging: no fit
    # a value that grows with the box (a settling speed, grains.settling_schiller_naumann)
    rising = domain_extrapolation([8, 12, 16], [12.4 - 20 * w**-2.6 for w in (8, 12, 16)])
    assert rising["order"] == pytest.approx(2.6, rel=1e-9) and rising["limit"] == pytest.approx(12.4, rel=1e-12)
    assert rising["factor_at_first"] > 1.0


def test_settling_frame_drag_balances_at_a_lower_reynolds_number():
    """The disk held in its own frame: the drag grows with Re (at 17.3 it exceeds the buoyant
    weight; at 8 it is below it)."""
    fast = run_case(build_case("settling-frame", {"cells_per_diameter": 8, "reynolds": 17.3, "end_time_s": 0.6,
                                                  "window_s": 0.2}))[1]
    slow = run_case(build_case("settling-frame", {"cells_per_diameter": 8, "reynolds": 8.0, "end_time_s": 0.6,
                                                  "window_s": 0.2}))[1]
    assert slow["drag_over_buoyant_weight"] < 1.0 < fast["drag_over_buoyant_weight"]
    assert fast["particle_reynolds"] == pytest.approx(17.3)


def test_cli_runs_a_canned_case_and_writes_readable_outputs(tmp_path):
    import xarray as xr

    from damcrack.cli import main

    out = tmp_path / "ca"
    assert main(["grains", "run", "cubic-array", "--set", "cells_per_diameter=6", "--out", str(out), "--quiet"]) == 0
    for f in ("summary.json", "history.nc", "field.vtk", "field.png", "profile.csv", "checkpoint.npz"):
        assert (out / f).is_file(), f
    head = (out / "field.vtk").read_bytes()[:200].decode("ascii", "replace")
    assert "STRUCTURED_POINTS" in head and "DIMENSIONS" in head
    with xr.open_dataset(out / "history.nc") as ds:
        assert ds["hydrodynamic_force"].shape[1:] == (1, 3)
    assert main(["grains", "run", "cubic-array", "--set", "solid_fraction=2", "--out", str(out), "--quiet"]) == 2


def _channel_toml(nx: int, ny: int) -> str:
    """[grid] and [fluid] of a body-force-driven 2D channel, 0.1 mm cells, walls at y = 0 and ny h."""
    return f"""
[grid]
cells = [{nx}, {ny}]
spacing_m = 1e-4
boundaries = {{ x = ["periodic", "periodic"], y = ["wall", "wall"] }}

[fluid]
viscosity_pa_s = 1e-3
body_force_pa_per_m = [10.0, 0.0, 0.0]
"""


def test_custom_scenario_file(tmp_path):
    from damcrack.cli import main

    toml = tmp_path / "box.toml"
    toml.write_text(_channel_toml(24, 24) + """
[[particles]]
center_m = [1.2e-3, 1.2e-3]
radius_m = 4e-4
fixed = true

[run]
max_steps = 20
""")
    assert main(["grains", "run", str(toml), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    bad = tmp_path / "bad.toml"
    bad.write_text('case = "cubic-array"\n[grid]\ncells = [8, 8]\nspacing_m = 0.1\n')
    assert main(["grains", "run", str(bad), "--out", str(tmp_path / "o2"), "--quiet"]) == 2
    still = tmp_path / "still.toml"  # a velocity on a wall side: an error naming the field, not ignored
    still.write_text(_channel_toml(24, 24).replace('y = ["wall", "wall"] }',
                                                   'y = ["wall", "wall"] }\ninflow_velocity_m_per_s = { y_low = [0.1, 0, 0] }'))
    assert main(["grains", "run", str(still), "--out", str(tmp_path / "o3"), "--quiet"]) == 2


def test_dense_random_bed_reaches_steady_state():
    """Touching spheres (porosity 0.45): the near-contact rows keep GMRES converging and the
    bed reaches steady state with the drag balancing the body force."""
    from damcrack.grains.cases import build_case
    from damcrack.grains.run import run_case

    s, sm = run_case(build_case("packed-bed", {"porosity": 0.45, "count": 12, "cells_per_diameter": 8, "seed": 2}))
    assert sm["stopped_by"] == "steady"
    assert sm["drag_balance_relative_error"] < 1e-6
    assert s.direct_rows > 0
    assert 60 < sm["ergun_friction_coefficient_K"] < 300  # coarse grid, 12 spheres: a sanity bracket only


def test_settling_box_width_and_terminal_speed_check():
    """The 3D settling case in a box wider than the report's (grains.settling_schiller_naumann
    measures the walls' effect this way): the grid follows the width, the sphere starts at the
    box's centre line and falls, and the summary says how much the speed still changes."""
    case = build_case("settling", {"dimension": 3, "cells_per_diameter": 4, "width_m": 0.015, "end_time_s": 0.02})
    h = 0.0025 / 4
    assert case.grid.shape == (24, 96, 24)
    assert case.particles.position[0, 0] == pytest.approx(12 * h) and case.particles.position[0, 2] == pytest.approx(12 * h)
    _, sm = run_case(case)
    assert sm["final_particle_reynolds"] > 0.5
    assert 0.0 < sm["speed_change_last_tenth"] < 0.5  # still accelerating after 0.02 s
    with pytest.raises(InputError, match="width_m"):
        build_case("settling", {"width_m": 0.005})


def test_free_sphere_settles_in_a_tube_with_zero_net_flow():
    """A free particle with tube walls and a prescribed flow rate in the exact multiplier (the
    tube's owner row and the flow-rate unknown used to break it): a coarse sphere settles, and
    after a few steps its velocity is near Stokes / Haberman-Sayre (loose here: 4 cells per
    diameter; the validation row runs 8)."""
    from damcrack.validation.grains_cases import settling_in_tube_run

    r = settling_in_tube_run(0.25, cells_per_diameter=4, steps=4)
    assert r["solver"].particles.velocity[0, 2] < 0
    assert 0.8 < r["ratio"] < 1.2


@pytest.mark.parametrize("shape", ["ellipse", "square", "triangle"])
def test_non_spherical_fractions_integrate_to_the_area_and_its_moments(shape):
    """2D ellipse and convex polygons, rotated: the face fractions sum to the section area and
    their first moment about the centroid vanishes; the polar moment matches the closed form."""
    n, h = 64, 1.0 / 64
    g = Grid((n, n, 1), h)
    centre = [[0.47, 0.52, 0.0]]
    if shape == "ellipse":
        p = Particles.ellipses(centre, [0.2, 0.1], 1000.0, True, angle=0.7)
        area, polar = np.pi * 0.02, np.pi * 0.02 * (0.04 + 0.01) / 4
    else:
        k = 4 if shape == "square" else 3
        phi = np.arange(k) * 2 * np.pi / k
        verts = 0.2 * np.column_stack([np.cos(phi), np.sin(phi)]) + [0.05, -0.02]  # off-centre on purpose
        p = Particles.polygons(centre, verts, 1000.0, True, angle=0.3)
        area = 0.5 * k * 0.04 * np.sin(2 * np.pi / k)
        side = 2 * 0.2 * np.sin(np.pi / k)
        polar = area * side**2 * (1 + 3 / np.tan(np.pi / k) ** 2) / 24  # regular k-gon about its centre
    assert p.section_area[0] == pytest.approx(area, rel=1e-12)
    assert p.section_polar[0] == pytest.approx(polar, rel=1e-12)
    s = FlowSolver(g, FluidProperties(1000.0, 1e-3), p, numerics=Numerics(subsamples=8))
    s._update_boxes()
    for c in range(2):
        _, f, r = s.face_list(0, c)
        assert f.sum() * h * h == pytest.approx(area, rel=3e-3)
        assert abs((f[:, None] * r[:, :2]).sum(axis=0)).max() * h * h < 1e-3 * area * 0.2
        assert (f * (r[:, :2] ** 2).sum(axis=1)).sum() * h * h == pytest.approx(polar, rel=1e-2)
    frac = s.solid_fraction()
    assert frac.sum() * h * h == pytest.approx(area, rel=3e-3)


def test_polygon_and_ellipse_inputs():
    from damcrack.grains.particles import polygon_properties

    with pytest.raises(ValueError, match="not convex"):
        polygon_properties([[0, 0], [2, 0], [1, 0.3], [2, 2], [0, 2]])
    with pytest.raises(ValueError, match="zero area"):
        polygon_properties([[0, 0], [1, 1], [2, 2]])
    planes_cw = polygon_properties([[0, 0], [0, 1], [1, 1], [1, 0]])[0]  # clockwise input
    assert (planes_cw[:, 2] > 0).all()
    g3 = Grid((16, 16, 16), 0.01)
    fl = FluidProperties(1000.0, 1e-3)
    ell = Particles.ellipses([[0.08, 0.08, 0.08]], [0.03, 0.02], 1000.0)
    with pytest.raises(InputError, match="particles.shape"):
        FlowSolver(g3, fl, ell)
    g2 = Grid((16, 16, 1), 0.01)
    with pytest.raises(InputError, match="contacts"):
        from damcrack.grains.contacts import ContactMaterial

        FlowSolver(g2, fl, Particles.ellipses([[0.08, 0.08, 0]], [0.03, 0.02], 1000.0),
                   contacts=ContactMaterial(model="linear", normal_stiffness=10.0))
    with pytest.raises(InputError, match="cells per"):  # 2 x 0.015 / 0.01 = 3 cells across the minor axis
        FlowSolver(g2, fl, Particles.ellipses([[0.08, 0.08, 0]], [0.04, 0.015], 1000.0))
    with pytest.raises(InputError, match="parameters.shape"):
        build_case("shear-rotation", {"shape": "star"})


def test_custom_scenario_with_an_ellipse_and_a_polygon(tmp_path):
    from damcrack.cli import main

    toml = tmp_path / "shapes.toml"
    toml.write_text(_channel_toml(48, 32) + """
[[particles]]
shape = "ellipse"
center_m = [1.2e-3, 1.6e-3]
semi_axes_m = [6e-4, 3e-4]
angle_deg = 30
density_kg_per_m3 = 1500

[[particles]]
shape = "polygon"
center_m = [3.4e-3, 1.6e-3]
vertices_m = [[0, 0], [8e-4, 0], [4e-4, 7e-4]]
fixed = true

[run]
max_steps = 10
""")
    assert main(["grains", "run", str(toml), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    import xarray as xr

    with xr.open_dataset(tmp_path / "o" / "history.nc") as ds:
        q = ds["orientation"].values[-1]
    assert q.shape == (2, 4)
    assert 2 * np.degrees(np.arctan2(q[0, 3], q[0, 0])) != pytest.approx(30.0, abs=1e-12)  # the ellipse turned
    bad = tmp_path / "bad.toml"
    bad.write_text(toml.read_text().replace("semi_axes_m = [6e-4, 3e-4]", "radius_m = 3e-4"))
    assert main(["grains", "run", str(bad), "--out", str(tmp_path / "o2"), "--quiet"]) == 2


def test_ellipse_in_shear_follows_jeffery_at_8_cells_per_diameter():
    """Coarse and short: the rotation rate with the major axis along the flow and across it
    (Jeffery: G/(r^2 + 1) and G r^2/(r^2 + 1)); the full half turn is grains.jeffery_ellipse."""
    _, sm = run_case(build_case("shear-rotation", {"shape": "ellipse", "cells_per_diameter": 8, "turns": 0.55}))
    rot = sm["rotation"]
    assert rot["half_turn_time"] == pytest.approx(rot["jeffery_half_turn_time"], rel=0.05)
    bins, jeffery = np.array(rot["bin_rates_over_half_rate"]), np.array(rot["jeffery_bin_rates_over_half_rate"])
    assert bins.max() / bins.min() == pytest.approx(jeffery.max() / jeffery.min(), rel=0.15)  # 3.39


def test_body_surface_is_the_closest_point_of_ellipses_and_polygons():
    from damcrack.grains.kernels import _body_surface
    from damcrack.grains.particles import polygon_properties

    rng = np.random.default_rng(3)
    a, b = 2.0, 0.7
    t = np.linspace(0.0, 2 * np.pi, 400_001)
    rim = np.column_stack([a * np.cos(t), b * np.sin(t)])
    square = polygon_properties([[0, 0], [2, 0], [2, 1], [0, 1]])[0]  # [-1, 1] x [-0.5, 0.5] about its centroid
    for _ in range(100):
        x, y = rng.uniform(-a, a), rng.uniform(-b, b)
        if (x / a) ** 2 + (y / b) ** 2 < 1:
            sx, sy, nx, ny, depth = _body_surface(x, y, 1, np.array([a, b]), square, 0)
            assert depth == pytest.approx(np.sqrt(((rim - [x, y]) ** 2).sum(axis=1)).min(), abs=1e-6)
            assert (sx / a) ** 2 + (sy / b) ** 2 == pytest.approx(1.0, abs=1e-12)
            assert np.hypot(nx, ny) == pytest.approx(1.0) and nx * sx / a**2 + ny * sy / b**2 > 0
        x, y = rng.uniform(-1, 1), rng.uniform(-0.5, 0.5)
        sx, sy, nx, ny, depth = _body_surface(x, y, 2, np.array([a, b]), square, 4)
        assert depth == pytest.approx(min(1 - abs(x), 0.5 - abs(y)), abs=1e-14)
        assert max(abs(sx) - 1.0, abs(sy) - 0.5) == pytest.approx(0.0, abs=1e-14)


def test_exact_multiplier_in_2d_keeps_a_sheared_start():
    """Plane Couette flow (moving walls, initial linear profile) past a fixed disk with the exact
    multiplier: the speed stays at the wall speed. The z ghost layers of a 2D run once doubled
    every step here (they were added to themselves), and the step collapsed after 20 steps."""
    case = build_case("shear-rotation", {"shape": "disk", "cells_per_diameter": 8, "turns": 0.1, "constraint": "exact"})
    case.particles.fixed[:] = True
    s = make_solver(case)
    wall = 0.5 * case.info["shear_rate"] * s.grid.lengths[1]
    for _ in range(25):
        s.step()
    assert s.max_velocity() < 1.1 * wall
    assert s.dt_prev == pytest.approx(0.5 * s.grid.spacing / s.max_velocity(), rel=0.05)


def test_free_ellipse_with_the_exact_multiplier_starts_at_jefferys_slow_rate():
    """Ghost points on an ellipse, free body: aligned with the flow it turns at about
    G/(r^2 + 1) (Jeffery; 0.2 G for r = 2), not at a disk's G/2 nor at rest. At this coarse level
    (2.8 cells across the semi-minor axis) it is 0.179 G; the accuracy is in grains.jeffery_exact."""
    _, sm = run_case(build_case("shear-rotation", {"shape": "ellipse", "cells_per_diameter": 8, "turns": 0.04,
                                                   "constraint": "exact", "reynolds": 0.01}))
    rot = sm["rotation"]
    rate = rot["mean_rate_over_half_rate"] * rot["half_rate"]
    assert 0.15 < rate < 0.25


def test_polyhedron_properties_of_a_box_and_a_regular_tetrahedron():
    """Volume and principal moments against the closed forms: a box a x b x c has
    I_x = V (b^2 + c^2) / 12; a regular tetrahedron of edge e, I = V e^2 / 20 about any axis."""
    from damcrack.grains.particles import polyhedron_properties

    box = np.array([[x, y, z] for x in (0, 3) for y in (0, 2) for z in (0, 1)], float)
    pr = polyhedron_properties(box + 5.0)
    assert pr["volume"] == pytest.approx(6.0, rel=1e-12)
    assert np.sort(pr["moments"]) == pytest.approx(np.sort([6 * 5 / 12, 6 * 10 / 12, 6 * 13 / 12]), rel=1e-12)
    assert pr["centroid"] == pytest.approx([6.5, 6.0, 5.5], rel=1e-12)
    assert len(pr["planes"]) == 6  # the hull's 12 triangles merged into 6 faces
    assert pr["inradius"] == pytest.approx(0.5, rel=1e-12)
    assert np.linalg.det(pr["axes"]) == pytest.approx(1.0, rel=1e-12)
    tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    pr = polyhedron_properties(tet)
    assert pr["volume"] == pytest.approx(8 / 3, rel=1e-12)
    assert pr["moments"] == pytest.approx(np.full(3, 8 / 3 * 8 / 20), rel=1e-12)
    inside = polyhedron_properties(np.vstack([tet, [[0.1, 0.0, 0.0]]]))  # not a corner: the same hull
    assert inside["volume"] == pytest.approx(pr["volume"], rel=1e-12)
    assert len(inside["planes"]) == 4
    with pytest.raises(ValueError, match="flat"):
        polyhedron_properties([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])


def test_polyhedron_fractions_integrate_to_its_volume_and_moments():
    """An irregular convex polyhedron, turned about an oblique axis: the cell fractions sum to its
    volume, and their first and second moments give its centroid and world inertia tensor."""
    rng = np.random.default_rng(3)
    verts = rng.normal(size=(14, 3)) * np.array([4e-4, 3e-4, 2.5e-4])
    h, n = 5e-5, 40
    centre = np.array([n * h / 2 + 0.3 * h, n * h / 2 - 0.2 * h, n * h / 2 + 0.1 * h])
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    q = np.concatenate([[np.cos(0.4)], np.sin(0.4) * axis])
    p = Particles.polyhedra([centre], verts, 2000.0, True, orientation=q)
    s = FlowSolver(Grid((n, n, n), h), FluidProperties(1000.0, 1e-3), p, numerics=Numerics(subsamples=6))
    phi = s.solid_fraction()
    assert phi.sum() * h**3 == pytest.approx(p.volume[0], rel=2e-3)
    c = (np.arange(n) + 0.5) * h
    X = np.stack(np.meshgrid(c, c, c, indexing="ij"), axis=-1) - p.position[0]
    assert (phi[..., None] * X).sum(axis=(0, 1, 2)) * h**3 / p.volume[0] == pytest.approx(np.zeros(3), abs=0.02 * h)
    second = np.einsum("ijk,ijka,ijkb->ab", phi, X, X) * h**3
    inertia = p.density[0] * (np.trace(second) * np.eye(3) - second)
    assert inertia == pytest.approx(p.world_inertia()[0], rel=0.01, abs=0.01 * np.abs(inertia).max())


def test_torque_free_asymmetric_polyhedron_keeps_its_angular_momentum_and_energy():
    """Between the fluid's kicks a free body turns with omega = I_world(q)^-1 L: L is kept, and the
    rotational energy L . omega / 2 of a torque-free asymmetric top stays constant (Euler)."""
    box = np.array([[x, y, z] for x in (-3, 3) for y in (-2, 2) for z in (-1, 1)], float) * 1e-4
    g = Grid((24, 24, 24), 5e-5)
    p = Particles.polyhedra([[6e-4, 6e-4, 6e-4]], box, 2000.0)
    s = FlowSolver(g, FluidProperties(1000.0, 1e-3), p)
    p.omega[0] = [3.0, 0.4, 2.0]  # near the intermediate axis' instability: a demanding case
    L0 = p.world_inertia()[0] @ p.omega[0]
    E0 = 0.5 * L0 @ p.omega[0]
    idx = np.array([0])
    for _ in range(400):
        old = p.omega[idx].copy()
        s._move(idx, p.velocity[idx].copy(), 1e-3, old)
    L1 = p.world_inertia()[0] @ p.omega[0]
    assert L1 == pytest.approx(L0, rel=1e-10)
    assert 0.5 * L1 @ p.omega[0] == pytest.approx(E0, rel=0.02)
    assert np.linalg.norm(p.orientation[0]) == pytest.approx(1.0, rel=1e-12)


def test_cube_in_shear_turns_at_half_the_shear_rate():
    """Short and coarse: a free neutrally buoyant cube at the centre of plane Couette flow (3D,
    Re = 0.1, 6 cells per equal-volume diameter) turns at G/2 (Bretherton 1962); the half turn at
    8 cells per diameter is grains.cube_rotation."""
    _, sm = run_case(build_case("shear-rotation", {"shape": "cube", "cells_per_diameter": 6, "turns": 0.08}))
    assert sm["rotation"]["mean_rate_over_half_rate"] == pytest.approx(1.0, abs=0.02)


def test_polyhedron_inputs():
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float) * 1e-3
    fl = FluidProperties(1000.0, 1e-3)
    with pytest.raises(InputError, match="2D"):
        FlowSolver(Grid((32, 32, 1), 1e-4), fl, Particles.polyhedra([[1.6e-3, 1.6e-3, 0]], cube, 2000.0))
    g3 = Grid((24, 24, 24), 1e-4)
    auto = FlowSolver(g3, fl, Particles.polyhedra([[1.2e-3] * 3], cube, 2000.0, True),
                      numerics=Numerics(viscous="backward-euler"))
    assert auto.constraint_mode == "exact"  # a fixed bed with implicit viscosity, as for spheres
    from damcrack.grains.contacts import ContactMaterial

    # polyhedra take contacts (polyhedron_contacts), with spheres in the set too (the linear law)
    mixed = Particles.concatenate([Particles.polyhedra([[0.8e-3] * 3], cube, 2000.0),
                                   Particles(np.array([[2.2e-3] * 3]), 0.3e-3, 2000.0, False)])
    both = FlowSolver(Grid((40, 40, 40), 1e-4), fl, mixed, contacts=ContactMaterial(model="linear",
                                                                                     normal_stiffness=10.0))
    assert both.dem.polyhedra
    from damcrack.grains.dem import DEM

    with pytest.raises(InputError) as err:  # a sphere's contact is on its depth: no volume law
        DEM(mixed, ContactMaterial(model="overlap-volume", normal_stiffness=1e10))
    assert err.value.field == "contacts.model"
    with_contacts = FlowSolver(Grid((40, 40, 40), 1e-4), fl, Particles.polyhedra([[2e-3] * 3], cube, 2000.0),
                               contacts=ContactMaterial(model="linear", normal_stiffness=10.0))
    assert with_contacts.dem.polyhedra


def test_custom_scenario_with_a_polyhedron(tmp_path):
    from damcrack.cli import main

    toml = tmp_path / "poly.toml"
    body = """[grid]
cells = [16, 16, 16]
spacing_m = 1.0e-4

[fluid]
body_force_pa_per_m = [100.0, 0.0, 0.0]

[[particles]]
shape = "polyhedron"
center_m = [8e-4, 8e-4, 8e-4]
vertices_m = [[0, 0, 0], [8e-4, 0, 0], [0, 8e-4, 0], [0, 0, 8e-4], [6e-4, 6e-4, 6e-4]]
angle_deg = 40
rotation_axis = [0, 1, 1]
density_kg_per_m3 = 1200

[run]
max_steps = 5
"""
    toml.write_text(body)
    assert main(["grains", "run", str(toml), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert (tmp_path / "o" / "field.png").stat().st_size > 0
    flat = "vertices_m = [[0, 0, 0], [8e-4, 0, 0], [0, 8e-4, 0], [8e-4, 8e-4, 0], [4e-4, 2e-4, 0]]"
    for wrong, why in (("center_m = [8e-4, 8e-4, 8e-4]", "center_m = [8e-4, 8e-4]"),  # a 2D centre
                       ("[6e-4, 6e-4, 6e-4]]", "[6e-4, 6e-4]]"),  # a 2D vertex
                       (next(l for l in body.splitlines() if l.startswith("vertices_m")), flat),
                       ("rotation_axis = [0, 1, 1]", "rotation_axis = [0, 0, 0]")):
        bad = tmp_path / "bad.toml"
        assert wrong in body
        bad.write_text(body.replace(wrong, why))
        assert main(["grains", "run", str(bad), "--out", str(tmp_path / "o2"), "--quiet"]) == 2, why


def test_polyhedral_sphere_with_the_exact_multiplier_has_the_spheres_drag():
    """A 320-face geodesic polyhedron of the sphere's volume in the simple cubic array (solid
    fraction 0.125, 12 cells per diameter): steady in a few backward-Euler steps, with K (from
    the equal-volume radius) within 1 % of the sphere's at the same resolution (measured -0.53 %;
    with the circumscribed radius it would be -1.7 %; 1280 faces: grains.polyhedral_sphere)."""
    from damcrack.grains.particles import geodesic_sphere, polyhedron_properties

    params = {"solid_fraction": 0.125, "cells_per_diameter": 12}
    _, sphere = run_case(build_case("cubic-array", params))
    case = build_case("cubic-array", params)
    v = geodesic_sphere(2)
    v = v * case.info["radius"] * (4 / 3 * np.pi / polyhedron_properties(v)["volume"]) ** (1 / 3)
    case.particles = Particles.polyhedra(case.particles.position, v, 2500.0, True)
    _, sm = run_case(case)
    assert sm["constraint"] == "exact" and sm["stopped_by"] == "steady" and sm["steps"] <= 8
    assert sm["drag_balance_relative_error"] < 1e-8
    assert sm["zick_homsy_K"] == pytest.approx(sphere["zick_homsy_K"], rel=0.01)


def test_free_cube_with_the_exact_multiplier_keeps_turning_at_half_the_shear_rate():
    """The exact multiplier's rigid-body unknowns with a polyhedron's world inverse inertia: a
    free cube started at G/2 in plane Couette flow keeps that rate over a short run (the half turn
    is in grains.cube_rotation)."""
    _, sm = run_case(build_case("shear-rotation", {"shape": "cube", "cells_per_diameter": 6, "turns": 0.015,
                                                   "constraint": "exact"}))
    assert sm["constraint"] == "exact"
    assert sm["rotation"]["mean_rate_over_half_rate"] == pytest.approx(1.0, abs=0.03)


def test_irregular_packed_bed_and_the_true_overlap_of_polyhedra():
    """Irregular grains (hulls of random points on the packed spheres) reach a steady Stokes
    state with the drag balancing the driving force; the start-up overlap check measures the
    polyhedra themselves, not their bounding spheres."""
    _, sm = run_case(build_case("packed-bed", {"porosity": 0.45, "count": 4, "cells_per_diameter": 8,
                                               "shape": "irregular", "vertices": 30}))
    assert sm["stopped_by"] == "steady" and sm["drag_balance_relative_error"] < 1e-5
    assert sm["porosity"] > 0.45 and 2.0 < sm["kozeny_constant"] < 12.0
    with pytest.raises(InputError, match="parameters.shape"):
        build_case("packed-bed", {"shape": "cubes"})
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * 2e-4
    fl = FluidProperties(1000.0, 1e-3)
    g = Grid((24, 24, 24), 5e-5)
    turned = [np.cos(np.pi / 8), 0.0, 0.0, np.sin(np.pi / 8)]  # 45 degrees about z
    # face to face 2e-6 apart: the bounding spheres (radius 3.5e-4) overlap by 84 %, the cubes not at all
    FlowSolver(g, fl, Particles.polyhedra([[4e-4, 6e-4, 6e-4], [8.02e-4, 6e-4, 6e-4]], cube, 2000.0, True))
    with pytest.raises(InputError, match="overlap"):  # a turned cube's corner 4.3e-5 deep in the other
        FlowSolver(g, fl, Particles.concatenate([
            Particles.polyhedra([[4e-4, 6e-4, 6e-4]], cube, 2000.0, True),
            Particles.polyhedra([[8.4e-4, 6e-4, 6e-4]], cube, 2000.0, True, orientation=turned)]))


def test_checkpoint_resume_of_a_free_turning_polyhedron(tmp_path):
    """A free asymmetric polyhedron (a 3:2:1 box, turned about an oblique axis) settling and
    turning: 3 + 3 steps through a checkpoint give the continuous run's orientation and spin."""
    box = np.array([[x, y, z] for x in (-3, 3) for y in (-2, 2) for z in (-1, 1)], float) * 1e-4
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    q = np.concatenate([[np.cos(0.3)], np.sin(0.3) * axis])

    def solver():
        p = Particles.polyhedra([[8e-4, 8e-4, 8e-4]], box, 2500.0, orientation=q)
        return FlowSolver(Grid((32, 32, 32), 5e-5), FluidProperties(1000.0, 1e-3), p, gravity=(0.0, -9.81, 0.0),
                          body_force=(0.0, -1500.0 * 9.81 * p.volume[0] / (32 * 5e-5) ** 3, 0.0))

    a = solver()
    for _ in range(6):
        a.step()
    b = solver()
    for _ in range(3):
        b.step()
    b.save_state(tmp_path / "c.npz")
    c = solver()
    c.load_state(tmp_path / "c.npz")
    for _ in range(3):
        c.step()
    assert np.abs(a.particles.omega).max() > 0  # it does turn
    assert np.allclose(c.particles.orientation, a.particles.orientation, rtol=0, atol=1e-14)
    assert np.allclose(c.particles.omega, a.particles.omega, rtol=1e-12, atol=0)


def test_polyhedral_spheroid_in_shear_starts_at_jefferys_slow_rate():
    """A free prolate spheroid (r = 2, a scaled geodesic polyhedron: an anisotropic inertia tensor)
    with its axis along the flow turns near Jeffery's slowest rate G / (r^2 + 1) = 0.4 G/2 at first,
    far below the G/2 of a sphere or cube (measured 0.455 over the first 0.07 rad at 6 cells per
    diameter, where Jeffery's mean is 0.40; the half turn is grains.jeffery_spheroid)."""
    _, sm = run_case(build_case("shear-rotation", {"shape": "spheroid", "aspect_ratio": 2.0, "cells_per_diameter": 6,
                                                   "turns": 0.02}))
    assert 0.35 < sm["rotation"]["mean_rate_over_half_rate"] < 0.6


@pytest.mark.parametrize("dim", [2, 3])
def test_packed_face_lists_decode_to_the_faces_and_fractions(dim):
    """The packed lists (box place + fraction) decode to faces whose centres sit at the stored
    offsets from the particle, with the fractions of a direct count of the sub-cell samples, in
    a periodic box with a particle across the side (its faces wrap)."""
    n, h = (40, 1.0 / 40)
    shape = (n, n, 1) if dim == 2 else (n, n, n)
    g = Grid(shape, h)
    centre = [[0.02, 0.5, 0.0]] if dim == 2 else [[0.02, 0.5, 0.47]]
    p = Particles(np.array(centre), 0.11, 1500.0, True)
    nsub = 4
    s = FlowSolver(g, FluidProperties(1000.0, 1e-3), p, numerics=Numerics(subsamples=nsub))
    s._update_boxes()
    for c in range(dim):
        index, frac, offset = s.face_list(0, c)
        assert len(index) > 0 and (frac > 0).all() and (frac <= 1).all()
        padded = s.u[c].shape
        ijk = np.array(np.unravel_index(index, padded)).T - GHOSTS
        face_centre = (ijk + np.where(np.arange(3) == c, 0.0, 0.5)) * h
        # offsets are unwrapped; the stored face is their periodic image
        for a in range(dim):
            assert np.allclose(np.mod(centre[0][a] + offset[:, a] - face_centre[:, a] + 0.5, 1.0), 0.5, atol=1e-12)
        if dim == 2:
            assert (ijk[:, 2] == 0).all() and (offset[:, 2] == 0).all()
        # the fraction by a direct count of the nsub^dim samples
        g1 = (np.arange(nsub) + 0.5) / nsub - 0.5
        grids = np.meshgrid(*([g1] * dim), indexing="ij")
        samples = np.stack([x.ravel() for x in grids], axis=1) * h
        d2 = ((offset[:, None, :dim] + samples[None]) ** 2).sum(axis=2)
        direct = (d2 <= 0.11**2).mean(axis=1)
        assert np.abs(direct - frac).max() <= 1.0 / nsub**dim + 1e-12
        assert np.mean(direct == frac) > 0.99
        # a wrapped face: the disk crosses x = 0
        assert (offset[:, 0] < -0.02).any() and (ijk[:, 0] > n // 2).any()


def test_banded_blend_and_fused_integrals_match_the_serial_passes():
    """Eq. 48 in parallel bands gives the serial, index-ordered blend to the bit, for any number
    of bands, where touching disks share faces and a disk's faces wrap across the periodic side;
    and the face-list pass's integrals are those of the separate pass (Eqs. 46-47)."""
    from damcrack.grains import kernels

    n, h = 48, 1.0 / 48
    g = Grid((n, n, 1), h, boundaries=((PERIODIC, PERIODIC), (WALL, WALL), (0, 0)))
    r = 0.06
    centres = [[0.01, 0.5, 0], [0.01 + 2 * r + 0.2 * h, 0.5, 0], [0.5, 0.3, 0], [0.5, 0.3 + 2 * r + 0.3 * h, 0]]
    p = Particles(np.array(centres), r, 1500.0, False)
    rng = np.random.default_rng(4)
    p.velocity[:, :2] = rng.normal(size=(4, 2))
    p.omega[:, 2] = rng.normal(size=4)
    s = FlowSolver(g, FluidProperties(1000.0, 1e-3), p)
    for c in range(2):
        s.u[c][...] = rng.normal(size=s.u[c].shape)
    m = p.count
    fused = tuple(np.zeros((m, 3)) for _ in range(3))
    s._update_boxes(fused)
    separate = tuple(np.zeros((m, 3)) for _ in range(3))
    s._face_integrals(p.velocity, p.omega, *separate)
    for a, b in zip(fused, separate):
        assert np.array_equal(a, b)
    # the reference: particle by particle in index order
    ref = [u.copy() for u in s.u]
    shared = 0
    for c in range(2):
        seen = set()
        for i in range(m):
            index, frac, offset = s.face_list(i, c)
            shared += len(seen.intersection(index.tolist()))
            seen.update(index.tolist())
            us = p.velocity[i, c] + (np.where(c == 0, -p.omega[i, 2] * offset[:, 1], p.omega[i, 2] * offset[:, 0]))
            flat = ref[c].ravel()
            flat[index] = frac * us + (1.0 - frac) * flat[index]
    assert shared > 0  # faces two particles blend
    for bands in (1, 3, 8, n):
        u = [x.copy() for x in s.u]
        kernels.particle_blend(u[0].ravel(), u[1].ravel(), u[2].ravel(), s.face_starts, s.face_counts, s.face_local,
                               s.face_frac, s.box_lo, s.box_n, s.face_position, s.origin, h, s.shape_arr, s.periodic,
                               p.velocity, p.omega, 2, bands)
        for c in range(2):
            assert np.array_equal(u[c], ref[c]), (bands, c)
