"""`lad serve --foxglove` gives the live view every tick of the drive (``Teleop.live``)."""

from __future__ import annotations

from lad.apps.web.runtime import Roles, Teleop


def test_the_teleop_hands_every_tick_to_its_live_view():
    teleop = Teleop.build(course="test", roles=Roles(driver="optimal", assistant="simulated"))
    seen = []
    teleop.live = seen.append
    ticks = [teleop.tick(now=0.1 * k) for k in range(3)]
    assert [t.index for t in seen] == [t.index for t in ticks]
    teleop.close()
