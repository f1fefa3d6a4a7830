"""The equivalent point orderings of a ground-truth polyline (MapTR's permutation-equivalent modelling).

A divider, or any polyline that is not closed, reads the same in both directions: 2 orderings. A closed
ped crossing or boundary (first point == last point, so P - 1 distinct points) reads the same from any
starting point in either direction: 2 (P - 1) orderings, each re-closed on its new first point.
"""

from __future__ import annotations

import torch
from torch import Tensor

from vad.conventions import MapClass

CLOSED_TOL = 1e-3  # [m] first and last point closer than this: the polyline is closed


def _closed_index(p: int) -> Tensor:
    """(2 (P - 1), P) point indices of every cyclic shift, forward and backward, re-closed."""
    n = p - 1
    rows = []
    for s in range(n):
        fwd = [(s + i) % n for i in range(n)]
        bwd = [(s - i) % n for i in range(n)]
        rows += [fwd + [fwd[0]], bwd + [bwd[0]]]
    return torch.tensor(rows, dtype=torch.long)


def equivalent_orderings(points: Tensor, labels: Tensor) -> tuple[Tensor, Tensor]:
    """points (G, P, 2), labels (G,) -> orderings (G, O, P, 2) with O = max(2, 2 (P - 1)), valid (G, O) bool."""
    g, p, _ = points.shape
    closed_idx = _closed_index(p).to(points.device)  # (O, P)
    o = max(2, closed_idx.shape[0])
    open_idx = torch.stack([torch.arange(p), torch.arange(p - 1, -1, -1)]).to(points.device)  # (2, P)
    open_idx = torch.cat([open_idx, open_idx[:1].expand(o - 2, p)], 0)  # padded with the identity
    closed = (points[:, 0] - points[:, -1]).norm(dim=-1) < CLOSED_TOL
    closed &= labels != int(MapClass.DIVIDER)
    if p < 3:
        closed &= False
    index = torch.where(closed[:, None, None], closed_idx[None, : o], open_idx[None])  # (G, O, P)
    ordered = torch.gather(points[:, None].expand(g, o, p, 2), 2, index[..., None].expand(g, o, p, 2))
    valid = torch.zeros(g, o, dtype=torch.bool, device=points.device)
    valid[:, :2] = True
    valid[closed] = True
    return ordered, valid
