# LQR on the lateral error state [e, de, theta_e, dtheta_e], gains from the discrete Riccati
# equation at the current speed (tabulated over speed), plus curvature feed-forward.
# The paper's variant (controller.variant=paper) redoes its truncated Riccati recursion at
# every step from the errors one wheelbase ahead (docs/racecar.md).
name: lqr
variant: null            # mdopt or paper; null: the profile's (current: mdopt, paper2021: paper)
params:
  q1: {subspace: control, lower: 0.1, upper: 7.0,  init: 1.0}
  q2: {subspace: control, lower: 0.0, upper: 0.3,  init: 0.0}
  q3: {subspace: control, lower: 0.0, upper: 10.0, init: 1.0}
  q4: {subspace: control, lower: 0.0, upper: 0.5,  init: 0.0}
  r:  {subspace: control, lower: 1.0, upper: 35.0, init: 1.0}
