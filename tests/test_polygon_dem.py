"""DEM contacts of 2D convex polygons (damcrack.grains.polygon_contacts); the validation rows
(restitution, durations, incline, tipping, momenta) run in test_validation_quick through
dem.polygon_contacts."""
import math

import numpy as np
import pytest

from damcrack.errors import InputError, SimulationError
from damcrack.grains import contacts as ct
from damcrack.grains import experiments as ex
from damcrack.grains import polygon_contacts as pc
from damcrack.grains.dem import DEM, DomainBox
from damcrack.grains.particles import Particles

BUF = np.zeros((pc.ROWS, 16))


def _square(cx, cy, side=1.0, angle=0.0):
    v = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * side / 2
    c, s = math.cos(angle), math.sin(angle)
    v = v @ np.array([[c, s], [-s, c]])
    return v[:, 0] + cx, v[:, 1] + cy


def test_overlap_of_offset_squares():
    ax, ay = _square(0.3, 0.9)
    bx, by = _square(0.0, 0.0)
    s, cx, cy, nx, ny, chord, found = pc.polygon_overlap(ax, ay, 4, bx, by, 4, 0.3, 0.9, BUF)
    # overlap [-0.2, 0.5] x [0.4, 0.5]
    assert s == pytest.approx(0.07, rel=1e-12)
    assert (cx, cy) == pytest.approx((0.15, 0.45), rel=1e-12)
    assert found == 2
    # the chord joins opposite corners of the overlap rectangle: (-0.2, 0.5) and (0.5, 0.4)
    assert chord == pytest.approx(math.hypot(0.7, 0.1), rel=1e-12)
    assert ny > 0.98 and nx * 0.1 + ny * 0.7 == pytest.approx(math.hypot(0.7, 0.1), rel=1e-9) or ny > 0.98
    # apart: no overlap
    ax, ay = _square(0.0, 1.2)
    assert pc.polygon_overlap(ax, ay, 4, bx, by, 4, 0.0, 1.2, BUF)[0] == 0.0


def test_overlap_of_a_corner_in_a_face():
    # a square turned 45 degrees pressing a corner 0.1 into the top face of another
    half_diag = math.sqrt(0.5)
    ax, ay = _square(0.0, 0.5 + half_diag - 0.1, angle=math.pi / 4)
    bx, by = _square(0.0, 0.0)
    s, cx, cy, nx, ny, chord, found = pc.polygon_overlap(ax, ay, 4, bx, by, 4, 0.0, 1.0, BUF)
    assert s == pytest.approx(0.01, rel=1e-9)  # triangle of base 0.2 and height 0.1
    assert cy == pytest.approx(0.5 - 0.1 / 3, rel=1e-9) and abs(cx) < 1e-12
    assert (nx, ny) == pytest.approx((0.0, 1.0), abs=1e-12) and chord == pytest.approx(0.2, rel=1e-9)


def test_contained_polygon_falls_back_to_the_centroid_line():
    ax, ay = _square(0.1, 0.05, side=0.2)
    bx, by = _square(0.0, 0.0)
    s, cx, cy, nx, ny, chord, found = pc.polygon_overlap(ax, ay, 4, bx, by, 4, 0.1, 0.05, BUF)
    assert s == pytest.approx(0.04, rel=1e-12) and found == 0
    assert (nx, ny) == pytest.approx((0.1 / math.hypot(0.1, 0.05), 0.05 / math.hypot(0.1, 0.05)))
    assert chord > 0


def test_wall_overlap_area_and_chord():
    px, py = _square(0.0, 0.45, angle=0.0)  # bottom 0.05 below the floor y = 0
    s, cx, cy, chord = pc.wall_overlap(px, py, 4, 0.0, 0.0, 0.0, 1.0, BUF)
    assert s == pytest.approx(0.05, rel=1e-12) and chord == pytest.approx(1.0, rel=1e-12)
    assert cy == pytest.approx(-0.025, rel=1e-12)
    assert pc.wall_overlap(px, py + 0.1, 4, 0.0, 0.0, 0.0, 1.0, BUF)[0] == 0.0


def _polys(pos, side=1e-3, angle=0.0, **kw):
    p = Particles.polygons(pos, ex.regular_polygon(4, side / math.sqrt(2)), 2500.0, angle=angle, **kw)
    p.ndim = 2
    p.depth = side
    return p


def test_periodic_image_contact():
    p = _polys([[0.5e-3, 1e-3, 0.0], [4.5e-3 + 1e-6, 1e-3, 0.0]])  # overlap 1e-6 m across x = 0 / 5 mm
    mat = ct.ContactMaterial(model="linear", normal_stiffness=1e3, friction=0.0)
    dem = DEM(p, mat, box=DomainBox((0, 0, 0), (5e-3, 0, 0), (True, False, False)), overlap_tolerance=0.01)
    assert dem.stats_arr[0] == 1
    # the image of 1 is on 0's left: 0 is pushed to +x; F = k S / L = k delta
    assert dem.force[0, 0] == pytest.approx(1e3 * 1e-6, rel=1e-6) and dem.force[1, 0] == -dem.force[0, 0]


def test_polygon_dem_bad_inputs_are_named():
    p = _polys([[0, 1e-3, 0]])
    with pytest.raises(InputError, match="contacts.model"):
        DEM(p, ct.ContactMaterial(model="hertz"))
    with pytest.raises(InputError, match="rolling_friction"):
        DEM(p, ct.ContactMaterial(model="linear", normal_stiffness=1e3, rolling_friction=0.1))
    with pytest.raises(InputError, match="walls.kind"):  # cylinders along z are circles; cones are not for 2D
        DEM(p, ct.ContactMaterial(model="linear", normal_stiffness=1e3),
            walls=[ct.Wall("cone", half_angle=0.5, axis=(0, 0, 1))])
    e = Particles.ellipses([[0, 1e-3, 0]], (1e-3, 5e-4), 2500.0)
    e.ndim = 2
    with pytest.raises(InputError, match="contacts"):
        DEM(e, ct.ContactMaterial(model="linear", normal_stiffness=1e3))
    q = _polys([[0, 0, 0], [0.5e-3, 0, 0]])
    with pytest.raises(InputError, match="overlaps"):
        DEM(q, ct.ContactMaterial(model="linear", normal_stiffness=1e3))


def test_reset_takes_the_orientation_from_outside():
    p = _polys([[0, 2e-3, 0]])
    dem = DEM(p, ct.ContactMaterial(model="linear", normal_stiffness=1e3),
              walls=[ct.Wall("plane", point=(0, 0, 0), normal=(0, 1, 0))])
    p.omega[0, 2] = 10.0
    dem.advance(100)
    assert p.angle()[0] == pytest.approx(10.0 * 100 * dem.dt, rel=1e-12)
    p.orientation[:] = Particles.polygons([[0, 0, 0]], ex.regular_polygon(4, 1.0), 1.0, angle=0.3).orientation
    dem.reset()
    assert dem.theta[0] == pytest.approx(0.3)


def _square_in_box(contacts, n=32, height=0.3, angle=0.2):
    from damcrack.grains.grid import PERIODIC, WALL, Grid
    from damcrack.grains.solver import FluidProperties, FlowSolver, Numerics

    L = 0.01
    h = L / n
    grid = Grid((n, n, 1), h, boundaries=((WALL, WALL), (WALL, WALL), (PERIODIC, PERIODIC)))
    side = 7 * h
    p = Particles.polygons([[0.5 * L, height * L, 0.0]], ex.regular_polygon(4, side / math.sqrt(2)), 2000.0,
                           angle=angle)
    return FlowSolver(grid, FluidProperties(1000.0, 1e-2), p, gravity=(0.0, -9.81, 0.0),
                      numerics=Numerics(cfl=0.5, dt_max=2e-3), contacts=contacts)


def test_settling_square_lands_flat_on_the_floor():
    """A tilted square settles through the fluid, lands on a corner, turns flat and rests."""
    mat = ct.ContactMaterial(model="linear", normal_stiffness=50.0, restitution=0.3, friction=0.3)
    s = _square_in_box(mat)
    for _ in range(500):
        s.step()
    assert max(s.dem_substeps) > 1
    p = s.particles
    theta = float(p.angle()[0])
    quarter = math.pi / 2
    assert abs(theta - quarter * round(theta / quarter)) < math.radians(1.0)  # flat on a face
    bottom = p.position[0, 1] - p.inner_radius[0]
    assert -0.02 * p.inner_radius[0] < bottom < 0.01 * p.inner_radius[0]
    assert abs(p.velocity[0, 1]) < 1e-4
    with pytest.raises(SimulationError):
        t = _square_in_box(None)
        for _ in range(500):
            t.step()


def _settled_example(tmp_path, name):
    """examples/NAME through the CLI: its summary, and the largest particle speed at the end."""
    import json
    from pathlib import Path

    from damcrack.cli import main

    example = Path(__file__).resolve().parents[1] / "examples" / name
    assert main(["grains", "run", str(example), "--out", str(tmp_path), "--quiet"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["dem"]["worst_overlap_over_radius"] < 0.01
    return s, float(np.linalg.norm(np.array(s["particle_velocity_m_per_s"]), axis=1).max())


def test_polygon_example_scenario_settles(tmp_path):
    """examples/grains_polygons_settling.toml through the CLI: five polygons come to rest."""
    s, speed = _settled_example(tmp_path, "grains_polygons_settling.toml")
    assert s["particles"] == 5 and speed < 1e-6  # at rest (3.6e-11 m/s), against a fall at ~2e-2 m/s


def test_mixed_example_scenario_settles(tmp_path):
    """examples/grains_mixed_settling.toml through the CLI: four polygons and two disks in one
    fluid-coupled DEM set come to rest (the last disk still rolls in a dip at 2.5e-6 m/s at
    0.8 s, against a fall at ~2e-2 m/s)."""
    s, speed = _settled_example(tmp_path, "grains_mixed_settling.toml")
    assert s["particles"] == 6 and speed < 1e-5


def test_ellipse_example_scenario_settles(tmp_path):
    """examples/grains_ellipses_settling.toml through the CLI: four ellipses and a triangle come to
    rest with the mean-depth-potential law (3.0e-6 m/s at 0.4 s, against a fall at ~2e-2 m/s)."""
    s, speed = _settled_example(tmp_path, "grains_ellipses_settling.toml")
    assert s["particles"] == 5 and speed < 1e-5


def test_scenario_contacts_table_is_checked(tmp_path):
    from damcrack.errors import InputError as IE
    from damcrack.scenario import load_grains_scenario

    bad = tmp_path / "bad.toml"
    bad.write_text('case = "custom"\n[grid]\ncells = [16, 16]\nspacing_m = 1e-4\n[contacts]\nmodel = "linear"\n')
    with pytest.raises(IE, match="normal_stiffness"):
        load_grains_scenario(bad)
    bad.write_text('case = "dkt"\n[contacts]\nmodel = "linear"\nnormal_stiffness = 1.0\n')
    with pytest.raises(IE, match="contacts"):
        load_grains_scenario(bad)
    bad.write_text('case = "custom"\n[grid]\ncells = [16, 16]\nspacing_m = 1e-4\n[contacts]\nmodel = "linear"\n'
                   'normal_stiffness = 1.0\nfriction = -1\n')
    with pytest.raises(IE, match="friction"):
        load_grains_scenario(bad)


def test_checkpoint_of_polygons_resumes_exactly(tmp_path):
    """Resumed while the square slides on the floor (loaded tangential spring), the run follows
    the uninterrupted one: springs, angle and the Verlet list are restored."""
    mat = ct.ContactMaterial(model="linear", normal_stiffness=50.0, restitution=0.3, friction=0.3)
    a = _square_in_box(mat, angle=0.0)
    a.particles.velocity[0, 0] = 0.02
    for _ in range(250):
        a.step()
    assert a.dem.stats.wall_contacts >= 1 and np.abs(a.dem.whist).max() > 0
    ck = tmp_path / "ck.npz"
    a.save_state(ck)
    b = _square_in_box(mat, angle=0.0)
    b.load_state(ck)
    assert np.array_equal(b.dem.theta, a.dem.theta)
    for _ in range(50):
        a.step()
        b.step()
    assert np.allclose(b.particles.position, a.particles.position, rtol=0, atol=1e-15)
    assert np.allclose(b.particles.omega, a.particles.omega, rtol=0, atol=1e-12)
    assert np.allclose(b.particles.angle(), a.particles.angle(), rtol=0, atol=1e-14)


# --- disks in a polygon set ---------------------------------------------------------------

def test_disk_polygon_overlap_geometry():
    """A disk centred on a square's corner overlaps it by the quarter disk (area pi r^2/4, centroid
    4r/(3 pi) in from the corner on both axes, chord r sqrt 2 across the corner); a disk over a
    face by the circular segment; two disks by the lens (closed forms)."""
    bx, by = _square(0.5, 0.5)  # the unit square [0, 1]^2
    r = 0.3
    s, cx, cy, nx, ny, chord, found = pc.circle_polygon_overlap(1.0, 1.0, r, bx, by, 4, 0.5, 0.5, BUF)
    assert s == pytest.approx(math.pi * r * r / 4, rel=1e-12)
    assert (cx, cy) == pytest.approx((1 - 4 * r / (3 * math.pi), 1 - 4 * r / (3 * math.pi)), rel=1e-12)
    assert found == 2 and chord == pytest.approx(r * math.sqrt(2), rel=1e-12)
    assert (nx, ny) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)), rel=1e-12)
    h = 0.1  # centre 0.1 above the top face
    s, cx, cy, nx, ny, chord, _ = pc.circle_polygon_overlap(0.4, 1.0 + h, r, bx, by, 4, -0.1, 0.6, BUF)
    assert s == pytest.approx(r * r * math.acos(h / r) - h * math.sqrt(r * r - h * h), rel=1e-12)
    assert chord == pytest.approx(2 * math.sqrt(r * r - h * h), rel=1e-12) and (nx, ny) == pytest.approx((0, 1))
    assert cx == pytest.approx(0.4, abs=1e-12)
    assert pc.circle_polygon_overlap(0.5, 1.0 + r, r, bx, by, 4, 0.0, 1.0, BUF)[0] == 0.0  # touching
    # apart by 1e-6 (no crossing): exactly no overlap, not the sum's round-off; inside: the whole disk
    assert pc.circle_polygon_overlap(0.2, 1.0 + r + 1e-6, r, bx, by, 4, -0.3, 0.8, BUF)[0] == 0.0
    assert pc.circle_polygon_overlap(0.5, 0.45, 0.2, bx, by, 4, 0.0, -0.05, BUF)[0] == pytest.approx(
        math.pi * 0.04, rel=1e-12)
    d = 0.45
    s, chord, aj = pc.lens_overlap(d, r, r)
    assert s == pytest.approx(2 * r * r * math.acos(d / (2 * r)) - d / 2 * math.sqrt(4 * r * r - d * d), rel=1e-12)
    assert chord == pytest.approx(math.sqrt(4 * r * r - d * d), rel=1e-12) and aj == pytest.approx(d / 2)
    assert pc.lens_overlap(0.61, r, r)[0] == 0.0
    s, hh, chord = pc.disk_wall_overlap(0.0, h, r, 0.0, 0.0, 0.0, 1.0)
    assert s == pytest.approx(r * r * math.acos(h / r) - h * math.sqrt(r * r - h * h), rel=1e-12) and hh == h


def test_disk_rests_on_a_polygon_without_turning():
    """A disk settles on the top face of a fixed square: F_n = k S / L carries its weight, and the
    normal force passes through its centre, so it neither turns nor drifts sideways."""
    out = ex.disk_on_polygon()
    assert out["weight_ratio"] == pytest.approx(1.0, rel=1e-6)  # the mean-depth law holds the weight
    assert 0 < out["depth"] < 0.01 * 5e-4
    assert out["drift"] < 1e-9 and out["spin"] < 1e-6 and out["speed"] < 1e-6


def test_disk_square_elastic_collision_conserves_momentum_and_energy():
    """Head-on, frictionless, undamped: a disk hits a free square's face; the mean depth S/L of a
    circular segment depends on the depth alone, so the contact force is conservative: kinetic
    energy comes back within velocity Verlet's bound (omega dt)^2/4 = 9.9e-4 at dt = t_c/50 (the
    error is -6.6e-5 there; -4.1e-4, +7.5e-5, +6.1e-6 at t_c/25, /100, /200), momentum exactly."""
    out = ex.disk_polygon_collision()
    assert out["parted"]
    assert out["momentum_change"] < 1e-12
    assert out["energy_ratio"] == pytest.approx(1.0, rel=(math.pi / 50) ** 2 / 4)
    assert out["spin"] < 1e-9 and out["sideways"] < 1e-12


def test_mixed_pile_of_disks_and_squares_settles():
    """Disks and squares poured on a floor together come to rest with small overlaps: disk-disk
    (lens), disk-square (segment or corner) and disk-wall contacts all act."""
    rng = np.random.default_rng(4)
    sq, dk = [], []
    for i in range(36):
        x = (i % 6 + 0.5) * 1.6e-3
        y = (i // 6 + 0.6) * 1.6e-3
        (sq if (i + i // 6) % 2 else dk).append([x + 1e-4 * rng.standard_normal(), y, 0.0])
    p = ex.squares_and_disks(sq, dk)
    n_sq = len(sq)
    mat = ct.ContactMaterial(model="linear", normal_stiffness=2e3, restitution=0.3, friction=0.5)
    dem = DEM(p, mat, walls=[ct.Wall("plane", point=(0, 0, 0), normal=(0, 1, 0))],
              box=DomainBox((0, 0, 0), (9.6e-3, 0, 0), (True, False, False)), gravity=(0, -9.81, 0), drag=20.0)
    dem.run(0.4)
    assert dem.kinetic_energy() < 1e-3 * (dem.mass * 9.81 * 5e-4).sum()
    assert dem.stats.worst_overlap < 0.1
    assert dem.stats_arr[0] > len(p.radius)  # a connected pile
    assert (p.position[n_sq:, 1] - 5e-4).min() > -0.02 * 5e-4  # no disk through the floor
    assert p.position[:, 1].max() < 6 * 1.6e-3
    low, high = dem.polygon_extent(1)  # disks by centre -+ radius, squares by their vertices
    assert np.all(np.isfinite(low)) and np.allclose(low[n_sq:], p.position[n_sq:, 1] - 5e-4)
    assert low[:n_sq].min() > -0.02 * 5e-4


def test_cylinder_walls_for_polygons_geometry_and_inputs():
    """A circle wall (a cylinder along z): nothing while the polygon is inside a drum or clear of a
    post; the drum's overlap is the polygon less its intersection with the disk; a disk's overlap
    is the lens with a post, the disk less the lens in a drum; a cylinder along x is refused."""
    sx, sy = _square(0.0, 0.0, side=1.0)
    assert pc.cylinder_wall_overlap(sx, sy, 4, 0.0, 0.0, 0.8, True, 0.0, 0.0, BUF)[0] == 0.0  # corners at 0.707
    assert pc.cylinder_wall_overlap(sx, sy, 4, 2.0, 0.0, 1.0, False, 0.0, 0.0, BUF)[0] == 0.0
    # the square's right half beyond a drum of radius 0.6 centred 0.55 to the left
    s, cx, cy, nx, ny, chord = pc.cylinder_wall_overlap(sx, sy, 4, -0.55, 0.0, 0.6, True, 0.0, 0.0, BUF)
    s_in = pc.circle_polygon_overlap(-0.55, 0.0, 0.6, sx, sy, 4, 0.55, 0.0, BUF)[0]
    assert s == pytest.approx(1.0 - s_in, rel=1e-12) and s > 0
    assert nx < -0.99 and abs(ny) < 1e-12 and abs(cy) < 1e-12 and cx > 0  # pushed back towards the drum's centre
    # the same square against a post: the intersection, pushed away from the post
    s, cx, cy, nx, ny, chord = pc.cylinder_wall_overlap(sx, sy, 4, 1.0, 0.0, 0.6, False, 0.0, 0.0, BUF)
    assert s == pytest.approx(pc.circle_polygon_overlap(1.0, 0.0, 0.6, sx, sy, 4, -1.0, 0.0, BUF)[0], rel=1e-12)
    assert nx < -0.99 and chord == pytest.approx(2 * math.sqrt(0.36 - 0.25), rel=1e-12)
    lens = pc.lens_overlap(1.2, 0.5, 1.0)[0]
    s, cx, cy, nx, ny, chord = pc.disk_cylinder_overlap(1.2, 0.0, 0.5, 0.0, 0.0, 1.0, False)
    assert s == pytest.approx(lens, rel=1e-14) and nx == 1.0
    s, cx, cy, nx, ny, chord = pc.disk_cylinder_overlap(0.7, 0.0, 0.5, 0.0, 0.0, 1.0, True)
    assert s == pytest.approx(math.pi * 0.25 - pc.lens_overlap(0.7, 0.5, 1.0)[0], rel=1e-12) and nx == -1.0
    assert pc.disk_cylinder_overlap(0.4, 0.0, 0.5, 0.0, 0.0, 1.0, True)[0] == 0.0
    p = ex.squares_and_disks([[0.0, 0.0, 0.0]], [])
    mat = ct.ContactMaterial(model="linear", normal_stiffness=1e3)
    with pytest.raises(InputError, match="walls.kind"):
        DEM(p, mat, walls=[ct.Wall("cylinder", axis=(1.0, 0.0, 0.0), radius=0.01)])
    DEM(p, mat, walls=[ct.Wall("cylinder", axis=(0.0, 0.0, -1.0), radius=0.01)])  # along z either way


def test_square_comes_to_rest_in_a_drum():
    out = ex.polygon_resting_on_cylinder(True, duration=0.2)
    assert out["weight_ratio"] == pytest.approx(1.0, abs=1e-5)
    assert out["drift"] < 1e-9 and out["tilt"] < 1e-6 and out["normal"][1] > 0.999999


def test_slotted_plane_wall_for_polygons():
    """A plane wall with a hole is a floor with a slot: its two parts are quadrilaterals beside
    the slot; a square over one part overlaps it as it would the plane, a square over the slot
    not at all, and a square bridging the slot rests; a disk narrower than the slot drops."""
    w = ct.Wall("plane", point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), hole_radius=0.3).packed()
    sx, sy = _square(0.6, 0.5 - 0.01)  # spans x 0.1..1.1, 0.01 below the line
    s_left, *_ = pc.slotted_wall_overlap(sx, sy, 4, 0.6, 0.49, 0.71, w, -1, 1e3, BUF)
    s_right, cx, cy, nx, ny, chord = pc.slotted_wall_overlap(sx, sy, 4, 0.6, 0.49, 0.71, w, 1, 1e3, BUF)
    assert s_left == 0.0 and s_right == pytest.approx(0.8 * 0.01, rel=1e-9)  # the part x 0.3..1.1
    assert cx == pytest.approx(0.7, rel=1e-9) and ny > 0.9998  # the chord tilts by 0.01 / 0.8
    sx, sy = _square(0.0, 0.2)  # half side 0.5 > 0.3: both parts, or nothing above the line
    assert pc.slotted_wall_overlap(sx, sy, 4, 0.0, 0.2, 0.71, w, 1, 1e3, BUF)[0] > 0
    sx, sy = _square(0.0, 0.2, side=0.5)  # narrower than the slot: no contact
    assert pc.slotted_wall_overlap(sx, sy, 4, 0.0, 0.2, 0.36, w, 1, 1e3, BUF)[0] == 0.0
    assert pc.slotted_wall_overlap(sx, sy, 4, 0.0, 0.2, 0.36, w, -1, 1e3, BUF)[0] == 0.0
    out = ex.polygon_on_slotted_floor(0.0, 0.3e-3, duration=0.1)
    assert out["weight_ratio"] == pytest.approx(1.0, abs=1e-5) and out["height"] > 0.49e-3
    out = ex.polygon_on_slotted_floor(0.0, 0.6e-3, disk=True, duration=0.02)
    assert out["height"] < 0.0 and out["weight_ratio"] == 0.0


def test_cone_wall_in_the_plane_is_a_hopper_for_polygons():
    """A cone with its axis in the plane acts as its two sides: a square cut by one side overlaps
    the solid behind that line only (an area in closed form), the sides mirror each other,
    a grain on the axis above a truncated V's orifice touches neither, and a cone along z is
    refused for polygons."""
    a = math.pi / 4
    w = ct.Wall("cone", point=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0), half_angle=a).packed()
    # side -1 of the axis +y is the line y = x (x > 0), its solid below it; the unit square
    # x 0.7..1.7, y 0.5..1.5 overlaps it in the part y < x: 0.48 (x 0.7..1.5) + 0.2 (x 1.5..1.7)
    sx, sy = _square(1.2, 1.0, side=1.0)
    s, cx, cy, nx, ny, chord = pc.cone_wall_overlap(sx, sy, 4, 1.2, 1.0, 0.71, w, -1, 1e3, BUF)
    exact = 0.68
    assert s == pytest.approx(exact, rel=1e-12)
    assert nx == pytest.approx(-math.sqrt(0.5), rel=1e-12) and ny == pytest.approx(math.sqrt(0.5), rel=1e-12)
    assert pc.cone_wall_overlap(sx, sy, 4, 1.2, 1.0, 0.71, w, 1, 1e3, BUF)[0] == 0.0
    mx, my = _square(-1.2, 1.0, side=1.0)
    sm, cxm, cym, nxm, nym, chm = pc.cone_wall_overlap(mx, my, 4, -1.2, 1.0, 0.71, w, 1, 1e3, BUF)
    assert sm == pytest.approx(s, rel=1e-12) and cxm == pytest.approx(-cx, rel=1e-12) and nxm == pytest.approx(-nx)
    truncated = ct.Wall("cone", point=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0), half_angle=a, z_min=0.8).packed()
    sx, sy = _square(0.0, 0.3, side=1.0)  # x -0.5..0.5 below the orifice's edges at (+-0.8, 0.8)
    assert pc.cone_wall_overlap(sx, sy, 4, 0.0, 0.3, 0.71, truncated, 1, 1e3, BUF)[0] == 0.0
    assert pc.cone_wall_overlap(sx, sy, 4, 0.0, 0.3, 0.71, truncated, -1, 1e3, BUF)[0] == 0.0
    assert pc.cone_wall_overlap(sx, sy, 4, 0.0, 0.3, 0.71, w, 1, 1e3, BUF)[0] > 0.0  # the sharp V holds it
    p = ex.squares_and_disks([[0.0, 0.0, 0.0]], [])
    mat = ct.ContactMaterial(model="linear", normal_stiffness=1e3)
    with pytest.raises(InputError, match="walls.kind"):
        DEM(p, mat, walls=[ct.Wall("cone", axis=(0.0, 0.0, 1.0), half_angle=a)])
    with pytest.raises(InputError, match="walls.cone.z_min"):
        ct.Wall("cone", axis=(0.0, 1.0, 0.0), half_angle=a, z_min=2.0, z_max=1.0).packed()


def test_square_slides_and_sticks_in_a_hopper():
    out = ex.polygon_sliding_in_hopper(0.0)
    assert out["acceleration"] == pytest.approx(0.5 * 9.81, rel=1e-9)  # g sin 30 deg
    assert ex.polygon_sliding_in_hopper(0.8)["acceleration"] == pytest.approx(0.0, abs=1e-3)
    out = ex.polygon_resting_in_hopper(orifice_half_width=0.8e-3, duration=0.03)
    assert out["height"] < 0 and out["weight_ratio"] == 0.0  # through the orifice


def test_polyline_hopper_matches_the_cone_wall():
    # the V of 0.23 mm segments: the same resting height as the cone wall's V, and the same slide
    cone = ex.polygon_resting_in_hopper(duration=0.1)
    line = ex.polygon_resting_in_hopper(duration=0.1, walls="polyline")
    assert line["height"] == pytest.approx(cone["height"], rel=1e-9)
    assert line["weight_ratio"] == pytest.approx(1.0, rel=1e-6)
    out = ex.polygon_sliding_in_hopper(0.0, walls="polyline")
    assert out["acceleration"] == pytest.approx(0.5 * 9.81, rel=1e-9)


@pytest.mark.parametrize("shape", ["square", "disk"])
def test_grain_crosses_polyline_joints_as_one_line(shape):
    out = ex.grain_across_polyline_joints(shape, 0.0, duration=0.14)
    assert out["x"] > -0.2e-3 and out["wall_contacts"] == 1  # two joints crossed
    assert out["height_range"] < 1e-6 * out["sink"]
    assert out["speed_min"] == pytest.approx(0.01, rel=1e-9) and out["speed_max"] == pytest.approx(0.01, rel=1e-9)


def test_segment_piece_geometry():
    # a square of side 1 centred at (0.7, 0.4) on the segment (0, 0)-(2, 0), both ends free: the part
    # below the line, 1 x 0.1, with the segment's normal; pressed past the free end at x = 2, the
    # part over the segment with the normal perpendicular to the chord (1.7, 0)-(2, -0.1)
    buf = np.zeros((pc.ROWS, 16))
    wall = ct.Wall("segment", vertices=((0.0, 0.0), (2.0, 0.0))).packed()
    xs = np.array([0.2, 1.2, 1.2, 0.2])
    ys = np.array([-0.1, -0.1, 0.9, 0.9])
    s, cx, cy, nx, ny, chord = pc.segment_wall_overlap(xs, ys, 4, 0.7, 0.4, 0.75, wall, 10.0, buf)
    assert s == pytest.approx(0.1, rel=1e-12) and (nx, ny) == (0.0, 1.0)
    assert cx == pytest.approx(0.7) and cy == pytest.approx(-0.05)
    s, cx, cy, nx, ny, chord = pc.segment_wall_overlap(xs + 1.5, ys, 4, 2.2, 0.4, 0.75, wall, 10.0, buf)
    assert s == pytest.approx(0.03, rel=1e-12)
    assert (nx, ny) == pytest.approx((0.1 / math.sqrt(0.1), 0.3 / math.sqrt(0.1)), rel=1e-12)
    # a convex bend: the sides meet sqrt(2) below the joint's level, and the piece stops half way
    ridge = ct.polyline_walls([(-1.0, -1.0), (0.0, 0.0), (1.0, -1.0)])
    packed = ct.link_segments(np.array([w.packed() for w in ridge]))
    assert pc._segment_depth(packed, 0, 100.0) == pytest.approx(0.5 * math.sqrt(2), rel=1e-12)


def _hull(rng, vertices, size=1e-3):
    from scipy.spatial import ConvexHull

    a = np.sort(rng.uniform(0.0, 2 * math.pi, vertices))
    pts = 0.5 * size * np.column_stack([np.cos(a), np.sin(a)])
    return pts[ConvexHull(pts).vertices]


def _gradient_error(dem, movers):
    """Largest difference between the contact forces and torques of ``dem`` and minus the
    central-difference gradient of its elastic energy, over the particles ``movers`` (positions
    and angles), relative to the largest force (torques: to the largest force times 1 mm)."""
    p = dem.particles

    def energy():
        dem._refresh_forces()
        return float(dem.energy[0])

    energy()
    force, torque = dem.force.copy(), dem.torque.copy()
    scale = float(np.abs(force[:, :2]).max())
    assert scale > 0
    worst = 0.0
    h, th = 1e-8, 1e-5  # 1e-5 of the sizes: far from round-off (a slot part reaches 1e3 radii)
    for i in movers:
        for c in range(2):
            p.position[i, c] += h
            ep = energy()
            p.position[i, c] -= 2 * h
            em = energy()
            p.position[i, c] += h
            worst = max(worst, abs(-(ep - em) / (2 * h) - force[i, c]) / scale)
        dem.theta[i] += th
        ep = energy()
        dem.theta[i] -= 2 * th
        em = energy()
        dem.theta[i] += th
        worst = max(worst, abs(-(ep - em) / (2 * th) - torque[i, 2]) / (scale * 1e-3))
    energy()
    return worst


def _press(dem, i, direction, extra):
    """Move particle i along ``direction`` in steps of 0.02 mm until its contacts grow, then
    ``extra`` [m] further."""
    p = dem.particles
    dem._refresh_forces()
    start = int(dem.stats_arr[0] + dem.stats_arr[1])
    for _ in range(400):
        dem._rebuild()
        dem._refresh_forces()
        if dem.stats_arr[0] + dem.stats_arr[1] > start:
            break
        p.position[i, :2] += 2e-5 * np.asarray(direction)
    else:
        raise AssertionError("no contact")
    p.position[i, :2] += extra * np.asarray(direction)


MDP = ct.ContactMaterial(model="mean-depth-potential", normal_stiffness=1e3, restitution=1.0, friction=0.0)


def test_mean_depth_potential_force_is_minus_the_energy_gradient():
    """The mean-depth-potential law's force and torque are minus the gradient of its energy
    k_n (S / H)^2 / 2 (central differences agree to 1e-5 of the force; a slot part, 1e3 radii long,
    costs the last digits): polygon
    pairs (two crossings, and four where corners cut into each other), a disk against a
    polygon, two disks, and every wall kind the law takes (plane, slotted plane, cone side,
    cylinder post and drum; polygons and disks)."""
    rng = np.random.default_rng(5)
    mm = 1e-3
    for _ in range(6):  # polygon pairs
        p = Particles.polygons([[0.0, 0.0, 0.0], [rng.uniform(-0.3, 0.3) * mm, 1.1 * mm, 0.0]],
                               [_hull(rng, 7), _hull(rng, 5)], 2500.0, angle=rng.uniform(0, 2 * math.pi, 2))
        p.ndim, p.depth = 2, mm
        dem = DEM(p, MDP)
        _press(dem, 1, (0.0, -1.0), rng.uniform(0.01, 0.08) * mm)
        assert _gradient_error(dem, [0, 1]) < 1e-5
    # two corners cutting into each other, from an elastic cluster: the outlines cross four times
    a = np.array([[3.7586, 4.6536], [4.0127, 4.0153], [4.7183, 4.3992], [4.5560, 4.8420], [4.1641, 4.9653],
                  [4.0096, 4.9209], [4.0010, 4.9168]]) * mm
    b = np.array([[4.0307, 4.0131], [3.5659, 4.7361], [3.5483, 4.6966], [3.5466, 4.6923], [3.5313, 4.3798],
                  [3.5516, 4.3210], [3.5547, 4.3135]]) * mm

    def centroid(v):
        x, y = v[:, 0], v[:, 1]
        cross = x * np.roll(y, -1) - np.roll(x, -1) * y
        return np.array([((x + np.roll(x, -1)) * cross).sum(), ((y + np.roll(y, -1)) * cross).sum()]) / (3 * cross.sum())

    p = Particles.polygons(np.zeros((2, 3)), [a, b], 2500.0)
    p.position[0, :2] = centroid(a)
    p.position[1, :2] = centroid(b)
    p.ndim, p.depth = 2, mm
    dem = DEM(p, MDP, overlap_tolerance=1.0)
    d = p.position[0, :2] - p.position[1, :2]
    wv, nv = dem.world_vertices, dem.n_vertices
    assert pc.polygon_overlap(wv[0, :nv[0], 0], wv[0, :nv[0], 1], nv[0], wv[1, :nv[1], 0], wv[1, :nv[1], 1], nv[1],
                              d[0], d[1], BUF)[6] == 4
    assert _gradient_error(dem, [0, 1]) < 1e-5
    # a disk on a polygon, and two disks (a mixed set), and the disk on a plane
    p = Particles.concatenate([Particles.polygons([[0.0, 0.0, 0.0]], [_hull(rng, 6)], 2500.0),
                               Particles(np.array([[0.2 * mm, 1.0 * mm, 0.0], [3 * mm, 0.0, 0.0]]), 0.4 * mm, 2500.0,
                                         False)])
    p.ndim, p.depth = 2, mm
    dem = DEM(p, MDP, walls=[ct.Wall("plane", point=(0.0, -0.6 * mm, 0.0), normal=(0.0, 1.0, 0.0))])
    _press(dem, 1, (0.0, -1.0), 0.03 * mm)
    assert _gradient_error(dem, [0, 1]) < 1e-5
    p.position[2, :2] = (1.2 * mm, 1.0 * mm)
    _press(dem, 2, (-1.0, 0.0), 0.04 * mm)  # disk on disk
    assert _gradient_error(dem, [1, 2]) < 1e-5
    p.position[2, :2] = (2.0 * mm, 0.0)
    _press(dem, 2, (0.0, -1.0), 0.05 * mm)  # a disk on the floor
    assert _gradient_error(dem, [2]) < 1e-5
    # walls: each kind with a polygon and with a disk
    poly = _hull(rng, 7)
    walls = {
        "tilted plane": ct.Wall("plane", point=(0.0, 0.0, 0.0), normal=(0.2, 1.0, 0.0)),
        "slot": ct.Wall("plane", point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), hole_radius=0.3 * mm),
        "cone side": ct.Wall("cone", point=(0.0, -2.0 * mm, 0.0), axis=(0.0, 1.0, 0.0), half_angle=math.pi / 4),
        "post": ct.Wall("cylinder", point=(0.0, -2.0 * mm, 0.0), axis=(0.0, 0.0, 1.0), radius=2.0 * mm, inside=False),
        "drum": ct.Wall("cylinder", point=(0.0, 1.0 * mm, 0.0), axis=(0.0, 0.0, 1.0), radius=2.0 * mm, inside=True),
    }
    for name, wall in walls.items():
        for disk in (False, True):
            start = [0.25 * mm, (-1.0 if name == "cone side" else 1.0) * mm, 0.0]  # the V's sides meet at -2 mm
            if disk:
                p = Particles.concatenate([Particles(np.array([start]), 0.45 * mm, 2500.0, False),
                                           Particles.polygons([[-1.0 * mm, 1.0 * mm, 0.0]], [poly], 2500.0)])
            else:
                p = Particles.polygons([start], [poly], 2500.0, angle=0.3)
            p.ndim, p.depth = 2, mm
            dem = DEM(p, MDP, walls=[wall])
            _press(dem, 0, (0.0, -1.0) if name != "drum" else (0.0, 1.0), 0.04 * mm)
            assert _gradient_error(dem, [0]) < 1e-5, (name, disk)
    # polylines (polygons): across a straight joint, a ridge and a 15 deg valley (one contact of the
    # joined pieces each: the flat block in the valley touches both sides apart, l = 0), and the
    # same block in a 60 deg valley (a corner: two contacts, one per side)
    lines = {"straight": [(-3 * mm, 0.0), (-0.1 * mm, 0.0), (0.2 * mm, 0.0), (3 * mm, 0.0)],
             "ridge": [(-3 * mm, -0.6 * mm), (0.1 * mm, 0.0), (3 * mm, -0.5 * mm)],
             "valley": [(-3 * mm, 0.4 * mm), (0.0, 0.0), (3 * mm, 0.4 * mm)],
             "corner": [(-3 * mm, 3 * mm * math.tan(math.radians(30))), (0.0, 0.0),
                        (3 * mm, 3 * mm * math.tan(math.radians(30)))]}
    block = np.array([[-1.0, -0.2], [1.0, -0.2], [1.0, 0.2], [-1.0, 0.2]]) * mm
    for name, pts in lines.items():
        flat = name in ("valley", "corner")
        shape, angle = (block, 0.0) if flat else (_hull(rng, 7), rng.uniform(0, 2 * math.pi))
        # (centred over the corner, whose two sides the block's corners then meet at once)
        p = Particles.polygons([[(0.0 if name == "corner" else 0.05) * mm, 1.5 * mm, 0.0]], [shape], 2500.0,
                               angle=angle)
        p.ndim, p.depth = 2, mm
        dem = DEM(p, MDP, walls=ct.polyline_walls(pts))
        _press(dem, 0, (0.0, -1.0), 0.03 * mm)
        dem._rebuild()
        dem._refresh_forces()
        assert int(dem.stats_arr[1]) == (2 if name == "corner" else 1), name
        assert _gradient_error(dem, [0]) < 1e-5, name
    # the disks of a polygon set on the same polylines: over the joint (one contact; across the
    # shared side, and in the valley also held above the joint, touching both sides apart) and in
    # the corner (two contacts)
    for name, pts in lines.items():
        # (x, y or None: pressed 0.03 mm past the first touch): in the 15 deg valley a disk touching
        # both sides has its lowest point r (1 / cos 7.6 deg - 1) = 5.3 um above the joint; at 3 um
        # it meets the two sides apart
        spots = {"valley": ((0.05 * mm, None), (0.0, 0.603 * mm)), "corner": ((0.0, None),)}
        for x, y in spots.get(name, ((0.05 * mm, None), (0.3 * mm, None))):
            p = Particles.concatenate([Particles(np.array([[x, y or 1.5 * mm, 0.0]]), 0.6 * mm, 2500.0, False),
                                       Particles.polygons([[8.0 * mm, 5.0 * mm, 0.0]], [block], 2500.0)])
            p.ndim, p.depth = 2, mm
            dem = DEM(p, MDP, walls=ct.polyline_walls(pts))
            if y is None:
                _press(dem, 0, (0.0, -1.0), 0.03 * mm)
            dem._rebuild()
            dem._refresh_forces()
            assert int(dem.stats_arr[1]) == (2 if name == "corner" else 1), (name, x)
            assert _gradient_error(dem, [0]) < 1e-5, (name, x)


@pytest.mark.parametrize("model", ["mean-depth-potential", "linear"])
def test_a_face_across_a_shallow_valley_is_one_contact_as_on_a_plane(model):
    """A 2 x 0.4 mm block lying flat across the joint of a polyline that turns towards it (a
    valley). Pressed 0.03 mm below a joint turning 0.01 deg, it crosses the pieces' shared side:
    one contact under both laws, with the straight floor's energy to the 0.3 % the valley's slope
    adds to the overlap (each side its own contact would double it). Held 0.01 mm above the joint
    of a 5 deg valley, it meets the two sides apart: the conservative law still makes it one
    contact (l = 0: the energy stays continuous when the block comes down onto the joint), whose
    force is minus its energy's gradient; the linear law there makes two."""
    mm = 1e-3
    block = np.array([[-1.0, -0.2], [1.0, -0.2], [1.0, 0.2], [-1.0, 0.2]]) * mm
    material = ct.ContactMaterial(model=model, normal_stiffness=1e3, restitution=1.0, friction=0.0)

    def vee(turn_deg):
        rise = 3 * mm * math.tan(math.radians(turn_deg / 2))
        return ct.polyline_walls([(-3 * mm, rise), (0.0, 0.0), (3 * mm, rise)])

    result = {}
    for name, walls, y in (("straight", vee(0.0), 0.17 * mm), ("nearly straight", vee(0.01), 0.17 * mm),
                           ("5 deg, apart", vee(5.0), 0.21 * mm)):
        p = Particles.polygons([[0.0, y, 0.0]], [block], 2500.0)
        p.ndim, p.depth = 2, mm
        dem = DEM(p, material, walls=walls, overlap_tolerance=0.5)
        dem._rebuild()
        dem._refresh_forces()
        result[name] = (float(dem.energy[0]), int(dem.stats_arr[1]))
        if name == "5 deg, apart" and model == "mean-depth-potential":
            assert _gradient_error(dem, [0]) < 1e-5
    assert result["straight"][1] == result["nearly straight"][1] == 1
    assert result["5 deg, apart"][1] == (1 if model == "mean-depth-potential" else 2)
    if model == "mean-depth-potential":
        # the sliver 2 x 0.03 mm: S = 6e-8 m^2, H = 2.03 mm, energy k (S / H)^2 / 2
        assert result["straight"][0] == pytest.approx(0.5e3 * (2 * mm * 0.03 * mm / (2.03 * mm)) ** 2, rel=1e-9)
        assert result["nearly straight"][0] == pytest.approx(result["straight"][0], rel=1e-2)


def test_mean_depth_potential_inputs():
    vee = ct.polyline_walls([(-1e-3, 0.0), (0.0, -1e-3), (1e-3, 0.0)])
    DEM(ex.squares_and_disks([[0.0, 0.0, 0.0]], []), MDP, walls=vee)  # polygons on segments: taken
    DEM(ex.squares_and_disks([[0.0, 0.0, 0.0]], [[3e-3, 0.0, 0.0]]), MDP, walls=vee)  # and their disks
    disks = ex.squares_and_disks([], [[0.0, 0.0, 0.0]])
    with pytest.raises(InputError, match="contacts.model"):
        DEM(disks, MDP)
    # one joined polyline carries one material: the joint's contact takes one set of parameters
    rough = ct.ContactMaterial(model="mean-depth-potential", normal_stiffness=MDP.normal_stiffness, friction=0.9)
    vee[1].material = rough
    with pytest.raises(InputError, match="walls.material"):
        DEM(ex.squares_and_disks([[0.0, 0.0, 0.0]], []), MDP, walls=vee)
    DEM(ex.squares_and_disks([[0.0, 0.0, 0.0]], []), MDP, walls=ct.polyline_walls(
        [(-1e-3, 0.0), (0.0, -1e-3), (1e-3, 0.0)], material=rough))  # the same material throughout: taken


def test_ellipse_contacts_are_its_inscribed_polygon_under_the_conservative_law():
    """An ellipse particle in the DEM collides as its inscribed 48-gon with the ellipse's own mass
    and inertia (mean-depth-potential only): released 1 deg off flat on a floor it rocks down
    without gaining energy and comes to rest on its flat side."""
    out = ex.polygon_ellipse_release(as_ellipse=True, duration=0.6)
    assert out["largest_kinetic_over_release"] < 1.0
    assert out["final_kinetic_over_release"] < 1e-3
    e = Particles.ellipses([[0, 1e-3, 0]], (1e-3, 5e-4), 2500.0)
    e.ndim = 2
    with pytest.raises(InputError, match="contacts.model"):
        DEM(e, ct.ContactMaterial(model="linear", normal_stiffness=1e3))
    dem = DEM(e, MDP)
    assert dem.n_vertices[0] == 48 and dem.mass[0] == pytest.approx(2500.0 * math.pi * 0.5e-6 * e.depth, rel=1e-12)
