"""DEM contacts of 3D convex polyhedra (damcrack.grains.polyhedron_contacts); the validation rows
(qhull, restitution, durations, incline, tipping, momenta, free rotation) run in
test_validation_quick through dem.polyhedron_contacts."""
import math

import numpy as np
import pytest

from damcrack.errors import InputError
from damcrack.grains import contacts as ct
from damcrack.grains import polyhedron_contacts as hc
from damcrack.grains import polyhedron_experiments as px
from damcrack.grains.dem import DEM, DomainBox
from damcrack.grains.particles import Particles

SIDE = 1.0e-3
CUBE = px.box_vertices(SIDE, SIDE, SIDE)
LINEAR = ct.ContactMaterial(model="linear", normal_stiffness=1.0e4, restitution=0.5, friction=0.5)


def test_face_loops_of_a_cube_run_counter_clockwise_outside():
    p = Particles.polyhedra([[0.0, 0.0, 0.0]], CUBE, 2500.0)
    verts, loops, counts = hc.face_loops(p.planes[0], int(p.n_planes[0]), float(p.radius[0]))
    assert len(verts) == 8 and list(counts) == [4] * 6
    for f in range(6):
        v = verts[loops[f, : counts[f]]]
        area = 0.5 * sum(np.cross(v[k] - v[0], v[k + 1] - v[0]) for k in range(1, 3))
        # the loop's vector area is the outward normal times the face's area
        assert area == pytest.approx(p.planes[0, f, :3] * SIDE**2, abs=1e-15)


def test_overlap_matches_qhull_on_random_pairs():
    out = px.overlap_against_qhull(pairs=25, seed=7)
    assert out["overlapping"] > 15 and out["wrong_empty"] == 0
    assert out["volume_error"] < 1e-10 and out["centroid_error"] < 1e-10 and out["closure"] < 1e-10


def test_a_separating_face_means_no_overlap():
    rng = np.random.default_rng(5)
    seen = 0
    for _ in range(60):
        q = rng.normal(size=(2, 4))
        p = Particles.polyhedra([[0.0, 0.0, 0.0], 1.6e-3 * rng.normal(size=3)], [rng.normal(size=(9, 3)) * 1e-3] * 2,
                                2500.0, orientation=q)
        geo = hc.Geometry(p)
        geo.update(p.position, p.orientation)
        sep = hc.separating_face(geo.vertices, geo.n_vertices, geo.normals, geo.offsets, p.n_planes, 0, 1, 0.0, 0.0,
                                 0.0, 0)
        vol = geo.pair(0, 1)[0]
        if sep != 0:
            seen += 1
            assert vol == 0.0
        # the cached face is tried first and gives the same answer
        assert hc.separating_face(geo.vertices, geo.n_vertices, geo.normals, geo.offsets, p.n_planes, 0, 1, 0.0, 0.0,
                                  0.0, sep) == sep
    assert seen > 10


def test_cube_at_rest_on_a_floor_sinks_by_its_weight():
    p = Particles.polyhedra([[0.0, 0.0, SIDE / 2]], CUBE, 2500.0)
    d = DEM(p, LINEAR, walls=[ct.Wall("plane", point=(0, 0, 0), normal=(0, 0, 1))], gravity=(0.0, 0.0, -9.81),
            drag=2000.0)
    d.run(0.02, chunk=5000)
    weight = float(d.mass[0]) * 9.81
    # a face-on contact: F_n = k_n delta with delta the mean depth
    assert SIDE / 2 - p.position[0, 2] == pytest.approx(weight / 1.0e4, rel=1e-6)
    assert np.abs(p.omega[0]).max() < 1e-9


def test_periodic_image_gives_the_same_contact():
    # two cubes face to face across the periodic x boundary, and the same pair side by side
    box = DomainBox((0.0, 0.0, 0.0), (4 * SIDE, 4 * SIDE, 4 * SIDE), (True, True, True))
    gap = 0.9 * SIDE
    # cube 1 sits at x = 0.05 side - gap + L: its image at 0.05 side - gap overlaps cube 0 by 0.1 side
    across = Particles.polyhedra([[0.05 * SIDE, 2 * SIDE, 2 * SIDE], [0.05 * SIDE - gap + 4 * SIDE, 2 * SIDE, 2 * SIDE]],
                                 CUBE, 2500.0)
    inside = Particles.polyhedra([[2 * SIDE, 2 * SIDE, 2 * SIDE], [2 * SIDE - gap, 2 * SIDE, 2 * SIDE]], CUBE, 2500.0)
    mat = ct.ContactMaterial(model="linear", normal_stiffness=1.0e4, restitution=0.5, friction=0.5)
    a = DEM(across, mat, box=box, overlap_tolerance=1.0)
    b = DEM(inside, mat, box=box, overlap_tolerance=1.0)
    assert a.stats_arr[0] == 1 and b.stats_arr[0] == 1
    assert a.force == pytest.approx(b.force, rel=1e-9, abs=1e-18)
    assert a.force[0, 0] == pytest.approx(1.0e4 * 0.1 * SIDE, rel=1e-9)


def test_checkpoint_round_trip_continues_to_the_bit():
    def make():
        rng = np.random.default_rng(2)
        pts = [rng.normal(size=(8, 3)) * 0.3e-3 for _ in range(8)]
        ijk = np.array([(i % 2, (i // 2) % 2, i // 4) for i in range(8)], float) * 1.1e-3
        p = Particles.polyhedra(ijk, pts, 2500.0, orientation=rng.normal(size=(8, 4)))
        p.velocity[:] = 0.05 * (p.position.mean(0) - p.position) / 1e-3
        p.omega[:] = rng.normal(size=(8, 3)) * 30
        return DEM(p, LINEAR, overlap_tolerance=1.0)

    a = make()
    a.advance(3000)
    state = {k: np.array(v, copy=True) for k, v in a.state_arrays().items()}
    pos, vel, om, q = (a.particles.position.copy(), a.particles.velocity.copy(), a.particles.omega.copy(),
                       a.particles.orientation.copy())
    a.advance(3000)
    b = make()
    b.particles.position[:] = pos
    b.particles.velocity[:] = vel
    b.particles.omega[:] = om
    b.particles.orientation[:] = q
    b.load_state_arrays(state)
    b.advance(3000)
    assert np.array_equal(a.particles.position, b.particles.position)
    assert np.array_equal(a.particles.orientation, b.particles.orientation)
    assert np.array_equal(a.angular_momentum, b.angular_momentum)


@pytest.mark.parametrize("change, field", [
    (dict(model="hertz"), "contacts.model"),
    (dict(model="mean-depth-potential"), "contacts.model"),
    (dict(rolling_friction=0.1), "contacts.rolling_friction"),
    (dict(lubrication=True, lubrication_viscosity=1e-3, lubrication_cutoff=1e-5), "contacts.lubrication"),
])
def test_refused_laws(change, field):
    p = Particles.polyhedra([[0.0, 0.0, 0.0]], CUBE, 2500.0)
    kw = dict(model="linear", normal_stiffness=1.0e4)
    kw.update(change)
    with pytest.raises(InputError) as err:
        DEM(p, ct.ContactMaterial(**kw))
    assert err.value.field == field


@pytest.mark.parametrize("wall, field", [
    (ct.Wall("segment", vertices=((0, 0), (1, 0))), "walls.kind"),  # a 2D wall (triangles are taken)
    (ct.Wall("plane", hole_radius=1e-3), "walls.plane.thickness"),  # a plate with a hole needs its thickness
])
def test_refused_walls(wall, field):
    p = Particles.polyhedra([[0.0, 0.0, 5e-3]], CUBE, 2500.0)
    with pytest.raises(InputError) as err:
        DEM(p, LINEAR, walls=[wall])
    assert err.value.field == field


def test_polyhedra_mixed_with_spheres_take_the_linear_law_only():
    cube = Particles.polyhedra([[0.0, 0.0, 0.0]], CUBE, 2500.0)
    ball = Particles(np.array([[3e-3, 0.0, 0.0]]), 0.5e-3, 2500.0, False)
    DEM(Particles.concatenate([cube, ball]), LINEAR)
    with pytest.raises(InputError) as err:
        DEM(Particles.concatenate([cube, ball]), ct.ContactMaterial(model="overlap-volume", normal_stiffness=1e10))
    assert err.value.field == "contacts.model"


def test_tilted_cube_on_an_edge_lands_and_settles_flat():
    # a cube released 20 deg off flat turns onto a face (the force acts at the overlap's centroid)
    a = math.radians(20.0)
    q = [math.cos(a / 2), 0.0, math.sin(a / 2), 0.0]
    p = Particles.polyhedra([[0.0, 0.0, 0.8 * SIDE]], CUBE, 2500.0, orientation=q)
    d = DEM(p, LINEAR, walls=[ct.Wall("plane", point=(0, 0, 0), normal=(0, 0, 1))], gravity=(0.0, 0.0, -9.81))
    d.run(0.1, chunk=5000)
    rot = p.rotation_matrices()[0]
    up = np.abs(rot.T @ np.array([0.0, 0.0, 1.0])).max()  # one body axis vertical
    assert up == pytest.approx(1.0, abs=1e-6)
    assert p.position[0, 2] == pytest.approx(SIDE / 2, rel=1e-4)


def test_cli_pours_polyhedra(tmp_path):
    import json

    from damcrack.cli import main

    out = tmp_path / "pour"
    assert main(["grains", "pack", "deposition", "--shape", "tetrahedron", "--box-m", "0.005", "0.005", "0.0012",
                 "--friction", "0.5", "--out", str(out), "--quiet"]) == 0
    sm = json.loads((out / "packing.json").read_text())
    count = round(0.005 * 0.005 * 0.0012 * 0.6 / (math.pi / 6 * 1e-9))  # --porosity 0.4 of the box
    assert sm["shape"] == "tetrahedron" and sm["count"] == count and sm["settled"]
    assert 0.3 < sm["porosity"] < 0.8 and sm["worst_overlap"] < 0.05
    for name in ("grains.vtu", "grains.csv", "porosity_profile.csv", "porosity_profile.png"):
        assert (out / name).stat().st_size > 0
    import meshio

    mesh = meshio.read(out / "grains.vtu")
    assert mesh.cells_dict["triangle"].shape[0] == count * 4  # four triangular faces per grain


def test_cli_shapes_match_the_packing_module():
    from damcrack.cli import build_parser
    from damcrack.grains.packing import POLYHEDRON_SHAPES

    pack = build_parser()._subparsers._group_actions[0].choices["grains"]
    action = next(a for a in pack._subparsers._group_actions[0].choices["pack"]._actions if a.dest == "shape")
    assert tuple(action.choices) == ("sphere",) + POLYHEDRON_SHAPES


def test_polyhedron_grain_has_the_equivalent_volume():
    from scipy.spatial import ConvexHull

    from damcrack.grains.packing import POLYHEDRON_SHAPES, polyhedron_grain

    for shape in POLYHEDRON_SHAPES:
        v = polyhedron_grain(shape, 1e-3, rng=3)
        assert ConvexHull(v).volume == pytest.approx(math.pi / 6 * 1e-9, rel=1e-12)
    with pytest.raises(InputError):
        polyhedron_grain("sphere", 1e-3)


def test_volumes_below_are_exact_for_a_tilted_cube():
    # a cube turned 45 deg about x: its section area at height z above its lowest edge is
    # side * 2 min(z, 2h - z) (h = side / sqrt 2), so the volume below z is side * z^2 up to h
    a = math.radians(45.0)
    p = Particles.polyhedra([[0.0, 0.0, 2e-3]], CUBE, 2500.0, orientation=[math.cos(a / 2), math.sin(a / 2), 0, 0])
    geo = hc.Geometry(p)
    geo.update(p.position, p.orientation)
    h = SIDE / math.sqrt(2.0)
    bottom = 2e-3 - h
    z = np.array([bottom - 1e-4, bottom + 0.3 * h, bottom + h, bottom + 1.7 * h, bottom + 2 * h + 1e-4])
    below = geo.volumes_below(z)
    dz = np.clip(z - bottom, 0.0, 2 * h)
    ref = np.where(dz <= h, SIDE * dz**2, SIDE**3 - SIDE * (2 * h - dz) ** 2)
    assert below == pytest.approx(ref, rel=1e-12, abs=1e-22)


def test_fluid_solver_takes_a_cube_resting_on_the_floor_with_contacts():
    from damcrack.grains.grid import WALL, Grid
    from damcrack.grains.solver import FlowSolver, FluidProperties

    grid = Grid((40, 40, 40), 1e-4, boundaries=((WALL, WALL),) * 3)
    fluid = FluidProperties(1000.0, 1e-3)
    resting = Particles.polyhedra([[2e-3, 2e-3, SIDE / 2]], CUBE, 2500.0)  # its circumscribed sphere crosses z = 0
    with pytest.raises(InputError, match="boundary"):
        FlowSolver(grid, fluid, resting.copy())
    solver = FlowSolver(grid, fluid, resting, contacts=LINEAR)
    assert solver.dem.polyhedra and solver.dem.stats_arr[1] == 0
