"""The planar model's state at one instant of a `drake-hid run ... --log` run log.

    python docs/studies/push_capture/initial_state.py --log tf.npz --time 1.0 1.04

prints, for each time, the planar state (left leg) and how far the logged state is from the
model's assumptions (right leg mirroring the left, non-sagittal joints at 0, soles flat).
"""

import argparse
import json

import numpy as np
from drake_hid.robot import model as hid_model
from drake_hid.robot import planar as planar_model


SAGITTAL_JOINTS = ("AFE", "KFE", "HFE")
OTHER_JOINTS = tuple(j for j in hid_model.LEG_JOINTS if j not in SAGITTAL_JOINTS)


def load_log(path):
    """Reads a run log: returns (state_time [s] (n,), state (n, nq + nv), pushes: the list of
    {body, start_s, duration_s, force_W} from the log's metadata)."""
    log = np.load(path, allow_pickle=True)
    meta = json.loads(str(log["meta_json"]))
    return log["state_time"], log["state"], meta.get("pushes", [])


def set_logged_state(plant, context, state_time, state, t):
    """Sets the plant's state to the logged sample nearest t; returns that sample's time [s]."""
    i = int(np.argmin(np.abs(state_time - t)))
    plant.SetPositionsAndVelocities(context, state[i])
    return float(state_time[i])


def planar_state(plant, context, side="L"):
    """Planar (q, v): AFE, KFE, HFE angles [rad] and rates [rad/s] of one leg."""
    joints = [plant.GetJointByName(f"{side}_{j}") for j in SAGITTAL_JOINTS]
    return (np.array([j.get_angle(context) for j in joints]),
            np.array([j.get_angular_rate(context) for j in joints]))


def planarity(plant, context):
    """How far the full state is from the planar model's assumptions. Returns a dict:
    max |q| [rad] of the non-sagittal leg joints, max |left - right| of the planar q [rad] and
    v [rad/s], the soles' max |roll|, |pitch| [rad], |pitch rate| [rad/s] and their x offset [m].
    """
    q_left, v_left = planar_state(plant, context, "L")
    q_right, v_right = planar_state(plant, context, "R")
    others = [plant.GetJointByName(f"{s}_{j}").get_angle(context)
              for s in hid_model.SIDES for j in OTHER_JOINTS]
    soles = [plant.GetFrameByName(f).CalcPoseInWorld(context) for f in hid_model.SOLE_FRAMES]
    rpy = np.array([s.rotation().ToRollPitchYaw().vector() for s in soles])
    return dict(non_sagittal_q=float(np.max(np.abs(others))),
                left_right_q=float(np.max(np.abs(q_left - q_right))),
                left_right_v=float(np.max(np.abs(v_left - v_right))),
                sole_roll=float(np.max(np.abs(rpy[:, 0]))),
                sole_pitch=float(np.max(np.abs(rpy[:, 1]))),
                sole_pitch_rate=float(max(abs(plant.GetFrameByName(f).CalcSpatialVelocityInWorld(
                    context).rotational()[1]) for f in hid_model.SOLE_FRAMES)),
                sole_dx=float(soles[0].translation()[0] - soles[1].translation()[0]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--log", default="tf.npz", help="run log (.npz) [%(default)s]")
    parser.add_argument("--time", type=float, nargs="+", default=[1.0], help="times [s]")
    args = parser.parse_args()
    plant, _ = planar_model.make_plant()
    context = plant.CreateDefaultContext()
    state_time, state, pushes = load_log(args.log)
    print("pushes in the log:", pushes)
    for t in args.time:
        t_sample = set_logged_state(plant, context, state_time, state, t)
        q, v = planar_state(plant, context)
        print(f"t = {t_sample:.3f} s: q (AFE, KFE, HFE) = {np.round(q, 5)} rad, "
              f"v = {np.round(v, 4)} rad/s")
        print("   ", {k: f"{x:.2e}" for k, x in planarity(plant, context).items()})


if __name__ == "__main__":
    main()
