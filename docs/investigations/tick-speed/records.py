"""The tick's records made as the tick makes them: the code of PYTHONPATH (main's dataclasses or tick's NamedTuples)."""
import timeit

import numpy as np

from lad.agents.gaze import GazeState
from lad.agents.observation import NOBODY, AssistantObservation, RobotObservation
from lad.agents.optimal_driver import DriverDecision
from lad.sim.simulator import SimObservation, SimState
from lad.triad.stages import Tick
from lad.triad.state import LapProgress, LapState

x = np.zeros(1)
p = np.zeros((1, 3))


def T(f):
    return min(timeit.repeat(f, number=20000, repeat=7)) / 20000 * 1e6
prog = LapProgress((1, 2), False, x, x, x, x, 0, 0, False, 600)
state = LapState(*(object() for _ in range(9)), prog, object())
cases = {
 "RobotObservation": lambda: RobotObservation(0.1, p, x, x, x),
 "AssistantObservation": lambda: AssistantObservation(None, x, x, x, NOBODY),
 "DriverDecision": lambda: DriverDecision(x, x, x, x, x, x),
 "GazeState": lambda: GazeState(x, x, x),
 "SimState": lambda: SimState(0.1, p, x, x),
 "SimObservation": lambda: SimObservation(0.1, x, x, x, p),
 "Tick": lambda: Tick(1, 0.1, {}, (), (), False),
}
if hasattr(LapProgress, "ticked"):
    cases["next progress"] = lambda: prog.ticked()
    cases["next state"] = lambda: LapState(seats=1, sim=1, sensed=2, driver=3, instructor=1, gaze=4, safety=5,
                                           impairments=6, help_held=7, progress=8, streams=1)
else:
    cases["next progress"] = lambda: prog._replace(ticks=prog.ticks + 1)
    cases["next state"] = lambda: state._replace(sim=1, sensed=2, driver=3, gaze=4, safety=5, impairments=6,
                                                 help_held=7, progress=8)
tot = 0
for k, f in cases.items():
    t = T(f)
    tot += t
    print(f"  {k:22s} {t:.3f} us")
print(f"  total {tot:.2f} us")
