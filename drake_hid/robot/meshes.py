"""STL meshes as Wavefront OBJ, for Meshcat.

Drake's Meshcat (the live view and the HTML replay) draws `.obj` and `.gltf` meshes, not `.stl`,
and many public URDFs (example-robot-data's Talos among them) give their visual meshes as STL:
without a conversion such a robot is drawn without its links. `obj_of_stl` writes an STL file's
triangles as an OBJ once, into a cache keyed by the STL's contents, and returns its path.
"""


import hashlib
import os
import pathlib
import re

import numpy as np

_BINARY_TRIANGLE = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)),
                             ("attribute", "<u2")])
_ASCII_VERTEX = re.compile(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)")


def cache_directory() -> pathlib.Path:
    """DRAKE_HID_MESH_CACHE if set, else ~/.cache/drake_hid/meshes."""
    if "DRAKE_HID_MESH_CACHE" in os.environ:
        return pathlib.Path(os.environ["DRAKE_HID_MESH_CACHE"])
    return pathlib.Path.home() / ".cache" / "drake_hid" / "meshes"


def read_stl(data: bytes) -> np.ndarray:
    """The triangles of an STL file's bytes (binary or ASCII), shape (T, 3, 3) [the file's
    units].

    Raises:
        ValueError: the bytes are neither a binary STL of the size its count gives nor an
            ASCII STL with whole triangles.
    """
    if len(data) >= 84:
        count = int(np.frombuffer(data, "<u4", 1, 80)[0])
        if len(data) == 84 + count * _BINARY_TRIANGLE.itemsize:
            triangles = np.frombuffer(data, _BINARY_TRIANGLE, count, 84)["vertices"]
            return triangles.astype(float)
    if data.lstrip().startswith(b"solid"):
        vertices = np.array(_ASCII_VERTEX.findall(data), dtype=float)
        if len(vertices) % 3 == 0 and len(vertices):
            return vertices.reshape(-1, 3, 3)
    raise ValueError("not an STL file: neither a binary STL of the size its triangle count "
                     "gives nor an ASCII STL of whole triangles")


def obj_text(triangles: np.ndarray) -> str:
    """An OBJ of the triangles: shared vertices (the same coordinates once), one normal per
    face (the right-handed normal of its corners; a degenerate face gets +z)."""
    vertices, index = np.unique(triangles.reshape(-1, 3), axis=0, return_inverse=True)
    faces = index.reshape(-1, 3) + 1
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    length = np.linalg.norm(normals, axis=1)
    normals = np.where(length[:, None] > 0, normals / np.maximum(length, 1e-300)[:, None],
                       [0.0, 0.0, 1.0])
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    lines += [f"vn {x:.6g} {y:.6g} {z:.6g}" for x, y, z in normals]
    lines += [f"f {a}//{k} {b}//{k} {c}//{k}" for k, (a, b, c) in enumerate(faces, start=1)]
    return "\n".join(lines) + "\n"


def obj_of_stl(path) -> pathlib.Path:
    """The OBJ of the STL file at `path`, written into `cache_directory()` on first use (its
    name the STL's SHA-256), and its path."""
    data = pathlib.Path(path).read_bytes()
    target = cache_directory() / f"{hashlib.sha256(data).hexdigest()[:32]}.obj"
    if not target.is_file():
        try:
            text = obj_text(read_stl(data))
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_suffix(f".{os.getpid()}.part")
        partial.write_text(text)
        partial.replace(target)  # whole or not at all, for concurrent sweep workers
    return target
