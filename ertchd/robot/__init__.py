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
    FLANGE_FROM_TCP,
    JOINT_LIMITS,
    JOINT_VELOCITY_LIMITS,
    ROTATION_TOLERANCE,
    TOOL_LENGTH,
    branch_labels,
    check_poses,
    direction_from_pitch_yaw,
    fk,
    fk_flange,
    ik,
    ik_batch,
    ik_family,
    pitch_yaw_from_direction,
    pitch_yaw_from_pose,
    pose_from_position_pitch_yaw,
    within_limits,
    wrist_centre,
)
from ertchd.robot._urdf import GRIPPER_OPENING, LINK_NAMES, URDF_PATH, urdf_text, write_urdf

__all__ = [
    "A2", "D1", "D4", "D6", "FLANGE_FROM_TCP", "GRIPPER_OPENING", "JOINT_LIMITS",
    "JOINT_VELOCITY_LIMITS", "LINK_NAMES", "ROTATION_TOLERANCE", "TOOL_LENGTH", "URDF_PATH",
    "branch_labels", "check_poses", "direction_from_pitch_yaw", "fk", "ik_family",
    "fk_flange", "ik", "ik_batch", "pitch_yaw_from_direction", "pitch_yaw_from_pose",
    "pose_from_position_pitch_yaw",
    "urdf_text", "within_limits", "wrist_centre", "write_urdf",
]
