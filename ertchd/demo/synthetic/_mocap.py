"""Motion-capture channel and ground-truth tables of simulated trials.

The paper's optical motion capture (10 cameras, 100 Hz) measures the hand pose directly from
wrist, palm, index and thumb markers, calibrated to ±0.47 mm. Here: the trial's motion is
sampled at ``rate_hz`` and every joint position gets independent Gaussian noise whose mean
absolute value is ``noise_mae`` (σ = noise_mae · sqrt(π/2)).
"""

from __future__ import annotations

import numpy as np
import polars as pl

from ertchd.demo._track_arrays import tracks_from_arrays, truth_from_arrays
from ertchd.demo._tracks import JOINTS

from ._demonstrator import Trial

__all__ = ["MOCAP_NOISE_MAE", "mocap_tracks", "truth_table"]

MOCAP_NOISE_MAE = 0.47e-3  # m, mean absolute error of the paper's calibrated mocap


def mocap_tracks(
    trial: Trial,
    demo_id: str,
    task: str,
    target: int,
    seed: int | np.random.Generator,
    *,
    rate_hz: float = 100.0,
    noise_mae: float = MOCAP_NOISE_MAE,
) -> pl.DataFrame:
    """Simulated motion-capture tracks of a trial (channel ``"mocap"``).

    Parameters
    ----------
    trial : Trial
    demo_id, task, target
        Identity columns of the rows.
    seed : int or numpy.random.Generator
    rate_hz : float
        Capture rate (the paper's system: 100 Hz).
    noise_mae : float
        Mean absolute position error per axis (m).

    Returns
    -------
    polars.DataFrame
        Tracks table (shoulder, elbow, wrist, hand), confidence 1, no gaps.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    n = int(np.floor(trial.duration * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    joints = trial.motion.sample(t)
    sigma = noise_mae * np.sqrt(np.pi / 2.0)
    noisy = {j: joints[j] + rng.normal(0.0, sigma, joints[j].shape) for j in JOINTS}
    return tracks_from_arrays(demo_id, task, target, "mocap", t, noisy)


def truth_table(
    trial: Trial, demo_id: str, task: str, target: int, t: np.ndarray | None = None
) -> pl.DataFrame:
    """Ground-truth table of a trial at its own sample times or at times ``t``, shape (N,)."""
    if t is None:
        return truth_from_arrays(demo_id, task, target, trial.t, trial.joints)
    t = np.asarray(t, float)
    return truth_from_arrays(demo_id, task, target, t, trial.motion.sample(t))
