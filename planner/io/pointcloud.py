"""Reading point clouds: `.ply` and `.pcd` (ASCII and binary) and `.npy`, with one-line errors.

`.ply` is read with plyfile, `.pcd` with pypcd4 (both maintained, pure Python over numpy),
`.npy` with numpy (an (N, 3) array, no pickles). Every problem with a file (missing,
unreadable, empty, no x/y/z, NaN or infinite points) is a `SceneFileError` naming the
file. Clouds of more than `PROGRESS_POINTS` points report their progress on stderr.
"""

from __future__ import annotations

import os
import sys
from typing import TextIO

import numpy as np
import plyfile

from planner.errors import SceneFileError, clip
from planner.world.octomap import voxel_centres

PROGRESS_POINTS = 2_000_000  # clouds larger than this report progress on stderr
_CHUNK = 1_000_000  # points voxelised per step


def _ply(path: str) -> np.ndarray:
    data = plyfile.PlyData.read(path)
    if "vertex" not in data:
        raise ValueError("no 'vertex' element")
    v = data["vertex"].data
    missing = [k for k in "xyz" if k not in (v.dtype.names or ())]
    if missing:
        raise ValueError(f"vertices lack {', '.join(missing)}")
    return np.column_stack([np.asarray(v[k], dtype=float) for k in "xyz"])


def _pcd(path: str) -> np.ndarray:
    import pypcd4  # half a second to import, only for .pcd files

    cloud = pypcd4.PointCloud.from_path(path)
    missing = [k for k in "xyz" if k not in cloud.fields]
    if missing:
        raise ValueError(f"fields lack {', '.join(missing)}")
    return np.asarray(cloud.numpy(("x", "y", "z")), dtype=float).reshape(-1, 3)


def _npy(path: str) -> np.ndarray:
    a = np.load(path, allow_pickle=False)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"expected an (N, 3) array, got shape {a.shape}")
    return np.asarray(a, dtype=float)


_READERS = {".ply": _ply, ".pcd": _pcd, ".npy": _npy}


def read_points(path: str) -> np.ndarray:
    """The points (N, 3) [m] of a `.ply`, `.pcd` or `.npy` file, in the file's frame.

    Raises `SceneFileError` naming the file if it is missing, of another type, unreadable,
    empty, or holds a NaN or infinite coordinate.
    """
    if not os.path.isfile(path):
        raise SceneFileError(path, "point cloud file not found")
    ext = os.path.splitext(path)[1].lower()
    reader = _READERS.get(ext)
    if reader is None:
        raise SceneFileError(path, f"point clouds are read from {', '.join(_READERS)} files")
    try:
        points = reader(path)
    except MemoryError:
        raise
    except Exception as e:  # each library raises its own types on malformed files
        raise SceneFileError(path, f"cannot read the point cloud ({clip(e, 160)})") from None
    if not len(points):
        raise SceneFileError(path, "the point cloud holds no points")
    bad = ~np.all(np.isfinite(points), axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise SceneFileError(
            path,
            f"{int(bad.sum())} of {len(points)} points are NaN or infinite (first: point {first})",
        )
    return points


def voxelise(
    points: np.ndarray, resolution: float, label: str, *, stream: TextIO | None = None
) -> np.ndarray:
    """Voxel centres (M, 3) of `points` (N, 3), in chunks; progress on stderr for big clouds."""
    n = len(points)
    if n <= PROGRESS_POINTS:
        return voxel_centres(points, resolution)
    stream = stream or sys.stderr
    parts = []
    for start in range(0, n, _CHUNK):
        parts.append(voxel_centres(points[start : start + _CHUNK], resolution))
        done = min(start + _CHUNK, n)
        print(f"\r{label}: voxelising {done:,} of {n:,} points", end="", file=stream, flush=True)
    centres = voxel_centres(np.vstack(parts), resolution)
    print(f"\r{label}: {n:,} points in {len(centres):,} voxels of {resolution:g} m", file=stream)
    return centres


def write_ply(path: str, points: np.ndarray, *, text: bool = False) -> None:
    """Write points (N, 3) as a PLY file of vertices (binary little-endian, or ASCII)."""
    v = np.empty(len(points), dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    v["x"], v["y"], v["z"] = np.asarray(points, dtype=float).T
    plyfile.PlyData([plyfile.PlyElement.describe(v, "vertex")], text=text).write(path)


def write_pcd(path: str, points: np.ndarray, *, text: bool = False) -> None:
    """Write points (N, 3) as a PCD file (binary, or ASCII)."""
    import pypcd4  # half a second to import, only for .pcd files

    cloud = pypcd4.PointCloud.from_xyz_points(np.asarray(points, dtype=np.float32))
    cloud.save(path, encoding=pypcd4.Encoding.ASCII if text else pypcd4.Encoding.BINARY)


__all__ = ["PROGRESS_POINTS", "read_points", "voxelise", "write_pcd", "write_ply"]
