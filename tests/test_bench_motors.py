"""The motor benchmark's call-by-call timing: what it adds up and that it leaves the code as it found it."""

import time

from bench.motors import _timed


class _Clock:
    def wait(self, s: float) -> str:
        time.sleep(s)
        return "done"


def test_timed_calls_add_their_own_time_and_are_restored_afterwards():
    original = _Clock.wait
    spent = [0.0]
    with _timed([(_Clock, "wait")], spent):
        assert _Clock().wait(0.02) == "done"
        assert _Clock().wait(0.01) == "done"
    assert 0.029 <= spent[0] < 0.2
    assert _Clock.wait is original
    _Clock().wait(0.01)
    assert spent[0] < 0.2  # no longer counted
