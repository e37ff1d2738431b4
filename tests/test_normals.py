"""Per-vertex normals (pbrmodels.scenes.normals) and the low-polygon meshes (pbrmodels.scenes.lowpoly)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pbrmodels.scenes.lowpoly import LOWPOLY_SPHERES, uv_sphere, write_lowpoly_spheres, write_ply
from pbrmodels.scenes.normals import corner_angles, face_normals, vertex_normals

MESHES = Path(__file__).resolve().parents[1] / "data" / "scenes" / "meshes"

#: the unit cube's 8 corners, shared by its 12 triangles (counter-clockwise from outside)
CUBE_VERTICES = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
CUBE_FACES = np.array([
    [0, 1, 3], [0, 3, 2],  # x = -1
    [4, 6, 7], [4, 7, 5],  # x = +1
    [0, 4, 5], [0, 5, 1],  # y = -1
    [2, 3, 7], [2, 7, 6],  # y = +1
    [0, 2, 6], [0, 6, 4],  # z = -1
    [1, 5, 7], [1, 7, 3],  # z = +1
])


class TestFaceNormals:
    def test01_orientation_and_area(self):
        n = face_normals(CUBE_VERTICES, CUBE_FACES)
        centroids = CUBE_VERTICES[CUBE_FACES].mean(1)
        # outward: each normal is the axis of the face its triangle lies on
        np.testing.assert_allclose(n, np.round(centroids / np.abs(centroids).max(1, keepdims=True)), atol=1e-12)
        raw = face_normals(CUBE_VERTICES, CUBE_FACES, normalize=False)
        np.testing.assert_allclose(0.5 * np.linalg.norm(raw, axis=1), 2.0)  # half of a 2 × 2 face

    def test02_degenerate_triangle_has_zero_normal(self):
        v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float)
        assert np.all(face_normals(v, np.array([[0, 1, 2]])) == 0.0)

    def test03_corner_angles_sum_to_pi(self):
        v, f = uv_sphere(5, 7)
        np.testing.assert_allclose(corner_angles(v, f).sum(1), np.pi, atol=1e-12)


class TestVertexNormals:
    def test01_cube_corners(self):
        """Angle weighting gives every corner the diagonal exactly, whatever the
        triangulation; the uniform and area averages lean toward the faces whose
        two triangles both touch the corner."""
        diagonal = CUBE_VERTICES / np.sqrt(3.0)
        angle = vertex_normals(CUBE_VERTICES, CUBE_FACES, "angle")
        np.testing.assert_allclose(angle, diagonal, atol=1e-12)
        for weighting in ("uniform", "area"):
            n = vertex_normals(CUBE_VERTICES, CUBE_FACES, weighting)
            np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
            error = np.degrees(np.arccos(np.clip(np.sum(n * diagonal, 1), -1, 1)))
            assert error.max() > 5.0  # some corners are 2:1 split between faces
            assert np.all(np.sum(n * diagonal, 1) > 0.8)  # but still point outward
        # the cube's triangles all have the same area: area weighting = uniform
        np.testing.assert_allclose(vertex_normals(CUBE_VERTICES, CUBE_FACES, "area"),
                                   vertex_normals(CUBE_VERTICES, CUBE_FACES, "uniform"), atol=1e-12)

    def test02_splitting_a_face_changes_uniform_not_angle(self):
        """Split the +x face's two triangles into four about its centre: the
        angle-weighted normals of the old vertices do not move, the uniform ones do."""
        v = np.vstack([CUBE_VERTICES, [[1.0, 0.0, 0.0]]])
        c = len(v) - 1
        faces = [f for f in CUBE_FACES.tolist() if f not in ([4, 6, 7], [4, 7, 5])]
        faces += [[4, 6, c], [6, 7, c], [7, 5, c], [5, 4, c]]
        faces = np.array(faces)
        np.testing.assert_allclose(vertex_normals(v, faces, "angle")[:8],
                                   vertex_normals(CUBE_VERTICES, CUBE_FACES, "angle"), atol=1e-12)
        assert not np.allclose(vertex_normals(v, faces, "uniform")[:8],
                               vertex_normals(CUBE_VERTICES, CUBE_FACES, "uniform"), atol=1e-3)
        np.testing.assert_allclose(vertex_normals(v, faces, "angle")[c], [1, 0, 0], atol=1e-12)

    def test03_area_weighting_is_the_sum_of_cross_products(self):
        rng = np.random.default_rng(3)
        v, f = uv_sphere(7, 9)
        v = v * rng.uniform(0.7, 1.3, (len(v), 1))  # a lumpy, irregular sphere
        raw = face_normals(v, f, normalize=False)
        total = np.zeros_like(v)
        for k in range(3):
            np.add.at(total, f[:, k], raw)
        np.testing.assert_allclose(vertex_normals(v, f, "area"), total / np.linalg.norm(total, axis=1, keepdims=True),
                                   atol=1e-12)
        uniform = vertex_normals(v, f, "uniform")
        area = vertex_normals(v, f, "area")
        angle = vertex_normals(v, f, "angle")
        assert np.abs(uniform - area).max() > 1e-3 and np.abs(area - angle).max() > 1e-3

    @pytest.mark.parametrize("weighting, order", [("uniform", 1), ("area", 1), ("angle", 2)])
    def test04_sphere_normals_converge_to_the_radius(self, weighting, order):
        """On UV spheres the largest angle between vertex normal and radius falls
        as h for the uniform and area averages (the triangles' diagonals tilt
        them) and as h² for the angle-weighted one."""
        errors = []
        for rings, segments in [(16, 24), (32, 48), (64, 96)]:
            v, f = uv_sphere(rings, segments)
            n = vertex_normals(v, f, weighting)
            errors.append(np.degrees(np.arccos(np.clip(np.sum(n * v, 1), -1, 1))).max())
        for coarse, fine in zip(errors, errors[1:]):
            assert coarse / fine == pytest.approx(2.0 ** order, rel=0.1)
        assert errors[-1] < 0.5

    def test05_weightings_differ_on_the_uv_sphere(self):
        v, f = uv_sphere(4, 6)
        n = {w: vertex_normals(v, f, w) for w in ("uniform", "area", "angle")}
        assert np.abs(n["uniform"] - n["area"]).max() > 1e-3
        assert np.abs(n["uniform"] - n["angle"]).max() > 1e-3
        # the poles are symmetric: every weighting gives the axis
        for w in n.values():
            np.testing.assert_allclose(w[-2:], [[0, 1, 0], [0, -1, 0]], atol=1e-12)

    def test06_unused_vertex_and_bad_input(self):
        v = np.vstack([CUBE_VERTICES, [[5.0, 5.0, 5.0]]])
        assert np.all(vertex_normals(v, CUBE_FACES)[-1] == 0.0)
        with pytest.raises(ValueError, match="weighting must be one of uniform, area, angle"):
            vertex_normals(CUBE_VERTICES, CUBE_FACES, "mean")
        with pytest.raises(ValueError, match="face indices must lie in"):
            vertex_normals(CUBE_VERTICES, CUBE_FACES + 8)
        with pytest.raises(ValueError, match=r"expected vertices \(V, 3\)"):
            vertex_normals(CUBE_VERTICES[:, :2], CUBE_FACES)


class TestLowPoly:
    def test01_uv_sphere(self):
        v, f = uv_sphere(6, 8)
        assert v.shape == (5 * 8 + 2, 3) and f.shape == (2 * 8 * 5, 3)
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0)
        n = face_normals(v, f)
        assert np.all(np.sum(n * v[f].mean(1), 1) > 0)  # counter-clockwise from outside
        # closed: every edge is shared by exactly two triangles, in opposite directions
        edges = {(a, b) for tri in f for a, b in zip(tri, np.roll(tri, -1))}
        assert len(edges) == 3 * len(f) and all((b, a) in edges for a, b in edges)
        with pytest.raises(ValueError, match="rings ≥ 2 and segments ≥ 3"):
            uv_sphere(1, 8)

    def test02_ply_round_trip(self, llvm, tmp_path):
        import mitsuba as mi

        v, f = uv_sphere(5, 7)
        n = vertex_normals(v, f, "angle")
        mesh = mi.load_dict({"type": "ply", "filename": str(write_ply(tmp_path / "s.ply", v, f, n))})
        params = mi.traverse(mesh)
        np.testing.assert_allclose(np.asarray(params["vertex_positions"]).reshape(-1, 3), v, atol=1e-6)
        np.testing.assert_allclose(np.asarray(params["vertex_normals"]).reshape(-1, 3), n, atol=1e-6)
        assert np.array_equal(np.asarray(params["faces"]).reshape(-1, 3), f)

    def test03_committed_meshes_are_the_generator_output(self, tmp_path):
        written = write_lowpoly_spheres(tmp_path)
        assert [p.stem for p in written] == list(LOWPOLY_SPHERES)
        for path in written:
            assert (MESHES / path.name).read_bytes() == path.read_bytes(), path.name
