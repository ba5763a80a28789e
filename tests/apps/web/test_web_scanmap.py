"""The assistant's map, built from scans only, agrees with the course's map where the scans have looked."""

import numpy as np

from lad.apps.web.scanmap import FREE, OCCUPIED, UNKNOWN, ScanMap, grey_png, occupancy_grey
from lad.sim.simulator import Simulator
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course


def test_a_map_from_scans_agrees_with_the_course():
    course, spec = get_course("test"), get_spec("arta")
    sim = Simulator(course.segments, spec)
    scan_map = ScanMap.for_course(course, free_range=4.0)
    for goal in (3, 8, 12):
        obs = sim.reset(course.goals[goal].as_array()[None], seed=0)
        assert scan_map.add(obs.poses[0], obs.scan[0]) > 0
    grey = scan_map.grey()
    truth = course.grid.occupancy >= 50  # (H, W), row 0 at the bottom, as the scan map
    # Slightly dilated truth: a reading lands on the wall's surface, which may fall in the neighbouring cell.
    near_wall = truth.copy()
    for axis in (0, 1):
        for shift in (-1, 1):
            near_wall |= np.roll(truth, shift, axis=axis)
    occupied, free = scan_map.logodds > 0, scan_map.logodds < 0  # more likely occupied / free than not
    assert occupied.sum() > 200 and free.sum() > 2000
    assert (grey[occupied] < grey[free].min()).all()  # the picture shows walls darker than free space
    assert near_wall[occupied].mean() > 0.97  # what the scans call a wall is a wall
    assert (~truth[free]).mean() > 0.99  # and what they call free is free
    assert (grey == UNKNOWN).sum() > 0.2 * grey.size  # the rest has not been seen yet


def test_pictures_are_north_up_pngs():
    occupancy = np.zeros((4, 6), dtype=np.int8)
    occupancy[0, :] = 100  # the bottom row
    grey = occupancy_grey(occupancy)
    assert grey[0, 0] == OCCUPIED and grey[3, 0] == FREE
    png = grey_png(grey)
    from io import BytesIO

    from PIL import Image

    picture = np.asarray(Image.open(BytesIO(png)))
    assert picture.shape == (4, 6) and (picture[-1] == OCCUPIED).all() and (picture[0] == FREE).all()
