"""The contact-surface frame of a stance foot, in which the CoP and friction rows are written.

The support rectangle and the friction pyramid belong to the ground the sole rests on, not to
the sole's measured orientation: a flat foot's sole tilts by a few 1e-4 rad on the contact's
compliance, and rows written in that tilted frame let a lateral force or a yaw moment buy
sole-frame normal force or pitch moment (e.g. f_z,S = f_z + tilt f_y). Once the CoP saturates,
the motion level then spends free internal forces (opposite lateral forces, opposite yaw
moments; only the 1e-3 force regulariser prices them) to win that margin, up to the friction
and torque limits: the legs twist, the feet spin and the robot falls (tests/test_robustness.py).

`CenterOfPressure` and `Friction` take `frame: ground` for these rows (default `sole`, the
measured sole frame). The surface frame keeps the foot's heading but takes its normal from the ground: z is the sole
normal of the nominal stance (flat ground or slope), x the sole's x-axis projected onto the
ground plane.
"""

import numpy as np

from drake_hid.errors import ScenarioError

FRAMES = ("sole", "ground")


def check_frame(task_name: str, frame: str) -> bool:
    """Returns whether `frame` is `ground`; raises ScenarioError unless it is one of FRAMES."""
    if frame not in FRAMES:
        raise ScenarioError(f"task {task_name!r}: frame must be one of {list(FRAMES)}, got {frame!r}")
    return frame == "ground"


def surface_rotation_of(R_WS: np.ndarray, z: np.ndarray) -> np.ndarray:
    """R_W,surface (3, 3) of a sole with orientation R_WS on a surface of unit normal z (World):
    z as z, the sole's x-axis projected onto the surface as x. (The control tick computes it
    by its compiled form, `drake_hid.geometry.kernels.surface_rotation_into`, through
    `TaskInputs.surface_rotation`; this form serves the plots and the replay.)"""
    x = R_WS[:, 0] - (R_WS[:, 0] @ z) * z
    norm = np.linalg.norm(x)
    if norm < 1e-6:
        # The sole stands on its toe or heel (x along the normal): keep the measured frame.
        return R_WS
    x = x / norm
    R = np.empty((3, 3))
    R[:, 0] = x
    # z x x written out (np.cross costs ~15 us on 3-vectors).
    R[0, 1] = z[1] * x[2] - z[2] * x[1]
    R[1, 1] = z[2] * x[0] - z[0] * x[2]
    R[2, 1] = z[0] * x[1] - z[1] * x[0]
    R[:, 2] = z
    return R
