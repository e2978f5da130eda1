# uav_stub: a planar quadrotor flying a waypoint loop (see mdopt_uav_stub/__init__.py).
# Objective: time to reach every waypoint in order [s], minimised.
# Override anything from the command line, e.g. system.params.mass.upper=3 system.time_limit=40
defaults:
  - _self_
  - /uav_position@_global_.uav_position: fixed   # fixed (kp_pos, kd_pos) or choice (the loop's structure searched too)

name: uav_stub

# The search space. The evaluator reads exactly these eight names; change bounds, initial
# values or log scaling freely, but do not add or remove entries.
params:
  # physical: the airframe design (see vehicle.py for what they buy)
  mass:              {subspace: physical, lower: 1.0, upper: 2.5, init: 1.5}    # kg, take-off mass
  arm_length:        {subspace: physical, lower: 0.1, upper: 0.35, init: 0.2}   # m, centre to rotor
  # decision: how the course is flown
  cruise_speed:      {subspace: decision, lower: 1.0, upper: 12.0, init: 3.0}   # m/s
  acceptance_radius: {subspace: decision, lower: 0.2, upper: 1.5, init: 0.5}    # m, waypoint counts as reached
  # control: PD gains in physical units, so their best values depend on the airframe
  kp_pos:            {subspace: control, lower: 0.5, upper: 8.0, init: 2.0, log: true}   # 1/s^2
  kd_pos:            {subspace: control, lower: 0.8, upper: 6.0, init: 2.0, log: true}   # 1/s
  kp_att:            {subspace: control, lower: 0.3, upper: 10.0, init: 2.0, log: true}  # N m/rad
  kd_att:            {subspace: control, lower: 0.05, upper: 2.0, init: 0.3, log: true}  # N m s/rad

dt: 0.005                 # s, fixed integration step (semi-implicit Euler)
time_limit: 30.0          # s, a flight still going then is infeasible ("timeout")
tilt_limit_deg: 80.0      # |pitch| beyond this is a crash (loss of control)
max_tilt_command_deg: 45.0  # the steepest pitch the position loop may ask for
shaped_penalty: true      # infeasible: time_limit * (2 - progress / n); false: the run's flat penalty

# Fixed technology and environment; defaults in vehicle.Technology.
technology:
  body_mass: 0.3            # kg, frame without arms
  arm_mass_per_length: 1.0  # kg/m per arm
  specific_power: 600.0     # W per kg of propulsion (mass - frame mass)
  figure_of_merit: 0.6      # rotor efficiency against ideal momentum theory
  prop_radius_ratio: 0.45   # propeller radius / arm length
  inertia_factor: 0.5       # pitch inertia = inertia_factor * mass * arm_length^2
  drag: 0.25                # N s/m, linear drag
  motor_tau: 0.03           # s, rotor thrust lag
  air_density: 1.225        # kg/m^3
  gravity: 9.81             # m/s^2

# A 45 m loop in the vertical plane: climb, a high crest, a steep dive to a low pass, home.
course:
  start: [0.0, 1.0]         # [x, z] m, hovering
  waypoints:
    - [4.0, 2.0]
    - [8.0, 6.0]
    - [12.0, 9.0]
    - [17.0, 7.0]
    - [18.0, 2.0]
    - [12.0, 1.0]
    - [6.0, 4.0]
    - [0.0, 1.0]
  box: {x_min: -3.0, x_max: 21.0, z_max: 12.0}  # leaving it is a crash; the ground z = 0 is too
