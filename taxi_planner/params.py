"""Model and planner parameters: Table I of the paper plus every value it leaves out.

Each field carries metadata: unit, allowed range, description and source. The same
metadata drives validation here and the ROS parameter descriptors in the node.
Key names are a contract: the YAML file, the ROS parameters and the plan JSON use them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import InputError

NODE_NAME = "taxi_planner"
CORNERING_MODELS = ("sideslip", "paper")
POWER_MODELS = ("exact", "line")
SMOOTHING = ("auto", "fillet", "spline")
THERMAL_LIMITS = ("temperature", "none")
# solve.backends.BACKENDS; auto: reach where it applies, else solve.backends.AUTO (Clarabel)
SOLVERS = ("auto", "clarabel", "reach")


def _p(default: Any, unit: str, lo: float | None, hi: float | None, doc: str, source: str, *,
       lo_open: bool = False, nullable: bool = False, choices: tuple[str, ...] | None = None,
       whole: bool = False) -> Any:
    """A parameter field with its unit, range [lo, hi] (lo open if lo_open) and source;
    whole: a count, which must be a whole number (held as a float, as YAML and ROS give it)."""
    meta = dict(unit=unit, lo=lo, hi=hi, lo_open=lo_open, doc=doc, source=source,
                nullable=nullable, choices=choices, whole=whole)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Aircraft:
    """Chassis and tyre parameters (Table I of the paper unless the source says otherwise)."""

    mass: float = _p(67250.0, "kg", 0.0, 1e6, "aircraft mass m", "Table I", lo_open=True)
    yaw_inertia: float = _p(3.75e6, "kg m^2", 0.0, 1e9, "yaw moment of inertia J_z",
                            "Table I", lo_open=True)
    half_track: float = _p(3.795, "m", 0.0, 20.0, "main gear y-distance a (half track)",
                           "Table I", lo_open=True)
    main_gear_x: float = _p(2.51, "m", 0.0, 30.0, "main gear x-distance behind the CG b_h",
                            "Table I", lo_open=True)
    nose_gear_x: float = _p(10.19, "m", 0.0, 60.0, "nose gear x-distance ahead of the CG b_f",
                            "Table I", lo_open=True)
    wheel_radius: float = _p(0.58, "m", 0.0, 2.0, "main wheel effective radius R_R",
                             "A320 main tyre 46x17R20 (model notes 8)", lo_open=True)
    rolling_coefficient: float = _p(0.01253, "1", 0.0, 0.1, "rolling friction coefficient mu_R",
                                    "within 0.008-0.02 (notes 8); Table II's fit uses 0.02 "
                                    "(docs/calibration.md)")
    friction_coefficient: float = _p(0.5, "1", 0.0, 2.0, "tyre friction coefficient mu at "
                                     "saturation", "paper, Sec. IV", lo_open=True)
    nose_cornering_stiffness: float = _p(1.49e5, "N/rad", 0.0, 1e8, "nose gear cornering "
                                         "stiffness c_f", "Table I", lo_open=True)
    main_cornering_stiffness: float = _p(6.16e5, "N/rad", 0.0, 1e8, "main gear cornering "
                                         "stiffness c_r (per gear)", "Table I", lo_open=True)
    nose_force_max: float = _p(3298.6, "N", 0.0, 1e6, "nose gear lateral force bound F_yf,max",
                               "Table I", lo_open=True)
    gravity: float = _p(9.81, "m/s^2", 0.0, 30.0, "gravity acceleration g", "standard",
                        lo_open=True)
    steering_angle_max: float | None = _p(
        math.radians(75.0), "rad", 0.0, math.pi / 2, "nose-wheel steering angle bound |delta|; "
        "null for none", "A320 FCOM DSC-32-20: the hand wheels steer up to 75 deg (below 20 kt)",
        lo_open=True, nullable=True)
    steering_rate_max: float | None = _p(
        math.radians(20.0), "rad/s", 0.0, 10.0, "nose-wheel steering rate bound |d delta/dt|; "
        "null for none", "assumed: 20 deg/s, the upper end of the 10-20 deg/s of hydraulic "
        "nose-wheel steering servos (no public A320 figure); full tiller in 3.75 s",
        lo_open=True, nullable=True)

    @property
    def rolling_resistance(self) -> float:
        """F_r = mu_R m g in N (Sec. II)."""
        return self.rolling_coefficient * self.mass * self.gravity

    @property
    def main_force_max(self) -> float:
        """Saturation force of one main gear in N (Sec. IV, weight share times mu m g)."""
        share = 0.5 * self.nose_gear_x / (self.nose_gear_x + self.main_gear_x)
        return share * self.friction_coefficient * self.mass * self.gravity


@dataclass(frozen=True)
class Motor:
    """One main-gear motor. The paper gives no values; sources say how each was chosen."""

    torque_max: float = _p(12000.0, "N m", 0.0, 1e6, "torque bound T_max, eq. (11)",
                           "assumed: 0.48 m/s^2 at 67 t from two motors", lo_open=True)
    power_max: float = _p(120e3, "W", 0.0, 1e7, "power bound P_max, eq. (12)",
                          "assumed: within published e-taxi motor ratings", lo_open=True)
    power_slope: float = _p(36.63, "N m s^2/m^2", 0.0, 1e6, "slope k_P of the power line, "
                            "eq. (28)", "secant from (b_P, T_max) to 15.43 m/s at P_max")
    power_knee: float = _p(33.64, "m^2/s^2", 0.0, 1e4, "knee b_P of the power line, eq. (28)",
                           "(P_max R_R / T_max)^2, where the power limit starts")
    heat_coefficient: float = _p(7.5e-9, "K/(N^2 m^2 s)", 0.0, 1.0, "heating coefficient k_h, "
                                 "eq. (13)", "assumed: about 100 K rise on a time-optimal taxi")
    cooling_coefficient: float = _p(1.0 / 600.0, "1/s", 0.0, 10.0, "cooling coefficient k_c, "
                                    "eq. (13)", "assumed: 10 min thermal time constant")
    ambient_temperature: float = _p(15.0, "degC", -80.0, 80.0, "ambient temperature theta_amb",
                                    "ISA sea level")
    temperature_max: float = _p(150.0, "degC", -80.0, 400.0, "critical-point temperature limit",
                                "assumed: class H insulation with margin")
    initial_temperature: float | None = _p(None, "degC", -80.0, 400.0, "critical-point "
                                           "temperature at the start of the route; null for "
                                           "ambient", "chosen: a cold motor", nullable=True)

    @property
    def start_temperature(self) -> float:
        """theta at s = 0 in degC: initial_temperature, or ambient if that is null."""
        if self.initial_temperature is None:
            return self.ambient_temperature
        return self.initial_temperature


@dataclass(frozen=True)
class Apu:
    """APU fuel model, eq. (14)."""

    idle_fuel_flow: float = _p(0.02, "kg/s", 0.0, 10.0, "idle fuel flow c_0", "Table I")
    fuel_per_watt: float = _p(6.95e-8, "kg/(s W)", 0.0, 1e-3, "fuel flow per watt c_1",
                              "Table I")


@dataclass(frozen=True)
class Planner:
    """Objective, boundary conditions, grid and speed limits."""

    epsilon: float = _p(0.0, "1", 0.0, 1.0, "objective weight: eps*C_T + (1-eps)*C_F, eq. (33)",
                        "paper, Table II")
    heat_limit: float | None = _p(None, "N^2 m^2 s", 0.0, math.inf, "heat budget E_h,max per "
                                  "motor, eq. (29); null for none", "Table II calibration",
                                  lo_open=True, nullable=True)
    thermal_limit: str = _p("temperature", "", None, None, "temperature: both motors stay "
                            "within motor.temperature_max at every grid point by eq. (13) with "
                            "cooling; none: no temperature constraint (heat_limit still applies)",
                            "chosen: the motors' rating", choices=THERMAL_LIMITS)
    jerk_max: float | None = _p(1.0, "m/s^3", 0.0, 100.0, "longitudinal jerk bound |da/dt|; "
                                "null for none", "chosen: within the 0.5-2 m/s^3 comfort range "
                                "of rail and road vehicles (Hoberock 1977 survey; de Winkel et "
                                "al. 2023)", lo_open=True, nullable=True)
    start_speed: float = _p(0.1, "m/s", 0.0, 100.0, "speed at the first grid point",
                            "paper, Sec. IV", lo_open=True)
    end_speed: float = _p(0.1, "m/s", 0.0, 100.0, "speed at the last grid point (0: end at "
                          "rest)", "paper, Sec. IV")
    ds_straight: float = _p(20.0, "m", 0.0, 1000.0, "grid spacing on straights",
                            "paper, Sec. IV", lo_open=True)
    ds_curve: float = _p(2.0, "m", 0.0, 1000.0, "grid spacing in curves", "paper, Sec. IV",
                         lo_open=True)
    curve_radius: float = _p(5000.0, "m", 0.0, math.inf, "radius below which a point counts as "
                             "curve (ds_curve spacing)", "chosen", lo_open=True)
    speed_limit_straight: float = _p(15.43, "m/s", 0.0, 100.0, "speed limit on straights",
                                     "30 kt, A320 practice (notes 8)", lo_open=True)
    lateral_acceleration_max: float = _p(1.0, "m/s^2", 0.0, 20.0, "lateral acceleration limit: "
                                         "v <= sqrt(a_lat/|kappa|)", "chosen: 0.1 g comfort",
                                         lo_open=True)
    speed_limit_turn_90: float = _p(5.14, "m/s", 0.0, 100.0, "speed limit in a 90 deg corner; "
                                    "corners of angle A get straight + (this - straight) * "
                                    "min(A / 90 deg, 1)", "10 kt company rule (notes 8)",
                                    lo_open=True)
    smoothing: str = _p("auto", "", None, None, "route points: fillet the corners of a "
                        "polyline, spline through points that already sample a smooth curve, "
                        "or auto: spline if no vertex turns more than 2 deg, else fillet",
                        "chosen", choices=SMOOTHING)
    min_turn_radius: float = _p(4.0, "m", 0.0, 1e4, "smallest fillet radius", "A320 CG turn "
                                "radius at 75 deg nose-wheel steering, about 4.2 m",
                                lo_open=True)
    max_deviation: float = _p(5.0, "m", 0.0, 1e3, "largest distance of the smoothed path from "
                              "the route polyline", "chosen: stay on the taxiway", lo_open=True)
    cornering_model: str = _p("sideslip", "", None, None, "cornering model: sideslip "
                              "(prescribed, physically consistent beta) or the paper's "
                              "zero sideslip", "model notes 3-4", choices=CORNERING_MODELS)
    power_model: str = _p("exact", "", None, None, "motor power limit: exact eq. (12) by "
                          "sequential tangents, or the paper's line eq. (28)", "model notes 7",
                          choices=POWER_MODELS)
    solver: str = _p("auto", "", None, None, "convex solver back end: clarabel (direct "
                     "scipy.sparse build, Clarabel), reach (the time-optimal paper model "
                     "only, by reachability), or auto (reach where it applies, else "
                     "clarabel)", "the fastest measured (docs/benchmarks.md)",
                     choices=SOLVERS)


@dataclass(frozen=True)
class Solver:
    """The convex solver's stopping rules for each solve of eq. (33) (Clarabel's settings).

    The tolerances are of the scaled problem (solve.conic: every variable of order 1, the
    objective in units of the cost of a plan at the route's top speed limit), so they have no
    unit. Clarabel's 1e-8 defaults sit at the edge of double precision for this problem: the
    residuals reach 1e-11, then the duality gap stalls between 1e-8 and 1e-6 on round-off.
    A 1e-6 relative gap is the target. Where the gap stalls just above it (1.6e-6 on the
    reference route's later solves), Clarabel reports AlmostSolved ("optimal_inaccurate") at
    the reduced tolerances (a 5e-5 gap, 1e-4 feasibility), inside the sequential loop's
    SEQ_TOL; every answer is verified independently anyway (plan.verify: bounds to 1e-5
    relative). Tighter reduced tolerances turn such stalls into failed solves (MEL_r16 then
    has no plan). A solve stopped by max_iterations or time_limit_s has no plan: status
    iteration_limit or time_limit, which the plan reports as a solver stop.
    """

    gap_tolerance_abs: float = _p(1e-6, "1", 0.0, 1.0, "absolute duality gap at which a solve "
                                  "is optimal, in units of the scaled objective (Clarabel "
                                  "tol_gap_abs)", "chosen: a 1e-6 gap (Clarabel's 1e-8 stalls "
                                  "on round-off)", lo_open=True)
    gap_tolerance_rel: float = _p(1e-6, "1", 0.0, 1.0, "duality gap relative to the objective "
                                  "at which a solve is optimal (Clarabel tol_gap_rel)",
                                  "chosen: a 1e-6 gap", lo_open=True)
    feasibility_tolerance: float = _p(1e-7, "1", 0.0, 1.0, "primal and dual residuals, relative "
                                      "to the problem data, at which a solve is optimal "
                                      "(Clarabel tol_feas)", "chosen: a tenth of the gap",
                                      lo_open=True)
    reduced_gap_tolerance_abs: float = _p(5e-5, "1", 0.0, 1.0, "absolute duality gap at which a "
                                          "stalled solve is optimal_inaccurate (Clarabel "
                                          "reduced_tol_gap_abs)", "Clarabel's default; within "
                                          "the sequential loop's SEQ_TOL", lo_open=True)
    reduced_gap_tolerance_rel: float = _p(5e-5, "1", 0.0, 1.0, "relative duality gap at which a "
                                          "stalled solve is optimal_inaccurate (Clarabel "
                                          "reduced_tol_gap_rel)", "Clarabel's default; within "
                                          "the sequential loop's SEQ_TOL", lo_open=True)
    reduced_feasibility_tolerance: float = _p(1e-4, "1", 0.0, 1.0, "relative residuals at which "
                                              "a stalled solve is optimal_inaccurate (Clarabel "
                                              "reduced_tol_feas)", "Clarabel's default",
                                              lo_open=True)
    max_iterations: float = _p(200.0, "1", 1.0, 1e5, "interior-point iterations per solve "
                               "before it stops (status iteration_limit; Clarabel max_iter)",
                               "Clarabel's default; the planner's solves take 20-40",
                               whole=True)
    time_limit_s: float | None = _p(None, "s", 0.0, math.inf, "Clarabel's own time per solve "
                                    "before it stops (status time_limit; Clarabel time_limit); "
                                    "null for none", "chosen: none (a plan's solves are timed "
                                    "by the caller)", lo_open=True, nullable=True)


SECTIONS: dict[str, type] = {"aircraft": Aircraft, "motor": Motor, "apu": Apu,
                             "planner": Planner, "solver": Solver}


@dataclass(frozen=True)
class Params:
    """All parameters, nested as in config/taxi_planner.yaml."""

    aircraft: Aircraft = field(default_factory=Aircraft)
    motor: Motor = field(default_factory=Motor)
    apu: Apu = field(default_factory=Apu)
    planner: Planner = field(default_factory=Planner)
    solver: Solver = field(default_factory=Solver)

    @property
    def sequential(self) -> bool:
        """True where planning takes the sequential loop (the sideslip cornering model, the
        exact power limit (12) or a flyability limit), not the paper's one convex solve."""
        ac, pl = self.aircraft, self.planner
        return (pl.cornering_model == "sideslip" or pl.power_model == "exact"
                or pl.thermal_limit != "none" or pl.jerk_max is not None
                or ac.steering_angle_max is not None or ac.steering_rate_max is not None)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict, exactly as in the YAML."""
        return {name: dataclasses.asdict(getattr(self, name)) for name in SECTIONS}

    def replace(self, section: str, **values: Any) -> Params:
        """A copy with some values of one section replaced and validated."""
        new = dataclasses.replace(getattr(self, section), **values)
        for key, value in values.items():
            check_value(section, key, value)
        return dataclasses.replace(self, **{section: new})


def field_meta(section: str, key: str) -> dict[str, Any]:
    """Metadata (unit, lo, hi, doc, source, ...) of one parameter."""
    for f in dataclasses.fields(SECTIONS[section]):
        if f.name == key:
            return dict(f.metadata)
    raise KeyError(f"{section}.{key}")


def check_value(section: str, key: str, value: Any, where: str = "") -> None:
    """Raise InputError naming the key if value is outside its physical range."""
    name = f"{where}{section}.{key}"
    try:
        meta = field_meta(section, key)
    except KeyError:
        raise InputError(f"unknown parameter {name}") from None
    if meta["choices"] is not None:
        if value not in meta["choices"]:
            raise InputError(f"{name} = {value!r} is not one of {', '.join(meta['choices'])}")
        return
    if value is None and meta["nullable"]:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} = {value!r} is not a number")
    if not math.isfinite(value) and not (value == math.inf and meta["hi"] == math.inf):
        raise InputError(f"{name} = {value} is not finite")
    lo, hi = meta["lo"], meta["hi"]
    below = value <= lo if meta["lo_open"] else value < lo
    if below or value > hi:
        bracket = "(" if meta["lo_open"] else "["
        raise InputError(f"{name} = {value} is outside {bracket}{lo:g}, {hi:g}] {meta['unit']}")
    if meta["whole"] and value != int(value):
        raise InputError(f"{name} = {value} is not a whole number")


def params_from_dict(data: dict[str, Any], where: str = "") -> Params:
    """Build Params from a nested dict (missing keys keep their defaults); validate all."""
    if not isinstance(data, dict):
        raise InputError(f"{where}parameters must be a mapping of sections")
    sections = {}
    for name, cls in SECTIONS.items():
        given = data.get(name, {}) or {}
        if not isinstance(given, dict):
            raise InputError(f"{where}{name} must be a mapping")
        known = {f.name for f in dataclasses.fields(cls)}
        for key in given:
            if key not in known:
                raise InputError(f"{where}unknown parameter {name}.{key}")
        values = {k: (float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
                  for k, v in given.items()}
        for key, value in values.items():
            check_value(name, key, value, where)
        sections[name] = cls(**values)
    for name in data:
        if name not in SECTIONS:
            raise InputError(f"{where}unknown section {name!r}")
    params = Params(**sections)
    check_consistency(params, where)
    return params


def check_consistency(params: Params, where: str = "") -> None:
    """Cross-parameter checks that a single range cannot express."""
    pl = params.planner
    if pl.ds_curve > pl.ds_straight:
        raise InputError(f"{where}planner.ds_curve = {pl.ds_curve} exceeds "
                         f"planner.ds_straight = {pl.ds_straight}")
    mo = params.motor
    if pl.thermal_limit == "temperature" and mo.start_temperature > mo.temperature_max:
        raise InputError(f"{where}motor.initial_temperature = {mo.start_temperature} exceeds "
                         f"motor.temperature_max = {mo.temperature_max}")
    for key in ("start_speed", "end_speed"):
        if getattr(pl, key) > pl.speed_limit_straight:
            raise InputError(f"{where}planner.{key} = {getattr(pl, key)} exceeds "
                             f"planner.speed_limit_straight = {pl.speed_limit_straight}")


def load_params(path: str | Path | None = None) -> Params:
    """Load a ROS 2 params file (taxi_planner: ros__parameters: ...); None gives the defaults."""
    if path is None:
        return Params()
    path = Path(path)
    where = f"{path}: "
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read config ({exc.strerror})") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark else ""
        raise InputError(f"{path}:{line} invalid YAML") from None
    try:
        data = doc[NODE_NAME]["ros__parameters"]
    except (TypeError, KeyError):
        raise InputError(f"{where}missing '{NODE_NAME}: ros__parameters:' block") from None
    return params_from_dict(data, where)
