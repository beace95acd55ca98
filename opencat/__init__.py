"""What the OpenCat firmware of a Petoi Bittle does and says, as pure functions (numpy and the standard library).

Every rule names the firmware file and function it was read from. The sources are PetoiCamp/OpenCat (the
NyBoard) and PetoiCamp/OpenCatEsp32 (the BiBoard), at the commits and firmware versions docs/architecture.md names;
a path such as ``src/motion.h`` means that file in the board's repository, or in both when the board is not named.

Modules: :mod:`opencat.boards` (names, baud, buffers, joint order), :mod:`opencat.protocol` (tokens and framing),
:mod:`opencat.versions` (version strings and the gyro commands by date), :mod:`opencat.motion` (the eased move of
an ``L`` frame), :mod:`opencat.gait` (a skill played on the board: its pace and the move into it),
:mod:`opencat.balance` (the gyro's ``adjust()``), :mod:`opencat.skills` (the skill table format: ``Instinct*.h``
arrays and the ``K`` payload), :mod:`opencat.postures` and :mod:`opencat.imu` (the IMU's printed lines). Three
users import it: the simulated board (``sweep.trial``), the host (``bittle``) and the emulator (``bittle.virtual``).
"""
