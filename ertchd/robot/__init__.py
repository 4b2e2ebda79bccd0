"""The Elfin 5 arm: URDF, batched forward kinematics and closed-form inverse kinematics.

>>> import numpy as np
>>> from ertchd.robot import fk, ik
>>> T = fk(np.array([0.1, -0.4, 1.2, 0.3, 0.8, -0.2]))
>>> ik(T).shape[1]
6
"""

from ertchd.robot._kinematics import (
    A2,
    D1,
    D4,
    D6,
    JOINT_LIMITS,
    ROTATION_TOLERANCE,
    TOOL_LENGTH,
    branch_labels,
    direction_from_pitch_yaw,
    fk,
    fk_flange,
    ik,
    ik_batch,
    ik_family,
    pitch_yaw_from_direction,
    pitch_yaw_from_pose,
    pose_from_position_pitch_yaw,
    wrist_centre,
)
from ertchd.robot._urdf import LINK_NAMES, URDF_PATH, urdf_text

__all__ = [
    "A2",
    "D1",
    "D4",
    "D6",
    "JOINT_LIMITS",
    "LINK_NAMES",
    "ROTATION_TOLERANCE",
    "TOOL_LENGTH",
    "URDF_PATH",
    "branch_labels",
    "direction_from_pitch_yaw",
    "fk",
    "fk_flange",
    "ik",
    "ik_batch",
    "ik_family",
    "pitch_yaw_from_direction",
    "pitch_yaw_from_pose",
    "pose_from_position_pitch_yaw",
    "urdf_text",
    "wrist_centre",
]
