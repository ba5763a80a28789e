"""Control: costmap and global planner, the DWA local controller with its critics, recovery, goal checking,
arbitration between driver and assistant, and the safety filter."""
