"""Peer simulators measured in the same process and scene as ours, for ``lad bench``."""
