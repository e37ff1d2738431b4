"""The files the scenes of ``tests/real_scenes`` reference, made at test time
by the tools that write those formats (nothing binary is committed):

- ``textures/sky.exr`` (an ``envmap``) and ``textures/roughness.exr`` (a
  ``bitmap``), float32 EXR written with OpenEXR;
- ``textures/checker.png`` and ``textures/slide.png`` (``bitmap`` textures,
  the projector's image), 8-bit sRGB PNG written with Pillow;
- ``meshes/blob.ply``, written by Mitsuba's own ``Mesh.write_ply``;
- ``meshes/blob.serialized``, the same mesh in Mitsuba's ``serialized``
  format, written with Mitsuba's own ``FileStream`` and ``ZStream`` (the
  zlib stream its reader uses) in the layout the ``serialized`` plugin
  documents: header 0x041C, version 4, then deflated flags, name, counts,
  positions, normals, faces; an end-of-file table of mesh offsets.

:func:`make_assets` writes them all into a scene folder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: The ``serialized`` format's identifier and version (Mitsuba's serialized.cpp).
SERIALIZED_FORMAT, SERIALIZED_VERSION = 0x041C, 0x0004
#: Flags of a serialized mesh: vertex normals present, single precision.
HAS_NORMALS, SINGLE_PRECISION = 0x0001, 0x1000


def blob_mesh(rings: int = 12, segments: int = 24):
    """(positions (V, 3), normals (V, 3), faces (F, 3) uint32): a unit
    sphere with a radial bump, so that its normals are not the sphere's."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    radius = 1.0 + 0.15 * np.sin(3.0 * p) * np.sin(t) ** 2
    direction = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1)
    positions = (radius[..., None] * direction).reshape(-1, 3)
    faces = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            faces += [(a, b, c), (b, d, c)]  # counter-clockwise seen from outside
    faces = np.array(faces, dtype=np.uint32)
    # area-weighted vertex normals of the closed surface
    v0, v1, v2 = (positions[faces[:, k]] for k in range(3))
    face_normals = np.cross(v1 - v0, v2 - v0)
    normals = np.zeros_like(positions)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return positions.astype(np.float32), normals.astype(np.float32), faces


def write_ply(path: Path, positions, normals, faces) -> Path:
    """The mesh as binary PLY, written by ``mitsuba.Mesh.write_ply``."""
    import drjit as dr
    import mitsuba as mi

    mesh = mi.Mesh("blob", len(positions), len(faces), has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = dr.ravel(mi.TensorXf(positions.ravel()))
    params["vertex_normals"] = dr.ravel(mi.TensorXf(normals.ravel()))
    params["faces"] = mi.UInt(faces.ravel())
    params.update()
    mesh.write_ply(str(path))
    return path


def write_serialized(path: Path, positions, normals, faces, name: str = "blob") -> Path:
    """The mesh as a one-mesh Mitsuba ``.serialized`` file, through Mitsuba's
    ``FileStream`` (little endian) and ``ZStream`` (deflate)."""
    import mitsuba as mi

    stream = mi.FileStream(str(path), mi.FileStream.ETruncReadWrite)
    stream.set_byte_order(mi.Stream.ELittleEndian)
    stream.write_uint16(SERIALIZED_FORMAT)
    stream.write_uint16(SERIALIZED_VERSION)
    deflated = mi.ZStream(stream, mi.ZStream.EDeflateStream)
    deflated.set_byte_order(mi.Stream.ELittleEndian)
    deflated.write_uint32(HAS_NORMALS | SINGLE_PRECISION)
    deflated.write(name.encode() + b"\0")
    deflated.write_uint64(len(positions))
    deflated.write_uint64(len(faces))
    deflated.write(np.ascontiguousarray(positions, dtype="<f4").tobytes())
    deflated.write(np.ascontiguousarray(normals, dtype="<f4").tobytes())
    deflated.write(np.ascontiguousarray(faces, dtype="<u4").tobytes())
    deflated.close()  # ends the deflate stream; the file stays open below it
    stream.write_uint64(0)  # offset of mesh 0
    stream.write_uint32(1)  # one mesh
    stream.close()
    return path


def write_exr(path: Path, rgb: np.ndarray) -> Path:
    """A float32 RGB EXR written with OpenEXR."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": np.ascontiguousarray(rgb, dtype=np.float32)}) as exr:
        exr.write(str(path))
    return path


def sky(width: int = 64, height: int = 32) -> np.ndarray:
    """A latitude-longitude sky: blue above, brown ground, and a small bright
    sun (so that an envmap's importance sampling matters)."""
    v = (np.arange(height) + 0.5) / height
    u = (np.arange(width) + 0.5) / width
    uu, vv = np.meshgrid(u, v)
    up = np.clip(1.0 - 2.0 * vv, 0.0, 1.0)[..., None]
    image = up * np.array([0.35, 0.55, 1.0]) + (1.0 - up) * np.array([0.25, 0.18, 0.1])
    sun = np.exp(-(((uu - 0.3) / 0.03) ** 2 + ((vv - 0.28) / 0.05) ** 2))[..., None]
    return (image + 40.0 * sun * np.array([1.0, 0.9, 0.7])).astype(np.float32)


def roughness(size: int = 32) -> np.ndarray:
    """A float texture in RGB (equal channels): stripes of roughness 0.05 to 0.5."""
    x = (np.arange(size) + 0.5) / size
    row = 0.05 + 0.45 * (0.5 + 0.5 * np.sin(6.0 * np.pi * x))
    return np.repeat(np.tile(row, (size, 1))[..., None], 3, axis=2).astype(np.float32)


def write_png(path: Path, rgb8: np.ndarray) -> Path:
    """An 8-bit RGB PNG written with Pillow."""
    from PIL import Image

    Image.fromarray(np.ascontiguousarray(rgb8, dtype=np.uint8), "RGB").save(path)
    return path


def checker(size: int = 32, cells: int = 8) -> np.ndarray:
    i = (np.arange(size) * cells // size)
    mask = (i[:, None] + i[None, :]) % 2 == 0
    return np.where(mask[..., None], [220, 200, 60], [40, 70, 160]).astype(np.uint8)


def slide(size: int = 32) -> np.ndarray:
    """The projector's image: red, green and blue bands on white."""
    image = np.full((size, size, 3), 255, np.uint8)
    image[: size // 3, :, 1:] = 30
    image[size // 3: 2 * size // 3, :, ::2] = 30
    image[2 * size // 3:, :, :2] = 30
    return image


def make_assets(folder: Path) -> list[Path]:
    """Write every asset the scenes reference into ``folder`` (the scene
    folder: ``textures/`` and ``meshes/`` are made there); returns the paths."""
    folder = Path(folder)
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    mesh = blob_mesh()
    return [
        write_exr(folder / "textures" / "sky.exr", sky()),
        write_exr(folder / "textures" / "roughness.exr", roughness()),
        write_png(folder / "textures" / "checker.png", checker()),
        write_png(folder / "textures" / "slide.png", slide()),
        write_ply(folder / "meshes" / "blob.ply", *mesh),
        write_serialized(folder / "meshes" / "blob.serialized", *mesh),
    ]
