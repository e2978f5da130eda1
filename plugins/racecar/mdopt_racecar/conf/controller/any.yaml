# Any controller: the controller type is searched jointly with everything else, each type with
# its own gains (a conditional parameter: a candidate's controller reads, and history.csv
# records, only the gains of the type it chose). The gains' bounds are those of
# pure_pursuit.yaml, stanley.yaml and lqr.yaml (tests/test_controller_any.py keeps them equal);
# override one as controller.params.controller_type.lqr.q1.upper=5.
name: any
variant: null            # for stanley and lqr: mdopt or paper; null: the profile's
softening: 1.0           # m/s, Stanley's (stanley.yaml)
params:
  controller_type:
    subspace: control
    choices: [pure_pursuit, stanley, lqr]
    init: pure_pursuit
    pure_pursuit:
      lookahead: {lower: "${bounds.lookahead.0}", upper: "${bounds.lookahead.1}", init: 1.0}
    stanley:
      k: {lower: null, upper: null, init: null}
    lqr:
      q1: {lower: 0.1, upper: 7.0,  init: 1.0}
      q2: {lower: 0.0, upper: 0.3,  init: 0.0}
      q3: {lower: 0.0, upper: 10.0, init: 1.0}
      q4: {lower: 0.0, upper: 0.5,  init: 0.0}
      r:  {lower: 1.0, upper: 35.0, init: 1.0}
