"""Human demonstrations: the real-data path a user's recordings take, and (re-exported) the synthetic person.

The real-data path (this package's modules): RGB video (:func:`open_video`,
:func:`write_video`) and its calibration (:class:`Camera`) -> a colour-marker tracker with
depth from apparent size (:func:`track_video`) or MediaPipe (:func:`track_video_mediapipe`),
or another tracker's files (importers: :func:`read_mediapipe_csv`, :func:`read_openpose_json`,
:func:`read_plain_csv`, ...) -> tracks tables in Parquet (:func:`write_tracks`,
:func:`read_tracks`) -> demo folders with a manifest (:func:`load_demonstrations`) and a
user's demonstrations folder (:func:`scan_user_demonstrations`,
:func:`import_user_demonstrations`).

The synthetic person (:mod:`ertchd.demo.synthetic`): a stand-in demonstrator
(:func:`simulate_trials`), its motion capture (:func:`mocap_tracks`), rendering
(:func:`render_frames`) and recorded demonstrations (:func:`record_demonstrations`).  It uses
the real-data path, which never imports it (an import-linter contract in ``pyproject.toml``);
its names are re-exported here so that ``from ertchd.demo import X`` keeps working.

Task frame: x forward from the body, y to its left, z up (metres, at the task start).
"""

from ertchd.demo._camera import Camera, side_camera
from ertchd.demo._demo_folder import DemoManifest, load_demonstrations, tracking_error_table
from ertchd.demo._importers import (
    TASK_FROM_IMAGE_AXES,
    read_mediapipe_csv,
    read_mediapipe_json,
    read_openpose_json,
    read_plain_csv,
)
from ertchd.demo._markers import DEFAULT_MARKER_RADIUS
from ertchd.demo._mediapipe import track_video_mediapipe
from ertchd.demo._track_arrays import JointSeries, demo_arrays, split_demos
from ertchd.demo._tracker import TrackerSettings, detect_markers, track_frames, track_video, tracking_error
from ertchd.demo._tracks import DemoDataError, read_tracks, read_truth, write_tracks, write_truth
from ertchd.demo._user import UserDemoError, import_user_demonstrations, scan_user_demonstrations
from ertchd.demo._video import open_video, write_video

# The synthetic person's names, re-exported for ``from ertchd.demo import X`` (imported last: the
# synthetic package uses the real-data modules above).
from ertchd.demo.synthetic import (
    RenderSettings,
    load_demo,
    mocap_tracks,
    record_demonstrations,
    render_frames,
    sample_outline,
    simulate_trials,
    task_outline,
    truth_table,
    write_user_demos,
)

__all__ = [
    "DEFAULT_MARKER_RADIUS",
    "TASK_FROM_IMAGE_AXES",
    "Camera",
    "DemoDataError",
    "DemoManifest",
    "JointSeries",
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
