"""The gait skills a virtual board plays (``k<gait>``, ``K``): its own board's tables and the firmware's playback.

Until the on-board playback model exists (issue 20: ``sweep.trial.onboard``), the virtual board knows postures only
and answers ``k<gait>`` as the firmware answers an unknown skill.
"""

from __future__ import annotations

from sweep.trial.spec import TrialSpec


def gait_source(board: str, spec: TrialSpec):
    """(look-up of a gait by name, player) for ``board``; (None, None) while no playback model is available."""
    return None, None
