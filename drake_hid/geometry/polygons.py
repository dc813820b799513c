"""Plane geometry of support regions: CoP rectangles, their hull, a point's margin in it."""

import numpy as np


def rectangle_corners(rectangle) -> np.ndarray:
    """Corners of [x_min, x_max, y_min, y_max] at z = 0, counter-clockwise, shape (4, 3)."""
    x_min, x_max, y_min, y_max = rectangle
    return np.array([[x_min, y_min, 0.0], [x_max, y_min, 0.0], [x_max, y_max, 0.0],
                     [x_min, y_max, 0.0]])


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Convex hull of points (N, 2) by Andrew's monotone chain, counter-clockwise, (M, 2)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, dtype=float), 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def polygon_margin(vertices, point) -> float:
    """Signed distance of `point` from the edges of a convex counter-clockwise polygon: the
    smallest distance to an edge's line when inside (positive), minus the largest excess over
    an edge's line when outside (negative)."""
    edges = np.roll(vertices, -1, axis=0) - vertices
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return float(np.min(np.einsum("ij,ij->i", normals, vertices - point)))
