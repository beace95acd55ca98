# The paper's motor model: pybullet_data's URDF effort, PyBullet's POSITION_CONTROL servo (a velocity constraint
# that reaches its target within a step up to the force): no torque-speed curve. The Laikago's default.
name: urdf
law: position
envelope_clip: false         # the paper's model: its rows say how far outside robot.envelope they went
pd: null
force_nm: 100.0              # the URDF's effort limit for every joint
# Actuator time constant, s (the engine's gain kp = sim.dt / time_constant_s). PyBullet's default kp 0.1 at
# 1/240 s is tau = 0.0417 s: with it most trials of grid=omega roll over; this compliant servo walks. The
# measured comparison is in docs/results/laikago.md.
time_constant_s: 0.08333333333333333
velocity_gain: 1.0           # PyBullet's default
max_speed_rad_s: null
latency_s: 0.0
resolution_rad: 0.0
