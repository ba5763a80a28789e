"""lad as live ROS nodes: ``lad ros assist`` (the node that goes on the chair), ``lad ros sim`` and ``lad ros
driver`` (the simulator and a simulated disabled driver as ROS nodes, so the whole triad runs on ROS).

Each node is a pure-Python core free of rospy (:mod:`.assist_core`, :mod:`.driver_core`, :mod:`.sim_core`)
that takes messages as plain values and returns what to publish, and a thin ROS 1 wrapper (:mod:`.nodes`)
that subscribes, converts messages and publishes. A ROS 2 wrapper would be one more file beside
:mod:`.nodes` calling the same cores. :mod:`.rosenv` finds rospy (Debian's ``python3-rospy`` lives in the
system Python's dist-packages, outside the project's venv).
"""
