"""The ragged-to-dense layout the torch code runs on.

Classes have 50..1500 points. Padding every class to the largest would triple the work, so each
class's points are cut into fixed-size blocks (the last one padded with zero-weight rows); a unit of
work is then (candidate model, block of its class) and per-candidate sums are ``index_add`` over
blocks. Points are centred on their class mean (numerics: the quadratic features below then stay
small) and carried as quadratic features, so a Gaussian log-density or a squared distance for every
(point, component) pair is one batched matrix product.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

BLOCK = 128          # points per block: small enough that padding wastes little, big enough for bmm
N_FEATURES = 10      # x0^2, x1^2, x2^2, x0x1, x0x2, x1x2, x0, x1, x2, 1


def default_device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def quadratic_features(x: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 10) features whose dot product with `gaussian_theta` is a log-density."""
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
    return torch.stack([x0 * x0, x1 * x1, x2 * x2, x0 * x1, x0 * x2, x1 * x2, x0, x1, x2,
                        torch.ones_like(x0)], dim=-1)


@dataclass
class Blocks:
    """All classes' points, centred per class, cut into blocks."""

    phi: torch.Tensor          # (n_blocks, BLOCK, 10) quadratic features of centred points
    phi_t: torch.Tensor        # (n_blocks, 10, BLOCK) the same, transposed: (component, point) products
    x: torch.Tensor            # (n_blocks, BLOCK, 3) centred points (zeros on padding)
    weight: torch.Tensor       # (n_blocks, BLOCK) sample weights, 0 on padding
    block_class: torch.Tensor  # (n_blocks,) class index of each block
    class_blocks: list[np.ndarray]   # per class, its block indices
    centre: torch.Tensor       # (n_classes, 3) the class means subtracted
    weight_sum: torch.Tensor   # (n_classes,)
    n_points: list[int]


def make_blocks(points: list[np.ndarray], weights: list[np.ndarray] | None, device: torch.device,
                block: int = BLOCK) -> Blocks:
    xs, ws, block_class, class_blocks, centres, n_points = [], [], [], [], [], []
    next_block = 0
    for c, p in enumerate(points):
        p = np.asarray(p, dtype=np.float64)
        w = np.ones(len(p)) if weights is None else np.asarray(weights[c], dtype=np.float64)
        centre = p.mean(axis=0)
        nb = -(-len(p) // block)
        pad = nb * block - len(p)
        xs.append(np.concatenate([p - centre, np.zeros((pad, 3))]).reshape(nb, block, 3))
        ws.append(np.concatenate([w, np.zeros(pad)]).reshape(nb, block))
        block_class += [c] * nb
        class_blocks.append(np.arange(next_block, next_block + nb))
        next_block += nb
        centres.append(centre)
        n_points.append(len(p))
    x = torch.as_tensor(np.concatenate(xs), device=device)
    weight = torch.as_tensor(np.concatenate(ws), device=device)
    phi = quadratic_features(x)
    return Blocks(phi=phi, phi_t=phi.transpose(1, 2).contiguous(), x=x, weight=weight,
                  block_class=torch.as_tensor(block_class, device=device), class_blocks=class_blocks,
                  centre=torch.as_tensor(np.stack(centres), device=device),
                  weight_sum=torch.as_tensor([float(np.sum(w)) for w in ws], device=device),
                  n_points=n_points)


def work_items(candidate_class: np.ndarray, blocks: Blocks) -> tuple[torch.Tensor, torch.Tensor]:
    """(candidate, block) pairs: every candidate meets every block of its class."""
    cand, blk = [], []
    for j, c in enumerate(candidate_class):
        b = blocks.class_blocks[int(c)]
        cand.append(np.full(len(b), j))
        blk.append(b)
    dev = blocks.phi.device
    return torch.as_tensor(np.concatenate(cand), device=dev), torch.as_tensor(np.concatenate(blk), device=dev)


def stats_from_resp(resp: torch.Tensor, phi: torch.Tensor, item_cand: torch.Tensor,
                    n_candidates: int) -> torch.Tensor:
    """Per-candidate, per-component weighted sums of the features: (J, K, 10).

    ``resp`` (W, B, K) already carries the sample weights. Feature 9 sums to N_k, 6..8 to sum r x,
    0..5 to the second moments.
    """
    s = torch.bmm(resp.transpose(1, 2), phi)
    out = torch.zeros((n_candidates,) + s.shape[1:], dtype=s.dtype, device=s.device)
    return out.index_add_(0, item_cand, s)


def second_moments(s: torch.Tensor) -> torch.Tensor:
    """(..., 10) feature sums -> (..., 3, 3) sum of r x x^T."""
    m = torch.empty(s.shape[:-1] + (3, 3), dtype=s.dtype, device=s.device)
    m[..., 0, 0], m[..., 1, 1], m[..., 2, 2] = s[..., 0], s[..., 1], s[..., 2]
    m[..., 0, 1] = m[..., 1, 0] = s[..., 3]
    m[..., 0, 2] = m[..., 2, 0] = s[..., 4]
    m[..., 1, 2] = m[..., 2, 1] = s[..., 5]
    return m
