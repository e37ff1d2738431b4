"""Per-vertex normals of a triangle mesh, in NumPy.

Gouraud (1971) shades a polygon mesh by giving each vertex the average of
the normals of the faces around it; the seeds write the same average. Which
average matters on coarse meshes, so three weightings are offered:

* ``"uniform"`` — the mean of the unit normals of the adjacent triangles
  (Gouraud 1971, the seeds): a vertex shared by more triangles of one face
  leans toward that face;
* ``"area"`` — weighted by triangle area (the sum of the unnormalized cross
  products, Foley et al.): big triangles dominate;
* ``"angle"`` — weighted by the triangle's angle at the vertex (Thürmer &
  Wüthrich 1998): independent of how each face is split into triangles,
  the weighting Mitsuba itself uses when it computes normals.

Examples
--------
>>> import numpy as np
>>> v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
>>> f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2]])
>>> np.round(vertex_normals(v, f, "angle")[0], 6)
array([-0.57735, -0.57735, -0.57735])
"""

from __future__ import annotations

import numpy as np
from jaxtyping import Float, Int

WEIGHTINGS = ("uniform", "area", "angle")


def face_normals(vertices: Float[np.ndarray, "V 3"], faces: Int[np.ndarray, "F 3"],
                 *, normalize: bool = True) -> Float[np.ndarray, "F 3"]:
    """Normal of each triangle, (p1 − p0) × (p2 − p0) (counter-clockwise
    faces point toward the viewer). Unnormalized, its length is twice the
    area; degenerate triangles get (0, 0, 0)."""
    p = np.asarray(vertices, np.float64)[np.asarray(faces)]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return _normalized(n) if normalize else n


def corner_angles(vertices: Float[np.ndarray, "V 3"], faces: Int[np.ndarray, "F 3"]) -> Float[np.ndarray, "F 3"]:
    """The interior angle of each triangle at each of its three corners (radians)."""
    p = np.asarray(vertices, np.float64)[np.asarray(faces)]
    angles = np.empty(p.shape[:2])
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        # atan2(|a × b|, a · b): accurate for tiny and near-straight angles
        angles[:, k] = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
    return angles


def vertex_normals(vertices: Float[np.ndarray, "V 3"], faces: Int[np.ndarray, "F 3"],
                   weighting: str = "uniform") -> Float[np.ndarray, "V 3"]:
    """Unit normal at each vertex: the weighted average of its triangles' unit
    normals (see the module docstring for ``weighting``). A vertex in no
    triangle, or whose normals cancel, gets (0, 0, 0)."""
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    vertices = np.asarray(vertices, np.float64)
    faces = np.asarray(faces, np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError(f"expected vertices (V, 3) and faces (F, 3), got {vertices.shape} and {faces.shape}")
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise ValueError(f"face indices must lie in [0, {len(vertices) - 1}]")
    unit = face_normals(vertices, faces)
    if weighting == "uniform":
        weights = np.ones(faces.shape)
    elif weighting == "area":
        weights = np.repeat(0.5 * np.linalg.norm(face_normals(vertices, faces, normalize=False), axis=1)[:, None],
                            3, axis=1)
    else:
        weights = corner_angles(vertices, faces)
    total = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(total, faces[:, k], weights[:, k, None] * unit)
    return _normalized(total)


def _normalized(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)
