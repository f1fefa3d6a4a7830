"""Road centrelines made of straight lines and circular arcs: exact lateral offsets, dense sampling, arclines.

Every lane of the synthetic world is a `Curve`: a start pose and a list of `Piece`s (straight, left arc, right
arc). Offsetting a curve sideways keeps it a curve of the same kind (an arc of radius R offset by d to its inside
becomes an arc of radius R - d), so lanes, dividers and road edges are exact parallels of one centreline, and
each piece is one nuScenes `arcline_path_3` record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PIECE_KINDS = ("S", "L", "R")  # straight, arc turning left (counter-clockwise), arc turning right


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) wrapped into (-pi, pi] [rad]."""
    w = np.mod(np.asarray(a, dtype=np.float64) + np.pi, 2.0 * np.pi) - np.pi
    w = np.where(w <= -np.pi, w + 2.0 * np.pi, w)
    return float(w) if np.ndim(a) == 0 else w


@dataclass(frozen=True)
class Piece:
    kind: str  # one of PIECE_KINDS
    length: float  # [m] arc length, > 0
    radius: float = 0.0  # [m] for "L"/"R"; unused for "S"

    def __post_init__(self) -> None:
        if self.kind not in PIECE_KINDS:
            raise ValueError(f"Piece.kind {self.kind!r} is not one of {PIECE_KINDS}")
        if not self.length > 0:
            raise ValueError(f"Piece.length must be > 0, got {self.length}")
        if self.kind != "S" and not self.radius > 0:
            raise ValueError(f"Piece.radius must be > 0 for an arc, got {self.radius}")

    @property
    def curvature(self) -> float:
        """Signed curvature [1/m], left positive."""
        return 0.0 if self.kind == "S" else (1.0 if self.kind == "L" else -1.0) / self.radius


def advance(pose: tuple[float, float, float], piece: Piece, s: float | np.ndarray) -> np.ndarray:
    """Poses (..., 3) = (x, y, yaw) reached after s [m] along `piece` from `pose`."""
    x0, y0, h0 = pose
    s = np.asarray(s, dtype=np.float64)
    k = piece.curvature
    if k == 0.0:
        return np.stack([x0 + s * math.cos(h0), y0 + s * math.sin(h0), np.full_like(s, h0)], axis=-1)
    h = h0 + k * s
    x = x0 + (np.sin(h) - math.sin(h0)) / k
    y = y0 - (np.cos(h) - math.cos(h0)) / k
    return np.stack([x, y, h], axis=-1)


@dataclass(frozen=True)
class Curve:
    start: tuple[float, float, float]  # (x [m], y [m], yaw [rad]) world frame
    pieces: tuple[Piece, ...]

    @property
    def length(self) -> float:
        return float(sum(p.length for p in self.pieces))

    def piece_starts(self) -> list[tuple[float, float, float]]:
        poses, pose = [], self.start
        for p in self.pieces:
            poses.append(pose)
            x, y, h = advance(pose, p, p.length)
            pose = (float(x), float(y), float(h))
        return poses

    @property
    def end(self) -> tuple[float, float, float]:
        pose = self.piece_starts()[-1]
        x, y, h = advance(pose, self.pieces[-1], self.pieces[-1].length)
        return (float(x), float(y), float(h))

    def offset(self, d: float) -> Curve:
        """The parallel curve d [m] to the left (negative: right)."""
        x, y, h = self.start
        start = (x - d * math.sin(h), y + d * math.cos(h), h)
        pieces = []
        for p in self.pieces:
            if p.kind == "S":
                pieces.append(p)
                continue
            r = p.radius - d if p.kind == "L" else p.radius + d
            if r <= 0.05:
                raise ValueError(f"offset {d} m inverts an arc of radius {p.radius} m")
            pieces.append(Piece(p.kind, p.length * r / p.radius, r))
        return Curve(start, tuple(pieces))

    def reversed(self) -> Curve:
        """The same curve travelled the other way (left arcs become right arcs)."""
        x, y, h = self.end
        flip = {"S": "S", "L": "R", "R": "L"}
        pieces = tuple(Piece(flip[p.kind], p.length, p.radius) for p in reversed(self.pieces))
        return Curve((x, y, float(wrap_angle(h + math.pi))), pieces)

    def then(self, other: Curve) -> Curve:
        """This curve followed by `other`'s pieces (other is assumed to start where this one ends)."""
        return Curve(self.start, self.pieces + other.pieces)

    def sample(self, step: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
        """Dense samples: poses (N, 3) (x, y, yaw) and arc length s (N,) [m], both ends included."""
        out, ss, s_acc = [], [], 0.0
        for pose, p in zip(self.piece_starts(), self.pieces, strict=True):
            n = max(int(math.ceil(p.length / step)), 1)
            s = np.linspace(0.0, p.length, n + 1)[:-1]
            out.append(advance(pose, p, s))
            ss.append(s + s_acc)
            s_acc += p.length
        out.append(np.asarray(self.end)[None])
        ss.append(np.array([s_acc]))
        return np.concatenate(out), np.concatenate(ss)

    def polyline(self, tolerance: float = 0.01) -> np.ndarray:
        """A sparse (N, 2) polyline within `tolerance` [m] of the curve (for map records)."""
        pts = []
        for pose, p in zip(self.piece_starts(), self.pieces, strict=True):
            if p.kind == "S":
                n = 1
            else:  # chord sag of an arc step l is l^2 / (8 R)
                n = max(int(math.ceil(p.length / math.sqrt(8.0 * p.radius * tolerance))), 1)
            pts.append(advance(pose, p, np.linspace(0.0, p.length, n + 1)[:-1])[:, :2])
        pts.append(np.asarray(self.end[:2])[None])
        return np.concatenate(pts)

    def arclines(self) -> list[dict]:
        """One devkit `arcline_path_3` record per piece (shape, radius, 3 segment lengths)."""
        recs = []
        for pose, p in zip(self.piece_starts(), self.pieces, strict=True):
            if p.kind == "S":
                shape, lengths, radius = "LSL", [0.0, p.length, 0.0], 1000.0
            else:
                shape, lengths, radius = ("LSL" if p.kind == "L" else "RSR"), [p.length, 0.0, 0.0], p.radius
            recs.append(
                {
                    "start_pose": [pose[0], pose[1], float(wrap_angle(pose[2]))],
                    "end_pose": [float(v) for v in advance(pose, p, p.length)],
                    "shape": shape,
                    "radius": radius,
                    "segment_length": lengths,
                }
            )
        for r in recs:
            r["end_pose"][2] = float(wrap_angle(r["end_pose"][2]))
        return recs


def corner(a: tuple[float, float, float], b: tuple[float, float, float]) -> Curve:
    """Straight-arc-straight curve from pose a to pose b (lines through them must meet ahead of a).

    Collinear poses give one straight piece. Used for the lane connectors through a junction.
    """
    ax, ay, ah = a
    bx, by, bh = b
    turn = float(wrap_angle(bh - ah))
    ua = np.array([math.cos(ah), math.sin(ah)])
    ub = np.array([math.cos(bh), math.sin(bh)])
    if abs(turn) < 1e-6:
        d = math.hypot(bx - ax, by - ay)
        return Curve(a, (Piece("S", d),))
    # a + t ua = b - u ub  ->  [ua, ub] [t, u] = b - a
    t, u = np.linalg.solve(np.stack([ua, ub], axis=1), np.array([bx - ax, by - ay]))
    tan_len = min(t, u)
    if tan_len <= 0:
        raise ValueError(f"no corner from pose {a} to pose {b}")
    radius = tan_len / math.tan(abs(turn) / 2.0)
    pieces = []
    if t - tan_len > 1e-6:
        pieces.append(Piece("S", t - tan_len))
    pieces.append(Piece("L" if turn > 0 else "R", radius * abs(turn), radius))
    if u - tan_len > 1e-6:
        pieces.append(Piece("S", u - tan_len))
    return Curve(a, tuple(pieces))
