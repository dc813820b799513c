"""The cache of generated source (`drake_hid.compiled.generated_sources`) and the planar model
built from it: the cached model computes bitwise what the freshly derived one does, and a cache
file that is not this user's own, not this key's, oversized or not JSON is never read."""

import dataclasses
import json
import os

import numpy as np
import pytest

from drake_hid import compiled
from drake_hid.robot import planar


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


def test_sources_generated_once_then_read(tmp_path, monkeypatch):
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(tmp_path))
    generate, calls = _counting({"f": "def f():\n    return 1\n"})
    first = compiled.generated_sources("unit", ["key", 1.5], generate)
    second = compiled.generated_sources("unit", ["key", 1.5], generate)
    assert first == second == {"f": "def f():\n    return 1\n"}
    assert len(calls) == 1
    # another key is another file, generated anew
    compiled.generated_sources("unit", ["key", 1.5000000000000002], generate)
    assert len(calls) == 2
    assert len(list(tmp_path.glob("unit-*.json"))) == 2


def test_cache_disabled_generates_every_time(tmp_path, monkeypatch):
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", "")
    generate, calls = _counting({"f": "x"})
    compiled.generated_sources("unit", ["k"], generate)
    compiled.generated_sources("unit", ["k"], generate)
    assert len(calls) == 2


def test_unwritable_directory_generates(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(blocker / "cache"))
    generate, calls = _counting({"f": "x"})
    assert compiled.generated_sources("unit", ["k"], generate) == {"f": "x"}
    assert len(calls) == 1


@pytest.mark.parametrize("tamper", ["other key", "not json", "not strings", "too large",
                                    "group writable", "a directory"])
def test_tampered_cache_file_is_not_read(tmp_path, monkeypatch, tamper):
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(tmp_path))
    generate, calls = _counting({"f": "the generated text"})
    compiled.generated_sources("unit", ["k"], generate)
    path = _only_file(tmp_path)
    data = json.loads(path.read_text())
    if tamper == "other key":
        path.write_text(json.dumps({"key": "0" * 64, "sources": {"f": "planted"}}))
    elif tamper == "not json":
        path.write_text("{not json")
    elif tamper == "not strings":
        path.write_text(json.dumps({"key": data["key"], "sources": {"f": ["planted"]}}))
    elif tamper == "too large":
        path.write_text(json.dumps({"key": data["key"], "sources": {
            "f": "planted" + " " * compiled.GENERATED_SOURCE_MAX_BYTES}}))
    elif tamper == "group writable":
        path.write_text(json.dumps({"key": data["key"], "sources": {"f": "planted"}}))
        os.chmod(path, 0o664)
    elif tamper == "a directory":
        path.unlink()
        path.mkdir()
    sources = compiled.generated_sources("unit", ["k"], generate)
    assert sources == {"f": "the generated text"}, tamper
    assert len(calls) == 2
    if tamper != "a directory":
        # replaced by what was generated, this user's only
        assert json.loads(path.read_text())["sources"] == sources
        assert path.stat().st_mode & 0o077 == 0


def test_planar_model_from_cache_equals_derived(tmp_path, monkeypatch):
    """The planar model built from its cached source (a second build) and one derived by sympy
    with the cache off compute the same bits: outputs, Jacobian, the batch form, centroidal
    quantities and the hip's motion at random points."""
    params = planar.read_params(planar.make_plant()[0])
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", "")
    derived = planar.PlanarModel(params)
    monkeypatch.setenv("DRAKE_HID_CACHE_DIR", str(tmp_path))
    planar.PlanarModel(params)                     # derives and writes
    assert len(list(tmp_path.glob("planar_model-*.json"))) == 1
    cached = planar.PlanarModel(params)            # reads
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, v, a = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        f = 100.0 * rng.normal()
        z = np.r_[q, v, a, f]
        assert np.array_equal(cached.outputs(q, v, a, f), derived.outputs(q, v, a, f))
        assert np.array_equal(cached.outputs_jacobian(z), derived.outputs_jacobian(z))
        assert np.array_equal(cached.centroidal(q, v), derived.centroidal(q, v))
        assert np.array_equal(cached.hip(q, v, a), derived.hip(q, v, a))
    batch = rng.normal(size=(10, 31))
    for got, want in zip(cached.outputs_batch(batch), derived.outputs_batch(batch)):
        assert np.array_equal(got, want)
    # other parameters (a heavier upper body) are another entry, not the cached one
    heavier = dict(params.links)
    mass, com, inertia = heavier["upper"]
    heavier["upper"] = (mass + 1.0, com, inertia)
    other = planar.PlanarModel(dataclasses.replace(params, links=heavier))
    assert len(list(tmp_path.glob("planar_model-*.json"))) == 2
    assert not np.array_equal(other.outputs(q, v, a, f), cached.outputs(q, v, a, f))
