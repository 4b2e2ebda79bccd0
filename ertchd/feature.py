"""Hand feature extraction from skeleton demonstrations (paper §III-D.1–2).

Right elbow and wrist positions → hand pose ``(x, y, z, pitch, yaw)`` with roll = 0 (the hand
tip is assumed on the elbow→wrist line) → lost frames filled by linear interpolation →
zero-phase Butterworth low-pass (cutoff 1 Hz) → resampling of every demonstration to
N = 101 points of normalized time → average: one 5-D *feature trajectory*.

Angle convention (shared with :func:`ertchd.robot.pose_from_position_pitch_yaw`): the tool
approach axis is ``d = (cos p cos y, cos p sin y, -sin p)``; pitch > 0 points downward and
yaw is the azimuth about +z. Hence ``pitch = atan2(-d_z, hypot(d_x, d_y))`` in
[-pi/2, pi/2] and ``yaw = atan2(d_y, d_x)``, unwrapped over time.

>>> import numpy as np
>>> elbow = np.zeros((3, 3))
>>> wrist = np.array([[1.0, 0, 0], [0, 1, 0], [1, 0, -1]])
>>> np.round(hand_pose_from_elbow_wrist(elbow, wrist)[:, 3:], 3)
array([[0.   , 0.   ],
       [0.   , 1.571],
       [0.785, 0.   ]])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import butter, sosfiltfilt

from ertchd.robot import pitch_yaw_from_direction  # the one convention (re-exported)

__all__ = [
    "FEATURE_COLUMNS",
    "N_POINTS",
    "FeatureResult",
    "average_feature",
    "fill_gaps",
    "hand_pose_from_elbow_wrist",
    "lowpass_min_samples",
    "lowpass_zero_phase",
    "pitch_yaw_from_direction",
    "resample",
]

FEATURE_COLUMNS: tuple[str, ...] = ("x", "y", "z", "pitch", "yaw")
"""Column names of a feature trajectory (positions in m, angles in rad)."""
N_POINTS = 101
"""Number of points of a resampled trajectory (the paper's N)."""


def hand_pose_from_elbow_wrist(elbow: ArrayLike, wrist: ArrayLike) -> NDArray[np.float64]:
    """Hand pose from elbow and wrist tracks (paper §III-D.1).

    Parameters
    ----------
    elbow, wrist : array_like, shape (T, 3)
        Joint positions over time; a row with any NaN is a lost frame.

    Returns
    -------
    feature : ndarray, shape (T, 5)
        Columns :data:`FEATURE_COLUMNS`: wrist position x, y, z, then pitch and yaw of the
        elbow→wrist direction (roll = 0 implied). Yaw is unwrapped over the valid frames
        (pitch lies in [-pi/2, pi/2] and needs no unwrapping). Rows of lost frames, and of
        frames where elbow and wrist coincide (direction undefined), are all NaN.
    """
    elbow = np.asarray(elbow, dtype=float)
    wrist = np.asarray(wrist, dtype=float)
    if elbow.ndim != 2 or elbow.shape[1] != 3 or elbow.shape != wrist.shape:
        raise ValueError(
            f"elbow and wrist must both have shape (T, 3), got {elbow.shape} and {wrist.shape}"
        )
    d = wrist - elbow
    pitch, yaw = pitch_yaw_from_direction(d)
    valid = np.all(np.isfinite(d), axis=1)  # inf - inf is NaN: finite d means both finite
    valid &= np.any(d != 0.0, axis=1)
    out = np.full((len(d), 5), np.nan)
    out[valid, :3] = wrist[valid]
    out[valid, 3] = pitch[valid]
    out[valid, 4] = np.unwrap(yaw[valid])
    return out


def _sos(fs: float, cutoff: float, order: int) -> NDArray[np.float64]:
    if not (np.isfinite(fs) and np.isfinite(cutoff)) or cutoff <= 0:
        raise ValueError(f"cutoff must be a positive finite frequency, got {cutoff!r}")
    if fs <= 2.0 * cutoff:
        raise ValueError(
            f"sampling rate {fs:g} Hz must exceed twice the cutoff ({2.0 * cutoff:g} Hz)"
        )
    if int(order) != order or order < 1:
        raise ValueError(f"filter order must be a positive integer, got {order!r}")
    return butter(int(order), cutoff, btype="low", fs=fs, output="sos")


def _padlen(sos: NDArray[np.float64]) -> int:
    # scipy.signal.sosfiltfilt's default padding: 3 * (2 * n_sections + 1 - trailing zeros)
    ntaps = 2 * len(sos) + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * ntaps


def lowpass_min_samples(order: int = 4) -> int:
    """Fewest samples :func:`lowpass_zero_phase` accepts for a given Butterworth order.

    ``sosfiltfilt`` pads the signal by odd extension of ``3 * (2 * n_sections + 1 - z)``
    samples (``z``: sections of first order) and needs more samples than that: 16 for
    order 4, 13 for order 3.
    """
    return _padlen(_sos(100.0, 1.0, order)) + 1


def lowpass_zero_phase(
    x: ArrayLike, fs: float, cutoff: float = 1.0, order: int = 4
) -> NDArray[np.float64]:
    """Zero-phase Butterworth low-pass along time (paper §III-D.2: cutoff 1 Hz).

    Parameters
    ----------
    x : array_like, shape (T,) or (T, d)
        Uniformly sampled signal without NaNs (fill gaps first, :func:`fill_gaps`).
    fs : float
        Sampling rate in Hz; must exceed ``2 * cutoff``.
    cutoff : float, default 1.0
        Cutoff of the Butterworth design in Hz (its own -3 dB point).
    order : int, default 4
        Order of the Butterworth design.

    Returns
    -------
    y : ndarray, same shape as ``x``

    Notes
    -----
    ``scipy.signal.sosfiltfilt`` runs the second-order-section filter forward and backward:
    zero phase, effective order ``2 * order`` (8 by default) and magnitude ``|H|**2``. The
    effective response is therefore -6 dB at ``cutoff``; its -3 dB point is at
    ``cutoff * (sqrt(2) - 1) ** (1 / (2 * order))`` (0.896 Hz for order 4 and 1 Hz, up to
    the bilinear warping, which is < 0.1 % at 60 Hz sampling).

    Edges: the signal is extended by odd reflection (which continues its end slopes) over
    two cutoff periods (``2 fs / cutoff`` samples) or as much as it is long, never less than
    ``sosfiltfilt``'s default padding. Against the default 15 samples this cuts the edge
    error on a 3 s ramp from 6 % to 0.02 % of its rise (60 Hz).

    Raises
    ------
    ValueError
        ``fs <= 2 * cutoff``, NaNs in ``x``, or fewer samples than
        :func:`lowpass_min_samples` (the filter's edge padding).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"signal must have shape (T,) or (T, d), got {x.shape}")
    sos = _sos(fs, cutoff, order)
    need = _padlen(sos) + 1
    if x.shape[0] < need:
        raise ValueError(
            f"signal too short for the zero-phase filter: {x.shape[0]} samples, need at least "
            f"{need} for order {order} ({need / fs:.3f} s at {fs:g} Hz)"
        )
    if not np.all(np.isfinite(x)):
        raise ValueError("signal contains NaN or infinite values; fill gaps before filtering")
    pad = min(x.shape[0] - 1, max(need - 1, int(np.ceil(2.0 * fs / cutoff))))
    return sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=pad)


def fill_gaps(
    x: ArrayLike,
    t: ArrayLike | None = None,
    *,
    min_valid_fraction: float = 0.5,
    name: str = "signal",
) -> tuple[NDArray[np.float64], int]:
    """Fill lost frames by linear interpolation in time.

    Parameters
    ----------
    x : array_like, shape (T,) or (T, d)
        Samples; a row with any NaN/inf is a lost frame.
    t : array_like, shape (T,), optional
        Strictly increasing sample times; default the sample index.
    min_valid_fraction : float, default 0.5
        Fewest valid rows tolerated, as a fraction of T.
    name : str
        Name of the track used in error messages (e.g. the demo id).

    Returns
    -------
    filled : ndarray, same shape as ``x``
        Interior gaps linearly interpolated; leading/trailing gaps hold the nearest valid row.
    n_filled : int
        Number of rows filled.

    Raises
    ------
    ValueError
        No valid row, or fewer than ``min_valid_fraction * T`` valid rows.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2) or x.shape[0] == 0:
        raise ValueError(f"{name}: samples must have shape (T,) or (T, d) with T > 0, got {x.shape}")
    x2 = x.reshape(len(x), -1)
    tt = np.arange(len(x), dtype=float) if t is None else np.asarray(t, dtype=float)
    if tt.shape != (len(x),):
        raise ValueError(f"{name}: times must have shape ({len(x)},), got {tt.shape}")
    valid = np.all(np.isfinite(x2), axis=1)
    n_valid = int(valid.sum())
    if n_valid == 0:
        raise ValueError(f"{name}: no valid samples (all {len(x)} frames lost)")
    if n_valid < min_valid_fraction * len(x):
        raise ValueError(
            f"{name}: too sparse, only {n_valid}/{len(x)} frames valid "
            f"({100.0 * n_valid / len(x):.0f} % < {100.0 * min_valid_fraction:.0f} % required)"
        )
    n_filled = len(x) - n_valid
    if n_filled == 0:
        return x.copy(), 0
    out = x2.copy()
    for k in range(x2.shape[1]):
        # np.interp holds the end values outside the valid range: nearest-valid fill
        out[~valid, k] = np.interp(tt[~valid], tt[valid], x2[valid, k])
    return out.reshape(x.shape), n_filled


def resample(x: ArrayLike, n: int = N_POINTS, t: ArrayLike | None = None) -> NDArray[np.float64]:
    """Linear resampling to ``n`` points of normalized time.

    Parameters
    ----------
    x : array_like, shape (T,) or (T, d), T >= 2
    n : int, default 101
    t : array_like, shape (T,), optional
        Strictly increasing sample times; default uniform sampling.

    Returns
    -------
    y : ndarray, shape (n,) or (n, d)
        ``x`` at normalized times ``linspace(0, 1, n)``; first and last samples are kept.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2) or x.shape[0] < 2:
        raise ValueError(f"resample needs shape (T,) or (T, d) with T >= 2, got {x.shape}")
    if n < 2:
        raise ValueError(f"n must be >= 2, got {n}")
    if t is None:
        u = np.linspace(0.0, 1.0, len(x))
    else:
        t = np.asarray(t, dtype=float)
        if t.shape != (len(x),) or np.any(np.diff(t) <= 0):
            raise ValueError("t must have shape (T,) and be strictly increasing")
        u = (t - t[0]) / (t[-1] - t[0])
    un = np.linspace(0.0, 1.0, n)
    x2 = x.reshape(len(x), -1)
    out = np.stack([np.interp(un, u, x2[:, k]) for k in range(x2.shape[1])], axis=1)
    return out.reshape((n,) + x.shape[1:])


@dataclass(frozen=True)
class FeatureResult:
    """Output of :func:`average_feature`.

    Attributes
    ----------
    mean : ndarray, shape (n, 5)
        The feature trajectory: average of ``per_demo``.
    per_demo : ndarray, shape (m, n, 5)
        Every demonstration gap-filled, low-passed and resampled (yaw branches aligned).
    raw : ndarray, shape (m, n, 5)
        Every demonstration gap-filled and resampled, not filtered.
    gaps_filled : ndarray of int, shape (m,)
        Lost frames filled per demonstration (NaN rows plus frames missing from the time
        stamps).
    names : tuple of str
        Demonstration names, in order.
    """

    mean: NDArray[np.float64]
    per_demo: NDArray[np.float64]
    raw: NDArray[np.float64]
    gaps_filled: NDArray[np.int64]
    names: tuple[str, ...]


def _demo_parts(demo: Any) -> tuple[Any, Any, Any, str | None]:
    if all(hasattr(demo, a) for a in ("t", "elbow", "wrist")):
        return demo.t, demo.elbow, demo.wrist, getattr(demo, "demo_id", None)
    try:
        t, elbow, wrist = demo
    except (TypeError, ValueError):
        raise TypeError(
            "each demo must be a (t, elbow, wrist) tuple or have .t, .elbow, .wrist"
        ) from None
    return t, elbow, wrist, None


def _on_frame_grid(
    t: NDArray[np.float64], x: NDArray[np.float64], name: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Insert NaN rows where the time stamps skip frames; returns (t, x, dt)."""
    if t.ndim != 1 or len(t) != len(x):
        raise ValueError(f"{name}: t must have shape ({len(x)},), got {t.shape}")
    if len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError(f"{name}: time stamps must be finite and strictly increasing")
    dt = float(np.median(np.diff(t)))
    steps = np.maximum(np.rint(np.diff(t) / dt).astype(np.int64), 1)
    if np.all(steps == 1):
        return t, x, dt
    idx = np.concatenate([[0], np.cumsum(steps)])
    tg = t[0] + dt * np.arange(idx[-1] + 1)
    tg[idx] = t
    xg = np.full((len(tg), x.shape[1]), np.nan)
    xg[idx] = x
    return tg, xg, dt


def average_feature(
    demos: Sequence[Any],
    *,
    n: int = N_POINTS,
    cutoff: float = 1.0,
    order: int = 4,
    min_demos: int = 2,
    min_valid_fraction: float = 0.5,
    names: Sequence[str] | None = None,
) -> FeatureResult:
    """The feature trajectory of a set of demonstrations (paper §III-D.2).

    Parameters
    ----------
    demos : sequence
        Each a tuple ``(t (T,), elbow (T, 3), wrist (T, 3))`` (times in s, positions in m,
        NaN rows for lost frames) or an object with ``.t``, ``.elbow``, ``.wrist`` (and
        optionally ``.demo_id``), such as the ``DemoArrays`` of :mod:`ertchd.demo`. T may differ.
    n : int, default 101
        Points per resampled trajectory.
    cutoff, order
        Low-pass design, see :func:`lowpass_zero_phase`.
    min_demos : int, default 2
        Fewest demonstrations accepted.
    min_valid_fraction : float, default 0.5
        Fewest valid frames per demonstration, see :func:`fill_gaps`.
    names : sequence of str, optional
        Names for error messages; default ``.demo_id`` or ``"demo <i>"``.

    Returns
    -------
    FeatureResult

    Notes
    -----
    Per demonstration: :func:`hand_pose_from_elbow_wrist`; frames missing from the time
    stamps (a step of k median intervals) become NaN rows; :func:`fill_gaps`; low-pass at
    ``fs = 1 / median(diff(t))``; :func:`resample` of the filtered and of the unfiltered
    track. Each demonstration's yaw is then shifted by a multiple of 2 pi to lie nearest
    the first one's (unwrapping is per track), and all by a common multiple so that the mean
    starts in (-pi, pi].

    Raises
    ------
    ValueError
        Fewer than ``min_demos`` demonstrations; a demonstration that is all NaN, too sparse,
        too short for the filter, or sampled too slowly (the message names it).
    """
    demos = list(demos)
    if len(demos) < min_demos:
        raise ValueError(f"need at least {min_demos} demonstrations, got {len(demos)}")
    if names is not None and len(names) != len(demos):
        raise ValueError(f"got {len(names)} names for {len(demos)} demonstrations")
    filtered, raw, gaps, labels = [], [], [], []
    for i, demo in enumerate(demos):
        t, elbow, wrist, demo_id = _demo_parts(demo)
        name = str(names[i]) if names is not None else (demo_id or f"demo {i}")
        labels.append(name)
        try:
            pose = hand_pose_from_elbow_wrist(elbow, wrist)
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
        tg, pose, dt = _on_frame_grid(np.asarray(t, dtype=float), pose, name)
        pose, n_filled = fill_gaps(pose, tg, min_valid_fraction=min_valid_fraction, name=name)
        try:
            smooth = lowpass_zero_phase(pose, 1.0 / dt, cutoff, order)
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
        filtered.append(resample(smooth, n))
        raw.append(resample(pose, n))
        gaps.append(n_filled)
    per_demo, raw_arr = np.stack(filtered), np.stack(raw)
    two_pi = 2.0 * np.pi
    shift = two_pi * np.rint((per_demo[:, :, 4].mean(1) - per_demo[0, :, 4].mean()) / two_pi)
    mean_start = np.mean(per_demo[:, 0, 4] - shift)
    shift += two_pi * np.ceil((mean_start - np.pi) / two_pi)
    per_demo[:, :, 4] -= shift[:, None]
    raw_arr[:, :, 4] -= shift[:, None]
    return FeatureResult(
        mean=per_demo.mean(axis=0),
        per_demo=per_demo,
        raw=raw_arr,
        gaps_filled=np.asarray(gaps, dtype=np.int64),
        names=tuple(labels),
    )
