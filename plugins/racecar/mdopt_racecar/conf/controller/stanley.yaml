# Stanley: heading error plus a cross-track term from the front axle.
# mdopt's variant: atan(k * e / (v + softening)) at the front axle (lf ahead of the centre of
# gravity), searched in k in [0.5, 5]: with the gym's bang-bang steering, k above about 3 makes
# the car weave and crash above 10 m/s on every shipped track (docs/racecar.md).
# The paper's variant: atan2(k * e, v) one wheelbase ahead, searched in the paper's [5, 10].
name: stanley
variant: null            # mdopt or paper; null: the profile's (current: mdopt, paper2021: paper)
softening: 1.0           # m/s, keeps mdopt's cross-track term finite at low speed
params:
  # null bounds and init: the profile's (current: [0.5, 5] from 3; paper2021: [5, 10] from 7.5)
  k: {subspace: control, lower: null, upper: null, init: null}
