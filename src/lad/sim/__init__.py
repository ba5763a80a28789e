"""Simulation: wheelchair specs, exact lidar, footprint collision, dynamics, the batched simulator and the
Gymnasium environment."""
