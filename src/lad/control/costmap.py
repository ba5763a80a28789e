"""A 2-D costmap with the inflation of ROS ``costmap_2d``, derived from an occupancy grid's distance field.

Cell costs follow ``costmap_2d``'s inflation layer, with ``d`` [m] the distance from a cell's centre to the
nearest non-free cell's centre (:attr:`lad.world.grid.OccupancyGrid.distance_field`):

=========================== ================================================================================
cost                        where
=========================== ================================================================================
254 :data:`LETHAL`          occupied and unknown cells (``d = 0``)
253 :data:`INSCRIBED`       ``0 < d <= inscribed_radius``: the robot's origin there means a collision
``floor(252 e^{-s (d - r)})`` ``inscribed_radius < d <= inflation_radius``, ``s = cost_scaling_factor``
0 :data:`FREE_COST`         beyond ``inflation_radius``
=========================== ================================================================================

The inscribed radius is, as in ROS, the distance from the footprint's origin (base_link) to its nearest
edge; the planner treats cells at or above :data:`INSCRIBED` as untraversable.

Example:
    >>> from lad.world.catalogue import get_course
    >>> costmap = build_costmap(get_course("test").grid, [[-0.3, -0.34], [0.8, -0.34], [0.8, 0.34], [-0.3, 0.34]])
    >>> costmap.inscribed_radius
    0.3
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lad.core.errors import ConfigError
from lad.core.geometry import circumscribed_radius, inscribed_radius, points_in_polygon, polygon_area
from lad.world.grid import OccupancyGrid

LETHAL = 254  # an obstacle (occupied or unknown cell)
INSCRIBED = 253  # the robot's origin here puts its footprint into an obstacle
MAX_NON_LETHAL = 252  # the highest cost of a traversable cell
FREE_COST = 0

DEFAULT_INFLATION_MARGIN = 0.25  # [m] default inflation radius beyond the footprint's circumscribed radius
_SLACK = 1e-9  # [m] tolerance of the distance comparisons


@dataclass(frozen=True, kw_only=True)
class CostmapConfig:
    """How obstacles are inflated.

    Attributes:
        inscribed_radius: [m] cells closer than this to an obstacle are untraversable; ``None`` takes the
            footprint's inscribed radius (origin to nearest edge).
        inflation_radius: [m] cost decays to 0 at this distance; ``None`` takes the footprint's circumscribed
            radius plus :data:`DEFAULT_INFLATION_MARGIN`.
        cost_scaling_factor: [1/m] exponential decay rate of the cost beyond the inscribed radius. Smaller
            values keep the cost high further out, which centres paths in corridors.
    """

    inscribed_radius: float | None = None  # [m]
    inflation_radius: float | None = None  # [m]
    cost_scaling_factor: float = 3.0  # [1/m]

    def __post_init__(self) -> None:
        for name in ("inscribed_radius", "inflation_radius"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise ConfigError("CostmapConfig", name, value, "a distance >= 0 in metres, or None for the "
                                  "footprint's default")
        if not (math.isfinite(self.cost_scaling_factor) and self.cost_scaling_factor > 0.0):
            raise ConfigError("CostmapConfig", "cost_scaling_factor", self.cost_scaling_factor,
                              "a positive decay rate in 1/m (ROS' default is 10)")
        if (self.inscribed_radius is not None and self.inflation_radius is not None
                and self.inflation_radius < self.inscribed_radius):
            raise ConfigError("CostmapConfig", "inflation_radius", self.inflation_radius,
                              f"a radius >= inscribed_radius = {self.inscribed_radius} m")


@dataclass(frozen=True, eq=False)
class Costmap:
    """Cell costs over an occupancy grid (read-only).

    Attributes:
        costs: ``(H, W)`` uint8, same cells as ``grid`` (row 0 at the bottom).
        grid: the occupancy grid the costs were derived from.
        config: the configuration as given.
        inscribed_radius: [m] the resolved inscribed radius.
        inflation_radius: [m] the resolved inflation radius.
    """

    costs: np.ndarray  # (H, W) uint8
    grid: OccupancyGrid
    config: CostmapConfig = field(default_factory=CostmapConfig)
    inscribed_radius: float = 0.0  # [m]
    inflation_radius: float = 0.0  # [m]

    def __post_init__(self) -> None:
        costs = np.asarray(self.costs)
        if costs.shape != self.grid.shape or costs.dtype != np.uint8:
            raise ConfigError("Costmap", "costs", (costs.shape, str(costs.dtype)),
                              f"a uint8 array of the grid's shape {self.grid.shape}")
        costs = costs.copy()
        costs.setflags(write=False)
        object.__setattr__(self, "costs", costs)

    @property
    def traversable(self) -> np.ndarray:
        """Boolean ``(H, W)``: cells the robot's origin may occupy (cost below :data:`INSCRIBED`)."""
        return self.costs < INSCRIBED

    def cost_at(self, points_map: np.ndarray) -> np.ndarray:
        """Cost of the cell under each map-frame point ``(N, 2)``, ``(N,)`` uint8; off-grid points are lethal."""
        rows, cols, inside = self.grid.cell_of(points_map)
        return np.where(inside, self.costs[rows, cols], LETHAL).astype(np.uint8)


def inflation_costs(distance: np.ndarray, inscribed_radius: float, inflation_radius: float,
                    cost_scaling_factor: float) -> np.ndarray:
    """``costmap_2d`` inflation of a distance field ``(H, W)`` [m] (0 on obstacles) to uint8 costs ``(H, W)``."""
    distance = np.asarray(distance, dtype=np.float64)
    # The field is a whole number of cells times the resolution: compare with a little slack so that a cell
    # exactly at the inscribed radius counts as inscribed, as costmap_2d's integer cell distances do.
    inscribed, inflation = inscribed_radius + _SLACK, inflation_radius + _SLACK
    decay = MAX_NON_LETHAL * np.exp(-cost_scaling_factor * np.maximum(distance - inscribed_radius, 0.0))
    costs = np.where(distance <= inflation, np.floor(decay), FREE_COST)
    costs = np.where(distance <= inscribed, INSCRIBED, costs)
    return np.where(distance <= 0.0, LETHAL, costs).astype(np.uint8)


def checked_footprint(footprint, source: str = "footprint") -> np.ndarray:
    """The footprint as a float64 ``(M, 2)`` polygon [m] around base_link's origin, or a ConfigError."""
    try:
        polygon = np.array(footprint, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(source, "footprint", footprint, "an (M, 2) polygon in metres") from None
    if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3 or not np.isfinite(polygon).all():
        raise ConfigError(source, "footprint", polygon.tolist(), "an (M, 2) polygon of M >= 3 finite vertices [m]")
    if abs(polygon_area(polygon)) <= 0.0 or not points_in_polygon(np.zeros((1, 2)), polygon)[0]:
        raise ConfigError(source, "footprint", polygon.tolist(),
                          "a polygon with non-zero area that contains base_link's origin")
    return polygon


def build_costmap(grid: OccupancyGrid, footprint, config: CostmapConfig | None = None) -> Costmap:
    """Inflate ``grid``'s obstacles for a robot with ``footprint`` ``(M, 2)`` [m] in base_link.

    Occupied and unknown cells are lethal, and so is everything beyond the grid (the distance field counts
    the border as an obstacle).

    Raises:
        ConfigError: the footprint is not a polygon around the origin, or the resolved inflation radius is
            smaller than the resolved inscribed radius.
    """
    config = config if config is not None else CostmapConfig()
    polygon = checked_footprint(footprint, "build_costmap")
    inscribed = config.inscribed_radius if config.inscribed_radius is not None else inscribed_radius(polygon)
    inflation = (config.inflation_radius if config.inflation_radius is not None
                 else max(circumscribed_radius(polygon) + DEFAULT_INFLATION_MARGIN, inscribed))
    if inflation < inscribed:
        raise ConfigError("CostmapConfig", "inflation_radius", inflation,
                          f"a radius >= the inscribed radius {inscribed:g} m")
    costs = inflation_costs(grid.distance_field, inscribed, inflation, config.cost_scaling_factor)
    return Costmap(costs, grid, config, float(inscribed), float(inflation))
