"""The fast engine: weighted EM for every candidate model of every class in one batched program.

A candidate is (class, k, covariance type); all of them iterate together (in two groups, k <= 4 and
k >= 5, each padded only to its largest k; padded components have log-weight -inf, so they take no
responsibility). Points are cut into
blocks (see `batching`), and the unit of work is a (candidate, block) pair: the E-step is one
``bmm`` of quadratic features against per-component coefficients, the M-step a ``bmm`` of
responsibilities against the same features followed by an ``index_add`` per candidate. Candidates
that have converged stop being updated and their work items are dropped from later iterations, so
the cost follows the slow candidates only.

It mirrors scikit-learn's EM step by step (same init labels, tol on the change of the mean
log-likelihood, reg_covar, +10 eps on N_k, the stopping rule, BIC parameter counts), with sample
weights on top: a weight multiplies a sample's responsibilities, the likelihood is the weighted sum
and n in the BIC is the weight sum, so integer weights equal duplicated samples.

Same seed, same inputs, same device: bitwise-identical output (tested on CPU). On CUDA the
``index_add`` sums use atomics, so bitwise repeatability there needs
``torch.use_deterministic_algorithms(True)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from reasoner.placement.batching import Blocks, default_device, make_blocks, second_moments, stats_from_resp, work_items
from reasoner.placement.kmeans import KMeansInit, kmeans_init
from reasoner.placement.model import (COVARIANCE_TYPES, MAX_ITER, REG_COVAR, TOL, CandidateScore,
                                      PlacementMixture, bic, candidate_grid, select_lowest_bic)

_EPS10 = 10.0 * float(np.finfo(np.float64).eps)   # sklearn adds this to N_k
_LOG_2PI = math.log(2.0 * math.pi)
_TYPE_CODE = {t: i for i, t in enumerate(COVARIANCE_TYPES)}


@dataclass
class _Candidates:
    cls: np.ndarray        # (J,) class index
    k: torch.Tensor        # (J,)
    type_code: torch.Tensor  # (J,)
    valid: torch.Tensor    # (J, K) component m exists (m < k)
    item_cand: torch.Tensor
    item_block: torch.Tensor
    item_km: torch.Tensor  # (W,) the k-means work item holding the same block's init labels


def _enumerate(blocks: Blocks, grids: list[list[tuple[int, str]]], km: KMeansInit, kmax: int) -> _Candidates:
    dev = blocks.x.device
    cls = np.array([c for c, g in enumerate(grids) for _ in g])
    ks = [k for g in grids for k, _ in g]
    codes = [_TYPE_CODE[t] for g in grids for _, t in g]
    item_cand, item_block = work_items(cls, blocks)
    km_items = [np.arange(km.item_offset[q], km.item_offset[q + 1])
                for q in (km.candidate_of[(int(c), k)] for c, k in zip(cls, ks))]
    k_t = torch.as_tensor(ks, device=dev)
    return _Candidates(cls=cls, k=k_t, type_code=torch.as_tensor(codes, device=dev),
                       valid=torch.arange(kmax, device=dev)[None, :] < k_t[:, None],
                       item_cand=item_cand, item_block=item_block,
                       item_km=torch.as_tensor(np.concatenate(km_items), device=dev))


def _m_step(s: torch.Tensor, cand: _Candidates, reg_covar: float) -> tuple[torch.Tensor, ...]:
    """Weights, means, full covariances of every candidate from its feature sums (J, K, 10).

    Every covariance type is computed from the per-component scatter and the candidate's own type
    is selected, which costs four tiny formulas instead of a branch per candidate.
    """
    valid = cand.valid
    nk = s[..., 9] + _EPS10
    means = s[..., 6:9] / nk[..., None]
    scatter = second_moments(s) / nk[..., None, None] - means[..., :, None] * means[..., None, :]
    eye = torch.eye(3, dtype=s.dtype, device=s.device)
    var = torch.diagonal(scatter, dim1=-2, dim2=-1)
    diag = torch.diag_embed(var)
    spherical = var.mean(-1)[..., None, None] * eye
    nk_valid = torch.where(valid, nk, torch.zeros_like(nk))
    tied = ((nk_valid[..., None, None] * scatter).sum(1) / nk_valid.sum(1)[:, None, None])[:, None].expand_as(scatter)
    code = cand.type_code[:, None, None, None]
    cov = torch.where(code == _TYPE_CODE["full"], scatter,
                      torch.where(code == _TYPE_CODE["tied"], tied,
                                  torch.where(code == _TYPE_CODE["diag"], diag, spherical))) + reg_covar * eye
    cov = torch.where(valid[..., None, None], cov, eye.expand_as(cov))   # padding: any PD matrix
    weights = nk_valid / nk_valid.sum(1, keepdim=True)
    return weights, means, cov


def _cholesky3(a: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Closed-form Cholesky of (..., 3, 3) SPD matrices: the six entries of L and a success flag.

    LAPACK's batched routines cost ~1 ms per call on thousands of 3x3 matrices, more than the whole
    rest of an M-step; the closed form is a handful of elementwise ops.
    """
    l00 = torch.sqrt(a[..., 0, 0])
    l10, l20 = a[..., 1, 0] / l00, a[..., 2, 0] / l00
    d11 = a[..., 1, 1] - l10 * l10
    l11 = torch.sqrt(d11)
    l21 = (a[..., 2, 1] - l20 * l10) / l11
    d22 = a[..., 2, 2] - l20 * l20 - l21 * l21
    l22 = torch.sqrt(d22)
    ok = (a[..., 0, 0] > 0) & (d11 > 0) & (d22 > 0)
    return l00, l10, l20, l11, l21, l22, ok


def _theta(weights: torch.Tensor, means: torch.Tensor, cov: torch.Tensor, valid: torch.Tensor
           ) -> tuple[torch.Tensor, torch.Tensor]:
    """Coefficients on the quadratic features giving log(w_k) + log N(x | mu_k, Sigma_k); also ok flags.

    With L = chol(Sigma) and M = L^-1 (lower triangular), the precision is M^T M and
    log det(Sigma)^-1/2 = -sum log diag L, as in sklearn's precision-Cholesky parametrisation.
    """
    l00, l10, l20, l11, l21, l22, ok = _cholesky3(cov)
    m00, m11, m22 = 1.0 / l00, 1.0 / l11, 1.0 / l22
    m10 = -l10 * m00 * m11
    m21 = -l21 * m11 * m22
    m20 = -(l20 * m00 + l21 * m10) * m22
    p00 = m00 * m00 + m10 * m10 + m20 * m20
    p11 = m11 * m11 + m21 * m21
    p22 = m22 * m22
    p01 = m10 * m11 + m20 * m21
    p02 = m20 * m22
    p12 = m21 * m22
    mu0, mu1, mu2 = means[..., 0], means[..., 1], means[..., 2]
    pm0 = p00 * mu0 + p01 * mu1 + p02 * mu2
    pm1 = p01 * mu0 + p11 * mu1 + p12 * mu2
    pm2 = p02 * mu0 + p12 * mu1 + p22 * mu2
    half_logdet_prec = -torch.log(l00 * l11 * l22)
    const = (-0.5 * (mu0 * pm0 + mu1 * pm1 + mu2 * pm2) - 1.5 * _LOG_2PI + half_logdet_prec
             + torch.log(weights.clamp_min(1e-300)))
    theta = torch.stack([-0.5 * p00, -0.5 * p11, -0.5 * p22, -p01, -p02, -p12, pm0, pm1, pm2, const], -1)
    pad = torch.zeros_like(theta)
    pad[..., 9] = -math.inf
    ok = ok | ~valid
    return torch.where(valid[..., None], theta, pad), ok.all(-1)


def _e_step(phi: torch.Tensor, phi_t: torch.Tensor, w: torch.Tensor, theta_items: torch.Tensor, resp: bool
            ) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Per-item weighted log-likelihood and (weighted) responsibilities, with a single exp pass.

    Log-densities are laid out (item, component, point) so that the max and the sum over components
    run along contiguous point vectors (a reduction over a short last axis is several times slower).
    """
    p = torch.bmm(theta_items, phi_t)                                  # (W, K, B) log w_k N_k(x)
    m = p.amax(1, keepdim=True)
    # exp of anything below about -708 underflows, and the CPU's exp is ~15x slower on that path;
    # clamping first turns those zeros into 1e-304, which no sum here can tell apart from 0.
    p.sub_(m).clamp_(min=-700.0).exp_()
    s = p.sum(1, keepdim=True)
    ll = ((torch.log(s) + m)[:, 0] * w).sum(-1)
    if not resp:
        return ll, None
    p.mul_(w[:, None] / s)
    return ll, torch.bmm(p, phi)                                       # (W, K, 10) feature sums


# Work items of converged candidates are dropped from the batch only once they are this share of
# it: regathering the features costs about one E-step, so doing it every iteration would not pay.
_COMPACT_BELOW = 0.8


def _em(blocks: Blocks, cand: _Candidates, km: KMeansInit, kmax: int, max_iter: int, tol: float,
        reg_covar: float):
    n_cand = len(cand.cls)
    dev, dt = blocks.x.device, blocks.x.dtype
    all_items = torch.arange(len(cand.item_cand), device=dev)
    wsum = blocks.weight_sum[torch.as_tensor(cand.cls, device=dev)]

    # Initialisation: the k-means labels as hard responsibilities, then one M-step (as sklearn does).
    w0 = blocks.weight[cand.item_block]
    phi0, phi0_t = blocks.phi[cand.item_block], blocks.phi_t[cand.item_block]
    resp0 = torch.nn.functional.one_hot(km.labels_items[cand.item_km], kmax).to(dt) * w0[..., None]
    weights, means, cov = _m_step(stats_from_resp(resp0, phi0, cand.item_cand, n_cand), cand, reg_covar)
    theta, ok = _theta(weights, means, cov, cand.valid)
    del resp0
    zeros_ll = torch.zeros(n_cand, dtype=dt, device=dev)
    zeros_s = torch.zeros((n_cand, kmax, 10), dtype=dt, device=dev)

    active = ok.clone()
    lower_bound = torch.full((n_cand,), -math.inf, dtype=dt, device=dev)
    n_iter = torch.zeros(n_cand, dtype=torch.long, device=dev)
    converged = torch.zeros(n_cand, dtype=torch.bool, device=dev)
    items, phi, phi_t, w = all_items, phi0, phi0_t, w0
    item_cand = cand.item_cand
    for _ in range(max_iter):
        ll_items, s_items = _e_step(phi, phi_t, w, theta[item_cand], resp=True)
        ll = zeros_ll.index_add(0, item_cand, ll_items)
        s = zeros_s.index_add(0, item_cand, s_items)
        new_w, new_mu, new_cov = _m_step(s, cand, reg_covar)
        new_theta, new_ok = _theta(new_w, new_mu, new_cov, cand.valid)
        upd = active & new_ok
        weights = torch.where(upd[:, None], new_w, weights)
        means = torch.where(upd[:, None, None], new_mu, means)
        cov = torch.where(upd[:, None, None, None], new_cov, cov)
        theta = torch.where(upd[:, None, None], new_theta, theta)
        ok = ok & (new_ok | ~active)
        new_lb = ll / wsum
        change = new_lb - lower_bound
        lower_bound = torch.where(active, new_lb, lower_bound)
        n_iter = n_iter + active.long()
        done = active & (change.abs() < tol)
        converged |= done
        active = active & ~done & ok
        keep = active[item_cand]
        n_keep = int(keep.sum())
        if n_keep == 0:
            break
        if n_keep < _COMPACT_BELOW * len(items):
            items = items[keep]
            item_cand = cand.item_cand[items]
            blk = cand.item_block[items]
            phi, phi_t, w = blocks.phi[blk], blocks.phi_t[blk], blocks.weight[blk]
    ll_items, _ = _e_step(phi0, phi0_t, w0, theta[cand.item_cand], resp=False)
    ll = torch.zeros(n_cand, dtype=dt, device=dev).index_add_(0, cand.item_cand, ll_items)
    ll = torch.where(ok, ll, torch.full_like(ll, -math.inf))
    return weights, means, cov, ll, n_iter, converged


# Candidates are run in groups of similar k, each padded only to its own largest k: padding every
# candidate to k = 8 would spend half the E-step on components that do not exist.
_K_GROUPS = ((1, 4), (5, 8))


def _k_groups(max_components: int) -> list[tuple[int, int]]:
    groups = [(lo, min(hi, max_components)) for lo, hi in _K_GROUPS if lo <= max_components]
    if max_components > _K_GROUPS[-1][1]:
        groups.append((_K_GROUPS[-1][1] + 1, max_components))
    return groups


# CPU threads for a fit. The program is thousands of small kernels, each an OpenMP region ending in
# a barrier; on the 2-core target shared with other work, two threads measured 5-13 s against
# 0.65-1.2 s for one (one descheduled thread stalls every barrier). One thread is the safe default.
CPU_THREADS = 1


def fit_torch(samples: list[np.ndarray], weights: list[np.ndarray] | None = None, max_components: int = 8,
              seed: int = 0, device: torch.device | str | None = None, max_iter: int = MAX_ITER,
              tol: float = TOL, threads: int | None = CPU_THREADS, reg_covar: float = REG_COVAR
              ) -> list[PlacementMixture]:
    """One lowest-BIC mixture per entry of ``samples`` ((n_c, 3) arrays, n_c >= 2).

    ``threads`` sets torch's CPU threads for the duration of the fit (None: leave them as they are).
    """
    device = torch.device(device) if device is not None else default_device()
    previous = torch.get_num_threads()
    if threads is not None and device.type == "cpu":
        torch.set_num_threads(threads)
    try:
        return _fit(samples, weights, max_components, seed, device, max_iter, tol, reg_covar)
    finally:
        torch.set_num_threads(previous)


def _fit(samples, weights, max_components, seed, device, max_iter, tol, reg_covar) -> list[PlacementMixture]:
    blocks = make_blocks(samples, weights, device)
    grids = [candidate_grid(len(np.unique(np.asarray(p), axis=0)), max_components) for p in samples]
    km = kmeans_init(blocks, [max(k for k, _ in g) for g in grids], seed)

    fitted: dict[tuple[int, int, str], tuple] = {}
    for lo, hi in _k_groups(max_components):
        sub = [[(k, t) for k, t in g if lo <= k <= hi] for g in grids]
        if not any(sub):
            continue
        cand = _enumerate(blocks, sub, km, hi)
        res = [r.cpu().numpy() for r in _em(blocks, cand, km, hi, max_iter, tol, reg_covar)]
        j = 0
        for c, g in enumerate(sub):
            for k, t in g:
                fitted[(c, k, t)] = tuple(r[j] for r in res)
                j += 1
    centre, wsum = blocks.centre.cpu().numpy(), blocks.weight_sum.cpu().numpy()

    out: list[PlacementMixture] = []
    for c, grid in enumerate(grids):
        scores = []
        for k, t in grid:
            _, _, _, ll, n_iter, conv = fitted[(c, k, t)]
            b = bic(ll, k, t, wsum[c]) if np.isfinite(ll) else math.inf
            scores.append(CandidateScore(k, t, float(b), float(ll), int(n_iter), bool(conv)))
        best = select_lowest_bic(scores)
        k = best.n_components
        w, mu, cov, *_ = fitted[(c, k, best.covariance_type)]
        out.append(PlacementMixture(
            covariance_type=best.covariance_type, weights=w[:k].copy(), means=mu[:k] + centre[c],
            covariances=cov[:k].copy(), bic=best.bic, n_samples=blocks.n_points[c],
            log_likelihood=best.log_likelihood, weight_sum=float(wsum[c]), n_iter=best.n_iter,
            converged=best.converged, engine="torch", candidates=tuple(scores)))
    return out
