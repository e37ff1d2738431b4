"""Low-polygon meshes for the shading-mode scenes: UV spheres with shared
vertices, per-vertex normals from :mod:`pbrmodels.scenes.normals`, as Mitsuba
meshes or PLY files.

:func:`write_lowpoly_spheres` regenerates the PLY files that
``data/scenes/lowpoly_spheres.xml`` loads::

    python -m pbrmodels.scenes.lowpoly data/scenes/meshes
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from jaxtyping import Float, Int

from pbrmodels.scenes.normals import vertex_normals

#: the spheres of ``lowpoly_spheres.xml``: file stem → (rings, segments)
LOWPOLY_SPHERES = {
    "sphere_6x8": (6, 8),
    "sphere_10x16": (10, 16),
    "sphere_24x48": (24, 48),
}


def uv_sphere(rings: int, segments: int) -> tuple[Float[np.ndarray, "V 3"], Int[np.ndarray, "F 3"]]:
    """A unit sphere about the origin, y up: ``rings`` bands of latitude
    and ``segments`` of longitude, one vertex at each pole, every vertex
    shared by its triangles, faces counter-clockwise seen from outside.

    Returns (vertices (V, 3), faces (F, 3)), V = (rings − 1)·segments + 2,
    F = 2·segments·(rings − 1)."""
    if rings < 2 or segments < 3:
        raise ValueError(f"a UV sphere needs rings ≥ 2 and segments ≥ 3, got {rings} and {segments}")
    theta = np.pi * np.arange(1, rings) / rings                # polar angle from +y
    phi = 2.0 * np.pi * np.arange(segments) / segments
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring_vertices = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    north, south = len(ring_vertices), len(ring_vertices) + 1
    vertices = np.vstack([ring_vertices, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]])

    def index(ring, seg):
        return ring * segments + seg % segments

    faces = []
    for s in range(segments):
        faces.append([north, index(0, s), index(0, s + 1)])
        faces.append([south, index(rings - 2, s + 1), index(rings - 2, s)])
        for r in range(rings - 2):
            a, b = index(r, s), index(r, s + 1)
            c, d = index(r + 1, s), index(r + 1, s + 1)
            faces += [[a, c, d], [a, d, b]]
    return vertices, np.asarray(faces, np.int64)


def to_mitsuba_mesh(name: str, vertices, faces, normals=None, *, bsdf=None):
    """An ``mi.Mesh`` (active variant) with these vertices, faces and, when
    given, per-vertex normals (otherwise the mesh has face normals only)."""
    import mitsuba as mi

    props = mi.Properties()
    if bsdf is not None:
        props["bsdf"] = bsdf
    mesh = mi.Mesh(name, len(vertices), len(faces), props, has_vertex_normals=normals is not None)
    params = mi.traverse(mesh)
    # the buffers' own types: dynamic arrays also in scalar variants
    params["vertex_positions"] = type(params["vertex_positions"])(np.asarray(vertices, np.float32).ravel())
    params["faces"] = type(params["faces"])(np.asarray(faces, np.uint32).ravel())
    if normals is not None:
        params["vertex_normals"] = type(params["vertex_normals"])(np.asarray(normals, np.float32).ravel())
    params.update()
    return mesh


def write_ply(path, vertices, faces, normals=None) -> Path:
    """Write a binary little-endian PLY (float32 positions and normals, uint32 faces)."""
    vertices = np.asarray(vertices, np.float32)
    faces = np.asarray(faces, np.uint32)
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(vertices)}",
              "property float x", "property float y", "property float z"]
    columns = [vertices]
    if normals is not None:
        header += ["property float nx", "property float ny", "property float nz"]
        columns.append(np.asarray(normals, np.float32))
    header += [f"element face {len(faces)}", "property list uchar uint vertex_indices", "end_header"]
    vertex_block = np.ascontiguousarray(np.hstack(columns), dtype="<f4")
    face_block = np.empty(len(faces), dtype=[("n", "u1"), ("i", "<u4", 3)])
    face_block["n"] = 3
    face_block["i"] = faces
    path = Path(path)
    from pbrmodels.base.atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "wb") as out:
            out.write(("\n".join(header) + "\n").encode("ascii"))
            out.write(vertex_block.tobytes())
            out.write(face_block.tobytes())
    return path


def write_lowpoly_spheres(directory, weighting: str = "uniform") -> list[Path]:
    """Write the PLY files of :data:`LOWPOLY_SPHERES` into ``directory``,
    with per-vertex normals averaged with ``weighting``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for stem, (rings, segments) in LOWPOLY_SPHERES.items():
        vertices, faces = uv_sphere(rings, segments)
        paths.append(write_ply(directory / f"{stem}.ply", vertices, faces, vertex_normals(vertices, faces, weighting)))
    return paths


if __name__ == "__main__":  # pragma: no cover - regeneration helper
    for written in write_lowpoly_spheres(sys.argv[1] if len(sys.argv) > 1 else "data/scenes/meshes"):
        print(written)
