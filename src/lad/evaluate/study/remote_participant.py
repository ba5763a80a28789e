"""The remote assistant's goal inference as a participant of the study (thesis §3.4's people, simulated).

:class:`RemoteParticipant` plays a drive to :class:`lad.agents.goal_inference.GoalInference` — the belief the
remote assistant steers by in the triad — tick by tick, with the driver steering alone (the study's drives
have no assistant), and takes over when its posterior of one goal reaches the assistant's ``sure`` (where it
steers fully), ``latency`` later. It uses the map and, where the combination shows it, the paired stick; it
has no gaze cue, so under ``gaze`` it answers as under ``map`` and under ``both`` as under ``haptic``. A drive
is one leg: arriving at a goal's pose does not exclude that goal (``arrival_radius`` 0), as it would in the
triad for the next leg.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lad.agents.goal_inference import CandidateFields, GoalInference
from lad.agents.remote_assistant import RemoteAssistantConfig
from lad.evaluate.study.participant import Inference, ParticipantConfig, decide
from lad.evaluate.study.stimuli import Drive


class RemoteParticipant:
    """Answers trials as the remote assistant would (see the module docstring).

    Args:
        course: the study's course.
        goals: the candidate (numbered) goal ids.
        spec: the wheelchair (footprint, stick mapping).
        config: the remote assistant's settings (its inference, ``sure``, ``latency``).
    """

    name = "remote"

    def __init__(self, course, goals, spec, config: RemoteAssistantConfig | None = None):
        self.config = config or RemoteAssistantConfig()
        # A study drive is one leg, ending where the driver arrives: no next leg begins there, so arriving at
        # a goal's pose does not exclude it (in the triad it would, for the leg after it).
        self.inference_config = replace(self.config.inference, arrival_radius=0.0)
        self.fields = CandidateFields(course, goals, spec.footprint)
        self.joystick_to_twist = spec.joystick_to_twist
        self.decision = ParticipantConfig(threshold=self.config.sure, reaction_time=self.config.latency)

    def posterior(self, drive: Drive, cues: frozenset[str]) -> np.ndarray:
        """The belief ``(T, G)`` over the candidate goals at every tick of ``drive``."""
        inference = GoalInference(self.fields, self.inference_config, drive.dt)
        inference.reset(1)
        twists = np.asarray(self.joystick_to_twist(drive.stick), dtype=np.float64) if "haptic" in cues else None
        out = np.empty((len(drive.time), len(self.fields.goal_ids)))
        for t in range(len(drive.time)):
            out[t] = inference.update(drive.pose[t:t + 1], drive.velocity[t:t + 1],
                                      None if twists is None else twists[t:t + 1])[0]
        return out

    def infer(self, drive: Drive, cues: frozenset[str]) -> Inference:
        """Its belief over ``drive`` and when it takes over with which goal."""
        posterior = self.posterior(drive, cues)
        goals = tuple(int(g) for g in self.fields.goal_ids)
        picked, takeover = decide(drive, posterior, goals, self.decision)
        return Inference(goals, drive.time, posterior, picked, takeover)
