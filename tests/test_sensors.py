"""Sensors against independent quantities: F/T vs contact results, IMU at rest, seeds, bias."""

import numpy as np
import pytest
from pydrake.geometry import HalfSpace
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig)
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_hid.errors import ModelError
from drake_hid.robot.model import add_robot, set_standing_pose
from drake_hid.sensors import (
    ForceTorqueSensor, ForceTorqueSensorConfig, Imu, ImuConfig, JointSensors,
    JointSensorsConfig, LoadCell, LoadCellConfig, connect_imu)
from drake_hid.sensors._common import NoiseStream

FT_JOINTS = ("l_ft_sensor_joint", "r_ft_sensor_joint")
PLATES = ("l_sole_plate", "r_sole_plate")
NOISE = ForceTorqueSensorConfig(force_noise_std=1.0, torque_noise_std=0.05,
                                filter_frequency=0.0, seed=11)


def build_standing(ft_config, imu_body="pelvis", connect=None):
    """The robot on the ground, joints held at the standing pose by the plant's implicit PD;
    the IMU on `imu_body`, wired by `connect(builder, plant, imu)` (default: the per-body
    ports)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=1e-3, discrete_contact_approximation="sap", contact_model="point"), builder)
    instance = add_robot(plant, weld_torso=True)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "ground",
                                    CoulombFriction(1.0, 1.0))
    for index in plant.GetJointActuatorIndices():
        plant.get_joint_actuator(index).set_controller_gains(PdControllerGains(p=3000, d=60))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    set_standing_pose(plant, context)
    desired = np.concatenate([plant.GetPositions(context, instance)[7:],
                              np.zeros(plant.num_actuators())])
    source = builder.AddSystem(ConstantVectorSource(desired))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
    sensors = []
    for name in FT_JOINTS:
        sensor = builder.AddSystem(ForceTorqueSensor(plant, name, None, ft_config))
        builder.Connect(plant.get_reaction_forces_output_port(),
                        sensor.GetInputPort("reaction_forces"))
        sensors.append(sensor)
    imu = builder.AddSystem(Imu(plant, imu_body, RigidTransform(), ImuConfig(seed=5)))
    if connect is None:
        builder.Connect(plant.get_body_poses_output_port(), imu.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        imu.GetInputPort("body_spatial_velocities"))
        builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                        imu.GetInputPort("body_spatial_accelerations"))
    else:
        connect(builder, plant, imu)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root),
                       plant.GetPositions(context))
    return diagram, plant, sensors, imu, simulator


def expected_reading(plant, plant_context, joint_name, plate_name):
    """Contact wrench on the sole plate (from contact results) plus the plate's weight,
    about the sensor (joint child frame) origin, expressed in that frame: the wrench the
    plate exerts on the foot in a static stance."""
    plate = plant.GetBodyByName(plate_name)
    frame = plant.GetJointByName(joint_name).frame_on_child()
    X_WS = frame.CalcPoseInWorld(plant_context)
    p_WS = X_WS.translation()
    results = plant.get_contact_results_output_port().Eval(plant_context)
    torque = np.zeros(3)
    force = np.zeros(3)
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        if info.bodyB_index() == plate.index():
            f = info.contact_force()
        elif info.bodyA_index() == plate.index():
            f = -info.contact_force()
        else:
            continue
        force += f
        torque += np.cross(info.contact_point() - p_WS, f)
    # Plate weight at its centre of mass.
    mass = plate.default_mass()
    weight = mass * np.array(plant.gravity_field().gravity_vector())
    p_WPcm = plate.EvalPoseInWorld(plant_context).multiply(
        plate.default_com())
    force += weight
    torque += np.cross(p_WPcm - p_WS, weight)
    R_SW = X_WS.rotation().inverse()
    return np.concatenate([R_SW.multiply(torque), R_SW.multiply(force)])


def test_force_torque_reading_equals_contact_wrench_in_static_stance():
    """After 1 s of standing: noise-free reading = contact wrench + plate weight in the sensor
    frame to 1e-6 (relative to body weight); with noise, every component within 5 sigma."""
    for config, tolerance in [
            (ForceTorqueSensorConfig(force_noise_std=0, torque_noise_std=0,
                                     filter_frequency=0.0), None), (NOISE, 5.0)]:
        diagram, plant, sensors, _, simulator = build_standing(config)
        simulator.AdvanceTo(1.0)
        root = simulator.get_context()
        plant_context = plant.GetMyContextFromRoot(root)
        total_weight = plant.CalcTotalMass(plant_context) * 9.81
        vertical = 0.0
        for sensor, joint, plate in zip(sensors, FT_JOINTS, PLATES):
            reading = sensor.GetOutputPort("wrench").Eval(sensor.GetMyContextFromRoot(root))
            expected = expected_reading(plant, plant_context, joint, plate)
            if tolerance is None:
                np.testing.assert_allclose(reading, expected, atol=1e-6 * total_weight)
            else:
                sigma = np.array([NOISE.torque_noise_std] * 3 + [NOISE.force_noise_std] * 3)
                assert np.all(np.abs(reading - expected) < tolerance * sigma), (reading, expected)
            vertical += expected[5]
        # The two feet carry the robot's weight less the plates' (static stance, 1 %).
        plates = sum(plant.GetBodyByName(p).default_mass() for p in PLATES) * 9.81
        assert abs(vertical - (total_weight - plates)) < 0.01 * total_weight


def test_imu_at_rest_reads_gravity_up_and_gyro_bias():
    """Standing still, the specific force is +g along World z (0.1 m/s^2) and the gyro reads its
    bias (5 noise sigma); the orientation quaternion has unit norm (1e-9)."""
    _, plant, _, imu, simulator = build_standing(NOISE)
    simulator.AdvanceTo(1.0)
    root = simulator.get_context()
    context = imu.GetMyContextFromRoot(root)
    q = imu.GetOutputPort("orientation").Eval(context)
    assert abs(np.linalg.norm(q) - 1) < 1e-9
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix
    R_WS = RotationMatrix(Quaternion(q / np.linalg.norm(q)))
    f_W = R_WS.multiply(imu.GetOutputPort("linear_acceleration").Eval(context))
    np.testing.assert_allclose(f_W, [0, 0, 9.81], atol=0.1)
    gyro = imu.GetOutputPort("angular_velocity").Eval(context)
    config = imu.config
    assert np.all(np.abs(gyro - np.array(config.gyro_bias)) < 5 * config.gyro_noise_std + 0.01)


def imu_readings_in_motion(connect, imu_body="pelvis"):
    """The IMU's three outputs every 1 ms over 0.3 s, the robot starting with its pelvis
    turning and moving (so that the base's angular velocity and acceleration are not zero)."""
    _, plant, _, imu, simulator = build_standing(NOISE, imu_body, connect)
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(root)
    v = np.zeros(plant.num_velocities())
    v[:6] = [0.4, -0.3, 0.2, 0.1, -0.05, 0.02]
    plant.SetVelocities(plant_context, v)
    context = imu.GetMyContextFromRoot(root)
    readings = []
    for k in range(300):
        simulator.AdvanceTo((k + 1) * 1e-3)
        readings.append(np.concatenate([imu.GetOutputPort(port).Eval(context) for port in (
            "orientation", "angular_velocity", "linear_acceleration")]))
    return np.array(readings)


def test_imu_on_the_floating_base_reads_the_same_from_the_plant_vectors():
    """On the floating base, `connect_imu` wires the plant's state and generalized acceleration
    instead of the per-body pose, velocity and acceleration lists: the readings (the
    orientation from the state's quaternion among them) are bitwise those of the per-body
    ports, with the base moving. On another body (the welded torso) the IMU has no such ports
    and `connect_imu` wires the per-body ones."""
    per_body = imu_readings_in_motion(None)
    vectors = imu_readings_in_motion(connect_imu)
    assert np.ptp(per_body[:, 4:7], axis=0).min() > 0.01  # the gyro saw the base turn
    np.testing.assert_array_equal(vectors, per_body)
    torso = imu_readings_in_motion(connect_imu, "torso")
    np.testing.assert_array_equal(torso, imu_readings_in_motion(None, "torso"))
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    add_robot(plant, weld_torso=True)
    plant.Finalize()
    assert Imu(plant, "pelvis").HasInputPort("state")
    assert not Imu(plant, "torso").HasInputPort("state")


def test_imu_with_half_of_the_base_vectors_connected_is_refused():
    """The base's state connected without its generalized acceleration: a ModelError naming
    both ports, not a silent mix of the two wirings."""
    def state_only(builder, plant, imu):
        builder.Connect(plant.get_body_poses_output_port(), imu.GetInputPort("body_poses"))
        builder.Connect(plant.get_state_output_port(), imu.GetInputPort("state"))

    with pytest.raises(ModelError, match="'state'.*'generalized_acceleration'"):
        build_standing(NOISE, "pelvis", state_only)[4].Initialize()


def run_joint_sensors(config, steps=50):
    sensors = JointSensors(2, config)
    context = sensors.CreateDefaultContext()
    sensors.GetInputPort("joint_state").FixValue(context, [0.3, -0.2, 0.0, 0.0])
    simulator = Simulator(sensors, context)
    readings = []
    for k in range(steps):
        simulator.AdvanceTo((k + 1) * 1e-3)
        readings.append(sensors.GetOutputPort("measured_state").Eval(context).copy())
    return np.array(readings)


def test_joint_sensors_are_reproducible_and_quantised():
    """Same seed -> identical readings; another seed differs; positions are multiples of the
    resolution (1e-9 rad) and within 5 sigma of the truth plus one step."""
    config = JointSensorsConfig(position_resolution=1e-3, position_noise_std=2e-3, seed=4)
    a = run_joint_sensors(config)
    b = run_joint_sensors(config)
    np.testing.assert_array_equal(a, b)
    c = run_joint_sensors(JointSensorsConfig(position_resolution=1e-3,
                                             position_noise_std=2e-3, seed=5))
    assert np.any(a != c)
    q = a[:, :2]
    np.testing.assert_allclose(q / 1e-3, np.round(q / 1e-3), atol=1e-6)
    assert np.all(np.abs(q - [0.3, -0.2]) < 5 * 2e-3 + 1e-3)


def test_load_cell_bias_and_noise():
    """Unfiltered load cell: mean of 2000 readings = torque + bias within 4 sigma/sqrt(N);
    their spread matches the configured std to 10 %."""
    config = LoadCellConfig(noise_std=0.3, bias=[0.5, -1.0], filter_frequency=0.0, seed=9)
    cell = LoadCell(2, config)
    context = cell.CreateDefaultContext()
    cell.GetInputPort("torque").FixValue(context, [10.0, 20.0])
    simulator = Simulator(cell, context)
    readings = []
    for k in range(2000):
        simulator.AdvanceTo((k + 1) * 1e-3)
        readings.append(cell.GetOutputPort("measured_torque").Eval(context).copy())
    readings = np.array(readings)
    assert np.all(np.abs(readings.mean(axis=0) - [10.5, 19.0]) < 4 * 0.3 / np.sqrt(2000))
    assert np.all(np.abs(readings.std(axis=0) / 0.3 - 1) < 0.1)


def test_random_seed_reseeds_every_sensor_and_each_foot_has_its_own_noise():
    """`random_seed` (documented as the seed of every noise source) changes every sensor's
    reading; the same seed gives bit-identical logs; seed 0 keeps the sensors' own seeds; and
    the two F/T sensors, which share one config, draw different noise (the standing pose is
    mirror-symmetric, so left minus mirrored right is noise only: its spread must be that of
    two independent streams, not zero)."""
    from drake_hid.sim.builder import noise_config
    from drake_hid.sim.scenario import load_scenario
    from drake_hid.sensors import ForceTorqueSensorConfig
    from drake_hid.sim.simulation import run_scenario

    config = ForceTorqueSensorConfig()
    assert noise_config(config, 0) is config
    assert len({noise_config(config, 0, 0).seed, noise_config(config, 0, 1).seed,
                noise_config(config, 1, 0).seed, noise_config(config, 1, 1).seed}) == 4

    def logs(seed):
        scenario = load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                                 "{duration_s: 0.2, random_seed: %d, sensors: {enabled: true}}"
                                 % seed)
        return run_scenario(scenario).logs

    first, again, other = logs(0), logs(0), logs(1)
    keys = [k for k in first if k.startswith("sensor_") and not k.endswith("_time")]
    assert len(keys) == 7
    for key in keys:
        assert np.array_equal(first[key], again[key]), key
        assert np.max(np.abs(first[key] - other[key])) > 1e-6, key
    # Mirror the right foot's wrench [tau; f] about the sagittal plane: tau_x, tau_z, f_y flip.
    left, right = first["sensor_l_ft_sensor"], first["sensor_r_ft_sensor"] * [-1, 1, -1, 1, -1, 1]
    late = first["sensor_l_ft_sensor_time"] > 0.1
    assert np.std((left - right)[late, 5]) > 0.1


def test_a_sensor_frame_on_a_link_welded_to_the_sole_plate_is_accepted():
    """The model's `l_ft_sensor` frame is on its own link welded to the sole plate: it is a
    valid reading frame (the docstring's example once raised), with the sensor's pose in the
    joint's child frame equal to the plant's relative transform (1e-12); a frame on a moving
    body (the pelvis) is refused by name."""
    from pydrake.multibody.plant import MultibodyPlant

    from drake_hid.errors import ModelError

    plant = MultibodyPlant(1e-3)
    add_robot(plant, weld_torso=True)
    plant.Finalize()
    sensor = ForceTorqueSensor(plant, "l_ft_sensor_joint", "l_ft_sensor")
    joint = plant.GetJointByName("l_ft_sensor_joint")
    X_JcS = plant.CalcRelativeTransform(plant.CreateDefaultContext(), joint.frame_on_child(),
                                        plant.GetFrameByName("l_ft_sensor"))
    np.testing.assert_allclose(sensor._p_JcS_Jc, X_JcS.translation(), atol=1e-12)
    np.testing.assert_allclose(sensor._R_SJc.matrix(), X_JcS.rotation().inverse().matrix(),
                               atol=1e-12)
    with pytest.raises(ModelError, match="'pelvis'.*welded"):
        ForceTorqueSensor(plant, "l_ft_sensor_joint", "pelvis")


def test_noise_stream_draws_the_generators_sequence():
    """`NoiseStream.take` draws ahead in blocks: the numbers it gives, over calls of any size
    (across the blocks' ends too), are those the Generator gives one call at a time, bitwise;
    after `forget` and a new state it gives that state's sequence."""
    sizes = [9, 6, 14, 1030, 3, 14] * 40
    stream = NoiseStream(np.random.default_rng(7))
    reference = np.random.default_rng(7)
    for size in sizes:
        np.testing.assert_array_equal(stream.take(size), reference.standard_normal(size))
    state = np.random.default_rng(8).bit_generator.state
    stream.generator.bit_generator.state = state
    stream.forget()
    np.testing.assert_array_equal(stream.take(20), np.random.default_rng(8).standard_normal(20))
