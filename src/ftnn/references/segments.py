"""The target path of each task type from the pose the frame starts it in, with absolute or
relative targets, and sequences of them (docs/tasks.md).

Every type takes its targets absolute (world coordinates [m]) or relative to the pose the frame
starts the segment in: ``offset`` for ``line`` and ``pose``, ``offsets`` for ``poses``,
``center_offset`` for ``circle`` (the centre relative to the circle's start), ``rpy_offset`` /
``rpy_offsets`` for a rotation. Relative targets are in world axes, or with ``axes = "frame"`` in
the frame's own axes at the start of the segment (its normal too, for a circle): an offset
[0, 0, 0.1] then moves 10 cm along the frame's z axis, and an ``rpy_offset`` turns about the
frame's axes (R₁ = R₀ R(rpy)) rather than the world's (R₁ = R(rpy) R₀).

A ``sequence`` runs its ``segments`` one after another, each from the pose where the one before
ended; every segment starts and ends at rest, so they join with matching position and velocity
(zero) and the joints come to rest at each junction.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..validation import check_keys, check_name, positive
from .task_paths import Circle, Segments, Sequence, TaskPath, _vec3, rpy_matrix

__all__ = ["MOVING", "SEGMENT_KEYS", "segment_path", "sequence_path"]

#: The keys of each segment type (in a sequence, or as a reference type of its own).
SEGMENT_KEYS: dict[str, tuple[str, ...]] = {
    "pose": ("position", "offset", "rpy", "rpy_offset", "duration", "axes"),
    "line": ("end", "offset", "duration", "axes"),
    "circle": ("radius", "period", "center", "center_offset", "normal", "ramp", "turns", "axes"),
    "poses": ("times", "positions", "offsets", "rpy", "rpy_offsets", "axes"),
    "hold": ("duration",),
}


def _axes(keys: dict[str, Any], R0: np.ndarray | None, what: str) -> tuple[np.ndarray, bool]:
    """The rotation taking relative targets to world axes, I (``axes = "world"``) or R₀
    (``"frame"``), and whether it is the frame's.
    """
    axes = keys.pop("axes", "world")
    if axes not in ("world", "frame"):
        raise ParameterError(f"{what}: axes must be 'world' or 'frame', got {axes!r}")
    if axes == "world":
        return np.eye(3), False
    if R0 is None:
        raise ParameterError(f"{what}: axes = 'frame' needs the frame's orientation held "
                             f"(orientation = 'hold'); with 'free' it is not known in advance")
    return R0, True


def _one_of(keys: dict[str, Any], absolute: str, relative: str, what: str) -> tuple[str, Any]:
    """Which of the two keys was given (exactly one must be)."""
    given = [k for k in (absolute, relative) if keys.get(k) is not None]
    if len(given) != 1:
        raise ParameterError(f"{what} needs {absolute!r} (world coordinates) or {relative!r} "
                             f"(relative to where the segment starts), "
                             f"{'not both' if given else 'got neither'}")
    return given[0], keys.pop(given[0])


def _rotation(keys: dict[str, Any], R0: np.ndarray | None, in_frame: bool, free: bool,
              absolute: str, relative: str, what: str) -> np.ndarray | None:
    """The target rotation of a pose: absolute ``rpy``, relative ``rpy_offset`` (about the
    frame's axes when ``in_frame``, else the world's), else held.
    """
    rpy, offset = keys.pop(absolute, None), keys.pop(relative, None)
    if rpy is None and offset is None:
        return R0
    if free:
        raise ParameterError(f"{what}: {absolute if rpy is not None else relative} given with "
                             f"orientation = 'free'")
    if rpy is not None and offset is not None:
        raise ParameterError(f"{what}: give {absolute!r} or {relative!r}, not both")
    if rpy is not None:
        return rpy_matrix(f"{what} {absolute}", rpy)
    turn = rpy_matrix(f"{what} {relative}", offset)
    assert R0 is not None  # not free
    return R0 @ turn if in_frame else turn @ R0


def segment_path(kind: str, p0: np.ndarray, R0: np.ndarray | None, keys: Mapping[str, Any],
                 *, in_sequence: bool = False) -> tuple[TaskPath, float | None]:
    """The path of segment type ``kind`` (:data:`SEGMENT_KEYS`) from the pose (p0 [m], R0, None
    when the orientation is free), and its duration [s] (None: a circle that turns on).

    ``in_sequence``: a circle stops after ``turns`` (default 1) there; alone it turns on unless
    ``turns`` is given.
    """
    check_name("task segment type", kind, SEGMENT_KEYS)
    what = f"{kind} segment" if in_sequence else kind
    check_keys(what, keys, SEGMENT_KEYS[kind])
    keys = {k: v for k, v in keys.items() if v is not None}
    free = R0 is None
    try:
        return _build(kind, p0, R0, free, keys, what, in_sequence)
    except KeyError as exc:
        raise ParameterError(f"{what} needs {exc.args[0]!r}") from None


def _build(kind: str, p0: np.ndarray, R0: np.ndarray | None, free: bool, keys: dict[str, Any],
           what: str, in_sequence: bool) -> tuple[TaskPath, float | None]:
    if kind == "hold":
        duration = positive(f"{what} duration", float(keys.pop("duration", 1.0)))
        rot = None if R0 is None else np.stack([R0, R0])
        return Segments(times=np.array([0.0, duration]), positions=np.stack([p0, p0]),
                        rotations=rot), duration
    axes, in_frame = _axes(keys, R0, what)
    if kind in ("pose", "line"):
        absolute = "position" if kind == "pose" else "end"
        key, value = _one_of(keys, absolute, "offset", what)
        goal = _vec3(f"{what} {key}", value)
        if key == "offset":
            goal = p0 + axes @ goal
        R1 = (_rotation(keys, R0, in_frame, free, "rpy", "rpy_offset", what) if kind == "pose"
              else R0)
        duration = positive(f"{what} duration", float(keys.pop("duration", 2.0)))
        rot = None if R1 is None or R0 is None else np.stack([R0, R1])
        return Segments(times=np.array([0.0, duration]), positions=np.stack([p0, goal]),
                        rotations=rot), duration
    if kind == "poses":
        times = np.asarray(keys.pop("times"), float).ravel()
        key, value = _one_of(keys, "positions", "offsets", what)
        pos = np.asarray(value, float)
        if pos.ndim != 2 or pos.shape != (times.size, 3):
            raise ParameterError(f"{what} {key} must be one [x, y, z] per time ({times.size}), "
                                 f"got shape {pos.shape}")
        if key == "offsets":
            pos = p0 + pos @ axes.T
        rots = None if R0 is None else np.broadcast_to(R0, (times.size, 3, 3))
        for name in ("rpy", "rpy_offsets"):
            given = keys.pop(name, None)
            if given is None:
                continue
            if free:
                raise ParameterError(f"{what}: {name} given with orientation = 'free'")
            r = np.asarray(given, float)
            if r.shape != (times.size, 3):
                raise ParameterError(f"{what} {name} must be one [roll, pitch, yaw] per time "
                                     f"({times.size}), got shape {r.shape}")
            one = "rpy" if name == "rpy" else "rpy_offset"
            turned = [_rotation({one: x}, R0, in_frame, free, "rpy", "rpy_offset", what)
                      for x in r]
            rots = np.stack([R for R in turned if R is not None])
        if times.size and times[0] > 0:  # start where the frame is
            times = np.r_[0.0, times]
            pos = np.vstack([p0, pos])
            rots = None if rots is None or R0 is None else np.vstack([R0[None], rots])
        path = Segments(times=times, positions=pos, rotations=rots)
        return path, float(times[-1])
    # circle
    radius = positive(f"{what} radius", float(keys.pop("radius", 0.05)))
    period = positive(f"{what} period", float(keys.pop("period", 4.0)))
    ramp = float(keys.pop("ramp", 0.5))
    if not ramp >= 0:
        raise ParameterError(f"{what} ramp must be ≥ 0 s, got {ramp}")
    turns = keys.pop("turns", 1.0 if in_sequence else None)
    if turns is not None:
        turns = positive(f"{what} turns", float(turns))
        if turns * period < ramp:
            raise ParameterError(f"{what}: {turns:g} turns of {period:g} s are shorter than its "
                                 f"ramp up and down ({ramp:g} s each way); lower the ramp")
    normal = axes @ _vec3(f"{what} normal", keys.pop("normal", (0.0, 0.0, 1.0)))
    if np.linalg.norm(normal) == 0:
        raise ParameterError(f"{what} normal must not be zero")
    normal = normal / np.linalg.norm(normal)
    if "center" in keys and "center_offset" in keys:
        raise ParameterError(f"{what}: give 'center' or 'center_offset', not both")
    if "center_offset" in keys:
        keys["center"] = p0 + axes @ _vec3(f"{what} center_offset", keys.pop("center_offset"))
    center = keys.pop("center", None)
    if center is None:  # through the start, centred along (world or frame) x in the plane
        x = axes[:, 0]
        axis = x - np.dot(x, normal) * normal
        if np.linalg.norm(axis) < 1e-6:
            y = axes[:, 1]
            axis = y - np.dot(y, normal) * normal
        c = p0 + radius * axis / np.linalg.norm(axis)
        start = p0
    else:  # the start: the point of the circle nearest the frame's initial position
        c = _vec3(f"{what} center", center)
        d = (p0 - c) - np.dot(p0 - c, normal) * normal
        if np.linalg.norm(d) < 1e-9:
            d = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        start = c + radius * d / np.linalg.norm(d)
        if in_sequence and np.linalg.norm(start - p0) > 1e-9:
            raise ParameterError(f"{what}: its start {np.round(start, 4).tolist()} m is not "
                                 f"where the segment before ended, {np.round(p0, 4).tolist()} m "
                                 f"(a circle in a sequence starts on the frame: give a centre "
                                 f"{radius:g} m from it in the circle's plane)")
    circle = Circle(center=c, normal=normal, start=start, period=period, ramp=ramp, R=R0,
                    turns=turns)
    return circle, circle.duration


#: The segment types that may pass through a junction without stopping (``stop = false``).
MOVING = ("line", "pose", "poses")


def sequence_path(segments: Any, p0: np.ndarray, R0: np.ndarray | None,
                  stop: bool = True) -> Sequence:
    """The :class:`Sequence` of ``segments`` (a list of tables, each with its ``type`` and the
    keys :data:`SEGMENT_KEYS` lists) from the pose (p0 [m], R0; None: orientation free).

    ``stop`` (default): every segment starts and ends at rest. False: consecutive line, pose
    and poses segments become one C² spline through their end points, so the frame passes each
    of those junctions with a continuous, non-zero velocity (the rotation still turns about one
    axis per segment, at rest at each pose); circles and holds start and end at rest.
    """
    if isinstance(segments, Mapping) or not hasattr(segments, "__len__") or not len(segments):
        raise ParameterError("sequence segments must be a non-empty list of tables, each with a "
                             "'type' (line, circle, pose, poses, hold)")
    if not isinstance(stop, (bool, np.bool_)):
        raise ParameterError(f"sequence stop must be true or false, got {stop!r}")
    starts, durations, paths, kinds = [], [], [], []
    t, p, R = 0.0, np.asarray(p0, float), R0
    for i, seg in enumerate(segments):
        if not isinstance(seg, Mapping) or "type" not in seg:
            raise ParameterError(f"sequence segment #{i + 1} must be a table with a 'type' (line, "
                                 f"circle, pose, poses, hold), got {seg!r}")
        keys = {k: v for k, v in seg.items() if k != "type"}
        try:
            path, duration = segment_path(seg["type"], p, R, keys, in_sequence=True)
        except ParameterError as exc:
            raise ParameterError(f"sequence segment #{i + 1}: {exc}") from None
        assert duration is not None  # in a sequence every segment ends
        starts.append(t)
        durations.append(duration)
        paths.append(path)
        kinds.append(seg["type"])
        end = path.sample([duration])
        t, p = t + duration, end.p[0]
        R = None if end.R is None else end.R[0]
    if not stop:
        starts, durations, paths = _without_stops(starts, durations, paths, kinds)
    return Sequence(starts=np.array(starts), durations=np.array(durations), paths=tuple(paths))


def _without_stops(starts: list[float], durations: list[float], paths: list[TaskPath],
                   kinds: list[str]) -> tuple[list[float], list[float], list[TaskPath]]:
    """Each run of consecutive :data:`MOVING` segments merged into one :class:`Segments` through
    all their knots (the junctions become interior knots of one spline).
    """
    out: tuple[list[float], list[float], list[TaskPath]] = ([], [], [])
    i = 0
    while i < len(paths):
        j = i + 1
        while kinds[i] in MOVING and j < len(paths) and kinds[j] in MOVING:
            j += 1
        if j - i == 1:
            path = paths[i]
        else:
            parts = [x for x in paths[i:j] if isinstance(x, Segments)]  # lines, poses: all
            assert len(parts) == j - i
            times = np.concatenate([parts[0].times] + [x.times[1:] + starts[i + k + 1] - starts[i]
                                                       for k, x in enumerate(parts[1:])])
            positions = np.vstack([parts[0].positions] + [x.positions[1:] for x in parts[1:]])
            held = [x.rotations for x in parts if x.rotations is not None]
            rots = (None if len(held) < len(parts) else
                    np.vstack([held[0]] + [r[1:] for r in held[1:]]))
            path = Segments(times=times, positions=positions, rotations=rots)
        out[0].append(starts[i])
        out[1].append(starts[j - 1] + durations[j - 1] - starts[i])
        out[2].append(path)
        i = j
    return out
