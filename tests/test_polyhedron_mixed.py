"""Spheres in a set of 3D convex polyhedra (polyhedron_contacts: a sphere's contact on its depth
to the other body's nearest surface point, the linear law): the nearest point against qhull's
triangles, forces at a face, an edge and a corner, rest, restitution, momenta, walls and the
geometry helpers. The validation rows run in test_validation_quick through dem.mixed_polyhedra."""
import math

import numpy as np
import pytest

from damcrack.grains import contacts as ct
from damcrack.grains import polyhedron_contacts as hc
from damcrack.grains import polyhedron_experiments as px
from damcrack.grains.dem import DEM
from damcrack.grains.particles import Particles

SIDE = 1.0e-3
CUBE = px.box_vertices(SIDE, SIDE, SIDE)
LINEAR = ct.ContactMaterial(model="linear", normal_stiffness=1.0e4, restitution=0.3, friction=0.5)


def test_nearest_point_matches_the_hulls_triangles():
    out = px.point_distance_against_triangles(trials=60, seed=3)
    assert out["distance_error"] < 1e-12 and 0 < out["inside"] < 60


@pytest.mark.parametrize("where", ["face", "edge", "corner"])
def test_force_on_a_sphere_at_a_face_an_edge_and_a_corner(where):
    out = px.sphere_on_cube(where)
    assert out["force_error"] < 1e-10 and out["reaction_error"] < 1e-12 and out["torque_error"] < 1e-10


def test_sphere_rests_on_a_cube_by_its_weight():
    out = px.sphere_at_rest_on_cube()
    assert out["sink"] == pytest.approx(out["sink_ref"], rel=1e-6) and out["speed"] < 1e-9


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_sphere_cube_impact_gives_back_the_restitution(e):
    out = px.sphere_cube_impact(e)
    assert out["restitution"] == pytest.approx(e, rel=0.01)
    assert out["momentum_change"] < 1e-14 and out["spin"] < 1e-9


def test_mixed_cluster_keeps_its_momenta():
    out = px.polyhedron_cluster(count=8, spheres=4, duration=0.01)
    assert out["most_contacts"] >= 1
    assert out["momentum_change"] < 1e-12 and out["angular_momentum_change"] < 1e-10


def test_sphere_of_a_mixed_set_takes_the_spheres_wall_contact():
    # in a horizontal cylinder (axis x) a sphere rests at the bottom, sunk by m g / k (the exact
    # surface, ct.wall_gap, as for spheres alone), while the cube's contact takes the prism
    r, R = 0.4e-3, 3e-3
    cube = Particles.polyhedra([[2e-3, 0.0, -R + SIDE / 2 + 0.2e-3]], CUBE, 2500.0)
    ball = Particles(np.array([[-2e-3, 0.0, -R + r + 1e-6]]), r, 2500.0, False)
    p = Particles.concatenate([cube, ball])
    wall = ct.Wall("cylinder", axis=(1.0, 0.0, 0.0), radius=R)
    dem = DEM(p, LINEAR, walls=[wall], gravity=(0.0, 0.0, -9.81))
    dem.run(0.05, chunk=1000)
    sink = p.position[1, 2] - (-R + r)
    assert -sink == pytest.approx(p.mass[1] * 9.81 / 1.0e4, rel=1e-6)
    assert dem.stats.wall_contacts == 3  # the sphere's one and the cube's two edges
    assert abs(p.position[0, 2] - (SIDE / 2 - math.sqrt(R**2 - SIDE**2 / 4))) < 1e-4 * SIDE


def test_geometry_helpers_take_spheres():
    r = 0.5e-3
    cube = Particles.polyhedra([[0.0, 0.0, SIDE / 2]], CUBE, 2500.0)
    ball = Particles(np.array([[3e-3, 0.0, r]]), r, 2500.0, False)
    p = Particles.concatenate([cube, ball])
    geo = hc.Geometry(p)
    geo.update(p.position, p.orientation)
    low, high = geo.extent(2)
    assert np.allclose(low, [0.0, 0.0], atol=1e-15) and np.allclose(high, [SIDE, 2 * r])
    levels = np.array([0.25e-3, 0.5e-3, 2e-3])
    h = np.clip(levels, 0.0, 2 * r)
    cap = np.pi * h**2 * (3 * r - h) / 3
    assert np.allclose(geo.volumes_below(levels), np.minimum(levels, SIDE) * SIDE**2 + cap, rtol=1e-12)
