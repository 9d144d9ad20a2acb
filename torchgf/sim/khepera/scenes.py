"""The Khepera's arenas, built into a PyBullet client: the paper's office arena and a textured one.

``office`` (the default, Strösslin et al. 2002, section 4: "an 80 x 80 cm boarded arena placed on a
table in a normal office"): plain light-grey boards, one plain rectangular object, the arena on a
table top (z = 0) in a 3.6 x 3.2 m room whose floor lies 0.75 m below. The room's 2.5 m walls are
made of panels of different grey, with a window, a door, shelves, cabinets and desks along them,
and the arena sits off the room's centre, so no view of the office repeats under a rotation of the
arena: the office above the boards is the distal cue, and a board seen from a few cm is a plain
surface.

``textured``: walls of segments of different grey and a few taller grey blocks outside, which make
every wall a landmark.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["SCENES", "build_scene"]

SCENES = ("office", "textured")

#: Grey level of the office arena's plain boards and its object (light-grey painted wood).
BOARD_GREY = 0.8
OBJECT_GREY = 0.45
TABLE_GREY = 0.55
#: The room: inner size (m), wall height (m), the table top's height above its floor (m), and the
#: arena centre's offset from the room's centre (m; off-centre so that the room is not symmetric
#: about the arena).
ROOM_SIZE = (3.6, 3.2)
ROOM_HEIGHT = 2.5
TABLE_HEIGHT = 0.75
ROOM_OFFSET = (0.45, -0.3)


def _box(p, client: int, half_extents, position, grey: float, yaw: float = 0.0) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(half_extents), physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=list(half_extents), rgbaColor=[grey, grey, grey, 1],
                              physicsClientId=client)
    return p.createMultiBody(0, col, vis, basePosition=list(position),
                             baseOrientation=p.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=client)


def _walls(p, client, half: float, thickness: float, height: float, greys) -> None:
    """Four walls around the square ``[-half, half]^2``, each ``len(greys[k])`` segments."""
    t, h = thickness / 2, height / 2
    for k, (axis, sign) in enumerate(((0, 1), (0, -1), (1, 1), (1, -1))):
        n = len(greys[k])
        seg = 2 * (half + 2 * t) / n
        for j in range(n):
            a = -(half + 2 * t) + (j + 0.5) * seg
            if axis == 0:
                pos, ext = (sign * (half + t), a, h), (t, seg / 2, h)
            else:
                pos, ext = (a, sign * (half + t), h), (seg / 2, t, h)
            _box(p, client, ext, pos, float(greys[k][j]))


def _object(p, client, center, size, height, grey) -> None:
    if size[0] > 0 and size[1] > 0:
        _box(p, client, (size[0] / 2, size[1] / 2, height / 2), (center[0], center[1], height / 2), grey)


def _textured(p, client, rng, *, half, wall_height, wall_thickness, wall_segments, object_center, object_size,
              object_height, landmarks) -> None:
    _box(p, client, (half + 0.5, half + 0.5, 0.005), (0, 0, -0.005), TABLE_GREY)  # the floor
    _walls(p, client, half, wall_thickness, wall_height, [rng.uniform(0.15, 0.95, wall_segments) for _ in range(4)])
    _object(p, client, object_center, object_size, object_height, 0.3)
    for k in range(landmarks):
        angle = 2 * math.pi * (k + rng.uniform(0.2, 0.8)) / max(landmarks, 1)
        dist = half + rng.uniform(0.25, 0.7)
        width, height = rng.uniform(0.08, 0.25), rng.uniform(0.25, 0.7)
        _box(p, client, (width, width, height / 2), (dist * math.cos(angle), dist * math.sin(angle), height / 2),
             float(rng.uniform(0.05, 0.9)))


def _office(p, client, rng, *, half, wall_height, wall_thickness, wall_segments, object_center, object_size,
            object_height, landmarks) -> None:
    # the arena on its table
    _box(p, client, (half + 0.2, half + 0.15, 0.01), (0.05, 0.0, -0.01), TABLE_GREY)  # table top
    for sx in (-1, 1):
        for sy in (-1, 1):
            _box(p, client, (0.025, 0.025, TABLE_HEIGHT / 2 - 0.01),
                 (0.05 + sx * (half + 0.12), sy * (half + 0.08), -TABLE_HEIGHT / 2 - 0.01), 0.3)
    _walls(p, client, half, wall_thickness, wall_height, [[BOARD_GREY]] * 4)
    _object(p, client, object_center, object_size, object_height, OBJECT_GREY)
    # the room around it, its floor at -TABLE_HEIGHT
    (rx, ry), (ox, oy) = ROOM_SIZE, ROOM_OFFSET
    floor = -TABLE_HEIGHT
    _box(p, client, (rx / 2, ry / 2, 0.01), (ox, oy, floor - 0.01), 0.35)  # floor
    _box(p, client, (rx / 2, ry / 2, 0.01), (ox, oy, floor + ROOM_HEIGHT + 0.01), 0.9)  # ceiling
    panel = 0.4  # m, the width of one wall panel
    for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
        length = ry if axis == 0 else rx
        n = max(int(round(length / panel)), 1)
        greys = rng.uniform(0.25, 0.85, n)
        for j in range(n):
            a = -length / 2 + (j + 0.5) * length / n
            if axis == 0:
                pos, ext = (ox + sign * (rx / 2 + 0.05), oy + a, floor + ROOM_HEIGHT / 2), (0.05, length / n / 2, ROOM_HEIGHT / 2)
            else:
                pos, ext = (ox + a, oy + sign * (ry / 2 + 0.05), floor + ROOM_HEIGHT / 2), (length / n / 2, 0.05, ROOM_HEIGHT / 2)
            _box(p, client, ext, pos, float(greys[j]))
    # a bright window on the +x wall, a dark door on the -y wall
    _box(p, client, (0.02, 0.6, 0.5), (ox + rx / 2 - 0.01, oy + 0.5, floor + 1.5), 0.98)
    _box(p, client, (0.45, 0.02, 1.0), (ox - 0.9, oy - ry / 2 + 0.01, floor + 1.0), 0.12)
    # furniture along the walls: shelves and cabinets (tall), desks with a monitor (low); random
    # sizes, greys and places, so the office has no symmetry
    for k in range(landmarks):
        wall = int(rng.integers(4))
        tall = rng.random() < 0.6
        width, depth = rng.uniform(0.4, 1.0), rng.uniform(0.3, 0.6)
        height = rng.uniform(1.2, 2.1) if tall else 0.75
        length = ry if wall < 2 else rx
        a = rng.uniform(-length / 2 + width / 2, length / 2 - width / 2)
        sign = 1 if wall % 2 == 0 else -1
        if wall < 2:
            cx, cy, ext = ox + sign * (rx / 2 - depth / 2), oy + a, (depth / 2, width / 2)
        else:
            cx, cy, ext = ox + a, oy + sign * (ry / 2 - depth / 2), (width / 2, depth / 2)
        _box(p, client, (*ext, height / 2), (cx, cy, floor + height / 2), float(rng.uniform(0.1, 0.8)))
        if not tall:  # a monitor on the desk
            _box(p, client, (0.12, 0.12, 0.2), (cx, cy, floor + height + 0.2), float(rng.uniform(0.05, 0.3)))


def build_scene(p, client: int, scene: str, *, scene_seed: int, **geometry) -> None:
    """Build ``scene`` (one of :data:`SCENES`) into PyBullet client ``client``; ``geometry``: the
    arena's ``half`` side, ``wall_height``, ``wall_thickness``, ``wall_segments``, ``object_center``,
    ``object_size``, ``object_height`` and the number of ``landmarks`` (furniture or blocks), in m."""
    rng = np.random.default_rng(scene_seed)
    {"office": _office, "textured": _textured}[scene](p, client, rng, **geometry)
