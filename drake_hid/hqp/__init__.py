"""Strict cascades of QPs (hierarchical QPs) on Drake's MathematicalProgram and OSQP."""

from drake_hid.hqp.cascade import CascadeOptions, CascadeSolver, solve
from drake_hid.hqp.level import HqpSolution, Level, LevelSolution

__all__ = [
    "CascadeOptions",
    "CascadeSolver",
    "HqpSolution",
    "Level",
    "LevelSolution",
    "solve",
]
