"""The safety filter on real nuScenes scenes: `vad bench real` (simple planners, GT scene, real drivable area)."""
