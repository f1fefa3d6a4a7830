"""Map mAP by Chamfer distance, as MapTR and VAD evaluate vectorized maps.

Every predicted and GT polyline is resampled to `sample_points` points evenly by arc length; the Chamfer
distance of two polylines is the mean of the two directed mean nearest-point distances. Per class and per
threshold (0.5 / 1.0 / 1.5 m), the predictions of the whole dataset are ranked by score; within its sample,
each prediction takes the GT polyline of its class with the smallest Chamfer distance: it is a true positive
when that distance is within the threshold and that GT was not already taken by a higher-scored prediction,
else a false positive (as the mmdet-style matching the reference uses: no second choice). AP is the area
under the precision-recall curve with the precision envelope ("area" mode, VOC 2010+). The class AP is its
mean over the thresholds, mAP the mean over the classes; a class with no GT in the data set is NaN and left
out of the mean.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vad.conventions import MAP_CLASS_NAMES


def resample_polyline(points: np.ndarray, n: int) -> np.ndarray:
    """(n, 2) points evenly spaced by arc length along a polyline (P, 2) (a point stays a point)."""
    pts = np.asarray(points, dtype=np.float64)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(pts[:1], n, axis=0)
    target = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(target, s, pts[:, 0]), np.interp(target, s, pts[:, 1])])


def chamfer_matrix(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """(N, M) [m] symmetric Chamfer distance between resampled polylines pred (N, S, 2) and gt (M, S, 2)."""
    out = np.zeros((len(pred), len(gt)))
    for i, p in enumerate(pred):
        d = np.linalg.norm(p[None, :, None, :] - gt[:, None, :, :], axis=-1)  # (M, S, S)
        out[i] = 0.5 * (d.min(axis=2).mean(axis=1) + d.min(axis=1).mean(axis=1))
    return out


def average_precision(scores: np.ndarray, tp: np.ndarray, num_gt: int) -> float:
    """Area under the precision envelope of ranked detections (scores (N,), tp (N,) bool); NaN if num_gt = 0."""
    if num_gt == 0:
        return float("nan")
    order = np.argsort(-np.asarray(scores), kind="stable")
    hits = np.asarray(tp, dtype=np.float64)[order]
    ctp, cfp = np.cumsum(hits), np.cumsum(1.0 - hits)
    recall = ctp / num_gt
    precision = ctp / np.maximum(ctp + cfp, np.finfo(np.float64).eps)
    mrec = np.concatenate([[0.0], recall, [1.0]])
    mpre = np.concatenate([[0.0], precision, [0.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    changed = np.flatnonzero(mrec[1:] != mrec[:-1])
    return float(np.sum((mrec[changed + 1] - mrec[changed]) * mpre[changed + 1]))


@dataclass
class MapAP:
    """Accumulates map predictions sample by sample; `compute()` gives the APs."""

    thresholds: tuple[float, ...] = (0.5, 1.0, 1.5)  # [m]
    sample_points: int = 100
    class_names: tuple[str, ...] = MAP_CLASS_NAMES
    _scores: dict = field(default_factory=dict)  # (class, threshold) -> list of score arrays
    _tp: dict = field(default_factory=dict)  # (class, threshold) -> list of tp arrays
    _num_gt: dict = field(default_factory=dict)  # class -> count

    def add(
        self,
        pred_points: np.ndarray,  # (N, P, 2) [m]
        pred_scores: np.ndarray,  # (N,)
        pred_labels: np.ndarray,  # (N,) vad.conventions.MapClass
        gt_points: np.ndarray,  # (M, P', 2) [m]
        gt_labels: np.ndarray,  # (M,)
    ) -> None:
        pred_labels, gt_labels = np.asarray(pred_labels), np.asarray(gt_labels)
        pred_scores = np.asarray(pred_scores, dtype=np.float64)
        for c in range(len(self.class_names)):
            p_idx, g_idx = np.flatnonzero(pred_labels == c), np.flatnonzero(gt_labels == c)
            self._num_gt[c] = self._num_gt.get(c, 0) + len(g_idx)
            if len(p_idx) == 0:
                continue
            order = p_idx[np.argsort(-pred_scores[p_idx], kind="stable")]
            pred = np.stack([resample_polyline(pred_points[i], self.sample_points) for i in order])
            if len(g_idx):
                gt = np.stack([resample_polyline(gt_points[j], self.sample_points) for j in g_idx])
                cd = chamfer_matrix(pred, gt)
            else:
                cd = np.full((len(order), 0), np.inf)
            for thr in self.thresholds:
                taken = np.zeros(len(g_idx), dtype=bool)
                tp = np.zeros(len(order), dtype=bool)
                for k in range(len(order)):
                    if cd.shape[1] == 0:
                        break
                    j = int(np.argmin(cd[k]))
                    if cd[k, j] <= thr and not taken[j]:
                        tp[k] = taken[j] = True
                self._scores.setdefault((c, thr), []).append(pred_scores[order])
                self._tp.setdefault((c, thr), []).append(tp)

    def compute(self) -> dict[str, float]:
        """{map_ap_<class>_<thr>m, map_ap_<class>, map_map}."""
        out: dict[str, float] = {}
        class_aps = []
        for c, name in enumerate(self.class_names):
            aps = []
            for thr in self.thresholds:
                scores = np.concatenate(self._scores.get((c, thr), [np.zeros(0)]))
                tp = np.concatenate(self._tp.get((c, thr), [np.zeros(0, bool)]))
                ap = average_precision(scores, tp, self._num_gt.get(c, 0))
                out[f"map_ap_{name}_{thr:g}m"] = ap
                aps.append(ap)
            out[f"map_ap_{name}"] = float(np.mean(aps))
            class_aps.append(out[f"map_ap_{name}"])
        valid = [a for a in class_aps if np.isfinite(a)]
        out["map_map"] = float(np.mean(valid)) if valid else float("nan")
        return out
