"""Legends off the data, and the check that no legend or inset covers plotted data.

:func:`legend_outside` puts an axes' legend beside it (right of the axes, where constrained
layout makes room). :func:`overlaps` lists every legend or inset axes of a figure whose
bounding box contains a plotted point (a vertex of a line, a scatter point or a bar inside the
axes' view) of any other axes; the figure tests call it for each figure type.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def legend_outside(ax: Any, **kwargs: Any) -> Any:
    """A legend to the right of ``ax`` (outside the data area); ``None`` without labels."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    opts = {"fontsize": 7, "loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0}
    opts.update(kwargs)
    return ax.legend(handles, labels, **opts)


def _points(ax: Any) -> np.ndarray:
    """Display coordinates of the plotted points of ``ax`` that lie inside its view."""
    out = []
    for line in ax.get_lines():
        xy = np.column_stack([line.get_xdata(orig=False), line.get_ydata(orig=False)]).astype(float)
        if xy.size:
            out.append(xy)
    for coll in ax.collections:
        offs = np.asarray(coll.get_offsets(), float)
        if offs.size and offs.ndim == 2:
            out.append(offs)
        for path in coll.get_paths():
            if path.vertices.size:
                out.append(np.asarray(path.vertices, float))
    for img in ax.get_images():
        x0, x1, y0, y1 = img.get_extent()
        out.append(np.array([[x0, y0], [x1, y1], [x0, y1], [x1, y0]], float))
    if not out:
        return np.empty((0, 2))
    xy = np.vstack(out)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    (xa, xb), (ya, yb) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    inside = (xy[:, 0] >= xa) & (xy[:, 0] <= xb) & (xy[:, 1] >= ya) & (xy[:, 1] <= yb)
    if not inside.any():
        return np.empty((0, 2))
    disp = ax.transData.transform(xy[inside])
    return disp[np.all(np.isfinite(disp), axis=1)]


def _name(ax: Any) -> str:
    return repr(ax.get_title() or ax.get_label() or "axes")


def overlaps(fig: Any) -> list[str]:
    """Legends and insets of ``fig`` that cover plotted points (module docstring); empty when
    every one sits off the data. Draws the figure first (the boxes need a renderer)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = []
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is not None:
            boxes.append((f"legend of {_name(ax)}", leg.get_window_extent(renderer), None))
        for child in ax.child_axes:
            boxes.append((f"inset of {_name(ax)}", child.get_window_extent(renderer), child))
    for leg in fig.legends:
        boxes.append(("figure legend", leg.get_window_extent(renderer), None))
    found = []
    for name, box, owner in boxes:
        for ax in fig.axes:
            if ax is owner:
                continue
            pts = _points(ax)
            hit = (
                (pts[:, 0] > box.x0)
                & (pts[:, 0] < box.x1)
                & (pts[:, 1] > box.y0)
                & (pts[:, 1] < box.y1)
            )
            if hit.any():
                found.append(f"{name} covers {int(hit.sum())} points of {_name(ax)}")
                break
    return found
