"""Tracks tables as arrays: one demo's joints aligned on one time base, and back.

:func:`tracks_from_arrays` / :func:`truth_from_arrays` build the long-format tables of
:mod:`ertchd.demo._tracks` from per-joint (T, 3) arrays; :func:`demo_arrays` and
:func:`split_demos` turn a table into :class:`DemoArrays`, the joints aligned on the union of
their time stamps, with NaN rows (confidence 0) where a joint has a gap or no sample.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import polars as pl

from ._tracks import JOINTS, TRACK_SCHEMA, TRUTH_SCHEMA, XYZ, DemoDataError

__all__ = [
    "DemoArrays",
    "JointSeries",
    "demo_arrays",
    "split_demos",
    "tracks_from_arrays",
    "truth_from_arrays",
]


@dataclass(frozen=True)
class DemoArrays:
    """One demo of one channel as aligned arrays.

    Attributes
    ----------
    demo_id, task, target, channel
        Identity of the demo.
    t : numpy.ndarray, shape (T,)
        Union of the joints' time stamps, strictly increasing (s).
    joints : dict[str, numpy.ndarray]
        Joint name -> positions, shape (T, 3), NaN rows where the joint has a gap or no
        sample at that time stamp.
    confidence : dict[str, numpy.ndarray]
        Joint name -> confidence, shape (T,), 0 at gaps.
    """

    demo_id: str
    task: str
    target: int
    channel: str
    t: np.ndarray
    joints: dict[str, np.ndarray]
    confidence: dict[str, np.ndarray]

    @property
    def elbow(self) -> np.ndarray:
        """Elbow positions, shape (T, 3)."""
        return self.joints["elbow"]

    @property
    def wrist(self) -> np.ndarray:
        """Wrist positions, shape (T, 3)."""
        return self.joints["wrist"]

    def gaps(self, joint: str) -> np.ndarray:
        """Boolean gap mask of a joint, shape (T,)."""
        return ~np.all(np.isfinite(self.joints[joint]), axis=1)


@runtime_checkable
class JointSeries(Protocol):
    """Joint positions sampled over time: one demonstration's ground truth for
    :func:`ertchd.demo.tracking_error`.

    Any object with these two attributes will do, e.g. a :class:`DemoArrays` or a simulated
    trial of the synthetic person (``ertchd.demo.synthetic.Trial``); the real-data path names
    no particular source of truth.

    Attributes
    ----------
    t : numpy.ndarray, shape (T,)
        Sample times (s), increasing.
    joints : Mapping[str, numpy.ndarray]
        Joint name (at least ``elbow``, ``wrist`` and the joint compared) -> positions (T, 3).
    """

    @property
    def t(self) -> np.ndarray: ...

    @property
    def joints(self) -> Mapping[str, np.ndarray]: ...


def tracks_from_arrays(
    demo_id: str,
    task: str,
    target: int,
    channel: str,
    t: np.ndarray,
    joints: Mapping[str, np.ndarray],
    confidence: Mapping[str, np.ndarray] | None = None,
) -> pl.DataFrame:
    """Build a tracks table from per-joint arrays sharing one time base.

    Parameters
    ----------
    demo_id, task, target, channel
        Identity columns (``channel`` in :data:`CHANNELS`).
    t : numpy.ndarray, shape (T,)
        Time stamps (s).
    joints : Mapping[str, numpy.ndarray]
        Joint name -> positions, shape (T, 3); NaN rows are gaps.
    confidence : Mapping[str, numpy.ndarray], optional
        Joint name -> confidence, shape (T,). Default 1 for valid samples.

    Returns
    -------
    polars.DataFrame
        Rows in :data:`TRACK_SCHEMA` (not validated; see :func:`validate_tracks`).
    """
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    parts = []
    for name, pos in joints.items():
        pos = np.asarray(pos, dtype=np.float64)
        if pos.shape != (t.size, 3):
            raise DemoDataError(f"joint {name!r}: positions must have shape ({t.size}, 3)")
        if confidence is not None and name in confidence:
            conf = np.asarray(confidence[name], dtype=np.float32).reshape(-1)
            if conf.size != t.size:
                raise DemoDataError(f"joint {name!r}: confidence must have shape ({t.size},)")
        else:
            conf = np.ones(t.size, dtype=np.float32)
        conf = np.where(np.all(np.isfinite(pos), axis=1), conf, 0.0).astype(np.float32)
        parts.append(
            pl.DataFrame(
                {
                    "demo_id": [demo_id] * t.size,
                    "task": [task] * t.size,
                    "target": np.full(t.size, int(target), dtype=np.int64),
                    "channel": [channel] * t.size,
                    "t": t,
                    "joint": [name] * t.size,
                    "x": pos[:, 0],
                    "y": pos[:, 1],
                    "z": pos[:, 2],
                    "confidence": conf,
                },
                schema=TRACK_SCHEMA,
            )
        )
    if not parts:
        return pl.DataFrame(schema=TRACK_SCHEMA)
    return pl.concat(parts)


def truth_from_arrays(
    demo_id: str, task: str, target: int, t: np.ndarray, joints: Mapping[str, np.ndarray]
) -> pl.DataFrame:
    """Build a ground-truth table (:data:`TRUTH_SCHEMA`) from per-joint (T, 3) arrays."""
    df = tracks_from_arrays(demo_id, task, target, "mocap", t, joints)
    return df.select(list(TRUTH_SCHEMA))


def _one_demo(df: pl.DataFrame, demo_id: str, channel: str | None) -> pl.DataFrame:
    sub = df.filter(pl.col("demo_id") == demo_id)
    if sub.height == 0:
        raise DemoDataError(f"demo {demo_id!r} not in the table")
    if "channel" in sub.columns:
        chans = sorted(sub["channel"].unique().to_list())
        if channel is None:
            if len(chans) > 1:
                raise DemoDataError(f"demo {demo_id!r} has channels {chans}: pass channel=")
            channel = chans[0]
        sub = sub.filter(pl.col("channel") == channel)
        if sub.height == 0:
            raise DemoDataError(f"demo {demo_id!r} has no {channel!r} channel (has {chans})")
    return sub


def demo_arrays(df: pl.DataFrame, demo_id: str, channel: str | None = None) -> DemoArrays:
    """Extract one demo as aligned arrays.

    Parameters
    ----------
    df : polars.DataFrame
        A tracks table (validated) or a ground-truth table.
    demo_id : str
        Demo to extract.
    channel : str, optional
        Channel to extract; required when the demo has several.

    Returns
    -------
    DemoArrays
        Joints aligned on the union of their time stamps (exact matches); a joint without a
        sample at a time stamp gets a NaN row there.
    """
    sub = _one_demo(df, demo_id, channel)
    has_conf = "confidence" in sub.columns
    first = sub.row(0, named=True)
    t_all = np.unique(sub["t"].to_numpy())
    joints: dict[str, np.ndarray] = {}
    confs: dict[str, np.ndarray] = {}
    for name in JOINTS:
        js = sub.filter(pl.col("joint") == name).sort("t")
        if js.height == 0:
            continue
        idx = np.searchsorted(t_all, js["t"].to_numpy())
        pos = np.full((t_all.size, 3), np.nan)
        pos[idx] = js.select(XYZ).to_numpy()
        conf = np.zeros(t_all.size, dtype=np.float32)
        conf[idx] = js["confidence"].to_numpy() if has_conf else 1.0
        joints[name] = pos
        confs[name] = conf
    return DemoArrays(
        demo_id=demo_id,
        task=first["task"],
        target=int(first["target"]),
        channel=first.get("channel", "truth"),
        t=t_all,
        joints=joints,
        confidence=confs,
    )


def split_demos(df: pl.DataFrame, channel: str | None = None) -> dict[str, DemoArrays]:
    """All demos of a table as :class:`DemoArrays`, keyed by demo_id (sorted)."""
    ids = sorted(df["demo_id"].unique().to_list())
    return {d: demo_arrays(df, d, channel) for d in ids}
