"""lad.triad.warmup: its parts compile the kernels a lap uses, with a lap's argument types."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from lad.core.errors import InputError
from lad.triad.warmup import PARTS, warm

# In a fresh process: every part, then the heavy kernels' compiled signatures, then a short lap of another
# course and driver. A part that called a kernel with other types than a lap does would leave the lap to compile
# a new signature, which is the work the warm-up is there to share.
_SCRIPT = textwrap.dedent("""
    import json
    from lad.triad.warmup import warm
    from lad.control import rollout, safety_kernels, planner, path_conflicts
    from lad.sim import lidar, simulator
    from lad.agents import optimal_driver
    kernels = {"dwa_batch": rollout.dwa_batch, "rig_serial": lidar._rig_serial,
               "filter_rows": safety_kernels._filter_rows, "step_serial": simulator._step_serial,
               "bookkeeping": optimal_driver._bookkeeping, "finish_plan": planner._finish_plan,
               "poses_and_chords": path_conflicts._poses_and_chords}
    warm(0, 1)
    before = {name: len(k.signatures) for name, k in kernels.items()}
    from lad.agents.help_policy import HelpPolicy
    from lad.sim.spec import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course
    course = get_course("validation")
    seats = [Seat(driver="driver-1", assistant="simulated", help_policy=HelpPolicy(kind="always"))]
    Triad(course, get_spec("arta"), seats, TriadConfig(max_lap_time=5.0)).run_lap(course.tracks[1], seed=1)
    after = {name: len(k.signatures) for name, k in kernels.items()}
    print(json.dumps({"before": before, "after": after}))
""")


def test_after_every_part_a_lap_compiles_none_of_the_heavy_kernels_again():
    import json

    out = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, timeout=900, check=True)
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    assert all(n >= 1 for n in counts["before"].values()), counts  # the parts did call every one of them
    assert counts["after"] == counts["before"]


def test_the_parts_split_the_loop_and_a_bad_part_is_refused():
    shares = [PARTS[part::2] for part in range(2)]
    assert sorted(f.__name__ for share in shares for f in share) == sorted(f.__name__ for f in PARTS)
    assert all(shares)
    with pytest.raises(InputError, match="part"):
        warm(2, 2)
    with pytest.raises(InputError, match="part"):
        warm(0, 0)
