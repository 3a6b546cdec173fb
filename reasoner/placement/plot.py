"""The placement map on the floor plan (the original's Fig. 4): a class's mixture density projected on the
floor, the furniture outlines of the semantic map, and the cluster means with their probabilities.

Everything drawn comes from the KB: the stored model (``places.stored_places``) and the
semantic map's boxes (``containment.load_boxes``). The projection is exact: the (x, y) marginal of a
Gaussian mixture is the mixture of the components' (x, y) marginals.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from kb.store import Store


DECADES = 3


def marginal_density(weights: np.ndarray, means: np.ndarray, covariances: np.ndarray,
                     xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """The (x, y) marginal density of a 3-D mixture on the grid ``xs`` x ``ys``: (len(ys), len(xs)), per m^2."""
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], -1)
    out = np.zeros(len(pts))
    for w, mu, cov in zip(weights, means, covariances):
        c = np.asarray(cov)[:2, :2]
        inv = np.linalg.inv(c)
        d = pts - np.asarray(mu)[:2]
        m = np.einsum("ni,ij,nj->n", d, inv, d)
        out += w * np.exp(-0.5 * m) / (2 * math.pi * math.sqrt(np.linalg.det(c)))
    return out.reshape(gy.shape)


def _box_corners(center: Sequence[float], yaw: float, half: Sequence[float]) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * np.asarray(half[:2])
    return np.asarray(center[:2]) + local @ np.array([[c, s], [-s, c]])


class FloorPlan:
    """The boxes of the semantic map needed for drawing: the home's extent, furniture, regions."""

    def __init__(self, store: Store) -> None:
        from kb.vocab import tidy
        from reasoner.semantic.containment import load_boxes

        self.rooms = load_boxes(store, tidy.Room)
        self.furniture = load_boxes(store, tidy.Furniture)
        if len(self.rooms):
            lo = (self.rooms.centers - self.rooms.halves)[:, :2].min(0)
            hi = (self.rooms.centers + self.rooms.halves)[:, :2].max(0)
        elif len(self.furniture):
            lo = (self.furniture.centers - self.furniture.halves)[:, :2].min(0) - 0.5
            hi = (self.furniture.centers + self.furniture.halves)[:, :2].max(0) + 0.5
        else:
            lo, hi = np.array([0.0, 0.0]), np.array([8.0, 6.0])
        self.extent = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


def draw(ax, plan: FloorPlan, model, *, title: str | None = None, resolution: float = 0.02,
         legend: bool = True, labels: bool = True, colorbar: bool = True):
    """Draw one class's placement map into a matplotlib axes; returns the density image."""
    from matplotlib.colors import LinearSegmentedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Polygon

    from reasoner.resolution import local_name

    x0, x1, y0, y1 = plan.extent
    xs = np.arange(x0, x1 + resolution / 2, resolution)
    ys = np.arange(y0, y1 + resolution / 2, resolution)
    places = model.places
    w = np.array([p.probability for p in places])
    means = np.array([[p.mean[0], p.mean[1], p.mean[2] or 0.0] for p in places])
    covs = np.stack([p.covariance for p in places])
    density = marginal_density(w / w.sum(), means, covs, xs, ys)
    # Log scaling over DECADES decades below the peak: tight shelves peak orders of magnitude above a
    # spread-out table, and a linear (or square-root) scale would show only the shelves.
    shown = np.clip(1.0 + np.log10(np.maximum(density / density.max(), 1e-300)) / DECADES, 0.0, 1.0)
    cmap = LinearSegmentedColormap.from_list(
        "placement", [(1, 1, 1, 0), (1.0, 0.9, 0.5, 0.55), (1.0, 0.62, 0.2, 0.8), (0.85, 0.2, 0.1, 0.92),
                      (0.4, 0.0, 0.15, 1.0)])
    for j in range(len(plan.rooms)):
        corners = _box_corners(plan.rooms.centers[j], plan.rooms.yaws[j], plan.rooms.halves[j])
        ax.add_patch(Polygon(corners, closed=True, facecolor="#f4f4f0", edgecolor="#333333", lw=2.0, zorder=0))
    image = ax.imshow(shown, origin="lower", extent=(xs[0], xs[-1], ys[0], ys[-1]), cmap=cmap, vmin=0, vmax=1,
                      interpolation="bilinear", zorder=2)
    for j in range(len(plan.furniture)):
        corners = _box_corners(plan.furniture.centers[j], plan.furniture.yaws[j], plan.furniture.halves[j])
        ax.add_patch(Polygon(corners, closed=True, facecolor="#d9d4c7", edgecolor="#5a5246", lw=1.0, alpha=0.55,
                             zorder=1))
        ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor="#5a5246", lw=1.0, zorder=3))
        if labels:
            cx, cy = plan.furniture.centers[j][:2]
            ax.text(cx, cy, (plan.furniture.labels[j] or "").replace("_", " "), ha="center", va="center",
                    fontsize=6.5, color="#3b352c", alpha=0.85, zorder=4)
    sizes = 30 + 220 * w / w.max()
    ax.scatter(means[:, 0], means[:, 1], s=sizes, marker="o", facecolor="none", edgecolor="#0b3d91", lw=1.6,
               zorder=5)
    ax.scatter(means[:, 0], means[:, 1], s=10, marker="+", color="#0b3d91", lw=1.0, zorder=5)
    if labels:
        # Labels in map coordinates, each moved up (down near the top wall) in steps until it clears the
        # labels already placed: places share a spot on the floor (fridge shelves above each other).
        taken: list[tuple[float, float]] = []
        step = 0.17
        for p, (mx, my, mz) in zip(places, means):
            right = mx > x1 - 1.4
            sign = -1.0 if my > y1 - 0.6 else 1.0
            ly = my + sign * 0.08
            while any(abs(tx - mx) < 1.1 and abs(ty - ly) < step * 0.9 for tx, ty in taken):
                ly += sign * step
            taken.append((mx, ly))
            ax.annotate(f"p={p.probability:.2f}, z {mz:.2f} m", (mx, my), xytext=(mx + (-0.08 if right else 0.08), ly),
                        textcoords="data", fontsize=7, ha="right" if right else "left", va="center",
                        color="#0b3d91", zorder=6, annotation_clip=True,
                        arrowprops=dict(arrowstyle="-", color="#0b3d91", lw=0.6, alpha=0.6),
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax.set_xlim(x0 - 0.1, x1 + 0.1)
    ax.set_ylim(y0 - 0.1, y1 + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, map frame)")
    ax.set_ylabel("y (m)")
    name = local_name(model.cls)
    ax.set_title(title if title is not None else
                 f"{name}: placement map ({len(places)} places, {model.sample_count} detections)", fontsize=10)
    if legend:
        handles = [Patch(facecolor="#d9d4c7", edgecolor="#5a5246", label="furniture (semantic map)"),
                   Line2D([], [], marker="o", ls="none", markerfacecolor="none", markeredgecolor="#0b3d91",
                          markersize=8, label="cluster mean (size ~ probability)"),
                   Patch(facecolor=(0.93, 0.35, 0.1, 0.9), label="placement density (floor projection)")]
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=7.5,
                  frameon=False)
    if colorbar:
        bar = ax.figure.colorbar(image, ax=ax, fraction=0.035, pad=0.02)
        bar.set_label(f"placement density (log scale, {DECADES} decades below the peak)", fontsize=8)
        bar.set_ticks([0, 1 / 3, 2 / 3, 1])
        bar.set_ticklabels(["1e-3", "1e-2", "1e-1", "peak"])
        bar.ax.tick_params(labelsize=7)
    return image


def plot_class(store: Store, cls: str, path: str | Path, *, dpi: int = 150, at=None) -> Path:
    """One class's placement map as a PNG; at time ``at`` (a datetime), its context model in force then."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from reasoner.placement.places import stored_places

    model = stored_places(store, cls, at=at).get(cls)
    if model is None:
        raise LookupError(cls)
    plan = FloorPlan(store)
    fig, ax = plt.subplots(figsize=(9.0, 6.6))
    title = None
    if at is not None:
        from reasoner.placement.context import Context
        from reasoner.resolution import local_name

        ctx = Context(model.day_part and model.day_part.rsplit("#", 1)[-1],
                      model.day_kind and model.day_kind.rsplit("#", 1)[-1])
        title = (f"{local_name(cls)} at {at:%a %Y-%m-%d %H:%M} UTC: "
                 + (f"the {ctx.label()} model" if model.context else "the pooled model")
                 + f" ({len(model.places)} places, {model.sample_count} detections)")
    draw(ax, plan, model, title=title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_grid(store: Store, path: str | Path, classes: Sequence[str] | None = None, *, columns: int = 5,
              dpi: int = 110) -> Path:
    """Every class's map (or ``classes``) in one grid image."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from reasoner.placement.places import stored_places
    from reasoner.resolution import local_name

    models = stored_places(store)
    names = sorted(classes if classes is not None else models, key=local_name)
    plan = FloorPlan(store)
    rows = max(1, -(-len(names) // columns))
    fig, axes = plt.subplots(rows, columns, figsize=(3.6 * columns, 2.9 * rows), squeeze=False,
                             layout="constrained")
    for ax, cls in zip(axes.ravel(), names):
        draw(ax, plan, models[cls], title=f"{local_name(cls)} ({len(models[cls].places)} places)", legend=False,
             labels=False, colorbar=False, resolution=0.04)
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.tick_params(labelsize=6)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle("Placement maps: density on the floor plan (log scale), cluster means (circle size ~ probability)",
                 fontsize=12)
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
