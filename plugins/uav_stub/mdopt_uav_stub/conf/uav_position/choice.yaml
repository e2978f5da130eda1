# The position loop's structure searched with everything else: a conditional parameter whose
# options each carry their own gains (docs/writing-a-plugin.md, "Conditional parameters").
# These params are merged over system.params; null leaves kp_pos and kd_pos out. Override a
# gain as uav_position.params.position_loop.pd.kp.upper=6.
name: choice
params:
  kp_pos: null
  kd_pos: null
  position_loop:
    subspace: control
    choices: [pd, damped]
    init: pd
    pd:                     # kp_pos and kd_pos, bounded as in uav_stub.yaml
      kp: {lower: 0.5, upper: 8.0, init: 2.0, log: true}       # 1/s^2
      kd: {lower: 0.8, upper: 6.0, init: 2.0, log: true}       # 1/s
    damped:                 # critically damped: kp_pos = bandwidth^2, kd_pos = 2 bandwidth
      bandwidth: {lower: 0.7, upper: 2.8, init: 1.4, log: true}  # 1/s
