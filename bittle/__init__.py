"""Replay of a CPG gait on a real Petoi Bittle over USB or Bluetooth serial (OpenCat firmware).

``protocol`` (pure: command bytes, L frames, echoes), ``convert`` (pure: model angles to firmware degrees, clamping),
``plan`` (the config's CPG as frames, checked before the port opens), ``link`` (pyserial: the safe sequence),
``replay`` (the real-time stream, the dry run), ``cli`` (``python -m bittle``).
"""
