"""Benchmarks of the harness against bare PyBullet (``make bench``). Speed is measured here, never in tests."""
