"""Maneuvers: short footprint-aware paths in (x, y, yaw), forwards and backwards, for tight spots.

The global planner plans for base_link's origin on an inflated costmap, which knows the footprint only as a
disc. That is right almost everywhere, but a 1.10 m long wheelchair whose axle sits at the back can still get
wedged: entering a doorway at an angle, or turning to a goal's heading next to a wall, where turning on the
spot sweeps the front into it. A person backs up, turns a little, and goes again. :class:`ManeuverPlanner`
finds such a sequence with a Hybrid A* search (Dolgov et al. 2008, as Navigation2's Smac planner does) over
short arcs driven forwards or backwards and turns on the spot, checking the footprint's covering circles
(the DWA's, :func:`lad.control.critics.cover_footprint`) against the grid's distance field along every
motion; :class:`ManeuverTracker` drives the result, segment by segment, at a low speed.

Search, in one numba kernel (:func:`hybrid_astar`):

* nodes are continuous poses; a node is kept only if it is the cheapest seen in its cell of a local window
  (``cell`` metres × ``heading_bins`` headings) around the start;
* successors: arcs of length ``step`` at each of the curvatures ``curvatures``, forwards and backwards, and
  turns on the spot by ``±rotation_step``; reversing costs ``reverse_penalty`` times its length, changing
  direction ``switch_penalty`` [m], turning on the spot ``rotation_cost`` [m/rad], and closeness to obstacles
  ``clearance_cost`` [m per m of clearance below ``clearance_influence``] per metre driven;
* a motion is admissible when the footprint keeps ``margin`` [m] of clearance along it and ``lead`` [m]
  beyond it in its direction (the safety layer's stop distance), or, where it is already closer (wedged),
  gets no closer;
* the target is reached within ``xy_tolerance`` of its position when a turn on the spot to its exact heading
  is admissible (that turn ends the maneuver); the heuristic is the straight-line distance plus the
  turning cost of the remaining heading error, weighted by ``heuristic_weight`` (> 1 trades optimality for
  speed); the search gives up after ``max_expansions``.

Example:
    >>> from lad.world.catalogue import get_course
    >>> course = get_course("test")
    >>> planner = ManeuverPlanner(course.grid, [[-0.3, -0.34], [0.8, -0.34], [0.8, 0.34], [-0.3, 0.34]])
    >>> start = course.goals[1].as_array()
    >>> maneuver = planner.plan(start, start + [0.0, 0.0, math.pi])  # turn round where it stands
    >>> maneuver is not None and bool(np.allclose(maneuver.poses[-1], start + [0.0, 0.0, math.pi]))
    True
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import NamedTuple, get_type_hints

import numba as nb
import numpy as np

from lad.control.critics import cover_footprint, footprint_clearance_at
from lad.control.path_geometry import closest_point_on_path, cumulative_length, point_along_path
from lad.core.errors import ConfigError
from lad.core.kinematics import diff_drive_step_one, wrap_angle

#: Segment kinds of a maneuver: driving forwards, backwards, or turning on the spot.
FORWARD, BACKWARD, ROTATE = 1, -1, 0


@dataclass(frozen=True, kw_only=True)
class ManeuverConfig:
    """The search's motions and costs, and how the tracker drives them."""

    step: float = 0.25  # [m] arc length of one motion
    curvatures: tuple[float, ...] = (0.0, 1.0, -1.0, 2.5, -2.5)  # [1/m] of the arcs
    rotation_step: float = math.pi / 8  # [rad] of one turn on the spot
    cell: float = 0.1  # [m] side of a search cell
    heading_bins: int = 72  # headings per full turn in the search's cells
    window: float = 5.0  # [m] half-size of the square searched around the start
    margin: float = 0.05  # [m] clearance the footprint keeps along every motion
    # The safety layer stops the wheelchair when a reading lies within its stop distance (0.15 m) ahead of
    # the footprint in the direction of travel: every motion is checked this much further on, so that the
    # maneuver is one the safety layer lets it drive.
    lead: float = 0.2  # [m] (turns on the spot: this much of the footprint's swing further)
    check_spacing: float = 0.05  # [m, or rad times the footprint's reach] between checked poses of a motion
    reverse_penalty: float = 1.5  # cost factor of a metre backwards
    switch_penalty: float = 1.0  # [m] cost of changing between forwards and backwards
    # [m/rad] cost of turning on the spot. A radian takes a second at ARTA's top turn rate, as 0.5 m does at
    # the forward `speed`; at 0.3 a goal in an alcove was reached by turning nearly a full circle (5.8 rad).
    rotation_cost: float = 0.4
    clearance_cost: float = 2.0  # [1] extra cost per metre driven per metre of clearance below the influence
    clearance_influence: float = 0.25  # [m]
    heuristic_weight: float = 1.5
    max_expansions: int = 40_000
    xy_tolerance: float = 0.12  # [m] the target's position is reached this close
    # The tracker:
    speed: float = 0.5  # [m/s] forwards
    reverse_speed: float = 0.3  # [m/s] backwards
    angular_speed: float = 1.0  # [rad/s] turning on the spot (ARTA's top speed), and the cap while driving
    # A segment whose poses come closer than margin + this to an obstacle is driven at `tight_speed` (tracking
    # errors grow with speed, and a few centimetres off the plan in a doorway leave the safety layer no room).
    tight_clearance: float = 0.03  # [m]
    tight_speed: float = 0.3  # [m/s]
    braking: float = 0.4  # [m/s²] planned deceleration into a driven segment's end (half of ARTA's)
    angular_braking: float = 0.75  # [rad/s²] planned deceleration into a turn's end (half of ARTA's)
    heading_gain: float = 2.0  # [1/s] turn rate per radian of heading error while driving a segment
    lateral_gain: float = 4.0  # [1/m²] turn rate per (m/s of speed × m of lateral error from the segment)
    segment_tolerance: float = 0.02  # [m] a driven segment is done this close to its end
    heading_tolerance: float = 0.02  # [rad] a turn on the spot is done this close to its heading
    patience: float = 1.0  # [s] a segment without any motion this long aborts the maneuver
    # Closed loop: at rest before a driven segment (more than 0.25 m from the maneuver's end), a wheelchair
    # farther than this from where the segment starts is off the plan (a maneuver started while it was still
    # moving, or the last segment's tracking error); the tracker stops and reports it, for the caller to plan
    # again.
    replan_xy: float = 0.03  # [m]
    replan_yaw: float = 0.04  # [rad]

    def __post_init__(self) -> None:
        for name in ("step", "rotation_step", "cell", "window", "check_spacing", "reverse_penalty",
                     "heuristic_weight", "xy_tolerance", "speed", "reverse_speed", "angular_speed", "tight_speed",
                     "braking", "angular_braking", "heading_gain", "lateral_gain", "segment_tolerance",
                     "heading_tolerance", "patience", "clearance_influence", "replan_xy", "replan_yaw"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError("ManeuverConfig", name, value, "a finite number > 0")
        for name in ("margin", "switch_penalty", "rotation_cost", "clearance_cost", "tight_clearance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError("ManeuverConfig", name, value, "a finite number >= 0")
        if not self.curvatures or not all(math.isfinite(k) for k in self.curvatures):
            raise ConfigError("ManeuverConfig", "curvatures", self.curvatures, "a non-empty tuple of finite 1/m")
        if not (isinstance(self.heading_bins, int) and 8 <= self.heading_bins <= 720):
            raise ConfigError("ManeuverConfig", "heading_bins", self.heading_bins, "an integer in [8, 720]")
        if not (isinstance(self.max_expansions, int) and self.max_expansions >= 1):
            raise ConfigError("ManeuverConfig", "max_expansions", self.max_expansions, "an integer >= 1")
        if self.heuristic_weight < 1.0:
            raise ConfigError("ManeuverConfig", "heuristic_weight", self.heuristic_weight, "a weight >= 1")

    def search_params(self) -> SearchParams:
        """The numbers :func:`hybrid_astar` takes: this config's fields of the same names."""
        return SearchParams(*(kind(getattr(self, name)) for name, kind in _SEARCH_FIELD_TYPES.items()))


class SearchParams(NamedTuple):
    """What :func:`hybrid_astar` reads of a :class:`ManeuverConfig` (the fields of the same names and units)."""

    step: float  # [m]
    rotation_step: float  # [rad]
    cell: float  # [m]
    heading_bins: int
    window: float  # [m]
    margin: float  # [m]
    lead: float  # [m]
    check_spacing: float  # [m]
    reverse_penalty: float
    switch_penalty: float  # [m]
    rotation_cost: float  # [m/rad]
    clearance_cost: float
    clearance_influence: float  # [m]
    heuristic_weight: float
    max_expansions: int
    xy_tolerance: float  # [m]


_SEARCH_FIELD_TYPES = get_type_hints(SearchParams)  # (float or int, by field, in order)


@dataclass(frozen=True)
class Maneuver:
    """A found maneuver: ``poses (N, 3)`` [m, m, rad] in the map frame, ``poses[0]`` the start, and ``kinds
    (N,)`` int8, ``kinds[i]`` how the wheelchair gets from ``poses[i - 1]`` to ``poses[i]`` (FORWARD,
    BACKWARD or ROTATE; ``kinds[0]`` is unused). ``cost`` [m] is the search's cost, ``expansions`` its work,
    ``clearances (N,)`` [m] the footprint's clearance at each pose (where the tracker must drive slowly)."""

    poses: np.ndarray
    kinds: np.ndarray
    cost: float
    expansions: int
    clearances: np.ndarray | None = None  # (N,) [m] the footprint's clearance at each pose (None: unknown)

    @property
    def reversals(self) -> int:
        """How many times the maneuver changes between driving forwards and backwards."""
        driven = self.kinds[1:][self.kinds[1:] != ROTATE]
        return int(np.count_nonzero(driven[1:] != driven[:-1])) if len(driven) > 1 else 0


@nb.njit(cache=True, inline="always")
def _clearance(field, frame, grid_params, circles, x, y, yaw):
    """Footprint clearance [m] at a map-frame pose (``frame``: the grid origin's x, y, cos, sin, yaw)."""
    rx, ry = x - frame[0], y - frame[1]
    gx, gy = frame[2] * rx + frame[3] * ry, -frame[3] * rx + frame[2] * ry
    g_yaw = yaw - frame[4]
    return footprint_clearance_at(field, grid_params[0], grid_params[1], circles, gx, gy, math.cos(g_yaw),
                                  math.sin(g_yaw))


@nb.njit(cache=True)
def _poses_clearance(field, frame, grid_params, circles, poses):
    out = np.empty(poses.shape[0])
    for i in range(poses.shape[0]):
        out[i] = _clearance(field, frame, grid_params, circles, poses[i, 0], poses[i, 1], poses[i, 2])
    return out


@nb.njit(cache=True)
def _arc_end(x, y, yaw, kappa, s):
    """Pose after driving arc length ``s`` [m] (negative: backwards) at curvature ``kappa`` [1/m]."""
    return diff_drive_step_one(x, y, yaw, s, kappa * s, 1.0)


@nb.njit(cache=True)
def _motion_clearance(field, frame, grid_params, circles, x, y, yaw, kappa, s, rotation, n):
    """Smallest footprint clearance over ``n`` poses of a motion: an arc (``s`` [m] at ``kappa``) or, when
    ``rotation`` is non-zero, a turn on the spot by ``rotation`` [rad]."""
    best = np.inf
    for k in range(1, n + 1):
        f = k / n
        if rotation != 0.0:
            px, py, pyaw = x, y, yaw + rotation * f
        else:
            px, py, pyaw = _arc_end(x, y, yaw, kappa, s * f)
        best = min(best, _clearance(field, frame, grid_params, circles, px, py, pyaw))
    return best


@nb.njit(cache=True)
def _cell_key(x, y, yaw, x0, y0, cell, n_xy, bins):
    i = int(math.floor((x - x0) / cell))
    j = int(math.floor((y - y0) / cell))
    if i < 0 or j < 0 or i >= n_xy or j >= n_xy:
        return -1
    h = int(round((yaw % (2.0 * math.pi)) / (2.0 * math.pi) * bins)) % bins
    return (j * n_xy + i) * bins + h


@nb.njit(cache=True)
def _motion_bit(kind):
    """The bit of a first motion's kind (FORWARD, BACKWARD, +2 left, -2 right) in a ban mask."""
    return 1 if kind == 1 else (2 if kind == -1 else (4 if kind == 2 else 8))


def ban_mask(kinds) -> int:
    """The bit mask :func:`hybrid_astar` takes for first motions ``kinds`` (an int or several; 0 is none)."""
    mask = 0
    for kind in np.atleast_1d(np.asarray(kinds, dtype=np.int64)):
        if kind != 0:
            mask |= int(_motion_bit(int(kind)))
    return mask


@nb.njit(cache=True)
def hybrid_astar(start, target, field, frame, grid_params, circles, curvatures, params, reach, banned=0):
    """Search a maneuver from ``start (3,)`` to ``target (3,)`` (map frame); see the module docstring.

    ``banned`` is a bit mask (:func:`ban_mask`) of the kinds of first motion excluded: FORWARD, BACKWARD,
    +2 turning left on the spot, -2 right; 0 excludes none.

    Returns ``(poses (N, 3), kinds (N,), cost, expansions)``; ``N = 0`` when none was found.
    """
    step, rot_step, cell = params.step, params.rotation_step, params.cell
    bins, half = params.heading_bins, params.window
    margin, lead, spacing = params.margin, params.lead, params.check_spacing
    reverse, switch, rot_cost = params.reverse_penalty, params.switch_penalty, params.rotation_cost
    clear_cost, influence, h_weight = params.clearance_cost, params.clearance_influence, params.heuristic_weight
    max_exp, xy_tol = params.max_expansions, params.xy_tolerance
    n_xy = int(math.ceil(2.0 * half / cell))
    x0, y0 = start[0] - half, start[1] - half
    n_arc = max(1, int(math.ceil((step + lead) / spacing)))
    rot_lead = lead / reach  # [rad] the swing that moves the footprint's farthest point by `lead`
    n_rot = max(1, int(math.ceil((rot_step + rot_lead) * reach / spacing)))
    n_motions = 2 * len(curvatures) + 2

    cap = max_exp * n_motions + 2
    nx = np.empty(cap)
    ny = np.empty(cap)
    nyaw = np.empty(cap)
    ng = np.empty(cap)
    nclear = np.empty(cap)
    parent = np.empty(cap, dtype=np.int64)
    kind = np.empty(cap, dtype=np.int8)
    best = {}  # cell key -> g of the cheapest node seen there
    nx[0], ny[0], nyaw[0], ng[0], parent[0], kind[0] = start[0], start[1], start[2], 0.0, -1, 0
    nclear[0] = _clearance(field, frame, grid_params, circles, start[0], start[1], start[2])
    count = 1
    heap = [(0.0, 0)]
    expansions = 0
    found = -1
    while len(heap) > 0 and expansions < max_exp:
        _, node = heapq.heappop(heap)
        key = _cell_key(nx[node], ny[node], nyaw[node], x0, y0, cell, n_xy, bins)
        if key in best and best[key] < ng[node] - 1e-12:
            continue  # a cheaper node took this cell after this one was queued
        expansions += 1
        x, y, yaw, g = nx[node], ny[node], nyaw[node], ng[node]
        dx, dy = target[0] - x, target[1] - y
        if dx * dx + dy * dy <= xy_tol * xy_tol:
            turn = wrap_angle(target[2] - yaw)
            sweep = turn + math.copysign(rot_lead, turn)
            n_final = max(1, int(math.ceil(abs(sweep) * reach / spacing)))
            c = _motion_clearance(field, frame, grid_params, circles, x, y, yaw, 0.0, 0.0, sweep, n_final) \
                if abs(turn) > 1e-9 else nclear[node]
            if c >= min(margin, nclear[node]) - 1e-9:
                nx[count], ny[count], nyaw[count] = x, y, yaw + turn
                ng[count], parent[count], kind[count] = g + rot_cost * abs(turn), node, 0
                nclear[count] = nclear[node]
                found = count
                count += 1
                break
        for m in range(n_motions):
            if m < 2 * len(curvatures):
                direction = 1.0 if m % 2 == 0 else -1.0
                kappa = curvatures[m // 2]
                rotation = 0.0
                c = _motion_clearance(field, frame, grid_params, circles, x, y, yaw, kappa,
                                      direction * (step + lead), 0.0, n_arc)
                ex, ey, eyaw = _arc_end(x, y, yaw, kappa, direction * step)
                k = 1 if direction > 0 else -1
                length = step
            else:
                rotation = rot_step if m == n_motions - 2 else -rot_step
                c = _motion_clearance(field, frame, grid_params, circles, x, y, yaw, 0.0, 0.0,
                                      rotation + math.copysign(rot_lead, rotation), n_rot)
                ex, ey, eyaw = x, y, yaw + rotation
                k = 0
                length = 0.0
            if c < min(margin, nclear[node]) - 1e-9:
                continue
            if node == 0 and banned != 0 and banned & _motion_bit(k if k != 0 else (2 if rotation > 0 else -2)):
                continue
            cost = length * (reverse if k < 0 else 1.0) + rot_cost * abs(rotation)
            if k != 0:
                previous = kind[node]
                if node != 0 and previous != 0 and previous != k:
                    cost += switch
                cost += clear_cost * length * max(0.0, influence - c)
            key = _cell_key(ex, ey, eyaw, x0, y0, cell, n_xy, bins)
            if key < 0:
                continue
            g1 = g + cost
            if key in best and best[key] <= g1:
                continue
            best[key] = g1
            nx[count], ny[count], nyaw[count], ng[count] = ex, ey, eyaw, g1
            parent[count], kind[count] = node, k
            nclear[count] = _clearance(field, frame, grid_params, circles, ex, ey, eyaw)
            # A turn on the spot keeps the kind of the motion before it, for the switch penalty's sake.
            if k == 0:
                kind[count] = kind[node]
            hx, hy = target[0] - ex, target[1] - ey
            h = math.sqrt(hx * hx + hy * hy) + rot_cost * abs(wrap_angle(target[2] - eyaw))
            heapq.heappush(heap, (g1 + h_weight * h, count))
            count += 1
    if found < 0:
        return np.empty((0, 3)), np.empty(0, dtype=np.int8), np.inf, expansions
    n = 0
    i = found
    while i >= 0:
        n += 1
        i = parent[i]
    poses = np.empty((n, 3))
    kinds = np.empty(n, dtype=np.int8)
    i = found
    for j in range(n - 1, -1, -1):
        poses[j, 0], poses[j, 1], poses[j, 2] = nx[i], ny[i], nyaw[i]
        p = parent[i]
        if p < 0:
            kinds[j] = 0
        elif abs(nx[i] - nx[p]) + abs(ny[i] - ny[p]) < 1e-12:
            kinds[j] = 0
        else:
            # forwards when the motion's displacement points along the parent's heading
            along = (nx[i] - nx[p]) * math.cos(nyaw[p]) + (ny[i] - ny[p]) * math.sin(nyaw[p])
            kinds[j] = 1 if along > 0 else -1
        i = p
    return poses, kinds, ng[found], expansions


class ManeuverPlanner:
    """Plans maneuvers for one footprint on one grid.

    Args:
        grid: the occupancy grid whose distance field is the obstacle model.
        footprint: ``(M, 2)`` [m] outline in base_link.
        config: motions, costs and tracking; defaults to :class:`ManeuverConfig`'s.
        circle_excess, circle_rows: the footprint's covering circles, as the DWA's
            (:func:`lad.control.critics.cover_footprint`).
    """

    def __init__(self, grid, footprint, config: ManeuverConfig | None = None, *, circle_excess: float = 0.02,
                 circle_rows: int = 2):
        self.grid = grid
        self.config = config or ManeuverConfig()
        self.circles = cover_footprint(np.asarray(footprint, dtype=np.float64), circle_excess, circle_rows)
        # The farthest any point of the footprint is from base_link: how far it sweeps per radian turned.
        self.reach = float(np.max(np.hypot(self.circles[:, 0], self.circles[:, 1]) + self.circles[:, 2]))
        self._field = np.ascontiguousarray(grid.distance_field, dtype=np.float64)
        origin = grid.origin
        self._frame = np.array([origin.x, origin.y, math.cos(origin.yaw), math.sin(origin.yaw), origin.yaw])
        self._grid_params = np.array([1.0 / grid.resolution, grid.resolution * math.sqrt(0.5)])
        self._curvatures = np.array(self.config.curvatures, dtype=np.float64)
        self._params = self.config.search_params()

    def clearance(self, pose) -> float:
        """[m] the footprint's clearance at a map-frame ``pose (3,)`` (negative when touching)."""
        x, y, yaw = (float(v) for v in np.ravel(pose)[:3])
        return float(_clearance(self._field, self._frame, self._grid_params, self.circles, x, y, yaw))

    def clearances(self, poses) -> np.ndarray:
        """``(N,)`` [m] the footprint's clearance at each of the map-frame ``poses (N, 3)``."""
        poses = np.ascontiguousarray(np.asarray(poses, dtype=np.float64).reshape(-1, 3))
        return _poses_clearance(self._field, self._frame, self._grid_params, self.circles, poses)

    def plan(self, start, target, *, banned=0) -> Maneuver | None:
        """The cheapest maneuver found from ``start (3,)`` to ``target (3,)``, or None within the search's
        budget (or when the target is outside the window around the start). ``banned``: a first motion not to
        use, or several (see :func:`first_motion`; 0: any), e.g. those the safety layer has refused here."""
        start = np.asarray(start, dtype=np.float64).reshape(3)
        target = np.asarray(target, dtype=np.float64).reshape(3)
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(target))):
            raise ConfigError("ManeuverPlanner.plan", "start/target", (start.tolist(), target.tolist()),
                              "finite poses [x, y, yaw]")
        poses, kinds, cost, expansions = hybrid_astar(start, target, self._field, self._frame, self._grid_params,
                                                      self.circles, self._curvatures, self._params, self.reach,
                                                      ban_mask(banned))
        if len(poses) == 0:
            return None
        poses[:, 2] = wrap_angle(poses[:, 2])
        return Maneuver(poses, kinds, float(cost), int(expansions), self.clearances(poses))

    def target_along(self, pose, path, goal, *, ahead: float, goal_within: float) -> np.ndarray | None:
        """Where a maneuver from ``pose`` should end: the ``goal (3,)`` itself when the plan ``path (K, 2)``
        reaches it within ``goal_within`` [m]; otherwise the first pose from ``ahead`` [m] along the path past
        the point closest to the wheelchair, facing along the path, where the footprint keeps the search's
        margin. None when no such pose exists before the path's end."""
        path = np.asarray(path, dtype=np.float64)
        goal = np.asarray(goal, dtype=np.float64).reshape(3)
        lengths = cumulative_length(path)
        _, _, arc = closest_point_on_path(np.asarray(pose, dtype=np.float64)[:2], path)
        if lengths[-1] - arc <= goal_within:
            return goal.copy()
        s = arc + ahead
        while s < lengths[-1]:
            point = point_along_path(path, s)
            after = point_along_path(path, min(s + 0.2, lengths[-1]))
            before = point_along_path(path, max(s - 0.2, 0.0))
            yaw = math.atan2(after[1] - before[1], after[0] - before[0])
            candidate = np.array([point[0], point[1], yaw])
            if self.clearance(candidate) >= self.config.margin:
                return candidate
            s += self.config.cell
        return goal.copy()


class ManeuverTracker:
    """Drives one wheelchair along a :class:`Maneuver`, segment by segment, one command per control period.

    A segment is a run of consecutive motions of one kind: driven (forwards or backwards) along its planned
    poses at ``speed`` or ``reverse_speed`` (the planned turn rate with corrections of the heading and lateral
    errors), slowing near its end; or a turn on the spot to the segment's last heading. The wheelchair starts
    from rest and stops between segments. At rest before a driven segment, when it is more than ``replan_xy``
    / ``replan_yaw`` from where that segment starts, the tracker holds it and sets ``off_plan``: the caller
    plans the rest afresh from there (or calls :meth:`carry_on`). When a segment makes no motion for
    ``patience`` seconds (the safety layer holding it, say), the tracker gives up (``failed``; ``held_kind``
    is the kind of motion refused, as :func:`first_motion` reports it).
    """

    def __init__(self, maneuver: Maneuver, config: ManeuverConfig, period: float):
        self.config = config
        self.period = float(period)
        self.maneuver = maneuver
        self.segments = _segments(maneuver)
        # (per segment) the smallest clearance of its poses [m], inf when the maneuver does not say
        clear = maneuver.clearances
        self._tightness = [np.inf if clear is None else float(np.min(clear[_segment_rows(maneuver, i)]))
                           for i in range(len(self.segments))]
        self.index = 0
        self.failed = False
        self.moved = False  # the wheelchair has moved since the maneuver began
        self.off_plan = False  # at rest before segment `index`, too far from where it starts
        self.held_kind = 0  # when failed: the kind of motion the wheelchair was refused
        self.replans = 0  # how many maneuvers before this one were planned afresh on the way (the caller's count)
        self.refused: tuple[int, ...] = ()  # first motions refused where this maneuver starts (the caller's record)
        self._checked = -1  # the last segment whose start was compared with the pose
        self._still = 0.0
        self._last = maneuver.poses[0].copy()

    @property
    def done(self) -> bool:
        """The last segment is finished (or the tracker gave up: see ``failed``)."""
        return self.failed or self.index >= len(self.segments)

    @property
    def turn_next(self) -> bool:
        """The current segment is a turn on the spot."""
        return self.index < len(self.segments) and self.segments[self.index][0] == ROTATE

    @property
    def target(self) -> np.ndarray:
        """``(3,)`` where the maneuver ends."""
        return self.maneuver.poses[-1]

    def remaining_cost(self) -> float:
        """[m] the search's cost of the segments from the current one on (lengths, reversing, turning and
        direction changes; without the clearance term): what a fresh maneuver from here is compared with."""
        cfg = self.config
        cost, previous = 0.0, 0
        for kind, poses in self.segments[self.index:]:
            if kind == ROTATE:
                cost += cfg.rotation_cost * abs(float(np.sum(np.abs(np.diff(np.unwrap(poses[:, 2]))))))
                continue
            chords = np.hypot(*np.diff(poses[:, :2], axis=0).T)
            half_turns = 0.5 * np.abs(wrap_angle(np.diff(poses[:, 2])))
            # an arc's length from its chord and the heading it turns through
            length = float(np.sum(chords * np.where(half_turns > 1e-9, half_turns / np.maximum(np.sin(half_turns),
                                                                                              1e-12), 1.0)))
            cost += length * (cfg.reverse_penalty if kind == BACKWARD else 1.0)
            if previous != 0 and previous != kind:
                cost += cfg.switch_penalty
            previous = kind
        return cost

    def carry_on(self) -> None:
        """Drive the current segment from where the wheelchair is, although it is off the plan."""
        self.off_plan = False

    def command(self, pose, velocity) -> np.ndarray:
        """``(2,)`` [m/s, rad/s] for this period from ``pose (3,)`` and the measured ``velocity (2,)``."""
        cfg = self.config
        pose = np.asarray(pose, dtype=np.float64)
        moved = math.hypot(pose[0] - self._last[0], pose[1] - self._last[1]) + 0.5 * abs(
            wrap_angle(pose[2] - self._last[2]))
        self._still = 0.0 if moved > 0.01 else self._still + self.period
        if moved > 0.01:
            self._last = pose.copy()
            self.moved = True
        if self._still >= cfg.patience and self.index < len(self.segments):
            self.failed = True
            self.held_kind = _segment_motion(*self.segments[self.index])
        if self.off_plan:
            return np.zeros(2)
        while not self.done:
            kind, poses = self.segments[self.index]
            if self._checked < self.index:  # a segment begins: from rest, where it starts
                if not _stopped(velocity):
                    return np.zeros(2)
                self._checked = self.index
                start = poses[0]
                # A turn on the spot is insensitive to the heading it starts from (it is checked with a lead of
                # swing), not to where: a few centimetres to one side its swing may meet a wall. So close to the
                # end a fresh search finds nothing better.
                if math.hypot(pose[0] - self.target[0], pose[1] - self.target[1]) > 0.25 and (
                        math.hypot(pose[0] - start[0], pose[1] - start[1]) > cfg.replan_xy
                        or (kind != ROTATE and abs(wrap_angle(pose[2] - start[2])) > cfg.replan_yaw)):
                    self.off_plan = True
                    return np.zeros(2)
            twist = self._follow(kind, poses, pose, velocity)
            if twist is not None:
                return twist
            self.index += 1
            self._still = 0.0
        return np.zeros(2)

    def _follow(self, kind: int, poses: np.ndarray, pose: np.ndarray, velocity) -> np.ndarray | None:
        """The command along one segment, or None when it is finished (and the wheelchair has stopped)."""
        cfg = self.config
        stopped = _stopped(velocity)
        if kind == ROTATE:
            error = wrap_angle(poses[-1, 2] - pose[2])
            if abs(error) <= cfg.heading_tolerance:
                return None if stopped else np.zeros(2)
            # As fast as braking at half the wheelchair's angular deceleration allows, to stop on the heading.
            w = math.copysign(min(cfg.angular_speed, max(0.15, math.sqrt(2.0 * cfg.angular_braking * abs(error)))),
                              error)
            return np.array([0.0, w])
        xy = poses[:, :2]
        lengths = cumulative_length(xy)
        i, closest, arc = closest_point_on_path(pose[:2], xy)
        to_go = lengths[-1] - arc
        end_distance = math.hypot(*(xy[-1] - pose[:2]))
        if to_go <= cfg.segment_tolerance or end_distance <= cfg.segment_tolerance:
            return None if stopped else np.zeros(2)
        sign = 1.0 if kind == FORWARD else -1.0
        speed = cfg.speed if kind == FORWARD else cfg.reverse_speed
        speed = min(speed, max(0.05, math.sqrt(2.0 * cfg.braking * to_go)))  # slow down into the segment's end
        if self._tightness[self.index] < cfg.margin + cfg.tight_clearance:
            speed = min(speed, cfg.tight_speed)  # a doorway with centimetres to spare: slowly and precisely
        # Follow the planned poses, heading included (the safety layer's stop zone lies straight ahead, so a
        # heading off the plan in a doorway is what holds the wheelchair): the planned turn rate, plus
        # corrections of the heading error and of the lateral error (left of the plan is positive).
        i = min(i, len(poses) - 2)
        chord = max(lengths[i + 1] - lengths[i], 1e-9)
        t = min(max((arc - lengths[i]) / chord, 0.0), 1.0)
        turn = wrap_angle(poses[i + 1, 2] - poses[i, 2])
        curvature = turn / chord  # [1/m] of the planned motion, per metre driven
        # Slow enough on tight arcs to turn at the planned rate, with a fifth of the top turn rate to spare.
        speed = min(speed, 0.8 * cfg.angular_speed / max(abs(curvature), 1e-9))
        planned_yaw = poses[i, 2] + t * turn
        direction = poses[i, 2] if kind == FORWARD else poses[i, 2] + math.pi
        lateral = -math.sin(direction) * (pose[0] - closest[0]) + math.cos(direction) * (pose[1] - closest[1])
        v = sign * speed
        w = (speed * curvature + cfg.heading_gain * wrap_angle(planned_yaw - pose[2])
             - cfg.lateral_gain * speed * lateral)
        return np.array([v, max(-cfg.angular_speed, min(cfg.angular_speed, w))])


def first_motion(maneuver: Maneuver) -> int:
    """The kind of a maneuver's first motion, as :meth:`ManeuverPlanner.plan` takes it in ``banned``: FORWARD,
    BACKWARD, +2 turning left on the spot, -2 turning right (0 for a maneuver without motions)."""
    if len(maneuver.poses) < 2:
        return 0
    kind = int(maneuver.kinds[1])
    if kind != ROTATE:
        return kind
    return 2 if wrap_angle(maneuver.poses[1, 2] - maneuver.poses[0, 2]) > 0 else -2


def _stopped(velocity) -> bool:
    return abs(float(velocity[0])) < 0.02 and abs(float(velocity[1])) < 0.05


def _segment_motion(kind: int, poses: np.ndarray) -> int:
    """A segment's kind as :func:`first_motion` names it (turns on the spot by their sense)."""
    if kind != ROTATE:
        return kind
    return 2 if wrap_angle(poses[-1, 2] - poses[0, 2]) > 0 else -2


def _segment_rows(maneuver: Maneuver, index: int) -> slice:
    """The rows of ``maneuver.poses`` that segment ``index`` of :func:`_segments` spans."""
    start = 0
    for k, (_, poses) in enumerate(_segments(maneuver)):
        if k == index:
            return slice(start, start + len(poses))
        start += len(poses) - 1
    raise IndexError(index)


def _segments(maneuver: Maneuver) -> list[tuple[int, np.ndarray]]:
    """Runs of one kind: ``(kind, poses (n + 1, 3))``, each starting where the previous one ended."""
    out: list[tuple[int, np.ndarray]] = []
    poses, kinds = maneuver.poses, maneuver.kinds
    start = 0
    for i in range(1, len(poses)):
        if i == len(poses) - 1 or kinds[i + 1] != kinds[i]:
            out.append((int(kinds[i]), poses[start:i + 1]))
            start = i
    return out
