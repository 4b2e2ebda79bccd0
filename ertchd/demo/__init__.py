"""Human demonstrations: synthetic demonstrator, RGB rendering, marker tracking, storage.

Pipeline (paper §III-D.1, §IV-B.1): a right arm moves through a task outline
(:func:`simulate_trials`) -> a motion-capture channel (:func:`mocap_tracks`) and RGB video
(:func:`render_frames`, :func:`write_video`) -> a colour-marker tracker with depth from
apparent size (:func:`track_video`) -> tracks tables in Parquet (:func:`write_tracks`,
:func:`read_tracks`). Importers read MediaPipe / OpenPose / plain CSV skeleton output.

Task frame: x forward from the body, y to its left, z up (metres, at the task start).
"""

from ertchd.demo._camera import Camera, side_camera
from ertchd.demo._dataset import load_demo
from ertchd.demo._demo_folder import DemoManifest, load_demonstrations, tracking_error_table
from ertchd.demo._demonstrator import simulate_trials
from ertchd.demo._example import write_user_demos
from ertchd.demo._importers import (
    TASK_FROM_IMAGE_AXES,
    read_mediapipe_csv,
    read_mediapipe_json,
    read_openpose_json,
    read_plain_csv,
)
from ertchd.demo._markers import DEFAULT_MARKER_RADIUS
from ertchd.demo._mediapipe import track_video_mediapipe
from ertchd.demo._mocap import mocap_tracks, truth_table
from ertchd.demo._outline import sample_outline
from ertchd.demo._render import RenderSettings, render_frames
from ertchd.demo._stage import record_demonstrations
from ertchd.demo._tasks import task_outline
from ertchd.demo._track_arrays import demo_arrays, split_demos
from ertchd.demo._tracker import TrackerSettings, detect_markers, track_frames, track_video, tracking_error
from ertchd.demo._tracks import DemoDataError, read_tracks, read_truth, write_tracks, write_truth
from ertchd.demo._user import UserDemoError, import_user_demonstrations, scan_user_demonstrations
from ertchd.demo._video import open_video, write_video

__all__ = [
    "DEFAULT_MARKER_RADIUS",
    "TASK_FROM_IMAGE_AXES",
    "Camera",
    "DemoDataError",
    "DemoManifest",
    "RenderSettings",
    "TrackerSettings",
    "UserDemoError",
    "demo_arrays",
    "detect_markers",
    "import_user_demonstrations",
    "load_demo",
    "load_demonstrations",
    "mocap_tracks",
    "open_video",
    "read_mediapipe_csv",
    "read_mediapipe_json",
    "read_openpose_json",
    "read_plain_csv",
    "read_tracks",
    "read_truth",
    "record_demonstrations",
    "render_frames",
    "sample_outline",
    "scan_user_demonstrations",
    "side_camera",
    "simulate_trials",
    "split_demos",
    "task_outline",
    "track_frames",
    "track_video",
    "track_video_mediapipe",
    "tracking_error",
    "tracking_error_table",
    "truth_table",
    "write_tracks",
    "write_user_demos",
    "write_truth",
    "write_video",
]
