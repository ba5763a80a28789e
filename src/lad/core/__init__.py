"""Core: SI types, planar geometry, kinematics, seeded randomness and typed registries.

Nothing here knows about courses or wheelchairs; every other layer builds on it.
"""
