"""ROS 2 adapters: thin nodes over the planner core (no model code here)."""
