"""drake-hid: hierarchical inverse dynamics for torque-controlled humanoids, as Drake systems.

The public names below are imported on first use, so that `import drake_hid.hqp` (numpy and
pydrake.solvers only) does not pull in the multibody and systems parts.
"""

import importlib

_PUBLIC = {
    "BalanceControllerSystem": "drake_hid.control.controller",
    "Hierarchical": "drake_hid.control.controller",
    "HierarchicalInverseDynamicsController": "drake_hid.control.controller",
    "Orthogonal": "drake_hid.control.orthogonal",
    "OrthogonalDecompositionController": "drake_hid.control.orthogonal",
    "HydraulicActuator": "drake_hid.actuators.hydraulic",
    "Hydraulic": "drake_hid.actuators.hydraulic",
    "TorqueBench": "drake_hid.actuators.torque_bench",
    "Ideal": "drake_hid.sim.scenario",
    "Balance": "drake_hid.sim.scenario",
    "StateEstimator": "drake_hid.sensors.estimator",
    "InvariantEkfEstimator": "drake_hid.sensors.ekf_estimator",
    "RobotQuantities": "drake_hid.robot.quantities",
    "Scenario": "drake_hid.sim.scenario",
    "load_scenario": "drake_hid.sim.scenario",
    "build_diagram": "drake_hid.sim.builder",
    "run_scenario": "drake_hid.sim.simulation",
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
