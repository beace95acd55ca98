# No disturbance: the paper's flat, undisturbed floor. Any scalar key here can be a grid axis or set on the command
# line; each perturbation draws its randomness from the trial's seed (sweep/trial/perturb/), and a trial's seed does not
# depend on this group, so a perturbed trial starts as the unperturbed one does. conf/robust/ says where the levels
# of the robustness suite come from.
push_dv: [0.0, 0.0, 0.0]   # m/s, velocity change [forward, left, up] of the whole robot (body frame); zeros = none
push_at_s: 2.0             # s after the controller starts
push_every_s: null         # s between pushes; null = one push
ground_friction: null      # lateral friction of the floor in this trial; null = sim.ground_friction. PyBullet
                           # multiplies it by the foot's (Laikago toes 1.0, Bittle feet 1.0: the coefficient itself)
restitution: 0.0           # restitution of foot-floor contacts, 0..1 (0: PyBullet's default, no bounce)
mass_scale: 1.0            # every link's mass times this; inertia follows (PyBullet derives it from the shapes)
added_mass_kg: 0.0         # kg of payload spread over the base (its inertia grows in proportion)
added_mass_frac: 0.0       # payload as a share of the robot's mass, added to added_mass_kg
com_offset_m: [0.0, 0.0, 0.0]  # m, the base's centre of mass moved [forward, left, up] in the body frame
motor_strength: 1.0        # every motor's torque limit times this
max_speed_rad_s: null      # rad/s, the servos' speed limit in this trial (law position: the engine's servo);
                           # null = robot.motor.max_speed_rad_s. The Bittle's servo alone: 4.36-14.96 (250-857 deg/s)
latency_s: 0.0             # s of command latency on top of robot.motor.latency_s, whole physics steps (sim.dt)
terrain: bumps             # bumps: smooth seeded heightfield | boxes: seeded boxes on the floor
terrain_amplitude_m: 0.0   # m: bumps +-amplitude, boxes up to this height; 0 = the flat plane
terrain_feature_m: 0.5     # m: width of a bump (correlation length) or side of a box
slope_deg: 0.0             # deg: the floor rises along the robot's initial heading (negative: falls)
