"""Agents: the optimal driver, disabilities and the disabled driver, gaze, help-request policies, assistants
(simulated, remote) and the ``Assistant`` protocol a learned model implements."""
