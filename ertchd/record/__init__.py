"""Recordings of every pipeline stage: MCAP (Foxglove schemas) and Rerun (.rrd + blueprints).

MCAP
    :class:`McapRecorder` writes one ``.mcap`` with Foxglove well-known schemas in protobuf
    (poses, transforms, scenes, joint states, JPEG frames) and ``ertchd.*`` JSON messages
    (feature trajectories, DMP rollouts, experiences, trials, statistics);
    :func:`read_mcap_summary` reads it back with the ``mcap`` reader.
Rerun
    :func:`open_recording` streams one stage to an ``.rrd`` with the stage's default
    blueprint (:func:`blueprint_for`); ``log_*`` helpers write the stage's entities on the
    timelines ``frame``, ``time``, ``phase`` and ``waypoint``.
Checks
    :func:`verify_rrd` (``rerun rrd verify``), :func:`convert_mcap` (``rerun mcap convert``).

All files are written atomically (temporary file in the same folder, then ``os.replace``).
Times in MCAP are integer nanoseconds; quaternions are xyzw everywhere.
"""

from ertchd.record._blueprints import (
    STAGES,
    blueprint_for,
    demonstrations_blueprint,
    dmp_blueprint,
    experiences_blueprint,
    feature_blueprint,
    planning_blueprint,
    statistics_blueprint,
)
from ertchd.record._json import JSON_SCHEMAS, to_jsonable
from ertchd.record._mcap import (
    JOINT_NAMES,
    McapRecorder,
    TopicSummary,
    read_mcap_json,
    read_mcap_metadata,
    read_mcap_summary,
    scene_update,
)
from ertchd.record._rerun import (
    FEATURE_COLUMNS,
    StageRecording,
    finite_runs,
    log_dmp_rollouts,
    log_feature,
    log_joint_scalars,
    log_statistics,
    log_tracks_3d,
    log_video_frames,
    open_recording,
    stage_app_id,
    statistics_metrics,
)
from ertchd.record._rerun_world import (
    log_experiences,
    log_robot_path,
    log_scene,
    log_trees,
    typical_experience,
    urdf_visuals,
)
from ertchd.record._verify import RerunToolError, convert_mcap, rerun_cli, rrd_entities, verify_rrd

__all__ = [
    "FEATURE_COLUMNS", "JOINT_NAMES", "JSON_SCHEMAS", "STAGES", "McapRecorder", "RerunToolError",
    "StageRecording", "TopicSummary", "blueprint_for", "convert_mcap",
    "demonstrations_blueprint", "dmp_blueprint", "experiences_blueprint", "feature_blueprint",
    "finite_runs", "log_dmp_rollouts", "log_experiences", "log_feature", "log_joint_scalars",
    "log_robot_path", "log_scene", "log_statistics", "log_tracks_3d", "log_trees", "log_video_frames",
    "open_recording", "planning_blueprint", "read_mcap_json", "read_mcap_metadata", "read_mcap_summary",
    "rerun_cli", "rrd_entities", "scene_update", "stage_app_id", "statistics_blueprint", "statistics_metrics",
    "to_jsonable", "typical_experience", "urdf_visuals", "verify_rrd",
]

from ertchd.record._stages import (  # noqa: E402
    write_demonstration_recordings,
    write_experience_recordings,
    write_feature_recordings,
    write_plan_recording,
    write_statistics_recordings,
)

__all__ += [
    "write_demonstration_recordings", "write_experience_recordings", "write_feature_recordings",
    "write_plan_recording", "write_statistics_recordings",
]
