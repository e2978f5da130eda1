# The position loop as system.params declares it: a PD with kp_pos and kd_pos searched.
name: fixed
params: {}
