"""What a non-editable install gets: the wheel `pip wheel .` builds carries every subpackage
and the robot models, and the package imported from it (outside the repository) finds them."""

import os
import pathlib
import shutil
import subprocess
import sys
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_pyproject_lists_every_subpackage():
    """pyproject lists its packages by hand (the models and the scenario files are mapped in from
    models/ and diagrams/): every directory of drake_hid with an __init__.py is in that list, and
    nothing else but those two."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    listed = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    found = sorted(".".join(p.parent.relative_to(ROOT).parts)
                   for p in (ROOT / "drake_hid").rglob("__init__.py"))
    assert sorted(set(listed) - {"drake_hid.models", "drake_hid.diagrams"}) == found


def test_a_wheel_carries_the_models_and_scenarios_and_finds_them(tmp_path):
    """`pip wheel . --no-deps` (setuptools fetched from the package index) on a copy of the
    tracked sources (a build in the tree would leave build/ behind, and files deleted since an
    earlier build would ride along from it), unpacked and imported ahead of the editable
    install, from a directory outside the repository: the
    package comes from the unpacked wheel, its MODELS_DIR is the wheel's drake_hid/models, and
    both model variants parse with the degrees of freedom REFERENCE gives: the lower body's 14
    leg joints (torso held) and the 25-DoF variant's joints, plus the floating base's 6
    (20 and 31 velocities). Its DIAGRAMS_DIR is the wheel's drake_hid/diagrams, with the
    experiments' scenario file and the paper's tables."""
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    source = tmp_path / "source"
    if tracked.returncode == 0 and tracked.stdout:
        for name in tracked.stdout.splitlines():
            if (ROOT / name).is_file():
                (source / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(ROOT / name, source / name)
    else:  # not a git checkout: everything but what a build or a run leaves behind
        shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
            ".git", "build", "*.egg-info", "__pycache__", ".pytest_cache", "results"))
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps",
                            "-q", "-w", str(tmp_path / "wheel")],
                           capture_output=True, text=True, timeout=600)
    assert built.returncode == 0, built.stderr[-3000:]
    (wheel,) = (tmp_path / "wheel").glob("drake_hid-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        archive.extractall(tmp_path / "site")
    for model in ("package.xml", "sarcos_lower_body.urdf", "sarcos_25dof.urdf"):
        assert f"drake_hid/models/sarcos_lower_body/{model}" in names
    for scenarios in ("experiments.yaml", "sweeps/push_table.yaml", "tables/paper.yaml"):
        assert f"drake_hid/diagrams/{scenarios}" in names
    script = (
        "import drake_hid, drake_hid.robot.model as m\n"
        "from pydrake.multibody.plant import MultibodyPlant\n"
        "import drake_hid.sim.experiments as e\n"
        "print(drake_hid.__file__)\nprint(m.MODELS_DIR)\nprint(e.DIAGRAMS_DIR)\n"
        "print(len(e.paper_tables()['hierarchies']) > 0)\n"
        "for variant, weld in (('lower_body', True), ('25dof', False)):\n"
        "    plant = MultibodyPlant(0.001)\n"
        "    m.add_robot(plant, variant, weld_torso=weld)\n"
        "    plant.Finalize()\n"
        "    print(plant.num_velocities())\n")
    env = {k: v for k, v in os.environ.items() if k != "DRAKE_HID_MODELS_DIR"}
    env["PYTHONPATH"] = str(tmp_path / "site")
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, env=env, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    package, models, diagrams, tables_read, *velocities = run.stdout.split()
    assert pathlib.Path(package).is_relative_to(tmp_path / "site")
    assert pathlib.Path(models) == tmp_path / "site" / "drake_hid" / "models"
    assert velocities == ["20", "31"]
    assert pathlib.Path(diagrams) == tmp_path / "site" / "drake_hid" / "diagrams"
    assert tables_read == "True"
