"""Procedural indoor layouts: the floor-plan builder and one module per kind of environment."""
