"""Lap pictures and the trace's record of who steered: without an assistant, the driver steers every tick."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

from lad.agents.help_policy import HelpPolicy  # noqa: E402
from lad.control.arbitration import ArbitrationConfig, Steering  # noqa: E402
from lad.evaluate.lap_plots import STEERING_COLOURS, draw_lap, save_lap_png  # noqa: E402
from lad.sim.spec_yaml import get_spec  # noqa: E402
from lad.triad.loop import Seat, Triad, TriadConfig  # noqa: E402
from lad.world.catalogue import get_course  # noqa: E402

SHORT_TRACK = (4, 8, 9)
ALWAYS = HelpPolicy(kind="always")


@pytest.fixture(scope="module")
def course():
    return get_course("test")


def _lap(course, mode: str = "ask_for_help"):
    """One lap of two disabled drivers who hold the help button: wheelchair 0 without an assistant, 1 with one."""
    seats = [Seat(driver="driver-3", assistant="none", help_policy=ALWAYS),
             Seat(driver="driver-3", assistant="simulated", help_policy=ALWAYS)]
    config = TriadConfig(arbitration=ArbitrationConfig(mode=mode, blend_alpha=1.0), max_lap_time=30.0)
    return Triad(course, get_spec("arta"), seats, config).run_lap(SHORT_TRACK, seed=3)


@pytest.fixture(scope="module")
def trace(course):
    return _lap(course)


def test_without_an_assistant_the_driver_steers_though_help_is_on(trace):
    lap = trace.lap_ticks(0)
    assert trace.help[lap, 0].all()  # the button is held: the record of the driver's request stays
    assert (trace.steering[lap, 0] == Steering.DRIVER).all()
    np.testing.assert_array_equal(trace.arbitrated[lap, 0], trace.executed[lap, 0])
    assisted = trace.lap_ticks(1)
    assert (trace.steering[assisted, 1] == Steering.ASSISTANT).all()


@pytest.mark.parametrize("mode", ["takeover", "blend"])
def test_no_assistant_means_the_driver_steers_in_every_arbitration_mode(course, mode):
    trace = _lap(course, mode)
    assert (trace.steering[trace.lap_ticks(0), 0] == Steering.DRIVER).all()
    assert (trace.steering[trace.lap_ticks(1), 1] == Steering.ASSISTANT).all()


def _legend(ax) -> list[str]:
    return [text.get_text() for text in ax.get_legend().get_texts()]


def _path_colours(ax) -> set[tuple[float, ...]]:
    lines = [c for c in ax.collections if isinstance(c, LineCollection) and c.get_zorder() == 4]
    return {tuple(np.round(rgba, 3)) for line in lines for rgba in line.get_colors()}


def test_the_picture_of_a_lap_without_assistant_says_the_driver_steers(course, trace):
    fig, ax = plt.subplots()
    try:
        draw_lap(course, trace, 0, ax)
        assert "driver steers" in _legend(ax) and "assistant steers" not in _legend(ax)
        assert "assistant none" in ax.get_title()
        assert _path_colours(ax) == {tuple(np.round(to_rgba(STEERING_COLOURS[Steering.DRIVER]), 3))}
        ax.clear()
        draw_lap(course, trace, 1, ax)
        assert "assistant steers" in _legend(ax)
    finally:
        plt.close(fig)


def test_save_lap_png_writes_a_picture(course, trace, tmp_path):
    path = save_lap_png(course, trace, tmp_path / "lap.png", 0, dpi=40)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_large_map_is_drawn_in_blocks_that_keep_its_thin_walls(tmp_path):
    import tracemalloc

    from lad.evaluate.plots import draw_course
    from lad.world.course_yaml import course_from_map

    # A 2,000 x 2,000 map (100 x 100 m at 0.05 m): a walled room with a pillar, unknown outside.
    pixels = np.full((2000, 2000), 205, dtype=np.uint8)
    pixels[100:1900, 100:1900] = 0
    pixels[110:1890, 110:1890] = 254
    pixels[900:1000, 900:1100] = 0
    pixels[500, 300:1700] = 0  # a wall one cell thin (image row 500: map row 1499)
    (tmp_path / "big.pgm").write_bytes(b"P5\n2000 2000\n255\n" + pixels.tobytes())
    (tmp_path / "big.yaml").write_text("image: big.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                                       "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    course = course_from_map(tmp_path / "big.yaml")
    tracemalloc.start()
    try:
        fig, ax = plt.subplots(figsize=(10, 10))
        draw_course(course, ax, tracks=False, goals=False)
        fig.savefig(tmp_path / "big.png", dpi=130)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    plt.close(fig)
    # Blocks of 2 x 2 cells drawn: about 110 MB. Given every cell, matplotlib makes a float RGBA copy of the
    # map and resamples it, 225-290 MB here.
    assert peak < 150e6, f"{peak / 1e6:.0f} MB"
    drawn = np.asarray(ax.get_images()[0].get_array())  # (H, W) codes, rows bottom-up
    assert drawn.shape == (1000, 1000)
    assert (drawn[1499 // 2, 150:850] == 1).all()  # the thin wall, in every block it runs through
    assert drawn[0, 0] == 2 and drawn[300, 300] == 0 and drawn[520, 500] == 1  # unknown outside, free, pillar
