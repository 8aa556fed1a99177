"""Voxel grids as octomap lays them out, and octomap's binary stream (`writeBinaryData`).

Octomap keys a voxel of side `res` by `floor(x / res) + 2**15` per axis in a tree of depth
16; its centre is `(key - 2**15 + 1/2) * res`. Points, octree shapes, coal's `OcTree`,
python-fcl's `OcTree` and MoveIt's `octomap_msgs/Octomap` (binary) all share this grid,
so one set of voxel centres is the same occupancy in every backend.

The binary stream is octomap's, written depth first: per inner node two bytes holding
2 bits per child (child i at bits 2i, 2i+1: 00 unknown, 01 free, 10 occupied, 11 inner),
then the inner children in order. Child i of a node takes the upper half of the node's
key range along x if bit 0 of i is set, along y for bit 1, along z for bit 2.
"""

from __future__ import annotations

import numpy as np

from planner.errors import InvalidValue

DEPTH = 16  # octomap's tree depth
KEY_OFFSET = 1 << (DEPTH - 1)  # key of the voxel whose lower corner is the origin
MAX_VOXELS = 20_000_000  # a decoded octomap expanding to more voxels is refused
_FREE, _OCCUPIED, _INNER = 1, 2, 3


def voxel_keys(points: np.ndarray, resolution: float) -> np.ndarray:
    """Octomap keys (N, 3) int64 of the voxels holding `points` (N, 3) [m]."""
    keys = np.floor(np.asarray(points, dtype=float) / resolution).astype(np.int64) + KEY_OFFSET
    if keys.size and (keys.min() < 0 or keys.max() >= 2 * KEY_OFFSET):
        reach = KEY_OFFSET * resolution
        raise InvalidValue("voxel grid", f"points beyond +-{reach:g} m at {resolution:g} m")
    return keys


def key_centres(keys: np.ndarray, resolution: float) -> np.ndarray:
    """Voxel centres (N, 3) [m] of octomap keys (N, 3)."""
    return (np.asarray(keys, dtype=float) - KEY_OFFSET + 0.5) * resolution


def voxel_centres(points: np.ndarray, resolution: float) -> np.ndarray:
    """Centres (M, 3) [m] of the voxels that hold at least one of `points` (N, 3), each once."""
    keys = np.unique(voxel_keys(points, resolution), axis=0)
    return key_centres(keys, resolution)


def _morton(keys: np.ndarray) -> np.ndarray:
    """Depth-first codes (N,): 16 three-bit child indices, root first, one per key."""
    code = np.zeros(len(keys), dtype=np.int64)
    for level in range(DEPTH):
        b = DEPTH - 1 - level
        child = ((keys[:, 0] >> b) & 1) | (((keys[:, 1] >> b) & 1) << 1)
        code = (code << 3) | child | (((keys[:, 2] >> b) & 1) << 2)
    return code


def encode_binary(centres: np.ndarray, resolution: float) -> bytes:
    """Octomap's binary stream of the occupied voxels at `centres` (N, 3) [m].

    Every voxel is a leaf at full depth (nothing pruned; readers accept that).
    """
    keys = np.unique(voxel_keys(centres, resolution), axis=0)
    if not len(keys):
        return b""
    code = _morton(keys)
    starts, levels, words = [], [], []
    for level in range(DEPTH):
        prefix = code >> (3 * (DEPTH - level))
        child = (code >> (3 * (DEPTH - 1 - level))) & 7
        pairs = np.unique(np.column_stack([prefix, child]), axis=0)
        nodes, inverse = np.unique(pairs[:, 0], return_inverse=True)
        word = np.zeros(len(nodes), dtype=np.int64)
        kind = _OCCUPIED if level == DEPTH - 1 else _INNER
        np.bitwise_or.at(word, inverse, kind << (2 * pairs[:, 1]))
        starts.append(nodes << (3 * (DEPTH - level)))
        levels.append(np.full(len(nodes), level))
        words.append(word)
    order = np.lexsort((np.concatenate(levels), np.concatenate(starts)))  # depth first
    word = np.concatenate(words)[order]
    out = np.empty(2 * len(word), dtype=np.uint8)
    out[0::2], out[1::2] = word & 0xFF, word >> 8
    return out.tobytes()


def decode_binary(data: bytes, resolution: float, what: str = "octomap") -> np.ndarray:
    """Centres (N, 3) [m] of the occupied voxels in octomap's binary stream `data`.

    Occupied leaves above full depth (pruned) are expanded into their voxels. Raises
    `InvalidValue` naming `what` if the stream ends early, runs on, or expands to more
    than `MAX_VOXELS` voxels.
    """
    buf = np.frombuffer(bytes(data), dtype=np.uint8)
    if not len(buf):
        return np.zeros((0, 3))
    leaves: list[tuple[int, int, int, int]] = []  # (level of the leaf, key corner x, y, z)
    stack = [(0, 0, 0, 0)]  # (level, key corner) of the nodes still to read, in order
    pos = 0
    while stack:
        level, x, y, z = stack.pop()
        if pos + 2 > len(buf):
            raise InvalidValue(what, f"binary data ends inside node {pos // 2} (corrupt?)")
        word = int(buf[pos]) | (int(buf[pos + 1]) << 8)
        pos += 2
        half = 1 << (DEPTH - 1 - level)
        inner = []
        for i in range(8):
            kind = (word >> (2 * i)) & 3
            cx, cy, cz = x + half * (i & 1), y + half * ((i >> 1) & 1), z + half * (i >> 2)
            if kind == _OCCUPIED:
                leaves.append((level + 1, cx, cy, cz))
            elif kind == _INNER:
                if level + 1 >= DEPTH:
                    raise InvalidValue(what, "binary data has nodes below full depth (corrupt?)")
                inner.append((level + 1, cx, cy, cz))
        stack.extend(reversed(inner))
    if pos != len(buf):
        raise InvalidValue(what, f"{len(buf) - pos} bytes after the last node (corrupt?)")
    return key_centres(_expand(leaves, what), resolution)


def _expand(leaves: list[tuple[int, int, int, int]], what: str) -> np.ndarray:
    """Full-depth keys (N, 3) of occupied leaves given as (level, key corner)."""
    if not leaves:
        return np.zeros((0, 3), dtype=np.int64)
    arr = np.array(leaves, dtype=np.int64)
    sides = 1 << (DEPTH - arr[:, 0])
    total = int(np.sum(sides**3))
    if total > MAX_VOXELS:
        raise InvalidValue(what, f"expands to {total} voxels, more than {MAX_VOXELS}")
    out = [arr[sides == 1, 1:]]
    for side in np.unique(sides[sides > 1]):
        grid = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
        corners = arr[sides == side, 1:]
        out.append((corners[:, None, :] + grid[None]).reshape(-1, 3))
    return np.concatenate(out)


__all__ = [
    "DEPTH",
    "KEY_OFFSET",
    "MAX_VOXELS",
    "decode_binary",
    "encode_binary",
    "key_centres",
    "voxel_centres",
    "voxel_keys",
]
