"""taxi_planner: convex optimal path following for electric aircraft taxi systems."""
