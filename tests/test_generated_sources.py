"""The cache of generated source (`drake_hid.compiled.generated_sources`) and the planar model
built from it: the cached model computes bitwise what sympy's own lambdify of the symbolic model
does, and a cache that is not private to this user (a file or directory of another user or
writable by others, a link, a second name, a pipe) or a file that is not this key's, oversized,
not JSON or missing a required entry is never read."""

import dataclasses
import json
import os
import threading

import numpy as np
import pytest

from drake_hid import compiled
from drake_hid.robot import planar

POSIX = hasattr(os, "getuid") and hasattr(os, "O_NOFOLLOW")
pytestmark = pytest.mark.skipif(not POSIX, reason="the cache is POSIX-only (owners, O_NOFOLLOW)")


def _counting(sources):
    calls = []

    def generate():
        calls.append(1)
        return dict(sources)
    return generate, calls


def _only_file(directory):
    files = [p for p in directory.iterdir() if p.suffix == ".json"]
    assert len(files) == 1
    return files[0]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    directory = tmp_path / "cache"
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(directory))
    return directory


def test_sources_generated_once_then_read(cache):
    generate, calls = _counting({"f": "def f():\n    return 1\n"})
    first = compiled.generated_sources("unit", ["key", 1.5], generate)
    second = compiled.generated_sources("unit", ["key", 1.5], generate)
    assert first == second == {"f": "def f():\n    return 1\n"}
    assert len(calls) == 1
    # another key is another file, generated anew; no key, no cache
    compiled.generated_sources("unit", ["key", 1.5000000000000002], generate)
    assert len(calls) == 2
    assert len(list(cache.glob("unit-*.json"))) == 2
    compiled.generated_sources("unit", None, generate)
    assert len(calls) == 3
    # the directory is made private
    assert cache.stat().st_mode & 0o077 == 0


def test_cache_disabled_generates_every_time(monkeypatch):
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", "")
    generate, calls = _counting({"f": "x"})
    compiled.generated_sources("unit", ["k"], generate)
    compiled.generated_sources("unit", ["k"], generate)
    assert len(calls) == 2


def test_directory_that_cannot_be_made_generates(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(blocker / "cache"))
    generate, calls = _counting({"f": "x"})
    assert compiled.generated_sources("unit", ["k"], generate) == {"f": "x"}
    assert len(calls) == 1


def _planted(cache, generate):
    """Fills the cache for key ["k"], then overwrites its file with planted sources of the same
    key; returns the file's path."""
    compiled.generated_sources("unit", ["k"], generate)
    path = _only_file(cache)
    key = json.loads(path.read_text())["key"]
    path.write_text(json.dumps({"key": key, "sources": {"f": "planted"}}))
    return path, key


@pytest.mark.parametrize("tamper", ["other key", "not json", "not strings", "too large",
                                    "missing entry", "group writable", "a directory",
                                    "a symlink", "a hard link", "a pipe"])
def test_tampered_cache_file_is_not_read(cache, tmp_path, tamper):
    generate, calls = _counting({"f": "the generated text"})
    path, key = _planted(cache, generate)
    # the planted file is read as it stands: the cases below are what turn it down
    assert compiled.generated_sources("unit", ["k"], generate) == {"f": "planted"}
    if tamper == "other key":
        path.write_text(json.dumps({"key": "0" * 64, "sources": {"f": "planted"}}))
    elif tamper == "not json":
        path.write_text("{not json")
    elif tamper == "not strings":
        path.write_text(json.dumps({"key": key, "sources": {"f": ["planted"]}}))
    elif tamper == "too large":
        path.write_text(json.dumps({"key": key, "sources": {
            "f": "planted" + " " * compiled.GENERATED_SOURCE_MAX_BYTES}}))
    elif tamper == "missing entry":
        path.write_text(json.dumps({"key": key, "sources": {"g": "planted"}}))
    elif tamper == "group writable":
        os.chmod(path, 0o664)
    elif tamper == "a directory":
        path.unlink()
        path.mkdir()
    elif tamper == "a symlink":
        target = tmp_path / "elsewhere.json"
        path.rename(target)
        path.symlink_to(target)
    elif tamper == "a hard link":
        os.link(path, tmp_path / "second_name.json")
    elif tamper == "a pipe":
        path.unlink()
        os.mkfifo(path)
    result = {}
    reader = threading.Thread(target=lambda: result.update(compiled.generated_sources(
        "unit", ["k"], generate, required=("f",))), daemon=True)
    reader.start()
    reader.join(timeout=30)
    assert not reader.is_alive(), f"{tamper}: the read blocked"
    assert result == {"f": "the generated text"}, tamper
    assert len(calls) == 2
    if tamper != "a directory":
        # replaced by what was generated: a regular file of one name, this user's only
        assert not path.is_symlink()
        assert json.loads(path.read_text())["sources"] == result
        assert path.stat().st_mode & 0o077 == 0
        assert path.stat().st_nlink == 1


@pytest.mark.parametrize("problem", ["writable by others", "another user's", "a symlink"])
def test_directory_not_private_is_not_used(tmp_path, monkeypatch, problem):
    directory = tmp_path / "cache"
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(directory))
    generate, calls = _counting({"f": "the generated text"})
    _planted(directory, generate)
    if problem == "writable by others":
        os.chmod(directory, 0o777)
    elif problem == "another user's":
        uid = os.getuid()
        monkeypatch.setattr(os, "getuid", lambda: uid + 1)
    elif problem == "a symlink":
        link = tmp_path / "link"
        link.symlink_to(directory)
        monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(link))
    with pytest.warns(UserWarning, match="generated-source cache") as warned:
        assert compiled.generated_sources("unit", ["k"], generate) == {"f": "the generated text"}
    assert "DRAKE_HID_CACHE_DIR" in str(warned[0].message)
    assert len(calls) == 2
    if problem != "another user's":
        # nothing written there either
        assert json.loads(_only_file(directory).read_text())["sources"] == {"f": "planted"}


def test_planar_model_from_cache_equals_sympy(tmp_path, monkeypatch):
    """The planar model built from its cached source (a second build) computes the same bits
    as sympy's lambdify of the symbolic model: outputs, Jacobian, the batch form, centroidal
    quantities and the hip's motion at 50 random points and a 31-knot batch."""
    params = planar.read_params(planar.make_plant()[0])
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(tmp_path))
    planar.PlanarModel(params)                     # derives and writes
    assert len(list(tmp_path.glob("planar_model-*.json"))) == 1
    cached = planar.PlanarModel(params)            # reads
    symbolic = planar.symbolic_functions(params)
    sympy_made = {name: planar.lambdify(symbolic[name], module)
                  for name, module in planar._FUNCTIONS.items()}
    shape = symbolic["jacobian_shape"]
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, v, a = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        f = 100.0 * rng.normal()
        z = np.r_[q, v, a, f]
        assert np.array_equal(cached.outputs(q, v, a, f),
                              np.asarray(sympy_made["outputs"](z), float))
        assert np.array_equal(cached.outputs_jacobian(z),
                              np.asarray(sympy_made["jacobian"](z), float).reshape(shape))
        assert np.array_equal(cached.centroidal(q, v),
                              np.array(sympy_made["kin"](np.r_[q, v].tolist())))
        assert np.array_equal(cached.hip(q, v, a),
                              np.asarray(sympy_made["hip"](np.r_[q, v, a]), float).ravel())
    batch = rng.normal(size=(10, 31))
    outputs, jacobian = cached.outputs_batch(batch)
    assert np.array_equal(outputs, np.array([np.broadcast_to(e, 31) for e in
                                             sympy_made["outputs"](batch)]))
    assert np.array_equal(jacobian, np.array([np.broadcast_to(e, 31) for e in
                                              sympy_made["jacobian"](batch)]).reshape(
                                                  *shape, 31))
    # other parameters (a heavier upper body) are another entry, not the cached one
    heavier = dict(params.links)
    mass, com, inertia = heavier["upper"]
    heavier["upper"] = (mass + 1.0, com, inertia)
    other = planar.PlanarModel(dataclasses.replace(params, links=heavier))
    assert len(list(tmp_path.glob("planar_model-*.json"))) == 2
    assert not np.array_equal(other.outputs(q, v, a, f), cached.outputs(q, v, a, f))
