"""Drawing the deformed arm into an RGB array (a small NumPy rasteriser, no GUI).

The links are drawn along their exact deformed shape (``Arm.link_shape``),
the hubs as discs, the goal (a point or the end effector of the goal angles)
as a red disc; deflections are drawn to scale, or exaggerated by
``exaggerate``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["render_arm"]

_BACKGROUND = (255, 255, 255)
_LINK = (30, 60, 160)
_HUB = (20, 20, 20)
_GOAL = (220, 40, 40)
_RIGID = (190, 190, 190)


def _stamp(img: np.ndarray, px: np.ndarray, radius: int, color) -> None:
    """Discs of `radius` pixels at the pixel centres px (k, 2) (column, row)."""
    h, w, _ = img.shape
    r = np.arange(-radius, radius + 1)
    dx, dy = np.meshgrid(r, r)
    keep = dx ** 2 + dy ** 2 <= radius ** 2 + 0.5
    dx, dy = dx[keep], dy[keep]
    cols = (np.rint(px[:, 0])[:, None] + dx[None, :]).astype(np.intp).ravel()
    rows = (np.rint(px[:, 1])[:, None] + dy[None, :]).astype(np.intp).ravel()
    ok = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    img[rows[ok], cols[ok]] = color


def _polyline(img: np.ndarray, px: np.ndarray, radius: int, color) -> None:
    seg = np.diff(px, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    pts = [px[:1]]
    for p0, d, L in zip(px[:-1], seg, lengths):
        k = max(1, int(np.ceil(L / 0.7)))
        s = np.arange(1, k + 1)[:, None] / k
        pts.append(p0 + s * d)
    _stamp(img, np.concatenate(pts), radius, color)


def render_arm(arm, q, goal_point=None, goal_q=None, size: int = 400, exaggerate: float = 1.0) -> np.ndarray:
    """An RGB image (size, size, 3) uint8 of the arm at q; optional goal point [m] or goal joint angles."""
    q = np.asarray(q, dtype=float)
    n = arm.n_links
    reach = sum(link.length for link in arm.links)
    scale = 0.45 * size / reach  # pixels per metre; the base in the centre

    def to_px(p: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(p)
        return np.column_stack([0.5 * size + scale * p[:, 0], 0.5 * size - scale * p[:, 1]])

    img = np.empty((size, size, 3), dtype=np.uint8)
    img[:] = _BACKGROUND
    shown = q.copy()
    if exaggerate != 1.0:
        shown[n:] *= exaggerate
    if goal_q is not None:
        qg = np.zeros_like(q)
        qg[:n] = goal_q
        for i in range(n):
            _polyline(img, to_px(arm.link_shape(qg, i, 12)), 1, _RIGID)
        goal_point = arm.end_effector(qg)
    for i in range(n):
        _polyline(img, to_px(arm.link_shape(shown, i, 40)), max(1, size // 200), _LINK)
    joints = arm.joint_positions(shown)
    _stamp(img, to_px(joints[:n]), max(2, size // 80), _HUB)
    if goal_point is not None:
        _stamp(img, to_px(np.asarray(goal_point, dtype=float)), max(2, size // 100), _GOAL)
    return img
