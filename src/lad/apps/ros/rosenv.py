"""Finding rospy: Debian's ROS 1 packages install into the system Python's dist-packages, not into lad's venv.

The nodes run in lad's interpreter (the venv, with numpy, numba and onnxruntime) and reach rospy by appending
the system's dist-packages directory to ``sys.path`` — *appended*, so every package the venv has (numpy,
PyYAML, ...) still comes from the venv, and only what it lacks (rospy, rosbag, the message packages, their
pure-Python helpers) comes from Debian. Both are CPython 3.11 on Debian 12, so the few compiled helpers rospy
imports (netifaces) load too. ``LAD_ROS_PYTHONPATH`` names other directories (``:``-separated), e.g. a ROS
workspace's ``devel/lib/python3/dist-packages``.
"""

from __future__ import annotations

import os
import shutil
import sys

from lad.core.errors import LadError

DEBIAN_DIST_PACKAGES = "/usr/lib/python3/dist-packages"
APT_PACKAGES = ("ros-core", "python3-rospy", "python3-rosbag", "python3-sensor-msgs", "python3-geometry-msgs",
                "python3-nav-msgs", "python3-tf2-msgs")
INSTALL_HINT = ("install Debian's ROS 1 packages: sudo apt-get install --no-install-recommends "
                + " ".join(APT_PACKAGES) + " (or `make ros`)")


class RosUnavailableError(LadError):
    """rospy (or roscore) cannot be found; the message says how to install it."""


def ros_paths() -> list[str]:
    """The directories searched for rospy after the interpreter's own, in order."""
    extra = [p for p in os.environ.get("LAD_ROS_PYTHONPATH", "").split(os.pathsep) if p]
    return [*extra, DEBIAN_DIST_PACKAGES]


def import_rospy():
    """The ``rospy`` module, from the interpreter's own path or else from :func:`ros_paths` (appended).

    Raises:
        RosUnavailableError: no rospy anywhere, with the apt-get command that installs it.
    """
    try:
        import rospy

        return rospy
    except ImportError:
        pass
    for path in ros_paths():
        if os.path.isdir(path) and path not in sys.path:
            sys.path.append(path)
    try:
        import rospy
    except ImportError as error:
        raise RosUnavailableError(f"rospy is not importable ({error}); searched {', '.join(ros_paths())}: "
                                  f"{INSTALL_HINT}") from None
    return rospy


def ros_unavailable_reason() -> str | None:
    """Why the ROS nodes cannot run here (no roscore, no rospy), or ``None`` when they can."""
    for command in ("roscore", "rosbag"):
        if shutil.which(command) is None:
            return f"no {command} on PATH: {INSTALL_HINT}"
    try:
        import_rospy()
    except RosUnavailableError as error:
        return str(error)
    return None
