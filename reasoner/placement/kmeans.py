"""The k-means initialisation both engines share.

scikit-learn's default GaussianMixture init is hard labels from ``KMeans(n_init=1)`` (k-means++
seeding, then Lloyd). Two engines seeding their own k-means would start EM from different places and
part ways on some classes, so the labels are computed once per (class, k), here, and handed to both:
the torch engine turns them into its first M-step, the sklearn engine into ``weights_init``,
``means_init`` and ``precisions_init`` (which is exactly what sklearn's own init does with its labels).

Batched: the seeding is greedy k-means++ (``2 + ln K`` local trials, weighted by the sample weights)
run once per class for ``K = max k`` centres; the first k of them are a k-means++ seeding for k, so
every k shares it. Lloyd then runs for all (class, k) at once over (candidate, block) work items.
The random draws come from a CPU generator seeded with ``seed``, so the labels are the same on a GPU.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from reasoner.placement.batching import Blocks, work_items

LLOYD_MAX_ITER = 300


@dataclass
class KMeansInit:
    """Hard labels for every (class, k): ``candidate_of[(c, k)]`` indexes the work items."""

    candidate_of: dict[tuple[int, int], int]
    item_cand: torch.Tensor     # (W,) k-means candidate of each work item
    item_block: torch.Tensor    # (W,)
    item_offset: np.ndarray     # (J + 1,) first work item of each candidate
    labels_items: torch.Tensor  # (W, B) label of each point (padding: arbitrary)
    n_points: list[int]

    def labels(self, c: int, k: int) -> np.ndarray:
        """The labels of class c's points for k components, in the order the points were given."""
        q = self.candidate_of[(c, k)]
        lab = self.labels_items[self.item_offset[q]:self.item_offset[q + 1]].reshape(-1)
        return lab[: self.n_points[c]].cpu().numpy()


def _padded_classes(blocks: Blocks) -> tuple[torch.Tensor, torch.Tensor]:
    """(C, N, 3) points and (C, N) weights, each class padded to the longest with zero weight."""
    nb = max(len(b) for b in blocks.class_blocks)
    dev = blocks.x.device
    zero_block = blocks.x.shape[0]        # an extra all-zero, zero-weight block pads the index
    idx = torch.full((len(blocks.class_blocks), nb), zero_block, dtype=torch.long, device=dev)
    for c, b in enumerate(blocks.class_blocks):
        idx[c, : len(b)] = torch.as_tensor(b, device=dev)
    x = torch.cat([blocks.x, torch.zeros_like(blocks.x[:1])])[idx]
    w = torch.cat([blocks.weight, torch.zeros_like(blocks.weight[:1])])[idx]
    return x.reshape(x.shape[0], -1, 3), w.reshape(w.shape[0], -1)


def kmeans_plusplus(x: torch.Tensor, w: torch.Tensor, n_centres: int, generator: torch.Generator) -> torch.Tensor:
    """Greedy weighted k-means++ for every class at once: (C, N, 3) -> (C, n_centres, 3)."""
    n_classes, n, _ = x.shape
    trials = 2 + int(math.log(n_centres))
    rows = torch.arange(n_classes, device=x.device)

    def pick(cum: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        target = u.to(x.device) * cum[:, -1:]
        return torch.searchsorted(cum, target.contiguous()).clamp_(max=n - 1)

    first = pick(torch.cumsum(w, 1), torch.rand((n_classes, 1), generator=generator, dtype=x.dtype))[:, 0]
    centres = [x[rows, first]]
    closest = ((x - centres[0][:, None]) ** 2).sum(-1)
    for _ in range(1, n_centres):
        cand = pick(torch.cumsum(w * closest, 1),
                    torch.rand((n_classes, trials), generator=generator, dtype=x.dtype))
        cx = x[rows[:, None], cand]                                          # (C, T, 3)
        d = torch.minimum(closest[:, None], ((x[:, None] - cx[:, :, None]) ** 2).sum(-1))
        best = (w[:, None] * d).sum(-1).argmin(1)
        closest = d[rows, best]
        centres.append(cx[rows, best])
    return torch.stack(centres, 1)


def _argmin_over_components(d: torch.Tensor) -> torch.Tensor:
    """argmin over axis 1 of (W, K, B), first index on ties; K elementwise passes beat torch's
    strided argmin, which is ~50x slower on a short middle axis."""
    best, idx = d[:, 0], torch.zeros(d[:, 0].shape, dtype=torch.long, device=d.device)
    for m in range(1, d.shape[1]):
        better = d[:, m] < best
        best = torch.where(better, d[:, m], best)
        idx = torch.where(better, m, idx)
    return idx


def kmeans_init(blocks: Blocks, k_max: list[int], seed: int = 0) -> KMeansInit:
    """Labels for k = 1..k_max[c] for every class c."""
    dev, dt = blocks.x.device, blocks.x.dtype
    generator = torch.Generator().manual_seed(seed)
    kmax = max(k_max)
    x_pad, w_pad = _padded_classes(blocks)
    seeds = kmeans_plusplus(x_pad, w_pad, kmax, generator)                 # (C, K, 3)

    cands = [(c, k) for c in range(len(k_max)) for k in range(1, k_max[c] + 1)]
    cand_class = np.array([c for c, _ in cands])
    cand_k = torch.as_tensor([k for _, k in cands], device=dev)
    item_cand, item_block = work_items(cand_class, blocks)
    n_items = np.bincount(item_cand.cpu().numpy(), minlength=len(cands))
    offset = np.concatenate([[0], np.cumsum(n_items)])
    comp = torch.arange(kmax, device=dev)
    valid = comp[None, :] < cand_k[:, None]                                # (J, K)
    centres = seeds[torch.as_tensor(cand_class, device=dev)].clone()       # (J, K, 3)
    labels = torch.zeros(blocks.weight[item_block].shape, dtype=torch.long, device=dev)
    # Lloyd, for the candidates whose labels still move: a candidate whose labels did not change is
    # at a fixed point, so its work items leave the batch (k = 1 never enters it).
    active = cand_k > 1
    for _ in range(LLOYD_MAX_ITER):
        items = torch.nonzero(active[item_cand])[:, 0]
        if len(items) == 0:
            break
        ic, blk = item_cand[items], item_block[items]
        wts = blocks.weight[blk]
        # |x - c|^2 = |x|^2 - 2 x.c + |c|^2, as one product with the quadratic features.
        theta = torch.cat([torch.ones_like(centres), torch.zeros_like(centres), -2.0 * centres,
                           (centres ** 2).sum(-1, keepdim=True)], -1)
        theta[..., 9] = torch.where(valid, theta[..., 9], torch.full_like(theta[..., 9], math.inf))
        new = _argmin_over_components(torch.bmm(theta[ic], blocks.phi_t[blk]))   # (W, B)
        changed = ((new != labels[items]) & (wts > 0)).any(-1)
        labels[items] = new
        moved = torch.zeros(len(cands), dtype=dt, device=dev).index_add_(0, ic, changed.to(dt)) > 0
        resp = torch.nn.functional.one_hot(new, kmax).to(dt) * wts[..., None]
        s = torch.zeros((len(cands), kmax, 3), dtype=dt, device=dev).index_add_(
            0, ic, torch.bmm(resp.transpose(1, 2), blocks.x[blk]))
        nk = torch.zeros((len(cands), kmax), dtype=dt, device=dev).index_add_(0, ic, resp.sum(1))
        # An emptied cluster keeps its centre (sklearn relocates it; with k <= distinct points and
        # shared labels either choice keeps the engines together).
        upd = (active & moved)[:, None] & (nk > 0)
        centres = torch.where(upd[..., None], s / nk.clamp_min(1e-300)[..., None], centres)
        active = active & moved
    return KMeansInit(candidate_of={ck: q for q, ck in enumerate(cands)}, item_cand=item_cand,
                      item_block=item_block, item_offset=offset, labels_items=labels,
                      n_points=blocks.n_points)
