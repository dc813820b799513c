"""STL meshes as OBJ for Meshcat (drake_hid/robot/meshes.py)."""

import struct

import numpy as np
import pytest
from pydrake.geometry import Mesh
from pydrake.multibody.tree import CalcSpatialInertia

from conftest import needs_distribution
from drake_hid.robot.meshes import obj_of_stl, read_stl

# A right tetrahedron, corners 0, x, y, z, faces wound outwards: volume 1/6.
CORNERS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
FACES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def binary_stl(triangles):
    data = bytearray(80) + struct.pack("<I", len(triangles))
    for triangle in triangles:
        data += struct.pack("<3f", 0, 0, 0) + struct.pack("<9f", *np.ravel(triangle)) + b"\0\0"
    return bytes(data)


def ascii_stl(triangles):
    lines = ["solid tetra"]
    for triangle in triangles:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {x} {y} {z}" for x, y, z in triangle]
        lines += ["endloop", "endfacet"]
    return ("\n".join(lines + ["endsolid tetra"]) + "\n").encode()


@pytest.mark.parametrize("write", [binary_stl, ascii_stl])
def test_an_stl_becomes_an_obj_drake_reads_with_its_volume(write, tmp_path, monkeypatch):
    """Binary and ASCII STL: the triangles read back exactly; the OBJ shares the 4 corners and
    Drake, reading it as a Mesh, finds the tetrahedron's volume 1/6 (CalcSpatialInertia at
    density 1, to 1e-12), so the faces are whole and wound outwards."""
    monkeypatch.setenv("DRAKE_HID_MESH_CACHE", str(tmp_path / "cache"))
    triangles = CORNERS[np.array(FACES)]
    stl = tmp_path / "tetra.stl"
    stl.write_bytes(write(triangles))
    np.testing.assert_array_equal(read_stl(stl.read_bytes()), triangles)
    obj = obj_of_stl(stl)
    assert obj.parent == tmp_path / "cache" and obj.suffix == ".obj"
    text = obj.read_text()
    assert text.count("\nv ") + text.startswith("v ") == 4 and text.count("\nf ") == 4
    mass = CalcSpatialInertia(Mesh(str(obj)), 1.0).get_mass()
    assert mass == pytest.approx(1.0 / 6.0, abs=1e-12)
    assert obj_of_stl(stl) == obj  # cached: the same file


def test_a_file_that_is_no_stl_is_refused_naming_it(tmp_path, monkeypatch):
    monkeypatch.setenv("DRAKE_HID_MESH_CACHE", str(tmp_path / "cache"))
    bad = tmp_path / "bad.stl"
    bad.write_bytes(b"not a mesh at all")
    with pytest.raises(ValueError, match="bad.stl: not an STL file"):
        obj_of_stl(bad)


@needs_distribution("example-robot-data")
def test_talos_visual_meshes_are_drawn_from_obj():
    """Talos's URDF gives its visual meshes as STL, which Drake's Meshcat does not draw: the
    text Drake parses names an OBJ for every one (docs/images/talos_replay.png is the HTML
    replay drawn by chromium)."""
    from xml.etree import ElementTree

    from drake_hid.robot.description import load_description, urdf_text
    from drake_hid.robot.model import MODELS_DIR

    _, text = urdf_text(load_description(MODELS_DIR / "talos" / "talos.yaml"))
    files = [m.get("filename") for m in
             ElementTree.fromstring(text).iterfind("link/visual/geometry/mesh")]
    assert len(files) > 20
    assert all(f.startswith("file://") and f.endswith(".obj") for f in files)
