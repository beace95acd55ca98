"""Replay of a CPG gait on a real Petoi Bittle over USB or Bluetooth serial (OpenCat firmware).

What the firmware does and says is :mod:`opencat` (tokens, frames, versions, the move rule); this package is the
host's side: ``plan`` (the config's CPG as frames, checked before the port opens; model angles to firmware degrees
by ``sweep.trial.joint_map``), ``skill_plan`` (the gait as a skill the board plays: the ``K`` message, the C array),
``link`` (pyserial: the safe sequence), ``stream`` (the real-time stream, one frame in flight), ``pace`` (the rate
each board sustains, from ``opencat.motion``), ``replay`` (the sessions), ``dry_run`` (describe and write the
frames), ``cli`` (``python -m bittle``); ``virtual`` (``python -m bittle.virtual``: a virtual Bittle, the firmware's
protocol on a pseudo-terminal with the sweep's robot behind it).
"""
