"""Demonstrations as data: traces recorded as rosbag2 (MCAP) bags, bags imported, LAD datasets built."""
