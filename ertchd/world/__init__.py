"""Scenes, planning problems and PyBullet collision checking."""

from ertchd.world._problems import (
    BENCHMARK_STREAM,
    CONDITIONS,
    HOME,
    PROBLEM_FAMILY,
    RRTC_TRAINING_STREAM,
    PlanningProblem,
    ProblemSet,
    UnreachableError,
    choose_start_goal,
    make_problem,
    problem_set,
    scripted_path,
    tcp_pose,
    valid_branches,
)
from ertchd.world._spec import HeldObject, SceneSpec, SceneSpecError, Shape, box, cylinder
from ertchd.world._tasks import (
    EXPERIMENT_GOAL_SPREAD,
    EXPERIMENT_START_SPREAD,
    SIMPLIFIED_TAG,
    TASK_NAMES,
    TASKS,
    TaskDef,
    Via,
    build_scene,
    get_task,
)
from ertchd.world._userscene import (
    TARGETS_KEY,
    SceneCheckError,
    UserTarget,
    check_task_scene,
    load_scene_file,
    scene_digest,
    scene_targets,
    scene_with_targets,
    task_from_scene,
)
from ertchd.world._world import (
    BaseIntersectionError,
    ConfigurationError,
    PathAuditor,
    World,
    held_object_clearance,
)

__all__ = [
    "BENCHMARK_STREAM", "EXPERIMENT_GOAL_SPREAD", "EXPERIMENT_START_SPREAD", "PROBLEM_FAMILY",
    "RRTC_TRAINING_STREAM", "BaseIntersectionError", "CONDITIONS", "HOME", "SIMPLIFIED_TAG", "TASKS",
    "TARGETS_KEY", "TASK_NAMES", "SceneCheckError", "UserTarget",
    "check_task_scene", "load_scene_file", "scene_digest", "scene_targets", "scene_with_targets",
    "task_from_scene",
    "ConfigurationError", "HeldObject", "PathAuditor", "PlanningProblem", "ProblemSet",
    "SceneSpec", "SceneSpecError", "Shape", "TaskDef", "UnreachableError", "Via", "World", "box",
    "build_scene", "choose_start_goal", "cylinder", "get_task", "held_object_clearance",
    "make_problem", "problem_set", "scripted_path", "tcp_pose", "valid_branches",
]
