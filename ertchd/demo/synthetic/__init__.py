"""The synthetic person: a stand-in demonstrator, its rendering and its recorded demonstrations.

The built-in default data, used where no one has filmed a task (paper §III-D.1, §IV-B.1):
a right arm (:mod:`._arm`) of a person with their own grasp and habits (:mod:`._person`)
moves through a task outline (:func:`task_outline`, :func:`sample_outline`) with
minimum-jerk timing (:mod:`._timing`) -> simulated trials with their ground truth
(:func:`simulate_trials`) -> a motion-capture channel (:func:`mocap_tracks`) or RGB video
(:func:`render_frames`) that the real-data path's marker tracker reads
(:func:`ertchd.demo.track_video`) -> the demonstrations stage's folders
(:func:`record_demonstrations`) and the worked example of a user's folder
(:func:`write_user_demos`).

This package uses the real-data path (:mod:`ertchd.demo`: camera, tracker, tracks tables,
video, demo folders); the real-data path never imports it (an import-linter contract in
``pyproject.toml``).  ``ertchd.demo`` re-exports the names below, so ``from ertchd.demo import
record_demonstrations`` works as before.
"""

from ertchd.demo.synthetic._dataset import load_demo
from ertchd.demo.synthetic._demonstrator import Trial, simulate_trials
from ertchd.demo.synthetic._example import write_user_demos
from ertchd.demo.synthetic._mocap import mocap_tracks, truth_table
from ertchd.demo.synthetic._outline import sample_outline
from ertchd.demo.synthetic._render import RenderSettings, render_frames
from ertchd.demo.synthetic._stage import record_demonstrations
from ertchd.demo.synthetic._tasks import task_outline

__all__ = [
    "RenderSettings",
    "Trial",
    "load_demo",
    "mocap_tracks",
    "record_demonstrations",
    "render_frames",
    "sample_outline",
    "simulate_trials",
    "task_outline",
    "truth_table",
    "write_user_demos",
]
