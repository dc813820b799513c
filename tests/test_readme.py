"""The README's Python blocks run as written, from the repository's root, and print what the
text around them says."""

import contextlib
import io
import os
import pathlib
import re

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def run_block(code):
    """Executes one block in a fresh namespace with the repository's root as the working
    directory; returns (namespace, printed text)."""
    namespace, out = {"__name__": "__readme__"}, io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README.md", "exec"), namespace)
    finally:
        os.chdir(cwd)
    return namespace, out.getvalue()


def test_the_readme_has_the_python_blocks_this_file_checks():
    assert len(BLOCKS) == 3


def test_the_diagram_block_prints_the_seed_tables_rows_and_a_standing_robot():
    """push_recovery's levels in the seed's momentum-balance table (REFERENCE section 3):
    constraints 6 + 2x6 = 18 eq and 2x14 + 2x4 + 2x4 + 2x14 = 72 ineq, motion 6 + (14 + 6) +
    2x6 = 38 eq; after the 5 Ns push the CoM it prints is the plant's (recomputed from the
    state logger's last sample, 1e-12 m) and within 2 cm of where it started; no level slack."""
    namespace, text = run_block(BLOCKS[0])
    assert "constraints: 18 eq, 72 ineq" in text
    assert "motion: 38 eq, 0 ineq" in text
    built = namespace["built"]
    log = built.state_logger.FindLog(namespace["context"])
    plant = built.plant
    fresh = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(fresh, log.data()[:, -1])
    assert log.sample_times()[-1] == pytest.approx(namespace["scenario"].duration_s, abs=1e-9)
    com = plant.CalcCenterOfMassPositionInWorld(fresh, [built.robot_instance])
    np.testing.assert_allclose(namespace["com"], com, atol=1e-12)
    moved = np.linalg.norm(com - built.initial_com)
    assert moved < 0.02
    assert f"CoM {1e3 * moved:.1f} mm" in text
    assert text.count("slack 0.0e+00") == 2


def test_the_extension_block_logs_the_feet_carrying_the_robots_weight():
    """The block's own logger, on `built.ports` in its own builder, from the default Context:
    after 1 s of standing the feet's vertical contact forces sum to the robot's weight (total
    mass from the plant times 9.81, 1 %), which it prints."""
    namespace, text = run_block(BLOCKS[1])
    plant = namespace["built"].plant
    weight = plant.CalcTotalMass(plant.CreateDefaultContext()) * 9.81
    forces = namespace["forces"]
    assert forces[2] + forces[5] == pytest.approx(weight, rel=0.01)
    assert f"the feet carry {forces[2] + forces[5]:.0f} N" in text
    assert namespace["built"].diagram is None


def test_the_cascade_block_prints_the_lexicographic_optimum():
    """By hand: level 1 minimises (y0 - 0.2)^2 + (0.5 - y0)^2 on y0 + y1 = 1, so y0 = 0.35
    with both slacks 0.15 and y1 = 0.65; level 2 can only move y2, to 1 (1e-4, OSQP)."""
    namespace, text = run_block(BLOCKS[2])
    solution = namespace["solution"]
    np.testing.assert_allclose(solution.y, [0.35, 0.65, 1.0], atol=1e-4)
    np.testing.assert_allclose(solution.levels[0].v, [0.15, 0.15], atol=1e-4)
    assert "y = [0.35 0.65 1.  ]" in text
