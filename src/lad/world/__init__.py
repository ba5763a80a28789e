"""World: occupancy grids and distance fields, ROS map_server files, courses, the generator and catalogue."""
