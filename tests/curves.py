"""Test curves shared by the path tests."""

import numpy as np


def loop3d(n: int = 13) -> np.ndarray:
    """A closed 3-D loop whose torsion changes sign (four times per lap)."""
    t = np.linspace(0.0, 2.0 * np.pi, n)
    pts = np.c_[2.0 * np.cos(t), 1.5 * np.sin(t), 0.4 * np.sin(2.0 * t)]
    pts[-1] = pts[0]
    return pts


def loop4d(n: int = 15) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n)
    pts = np.c_[2.0 * np.cos(t), 1.5 * np.sin(t), 0.4 * np.sin(2.0 * t), 0.3 * np.cos(3.0 * t)]
    pts[-1] = pts[0]
    return pts


def loop2d(n: int = 11) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n)
    pts = np.c_[2.0 * np.cos(t), np.sin(t) * (1.2 + 0.3 * np.cos(t))]
    pts[-1] = pts[0]
    return pts


def s_curve_2d() -> np.ndarray:
    """An open 2-D path with an inflection and a straight stretch."""
    return np.array(
        [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.6], [5.0, 1.6], [6.0, 2.0],
         [7.0, 1.4], [8.0, 0.4], [9.0, 0.0]]
    )  # fmt: skip


def s_curve_3d() -> np.ndarray:
    """The planar S lifted into 3-D: curvature vanishes at its inflection (not framed)."""
    pts = s_curve_2d()
    return np.c_[pts, np.zeros(len(pts))]


def helix_open(p: int = 3) -> np.ndarray:
    t = np.linspace(0.0, 3.0 * np.pi, 12)
    cols = [np.cos(t), np.sin(t), 0.25 * t]
    if p == 4:
        cols.append(0.3 * np.sin(1.5 * t))
    return np.column_stack(cols[:p]) if p >= 3 else np.column_stack(cols[:2])
