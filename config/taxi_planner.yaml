# taxi_planner parameters in ROS 2 params-file form (ros2 run taxi_planner planner --ros-args
# --params-file config/taxi_planner.yaml). taxi-plan --config reads the same file.
# Units and sources: docs/parameters.md. These are the built-in defaults.
taxi_planner:
  ros__parameters:
    aircraft:
      mass: 67250.0                    # kg, Table I
      yaw_inertia: 3750000.0           # kg m^2, Table I
      half_track: 3.795                # m, a, Table I
      main_gear_x: 2.51                # m, b_h, Table I
      nose_gear_x: 10.19               # m, b_f, Table I
      wheel_radius: 0.58               # m, A320 46x17R20
      rolling_coefficient: 0.01253     # -, literature 0.008-0.02 (Table II uses 0.02)
      friction_coefficient: 0.5        # -, paper Sec. IV
      nose_cornering_stiffness: 149000.0   # N/rad, Table I
      main_cornering_stiffness: 616000.0   # N/rad per gear, Table I
      nose_force_max: 3298.6           # N, Table I
      gravity: 9.81                    # m/s^2
      steering_angle_max: 1.3089969389957472   # rad (75 deg), A320 tiller; null = none
      steering_rate_max: 0.3490658503988659    # rad/s (20 deg/s), assumed; null = none
    motor:
      torque_max: 12000.0              # N m per motor
      power_max: 120000.0              # W per motor
      power_slope: 36.63               # N m s^2/m^2, k_P of eq. (28)
      power_knee: 33.64                # m^2/s^2, b_P of eq. (28)
      heat_coefficient: 7.5e-09        # K/(N^2 m^2 s), k_h of eq. (13)
      cooling_coefficient: 0.0016666666666666668  # 1/s, k_c of eq. (13)
      ambient_temperature: 15.0        # degC
      temperature_max: 150.0           # degC
      initial_temperature: null        # degC at the start; null = ambient
    apu:
      idle_fuel_flow: 0.02             # kg/s, Table I
      fuel_per_watt: 6.95e-08          # kg/(s W), Table I
    planner:
      epsilon: 0.0                     # 0 = fuel, 1 = time, eq. (33)
      heat_limit: null                 # N^2 m^2 s per motor, eq. (29); null = none
      thermal_limit: temperature       # temperature (eq. 13, theta <= temperature_max) or none
      jerk_max: 1.0                    # m/s^3, longitudinal jerk bound; null = none
      start_speed: 0.1                 # m/s
      end_speed: 0.1                   # m/s
      ds_straight: 20.0                # m
      ds_curve: 2.0                    # m
      curve_radius: 5000.0             # m, below this a point is "curve"
      speed_limit_straight: 15.43      # m/s (30 kt)
      lateral_acceleration_max: 1.0    # m/s^2
      speed_limit_turn_90: 5.14        # m/s (10 kt) in a 90 deg corner of a filleted route
      smoothing: auto                  # fillet, spline, or auto (spline if no vertex turns > 2 deg)
      min_turn_radius: 4.0             # m, smallest fillet radius
      max_deviation: 5.0               # m, largest distance from the route polyline
      cornering_model: sideslip        # sideslip (free beta, SCP) or paper (beta = 0)
      power_model: exact               # exact eq. (12) by sequential tangents, or line (eq. 28)
      solver: auto                     # auto (reach where it applies, else clarabel), clarabel or reach
    solver:                            # Clarabel's stopping rules per convex solve (scaled problem)
      gap_tolerance_abs: 1.0e-06       # -, absolute duality gap of an optimal solve (tol_gap_abs)
      gap_tolerance_rel: 1.0e-06       # -, relative duality gap of an optimal solve (tol_gap_rel)
      feasibility_tolerance: 1.0e-07   # -, relative primal/dual residuals (tol_feas)
      reduced_gap_tolerance_abs: 5.0e-05   # -, gap of a stalled solve still accepted as optimal_inaccurate
      reduced_gap_tolerance_rel: 5.0e-05   # -, relative gap of the same (reduced_tol_gap_rel)
      reduced_feasibility_tolerance: 0.0001  # -, residuals of the same (reduced_tol_feas)
      max_iterations: 200              # interior-point iterations per solve; then status iteration_limit
      time_limit_s: null               # s per solve, then status time_limit (no plan); null = none
