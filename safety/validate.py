"""Input validation: the first problem in a `FilterInput`, as a message naming the field, or None.

Never raises on bad numbers or shapes; the filter turns a message into `invalid_input`.
"""

from __future__ import annotations

import numpy as np

from safety.input import FilterInput

MAX_COORD = 1000.0  # [m] anything farther from the ego is absurd for a 3 s plan
MAX_SIZE = 50.0  # [m] box / footprint dimensions
MAX_SPEED = 80.0  # [m/s]
MAX_HORIZON = 100


def _array(value, name: str, shape: tuple) -> tuple[np.ndarray | None, str | None]:
    """Float array with the given shape (None = any size on that axis), or an error message."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None, f"{name}: not a numeric array"
    if arr.ndim != len(shape) or any(s is not None and a != s for a, s in zip(arr.shape, shape, strict=True)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        return None, f"{name}: shape {arr.shape}, expected {want}"
    if not np.all(np.isfinite(arr)):
        return None, f"{name}: contains NaN or infinite values"
    return arr, None


def _number(value, name: str, lo: float, hi: float) -> str | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return f"{name}: not a number ({value!r})"
    if not np.isfinite(v):
        return f"{name}: NaN or infinite"
    if not lo <= v <= hi:
        return f"{name}: {v} outside [{lo}, {hi}]"
    return None


def _map_points_ok(map_points) -> bool:
    """Every polyline valid, checked at once where all have the same number of points (the usual case)."""
    try:
        arr = np.asarray(map_points, dtype=np.float64)  # (M, P, 2); ragged or non-numeric input raises
    except (TypeError, ValueError):
        return False
    if arr.ndim != 3 or arr.shape[1] < 2 or arr.shape[2] != 2 or not np.isfinite(arr).all():
        return False
    if np.abs(arr).max() > MAX_COORD:
        return False
    return bool((np.linalg.norm(np.diff(arr, axis=1), axis=2).sum(1) >= 1e-6).all())


def validate_input(inp: FilterInput) -> str | None:
    """The first problem found, naming the field, or None when the input is usable."""
    if not isinstance(inp, FilterInput):
        return f"input: expected a FilterInput, got {type(inp).__name__}"
    msg = _number(inp.dt, "dt", 1e-3, 5.0)
    if msg:
        return msg
    e = inp.ego
    for name, lo, hi in (("speed", 0.0, MAX_SPEED), ("accel", -30.0, 30.0), ("yaw_rate", -10.0, 10.0),
                         ("length", 0.1, MAX_SIZE), ("width", 0.1, MAX_SIZE),
                         ("rear_axle_to_center", -MAX_SIZE, MAX_SIZE)):
        msg = _number(getattr(e, name, None), f"ego.{name}", lo, hi)
        if msg:
            return msg
    plan, msg = _array(inp.plan, "plan", (None, 2))
    if msg:
        return msg
    T = plan.shape[0]
    if not 1 <= T <= MAX_HORIZON:
        return f"plan: {T} waypoints, expected 1..{MAX_HORIZON}"
    if np.abs(plan).max() > MAX_COORD:
        return f"plan: coordinate beyond {MAX_COORD} m"
    boxes, msg = _array(inp.agent_boxes, "agents.box", (None, 5))
    if msg:
        return msg
    N = boxes.shape[0]
    if N:
        if np.abs(boxes[:, :2]).max() > MAX_COORD:
            return f"agents.box: position beyond {MAX_COORD} m"
        if (boxes[:, 2:4] <= 0).any() or (boxes[:, 2:4] > MAX_SIZE).any():
            return f"agents.box: length and width must be in (0, {MAX_SIZE}] m"
    scores, msg = _array(inp.agent_scores, "agents.score", (N,))
    if msg:
        return msg
    if ((scores < 0) | (scores > 1)).any():
        return "agents.score: outside [0, 1]"
    if len(inp.agent_labels) != N:
        return f"agents.label: {len(inp.agent_labels)} labels for {N} agents"
    mask = np.asarray(inp.mode_mask)
    K = mask.shape[1] if mask.ndim == 2 else 0
    if mask.shape != (N, K) or mask.dtype != bool:
        return f"agents.modes: mask shape {mask.shape} / dtype {mask.dtype}, expected ({N}, K) bool"
    trajs = np.asarray(inp.mode_trajs, dtype=np.float64)
    if N and K:
        if trajs.shape != (N, K, T, 2):
            return f"agents.modes.traj: shape {trajs.shape}, expected ({N}, {K}, {T}, 2) (T = plan length)"
        if not np.isfinite(trajs[mask]).all():
            return "agents.modes.traj: contains NaN or infinite values"
        if np.abs(trajs[mask]).max(initial=0.0) > MAX_COORD:
            return f"agents.modes.traj: position beyond {MAX_COORD} m"
        probs, msg = _array(np.where(mask, inp.mode_probs, 0.0), "agents.modes.prob", (N, K))
        if msg:
            return msg
        if (probs < 0).any():
            return "agents.modes.prob: negative probability"
    M = len(inp.map_points)
    labels = np.asarray(inp.map_labels)
    if labels.shape != (M,):
        return f"map.label: {labels.shape[0] if labels.ndim else 'no'} labels for {M} map elements"
    numeric = labels.dtype.kind in "iuf"  # a numeric check is several times cheaper than np.isin
    if M and not (((labels == 0) | (labels == 1) | (labels == 2)).all() if numeric else np.isin(labels, (0, 1, 2)).all()):
        return "map.label: must be divider (0), ped_crossing (1) or boundary (2)"
    mscores, msg = _array(inp.map_scores, "map.score", (M,))
    if msg:
        return msg
    if ((mscores < 0) | (mscores > 1)).any():
        return "map.score: outside [0, 1]"
    if M and _map_points_ok(inp.map_points):
        return None
    for i, pts in enumerate(inp.map_points):  # find the first bad element and name it
        arr, msg = _array(pts, f"map[{i}].points", (None, 2))
        if msg:
            return msg
        if arr.shape[0] < 2:
            return f"map[{i}].points: {arr.shape[0]} point(s), a polyline needs >= 2"
        if np.abs(arr).max() > MAX_COORD:
            return f"map[{i}].points: coordinate beyond {MAX_COORD} m"
        if np.linalg.norm(np.diff(arr, axis=0), axis=1).sum() < 1e-6:
            return f"map[{i}].points: degenerate polyline (zero length)"
    return None
