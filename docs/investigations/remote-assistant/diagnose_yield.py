"""`lad assistant diagnose --course test --track 1 --driver driver-1 --laps 5 --max-lap-time 900` with another
resist_threshold (the first argument; inf: the assistant before the yield), printed as JSON:

    PYTHONPATH=src python docs/investigations/remote-assistant/diagnose_yield.py inf
"""
import json
import sys

from lad.agents.remote_assistant import RemoteAssistantConfig, remote_assistant_factory
from lad.evaluate.assistant_diagnosis import diagnose_laps
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course

course, spec = get_course("test"), get_spec("arta")
config = RemoteAssistantConfig(resist_threshold=float(sys.argv[1]))
_, _, diagnosis = diagnose_laps(course, spec, "driver-1", course.tracks[1], laps=5, seed=0, max_lap_time=900.0,
                                make_remote=remote_assistant_factory(course, spec, config))
print(json.dumps({"resist_threshold": sys.argv[1], "finished": diagnosis.finished, "counts": diagnosis.counts,
                  "interventions": [vars(i) for i in diagnosis.interventions]}, indent=1, default=str))
