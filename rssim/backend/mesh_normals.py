"""Deterministic smooth vertex normals for meshes Mitsuba normalled itself.

A mesh loaded without normals (an OBJ with no ``vn`` lines, a PLY without nx/ny/nz) gets
smooth vertex normals from Mitsuba's ``recompute_vertex_normals``: angle-weighted face
normals (Thuermer and Wuethrich, JGT 1998), which the JIT variants accumulate with an
atomic ``scatter_reduce``.  The order of those float additions follows the thread
schedule, so the same scene rendered twice could differ in the last bits of a normal --
and, through the shading frame, in a few pixels (the 5e-7 EXR difference of issue #14).

`make_normals_deterministic` recomputes the same weighting in numpy, in a fixed order,
and writes it back wherever it agrees with what Mitsuba computed (to 1e-4): normals that
came from a file differ from the angle-weighted ones and are left alone.
"""

from __future__ import annotations

import mitsuba as mi
import numpy as np

#: largest difference from Mitsuba's own computation that still counts as "computed"
AGREEMENT = 1e-4


def angle_weighted_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """positions (V, 3), faces (F, 3) -> unit vertex normals (V, 3) float32, in a fixed
    summation order (face by face); vertices without area get (1, 0, 0) as in Mitsuba."""
    p = positions.astype(np.float64)
    v = p[faces]  # (F, 3 corners, 3)
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    out = np.zeros_like(p)
    for i in range(3):
        d0 = v[:, (i + 1) % 3] - v[:, i]
        d1 = v[:, (i + 2) % 3] - v[:, i]
        d0 /= np.maximum(np.linalg.norm(d0, axis=1, keepdims=True), 1e-300)
        d1 /= np.maximum(np.linalg.norm(d1, axis=1, keepdims=True), 1e-300)
        angle = np.arccos(np.clip((d0 * d1).sum(1), -1.0, 1.0))
        np.add.at(out, faces[:, i], n * angle[:, None])  # unbuffered, in index order
    length = np.linalg.norm(out, axis=1, keepdims=True)
    out = np.where(length > 0, out / np.where(length > 0, length, 1.0), [1.0, 0.0, 0.0])
    return out.astype(np.float32)


def make_normals_deterministic(params: mi.SceneParameters) -> list[str]:
    """Replace Mitsuba-computed vertex normals by `angle_weighted_normals`; returns the
    keys changed (``params.update()`` is left to the caller)."""
    changed = []
    for key in [k for k in params.keys() if k.endswith(".vertex_normals")]:
        base = key[: -len(".vertex_normals")]
        if f"{base}.faces" not in params or f"{base}.vertex_positions" not in params:
            continue
        current = np.array(params[key], dtype=np.float32).reshape(-1, 3)
        if not len(current):
            continue
        positions = np.array(params[f"{base}.vertex_positions"], dtype=np.float32).reshape(-1, 3)
        faces = np.array(params[f"{base}.faces"], dtype=np.int64).reshape(-1, 3)
        ours = angle_weighted_normals(positions, faces)
        if ours.shape == current.shape and np.abs(ours - current).max() <= AGREEMENT:
            params[key] = type(params[key])(ours.ravel())
            changed.append(key)
    return changed
