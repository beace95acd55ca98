"""Watch one trial in PyBullet's GUI, in real time: ``python -m sweep.show [key=value ...]`` (same overrides).

It needs a display. Where there is none it says so and exits; ``make video`` renders headless instead.
"""

from __future__ import annotations

import os
import sys
import time

from sweep.config.compose import compose_config
from sweep.config.errors import ConfigError
from sweep.config.identity import trial_seed
from sweep.trial.spec import trial_config, trial_spec


def has_display() -> bool:
    """A GUI can open: an X or Wayland display on Linux; macOS and Windows always have one."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not has_display():
        sys.stderr.write(
            "error: python -m sweep.show opens PyBullet's GUI and needs a display (DISPLAY is not set here).\n"
            "       For a video without a display: make video (renders the best trial of a run headless).\n"
        )
        return 2
    try:
        cfg = compose_config([a for a in argv if a.split("=", 1)[0] not in ("seed",)])
        spec = trial_spec(cfg)
    except ConfigError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    seeds = [int(a.split("=", 1)[1]) for a in argv if a.startswith("seed=")]
    seed = seeds[-1] if seeds else trial_seed(trial_config(cfg), int(cfg.get("seed_offset") or 0))
    from sweep.trial.episode import simulate
    from sweep.trial.world import World

    world = World(spec.robot, spec.sim, gui=True)
    start = time.perf_counter()

    def real_time(_world: World, t: float) -> None:
        lag = start + spec.trial.settle_s + t - time.perf_counter()
        if lag > 0:
            time.sleep(lag)

    try:
        row, _ = simulate(spec, seed, observer=real_time, world=world)
    finally:
        world.close()
    print(f"status {row['status']} {row['fall_cause']}: {row['distance_m']:.2f} m, {row['speed_bls']:.2f} BL/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
