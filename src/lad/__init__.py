"""lad: Learning Assistance by Demonstration for smart wheelchairs.

Layers, bottom to top (see docs/architecture.md): ``core`` (types, geometry, kinematics), ``world``
(courses and maps), ``sim`` (wheelchairs, lidar, dynamics, Gymnasium env), ``evaluate`` (plots and reports)
and ``apps`` (the ``lad`` command). A module imports only from layers below it.
"""

__version__ = "0.1.0"
