"""Headless rendering of an arm with Pillow: no display, no OpenGL, about a millisecond a frame.

Planar arms are drawn in their plane; spatial arms in an orthographic view from
``azimuth`` / ``elevation`` with the floor grid. The skeleton (:mod:`mr_gym.envs.skeleton`) joins the joint
axes (each drawn at the point nearest the previous one) and the end-effector; obstacles are drawn as discs.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

from mr_gym.symbolic.robots import Robot

from .skeleton import home_points, skeleton

__all__ = ["Renderer"]


class Renderer:
    """Draws frames of one arm as ``uint8`` arrays of shape ``(size, size, 3)``."""

    def __init__(self, robot: Robot, size: int = 400, azimuth: float = 40.0, elevation: float = 25.0):
        self.robot = robot
        self.size = int(size)
        self.home = home_points(robot)
        reach = float(np.linalg.norm(np.diff(np.vstack([np.zeros(3), self.home]), axis=0), axis=1).sum())
        self.scale = 0.45 * self.size / max(reach, 1e-6)
        az, el = math.radians(azimuth), math.radians(elevation)
        if robot.planar:
            self.right, self.up = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
        else:
            self.right = np.array([-math.sin(az), math.cos(az), 0.0])
            self.up = np.array([-math.sin(el) * math.cos(az), -math.sin(el) * math.sin(az), math.cos(el)])
        self.center = np.array([0.0, 0.0, 0.0 if robot.planar else 0.35 * reach])
        self._fig = None

    def _px(self, p):
        p = np.asarray(p, float) - self.center
        return (self.size / 2 + self.scale * (p @ self.right), self.size / 2 - self.scale * (p @ self.up))

    def draw(self, q, extras=None) -> np.ndarray:
        extras = extras or {}
        img = Image.new("RGB", (self.size, self.size), (250, 250, 247))
        d = ImageDraw.Draw(img)
        if not self.robot.planar:  # the floor
            g = np.linspace(-1.0, 1.0, 9)
            for x in g:
                d.line([self._px([x, -1, 0]), self._px([x, 1, 0])], fill=(225, 225, 220), width=1)
                d.line([self._px([-1, x, 0]), self._px([1, x, 0])], fill=(225, 225, 220), width=1)
        else:
            c = self._px([0, 0, 0])
            d.line([(0, c[1]), (self.size, c[1])], fill=(230, 230, 225))
            d.line([(c[0], 0), (c[0], self.size)], fill=(230, 230, 225))
        for c in extras.get("spheres", ()):  # obstacles (centre, radius), behind the arm: an orthographic view
            x, y = self._px(c[:3])
            r = float(c[3]) * self.scale
            d.ellipse([x - r, y - r, x + r, y + r], fill=(240, 200, 160), outline=(200, 120, 60), width=2)
        if "reference" in extras:  # a ghost of the reference configuration
            self._arm(d, skeleton(self.robot, extras["reference"], self.home), (200, 200, 210), (200, 200, 210), 5)
        pts = skeleton(self.robot, q, self.home)
        self._arm(d, pts, (40, 90, 160), (25, 40, 70), 7, extras.get("passive"))
        e = self._px(pts[-1])
        d.ellipse([e[0] - 5, e[1] - 5, e[0] + 5, e[1] + 5], fill=(40, 170, 80))
        if "target" in extras:
            t = self._px(extras["target"])
            d.ellipse([t[0] - 7, t[1] - 7, t[0] + 7, t[1] + 7], outline=(210, 50, 40), width=3)
        for key, width in (("target_frame", 4), ("tip_frame", 2)):  # a frame's axes: x red, y green, z blue
            if key in extras:
                self._axes(d, np.asarray(extras[key], float), width)
        return np.asarray(img, dtype=np.uint8)

    #: the drawn axes' length, pixels
    AXIS_PIXELS = 28

    def _axes(self, d, T, width):
        """The axes of the frame ``T`` (4, 4) drawn from its origin, :data:`AXIS_PIXELS` long each."""
        o = T[:3, 3]
        length = self.AXIS_PIXELS / self.scale
        for k, colour in enumerate(((220, 40, 40), (40, 170, 60), (40, 80, 220))):
            d.line([self._px(o), self._px(o + length * T[:3, k])], fill=colour, width=width)

    def _arm(self, d, pts, link, joint, width, passive=None):
        """The links through ``pts`` and a disc at each joint (a ring, wider, at a ``passive`` one: no motor)."""
        px = [self._px(p) for p in pts]
        d.line(px, fill=link, width=width, joint="curve")
        for j, (x, y) in enumerate(px[:-1]):
            r = width * 0.8
            if passive is not None and 1 <= j <= len(passive) and passive[j - 1]:  # px[0] is the base
                r = width * 1.3
                d.ellipse([x - r, y - r, x + r, y + r], fill=(250, 250, 247), outline=joint, width=3)
            else:
                d.ellipse([x - r, y - r, x + r, y + r], fill=joint)

    def show(self, frame, fps=50):
        """``render_mode="human"``: a matplotlib window, updated in place."""
        try:
            import matplotlib.pyplot as plt
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise RuntimeError("render_mode='human' needs matplotlib (pip install 'mr-gym[notebooks]')") from exc
        if self._fig is None:
            plt.ion()
            self._fig, ax = plt.subplots(figsize=(5, 5))
            ax.axis("off")
            self._im = ax.imshow(frame)
        else:
            self._im.set_data(frame)
        self._fig.canvas.draw_idle()
        plt.pause(1.0 / fps)

    def close(self):
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None
