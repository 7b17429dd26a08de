"""Room maps made from other tools' data: nav2 / ROS map_server occupancy grids and PLY point clouds."""
