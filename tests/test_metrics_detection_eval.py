"""Detection mAP / NDS end to end: records of a tiny nuScenes-format dataset, their GT boxes as predictions,
the results JSON, and the devkit's DetectionEval."""

from __future__ import annotations

import data_tiny_nuscenes as tiny
import numpy as np
import pytest

from eval.metrics.detection import SampleDetections, detection_eval, write_results_json


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    from nuscenes import NuScenes

    from vad.data.convert import convert_dataset
    from vad.data.manifest import RecordStore

    root = tiny.write_tiny_dataset(tmp_path_factory.mktemp("tiny"))
    out = tmp_path_factory.mktemp("rec") / "records"
    convert_dataset(root, tiny.VERSION, out, progress=False)
    store = RecordStore(out)
    records = [store.load(t) for t in store.tokens("train")]
    return NuScenes(version=tiny.VERSION, dataroot=str(root), verbose=False), records


def _detections(records, shift=0.0):
    return [
        SampleDetections(r.sample_token, r.ego_to_global, r.boxes + [shift, 0, 0, 0, 0, 0, 0, 0, 0],
                         np.full(len(r.labels), 0.9), r.labels)
        for r in records
    ]  # fmt: skip


@pytest.mark.slow
def test_gt_boxes_as_predictions_score_ap_one(setup, tmp_path):
    nusc, records = setup
    path = write_results_json(tmp_path / "results.json", _detections(records))
    out = detection_eval(nusc, path, "mini_train", tmp_path / "eval")
    assert out["det_ap_car"] == pytest.approx(1.0) and out["det_ap_traffic_cone"] == pytest.approx(1.0)
    assert (
        out["det_trans_err_car"] < 1e-6
        and out["det_scale_err_car"] < 1e-6
        and out["det_orient_err_car"] < 1e-6
    )
    # car and cone found; the pedestrian 20 m to the side is outside the records' range, so it is missed
    assert out["det_ap_pedestrian"] == 0.0 and out["det_map"] == pytest.approx(0.2)
    shifted = write_results_json(tmp_path / "shifted.json", _detections(records, shift=1.5))
    worse = detection_eval(nusc, shifted, "mini_train", tmp_path / "eval2")
    assert worse["det_ap_car"] < out["det_ap_car"] and worse["det_nds"] < out["det_nds"]
    assert worse["det_trans_err_car"] == pytest.approx(1.5, abs=1e-6)
