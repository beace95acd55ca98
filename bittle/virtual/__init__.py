"""A virtual Bittle: the OpenCat firmware's serial protocol on a pseudo-terminal, with the sweep's PyBullet Bittle
behind it (``python -m bittle.virtual``).

``board`` (the firmware's protocol as a state machine in board time: reading, tokens, echoes, gyro by version,
faults), ``postures`` (Petoi's posture table), ``port`` (the pty and the loop between it and a board); the
physics-backed robot, the report and the command line build on them. The tests' fake board is ``board`` with no
motion behind it.
"""
