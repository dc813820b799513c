"""drake-hid: hierarchical inverse dynamics for torque-controlled humanoids, as Drake systems.

The public names below are imported on first use, so that `import drake_hid.hqp` (numpy and
pydrake.solvers only) does not pull in the multibody and systems parts.
"""

import importlib

_PUBLIC = {
    "BalanceControllerSystem": "drake_hid.controller",
    "HierarchicalControllerConfig": "drake_hid.controller",
    "HierarchicalInverseDynamicsController": "drake_hid.controller",
    "OrthogonalControllerConfig": "drake_hid.orthogonal",
    "OrthogonalDecompositionController": "drake_hid.orthogonal",
    "HydraulicActuator": "drake_hid.hydraulic_actuator",
    "StateEstimator": "drake_hid.estimator",
    "InvariantEkfEstimator": "drake_hid.ekf_estimator",
    "RobotQuantities": "drake_hid.robot",
    "Scenario": "drake_hid.scenario",
    "load_scenario": "drake_hid.scenario",
    "build_diagram": "drake_hid.builder",
    "run_scenario": "drake_hid.simulation",
    "DrakeHidError": "drake_hid.errors",
    "ScenarioError": "drake_hid.errors",
    "SweepError": "drake_hid.errors",
    "ModelError": "drake_hid.errors",
    "HqpError": "drake_hid.errors",
    "SignalError": "drake_hid.errors",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name):
    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'drake_hid' has no attribute {name!r}")
