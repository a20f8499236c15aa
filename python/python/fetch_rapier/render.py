"""The ``rgb_array`` renderer of the Fetch tasks: a schematic, not a picture of the robot.

Two orthographic panels side by side, each 240 x 240 pixels: on the left the view from above (world y to
the right, world x up, so the robot stands below the picture), on the right the view from the side (world
x to the right, z up). Drawn as flat shapes: the table (grey), the block or puck (dark grey, axis-aligned:
its rotation is not drawn), the gripper (blue) with its two fingers at their observed opening, and the
goal (red, the 5 cm success radius). The arm is not drawn. Everything comes from the observation and the
task's table and object models.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

#: Pixels per panel side.
PANEL = 240
#: Metres shown across a panel.
SPAN = 1.3
#: The point each panel centres on: (x, y, z) in metres.
CENTRE = (1.3, 0.75, 0.55)

_BACKGROUND = (250, 250, 250)
_TABLE = (200, 200, 200)
_OBJECT = (60, 60, 60)
_GRIPPER = (40, 90, 200)
_FINGER = (20, 50, 140)
_GOAL = (220, 40, 40)
_FLOOR = (170, 150, 120)

#: Half extents of the gripper palm drawn (m).
_PALM = (0.03, 0.05, 0.03)


def _collision_half_extents(urdf: str) -> tuple[float, float, float]:
    """Half extents of a one-link URDF's collision box, or of the box around its cylinder."""
    geometry = ET.fromstring(urdf).find("./link/collision/geometry")
    if geometry is None:
        raise ValueError("the model has no collision geometry")
    box = geometry.find("box")
    if box is not None:
        sx, sy, sz = (float(v) for v in box.get("size").split())
        return sx / 2, sy / 2, sz / 2
    cylinder = geometry.find("cylinder")
    if cylinder is not None:
        r, length = float(cylinder.get("radius")), float(cylinder.get("length"))
        return r, r, length / 2
    raise ValueError("the model's collision geometry is neither a box nor a cylinder")


class FetchScene:
    """What stays fixed in a Fetch task's pictures (table, object size), and the drawing of one state."""

    def __init__(self, task: str, has_object: bool, table_center, table_urdf: str, object_urdf: str):
        """The scene of ``task``, its table of model ``table_urdf`` centred at ``table_center``."""
        self.task = task
        self.has_object = has_object
        self.table_center = np.asarray(table_center, dtype=np.float64)
        self.table_half = np.asarray(_collision_half_extents(table_urdf))
        self.object_half = np.asarray(_collision_half_extents(object_urdf))

    @staticmethod
    def _pixels(u: float, v: float, centre_u: float, centre_v: float) -> tuple[float, float]:
        """Panel pixel (column, row) of world coordinates (u right, v up)."""
        scale = PANEL / SPAN
        return (u - centre_u) * scale + PANEL / 2, PANEL / 2 - (v - centre_v) * scale

    def _rect(self, img, lo, hi, centre, colour):
        """Fills the world rectangle [lo, hi] (u, v) of a panel."""
        c0, r1 = self._pixels(lo[0], lo[1], *centre)
        c1, r0 = self._pixels(hi[0], hi[1], *centre)
        c0, c1 = int(np.clip(np.floor(c0), 0, PANEL)), int(np.clip(np.ceil(c1), 0, PANEL))
        r0, r1 = int(np.clip(np.floor(r0), 0, PANEL)), int(np.clip(np.ceil(r1), 0, PANEL))
        img[r0:r1, c0:c1] = colour

    def _disc(self, img, at, radius, centre, colour, ring=False):
        """Fills (or outlines) a world disc of a panel."""
        cu, cv = self._pixels(at[0], at[1], *centre)
        r = radius * PANEL / SPAN
        rows, cols = np.ogrid[:PANEL, :PANEL]
        d = np.hypot(cols + 0.5 - cu, rows + 0.5 - cv)
        mask = (np.abs(d - r) <= 1.2) if ring else (d <= r)
        img[mask] = colour

    def _panel(self, obs: dict, axes: tuple[int, int]) -> np.ndarray:
        """One panel: world axes ``axes`` (u, v) drawn right and up."""
        img = np.empty((PANEL, PANEL, 3), dtype=np.uint8)
        img[:] = _BACKGROUND
        u, v = axes
        centre = (CENTRE[u], CENTRE[v])
        if v == 2:
            self._rect(img, (-10.0, -1.0), (10.0, 0.0), centre, _FLOOR)
        t, th = self.table_center, self.table_half
        self._rect(img, (t[u] - th[u], t[v] - th[v]), (t[u] + th[u], t[v] + th[v]), centre, _TABLE)
        o = np.asarray(obs["observation"], dtype=np.float64)
        grip = o[0:3]
        if self.has_object:
            block, oh = o[3:6], self.object_half
            self._rect(img, (block[u] - oh[u], block[v] - oh[v]), (block[u] + oh[u], block[v] + oh[v]), centre, _OBJECT)
            fingers = o[9:11]
        else:
            fingers = o[3:5]
        p = _PALM
        self._rect(img, (grip[u] - p[u], grip[v] - p[v] + (0.05 if v == 2 else 0.0)), (grip[u] + p[u], grip[v] + p[v] + (0.05 if v == 2 else 0.0)), centre, _GRIPPER)
        # The fingers slide along world y, each its observed opening away from the grip site.
        for side, width in ((1.0, fingers[0]), (-1.0, fingers[1])):
            f = grip.copy()
            f[1] += side * (float(width) + 0.005)
            self._rect(img, (f[u] - 0.006, f[v] - 0.02 if v == 2 else f[v] - 0.006), (f[u] + 0.006, f[v] + 0.02 if v == 2 else f[v] + 0.006), centre, _FINGER)
        goal = np.asarray(obs["desired_goal"], dtype=np.float64)
        self._disc(img, (goal[u], goal[v]), 0.012, centre, _GOAL)
        self._disc(img, (goal[u], goal[v]), 0.05, centre, _GOAL, ring=True)
        return img

    def draw(self, obs: dict) -> np.ndarray:
        """The picture of the state ``obs`` (an observation dict): ``uint8`` ``[240, 480, 3]``."""
        top = self._panel(obs, (1, 0))
        side = self._panel(obs, (0, 2))
        return np.concatenate([top, side], axis=1)
