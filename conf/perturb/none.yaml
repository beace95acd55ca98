# No disturbance: the paper's flat, undisturbed floor. Any key here can be a grid axis or set on the command line.
push_dv: [0.0, 0.0, 0.0]   # m/s, velocity change [forward, left, up] of the whole robot (body frame); zeros = none
push_at_s: 2.0             # s after the controller starts
