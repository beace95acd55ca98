settle_s: 1.0            # s standing in the CPG's rest pose before it starts
duration_s: 10.0         # s of CPG locomotion (the paper's trials)
spawn_rpy: [0.0, 0.0, 0.0]   # rad, initial roll, pitch, yaw of the base
record: false            # keep time series (plots, video); sweeps leave it off
fault: none              # fault injection to test the harness: none | raise | exit | nan
