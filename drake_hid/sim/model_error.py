"""Model error as scenario data: the simulated plant differs from the controller's model.

The controller (and the estimator and the capture planner) keep the nominal model; only the
simulated MultibodyPlant's parameters change. Masses and centres of mass are parameters of the
plant's Context (Drake keeps no settable defaults for them once a model is parsed), so
`apply_model_error` writes them into a Context; `run_scenario` does so before it simulates, and
so must a user who simulates a `BuiltDiagram` with a Simulator of their own:
``apply_model_error(scenario.model_error, built.plant, plant_context, built.robot_instance)``.
"""


import math
from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np
from pydrake.multibody.tree import SpatialInertia

from drake_hid.errors import ScenarioError


@dataclass
class ModelErrorConfig:
    """How the simulated robot differs from the controller's model.

    Attributes:
        mass_scale: Every link's mass times this, its rotational inertia with it (a uniformly
            denser robot), in [0.1, 10].
        link_mass_scale: Per link name, a further factor on that link's mass and inertia.
        link_com_offset_m: Per link name, an offset of its centre of mass in the link's frame
            [m] (3 numbers); the link's central inertia is kept.
        torque_scale: The torques reaching the joints are the actuators' output times this
            (an actuator gain error), in [0.1, 10].
    """

    mass_scale: float = 1.0
    link_mass_scale: Dict[str, float] = field(default_factory=dict)
    link_com_offset_m: Dict[str, List[float]] = field(default_factory=dict)
    torque_scale: float = 1.0

    def changes_inertia(self) -> bool:
        """Whether any link's mass or CoM differs (torque_scale is a system, not a parameter)."""
        return (self.mass_scale != 1.0 or bool(self.link_mass_scale)
                or bool(self.link_com_offset_m))

    def validate(self, key: str = "model_error") -> None:
        """Raises ScenarioError naming the key, the value and what is valid (link names are
        checked against the model when the Diagram is built)."""
        def scale(name, value, high):
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and 0.1 <= value <= high):
                raise ScenarioError(f"{name} must be a finite number in [0.1, {high}], "
                                    f"got {value!r}")
        scale(f"{key}.mass_scale", self.mass_scale, 10.0)
        scale(f"{key}.torque_scale", self.torque_scale, 10.0)
        for link, value in self.link_mass_scale.items():
            scale(f"{key}.link_mass_scale.{link}", value, 10.0)
        for link, offset in self.link_com_offset_m.items():
            if len(offset) != 3 or not all(math.isfinite(float(v)) and abs(float(v)) <= 0.5
                                           for v in offset):
                raise ScenarioError(f"{key}.link_com_offset_m.{link} must be 3 finite numbers "
                                    f"within +-0.5 m, got {offset}")


def _links(plant, instance):
    return {plant.get_body(index).name(): plant.get_body(index)
            for index in plant.GetBodyIndices(instance)}


def check_model_error(config: ModelErrorConfig, plant, instance,
                      key: str = "model_error") -> None:
    """Raises ScenarioError for a link name the model does not have."""
    links = _links(plant, instance)
    for table in ("link_mass_scale", "link_com_offset_m"):
        for name in getattr(config, table):
            if name not in links:
                raise ScenarioError(f"{key}.{table}: the robot has no link {name!r}; its links: "
                                    f"{sorted(links)}")


def apply_model_error(config: ModelErrorConfig, plant, plant_context, instance) -> None:
    """Writes the scaled masses and moved centres of mass into `plant_context`.

    Each link's spatial inertia is taken about its centre of mass (central inertia I_cm, mass
    m, CoM p), scaled (m s, I_cm s), the CoM moved by the offset, and set back about the link
    frame's origin (`SpatialInertia.MakeFromCentralInertia`).
    """
    if not config.changes_inertia():
        return
    check_model_error(config, plant, instance)
    for name, body in _links(plant, instance).items():
        mass = body.default_mass()
        if not mass > 0:
            continue
        s = config.mass_scale * config.link_mass_scale.get(name, 1.0)
        offset = np.asarray(config.link_com_offset_m.get(name, [0.0, 0.0, 0.0]), dtype=float)
        M_BBo_B = body.default_spatial_inertia()
        p_BoBcm = M_BBo_B.get_com()
        I_BBcm = M_BBo_B.Shift(p_BoBcm).CalcRotationalInertia()
        body.SetSpatialInertiaInBodyFrame(plant_context, SpatialInertia.MakeFromCentralInertia(
            mass * s, p_BoBcm + offset, I_BBcm * s))
