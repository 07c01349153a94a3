"""Pictures of an instance (the paper's Figure 1) and of a solution's paths (Figure 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mrta.collisions import positions, swap_events, vertex_events
from mrta.instance import Instance
from mrta.solution import Solution


def draw(instance: Instance, solution: Solution | None, out: str | Path,
         numbers: bool | None = None) -> None:
    """Draw the grid (blocked gray, depot red, tasks blue) and each route in its own colour,
    with collisions marked by black crosses. Writes PNG or SVG by ``out``'s suffix."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = instance.width, instance.height
    scale = max(4.0, min(12.0, max(w, h) * 0.35))
    fig, ax = plt.subplots(figsize=(scale * w / max(w, h) + 1.5, scale * h / max(w, h) + 0.8))
    img = np.ones((h, w, 3))
    img[~instance.grid.free.reshape(h, w)] = (0.6, 0.6, 0.6)
    for t in instance.tasks:
        img[divmod(t, w)] = (0.55, 0.7, 1.0)
    img[divmod(instance.depot, w)] = (1.0, 0.5, 0.5)
    ax.imshow(img, origin="upper", extent=(-0.5, w - 0.5, h - 0.5, -0.5))
    step = max(1, max(w, h) // 16)
    ax.set_xticks(np.arange(0, w, step))
    ax.set_yticks(np.arange(0, h, step))
    if w <= 40 and h <= 40:
        ax.set_xticks(np.arange(-0.5, w, 1), minor=True)
        ax.set_yticks(np.arange(-0.5, h, 1), minor=True)
        ax.grid(which="minor", color="0.85", linewidth=0.5)
    if numbers if numbers is not None else (w * h <= 400):
        for cell in range(w * h):
            r, c = divmod(cell, w)
            ax.text(c, r, str(cell + 1), ha="center", va="center", color="0.35",
                    fontsize=max(4.0, min(9.0, 90.0 / max(w, h))))
    title = f"{instance.name}: {instance.n_tasks} tasks (blue), depot (red)"
    if solution is not None and solution.routes:
        colours = plt.get_cmap("tab10")
        k = len(solution.routes)
        for i, route in enumerate(solution.routes):
            rc = np.array([divmod(c, w) for c in route.path], dtype=float)
            off = (i - (k - 1) / 2) * 0.12  # fan overlapping routes apart
            ax.plot(rc[:, 1] + off, rc[:, 0] + off, "-o", color=colours(i % 10), lw=1.6, ms=2.5,
                    label=f"robot {i + 1}: {len(route.tasks)} tasks, {len(route.path) - 1} steps")
        pos = positions([r.path for r in solution.routes], instance.depot)
        marks, pairs = [], 0
        if instance.vertex_conflicts:
            _, cells, n = vertex_events(pos, instance.depot)
            marks += [divmod(int(c), w) for c in cells]
            pairs += int(n.sum())
        if instance.swap_conflicts:
            _, a, b, n = swap_events(pos, instance.depot)
            marks += [tuple(np.add(divmod(int(x), w), divmod(int(y), w)) / 2)
                      for x, y in zip(a, b, strict=True)]
            pairs += int(n.sum())
        if marks:
            m = np.array(marks, dtype=float)
            ax.plot(m[:, 1], m[:, 0], "x", color="black", ms=10, mew=2.5,
                    label=f"collisions: {pairs}")
        cost = f"{solution.objective:g}" if solution.objective is not None else "?"
        title = f"{instance.name}: {solution.method}, cost {cost}, {k} robots"
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_title(title)
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    fig.savefig(out, dpi=150, bbox_inches="tight")
    plt.close(fig)
