"""Loss normalisers that agree across data-parallel processes.

A loss summed over a batch is divided by the number of matched targets. Under DDP every process sees only
its share, and DDP averages gradients over the W processes; dividing each process's sum by (global count /
W) makes the averaged gradient equal to that of one process holding the whole global batch (DETR's
`num_boxes` all-reduce). Without a process group this is just max(count, 1).
"""

from __future__ import annotations

import torch
import torch.distributed as dist


def global_count(count: float | int | torch.Tensor) -> float:
    """max(global sum of `count`, 1) / W: what to divide this process's loss sum by.

    Clamping the *sum* (not the per-process mean) keeps the equality with one process when the whole
    global batch holds fewer targets than there are processes.
    """
    value = float(count.detach().sum()) if isinstance(count, torch.Tensor) else float(count)
    if dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1:
        t = torch.tensor([value], dtype=torch.float64)
        dist.all_reduce(t, op=dist.ReduceOp.SUM)
        return max(float(t), 1.0) / dist.get_world_size()
    return max(value, 1.0)
