"""Eq. (33)'s constraints, one module per family, as rows of the conic problem (conic.build
calls each family's builder in turn; the algorithm, a conic solver, is elsewhere).

- formulation: what the families share (the request's scales, the variables, the effort
  rows, the collected slacks and readout quantities);
- efforts: the effort map (23)-(25), the speed limits (34), the torque bound (11), the
  nose-gear bound, the free sideslip's trust region;
- power: the power line (28) or the tangents of (12);
- thermal: the heat budget (29) and the temperature limit (13);
- rates: the jerk bound and the start state's jerk;
- steering: the steering angle (4) and its rate;
- reversals: no effort reversals on earlier iterates' steps;
- deadlines: the required arrival times;
- objective: the travel time (30), the fuel (32), the weighted sum (33), its scale, the
  slack weights and the smoothing term.
"""
