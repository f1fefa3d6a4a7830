"""Loss weights, matching costs and planning-constraint thresholds.

Weights are the paper's code base's defaults (VAD-Base end-to-end config); thresholds are the paper's
(confidence 0.5, agent range 3.0 m, lateral 1.5 m / longitudinal 3.0 m, boundary 1.0 m, lane range 2.0 m).
Every term of `vad.losses.criterion.Criterion` is weighted here and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LossConfig:
    # --- weights of the named terms ----------------------------------------------------------------------
    agent_cls: float = 2.0  # focal classification of agent queries
    agent_box: float = 0.25  # L1 on the box code
    map_cls: float = 2.0  # focal classification of map instances
    map_pts: float = 1.0  # Manhattan point loss (normalised coordinates), min over equivalent orderings
    map_dir: float = 0.005  # edge-direction cosine loss
    motion_reg: float = 0.2  # L1 on the best (winner-takes-all) mode
    motion_cls: float = 0.2  # focal loss on the mode scores
    plan_l1: float = 1.0  # imitation on the commanded plan
    map_seg: float = 1.0  # auxiliary BEV map segmentation (model.map_seg_aux only; not the paper)
    agent_heatmap: float = 1.0  # dense proposal heatmap (model.agent_query_init = "heatmap" only; not the paper)
    plan_col: float = 1.0  # ego-agent collision constraint
    plan_bound: float = 1.0  # ego-boundary overstepping constraint
    plan_dir: float = 0.5  # ego-lane direction constraint
    heatmap_sigma: float = 1.0  # [BEV cells] Gaussian spread of the heatmap targets
    map_seg_radius: float = 1.0  # [m] a cell is on a polyline when its centre is this close
    deep_supervision: bool = True  # also supervise every earlier decoder layer (same weights)
    # --- focal loss and matching -------------------------------------------------------------------------
    focal_alpha: float = 0.25
    focal_gamma: float = 2.0
    match_agent_cls: float = 2.0
    match_agent_box: float = 0.25
    match_map_cls: float = 2.0
    match_map_pts: float = 1.0
    box_code_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.2, 0.2)
    # --- planning constraints (the paper's thresholds) ----------------------------------------------------
    agent_score_thresh: float = 0.5
    map_score_thresh: float = 0.5
    agent_range: float = 3.0  # [m] closest agent considered within this distance
    col_lateral: float = 1.5  # [m] lateral safety distance
    col_longitudinal: float = 3.0  # [m] longitudinal safety distance
    bound_dist: float = 1.0  # [m] distance kept from road boundaries
    dir_range: float = 2.0  # [m] lane dividers within this distance give the direction

    def __post_init__(self) -> None:
        if len(self.box_code_weights) != 10:
            raise ValueError(f"loss.box_code_weights has {len(self.box_code_weights)} entries; the box code has 10")
        if self.map_seg_radius <= 0:
            raise ValueError(f"loss.map_seg_radius = {self.map_seg_radius} must be > 0")
        if self.heatmap_sigma <= 0:
            raise ValueError(f"loss.heatmap_sigma = {self.heatmap_sigma} must be > 0")
        for name in ("agent_range", "col_lateral", "col_longitudinal", "bound_dist", "dir_range"):
            if getattr(self, name) <= 0:
                raise ValueError(f"loss.{name} = {getattr(self, name)} must be > 0")
