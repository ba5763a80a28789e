"""Top-down RGB frames of wheelchairs on a course, drawn with numpy and PIL (the Gymnasium envs' ``rgb_array``).

A frame shows the course (floor white, obstacles dark, unknown grey, walls outlined), every goal of the course
as a small grey disc, and for the wheelchair drawn: its plan (green line), its merged scan as points (red), its
goal (a green ring of the arrival radius with the goal's heading) and its footprint (blue, outlined in red while
in contact) with a heading line; a caption above the map. The map's +y points up. Frames are deterministic:
the same inputs give the same pixels.

Example:
    >>> from lad.world.catalogue import get_course
    >>> from lad.sim.spec_yaml import get_spec
    >>> renderer = CourseRenderer(get_course("test"), get_spec("arta").footprint)
    >>> frame = renderer.frame([2.0, 2.0, 0.0])
    >>> frame.shape, frame.dtype
    ((672, 640, 3), dtype('uint8'))
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from lad.core.errors import ConfigError, InputError
from lad.world.course import Course

FLOOR = (255, 255, 255)
OBSTACLE = (58, 58, 58)
UNKNOWN = (200, 200, 200)
WALL = (0, 0, 0)
COURSE_GOAL = (185, 185, 185)
PLAN = (44, 160, 44)
SCAN = (214, 39, 40)
GOAL = (0, 128, 0)
CHAIR = (31, 119, 180)
CHAIR_OUTLINE = (12, 50, 90)
CONTACT = (214, 39, 40)
TEXT = (20, 20, 20)
HEADER = (240, 240, 240)

_BLOCK = 16  # [px] frame sides are multiples of this (video encoders work in 16-pixel macroblocks)


class CourseRenderer:
    """Draws frames of one course; the course's picture is drawn once, each frame starts from a copy of it.

    Args:
        course: the course (its occupancy grid, outlines and goals).
        footprint: ``(M, 2)`` [m] the wheelchair's outline in base_link (e.g. ``spec.footprint``).
        max_size: [px] the frame's longer side (rounded up to a multiple of 16).
        margin: [m] space around the map.

    Frames are ``(H, W, 3)`` uint8: a strip of ``header`` rows for a caption, then the map, its largest y at
    the top.
    """

    def __init__(self, course: Course, footprint, *, max_size: int = 640, margin: float = 0.25):
        if isinstance(max_size, bool) or int(max_size) != max_size or max_size < 2 * _BLOCK:
            raise ConfigError("CourseRenderer", "max_size", max_size, f"an integer number of pixels >= {2 * _BLOCK}")
        if not (math.isfinite(margin) and margin >= 0):
            raise ConfigError("CourseRenderer", "margin", margin, "a non-negative distance [m]")
        footprint = np.asarray(footprint, dtype=np.float64)
        if footprint.ndim != 2 or footprint.shape[1] != 2 or len(footprint) < 3:
            raise InputError("CourseRenderer", "footprint", footprint.shape, "an (M, 2) polygon with M >= 3 [m]")
        self.course, self.footprint = course, footprint
        grid = course.grid
        h, w = grid.shape
        corners = grid.grid_to_map(np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]))  # (4, 2) [m]
        extent = corners.max(axis=0) - corners.min(axis=0) + 2 * margin  # (2,) [m]
        self.pixels_per_metre = int(max_size) / float(extent.max())  # [px / m]
        width, height = (-(-math.ceil(side * self.pixels_per_metre) // _BLOCK) * _BLOCK for side in extent)
        font_size = max(10, max(width, height) // 45)  # [px]
        self.header = -(-round(1.6 * font_size) // _BLOCK) * _BLOCK  # [px] the caption's strip above the map
        self.shape = (height + self.header, width)  # (H, W) [px]
        # The map point at the map area's lower left corner, the map centred in it.
        padding = (np.array([width, height]) / self.pixels_per_metre - extent) / 2  # (2,) [m]
        self.lower = corners.min(axis=0) - margin - padding  # (2,) [m]
        self._font = ImageFont.load_default(size=font_size)
        self._background = self._draw_course()

    # -- frames of reference -----------------------------------------------------------------------------
    def to_pixels(self, points_map) -> np.ndarray:
        """Map-frame points ``(N, 2)`` [m] to pixel coordinates ``(N, 2)`` ``(column, row)`` [px], as PIL reads
        them: pixel ``(i, j)``'s centre is at ``(i, j)``."""
        p = np.asarray(points_map, dtype=np.float64).reshape(-1, 2)
        column = (p[:, 0] - self.lower[0]) * self.pixels_per_metre - 0.5
        row = self.shape[0] - (p[:, 1] - self.lower[1]) * self.pixels_per_metre - 0.5
        return np.stack([column, row], axis=1)

    def _polyline(self, points_map) -> list[tuple[float, float]]:
        return [tuple(p) for p in self.to_pixels(points_map).tolist()]

    def _draw_course(self) -> Image.Image:
        """The course's picture: cells as the grid says, outlines as drawn lines, the course's goals as discs."""
        grid, (height, width) = self.course.grid, self.shape
        columns, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
        centres = np.stack([self.lower[0] + columns.ravel() / self.pixels_per_metre,
                            self.lower[1] + (height - rows.ravel()) / self.pixels_per_metre], axis=1)  # (H*W, 2)
        in_header = rows.ravel() < self.header
        cell_rows, cell_cols, inside = grid.cell_of(centres)
        occupancy = np.full(len(centres), -1, dtype=np.int16)  # off the grid is unknown
        occupancy[inside] = grid.occupancy[cell_rows[inside], cell_cols[inside]]
        pixels = np.empty((len(centres), 3), dtype=np.uint8)
        pixels[occupancy == 0] = FLOOR
        pixels[occupancy > 0] = OBSTACLE
        pixels[occupancy < 0] = UNKNOWN
        pixels[in_header] = HEADER
        image = Image.fromarray(pixels.reshape(height, width, 3), "RGB")
        draw = ImageDraw.Draw(image)
        for segment in self.course.segments:
            draw.line(self._polyline(segment.reshape(2, 2)), fill=WALL, width=1)
        radius = max(2.0, 0.12 * self.pixels_per_metre)  # [px]
        for goal in self.course.goals.values():
            (x, y), = self.to_pixels([goal.x, goal.y])
            draw.ellipse((x - radius, y - radius, x + radius, y + radius), fill=COURSE_GOAL)
        return image

    # -- a frame ------------------------------------------------------------------------------------------
    def frame(self, pose, *, scan=None, goal=None, goal_radius: float = 0.3, plan=None, contact: bool = False,
              caption: str = "") -> np.ndarray:
        """One frame ``(H, W, 3)`` uint8 of a wheelchair at ``pose``.

        Args:
            pose: ``(3,)`` [m, m, rad] base_link in the map frame.
            scan: ``(C,)`` [m] the merged scan (channel ``k`` at ``k * 2 pi / C`` rad in base_link); readings
                that are not finite are not drawn.
            goal: ``(3,)`` [m, m, rad] the goal pose in the map frame.
            goal_radius: [m] the arrival radius drawn around the goal.
            plan: ``(K, 2)`` [m] a planned path in the map frame.
            contact: outline the footprint in red (stopped at an obstacle).
            caption: a line of text in the strip above the map.
        """
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        image = self._background.copy()
        draw = ImageDraw.Draw(image)
        scale = self.pixels_per_metre
        line = max(1, round(0.05 * scale))  # [px]
        if plan is not None and len(plan) > 1:
            draw.line(self._polyline(plan), fill=PLAN, width=line, joint="curve")
        if goal is not None:
            goal = np.asarray(goal, dtype=np.float64).reshape(3)
            (x, y), = self.to_pixels(goal[:2])
            r = goal_radius * scale
            draw.ellipse((x - r, y - r, x + r, y + r), outline=GOAL, width=line)
            tip = goal[:2] + 1.5 * goal_radius * np.array([math.cos(goal[2]), math.sin(goal[2])])
            draw.line(self._polyline([goal[:2], tip]), fill=GOAL, width=line)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        outline = self.footprint @ np.array([[c, s], [-s, c]]) + pose[:2]  # (M, 2) map frame
        draw.polygon(self._polyline(outline), fill=CHAIR, outline=CONTACT if contact else CHAIR_OUTLINE,
                     width=max(1, line // 2) if not contact else 2 * line)
        front = max(0.3, float(self.footprint[:, 0].max()) + 0.15)  # [m] ahead of base_link
        draw.line(self._polyline([pose[:2], pose[:2] + front * np.array([c, s])]), fill=CHAIR_OUTLINE, width=line)
        if caption:
            draw.text((6, self.header / 2), caption, fill=TEXT, font=self._font, anchor="lm")
        pixels = np.array(image)  # (H, W, 3), writable
        if scan is not None:  # stamped into the array: 720 small squares cost PIL ~5 ms a frame
            self._stamp_scan(pixels, pose, np.asarray(scan, dtype=np.float64).reshape(-1))
        return pixels

    def _stamp_scan(self, pixels: np.ndarray, pose: np.ndarray, scan: np.ndarray) -> None:
        """Paint each finite reading of ``scan (C,)`` as a small square into ``pixels (H, W, 3)`` in place."""
        angles = pose[2] + np.arange(len(scan)) * (2.0 * np.pi / len(scan))  # (C,) [rad] map frame
        hit = np.isfinite(scan)
        points = pose[:2] + scan[hit, None] * np.stack([np.cos(angles[hit]), np.sin(angles[hit])], axis=1)
        centres = np.rint(self.to_pixels(points)).astype(np.int64)  # (P, 2) (column, row)
        half = max(1, round(0.03 * self.pixels_per_metre))  # [px] half the side of a point's square
        offsets = np.arange(-half, half + 1)
        columns = (centres[:, 0, None, None] + offsets[None, None, :]).repeat(len(offsets), axis=1)  # (P, k, k)
        rows = (centres[:, 1, None, None] + offsets[None, :, None]).repeat(len(offsets), axis=2)
        height, width = self.shape
        inside = (columns >= 0) & (columns < width) & (rows >= 0) & (rows < height)
        pixels[rows[inside], columns[inside]] = SCAN
