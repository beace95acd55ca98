"""The virtual Bittle: a board (:mod:`bittle.virtual.board`) on a pty (:mod:`bittle.virtual.port`) with the robot
(:mod:`bittle.virtual.robot`) behind it, on one clock, and its report.

Board time is the wall clock times the speed factor (``--speed 4``: four times real time; every board timing, the
servos and the physics alike). One loop serves the port and steps the physics: it reads what came, lets the board
run up to now, writes what the board printed, then steps the physics a step towards now and waits for the next
thing due; after the board printed, it keeps to the port for the client's reply (:data:`REPLY_WAIT_S`) before it
steps again. The board keeps time by the clock whatever the physics does; the physics applies each command at its
board time, so when it lags (a loaded machine) it lags, and catches up, without changing what it simulates. Waits
are bounded: a wait for bytes is at most :data:`MAX_WAIT_S`, the catch-up at exit at most :data:`CATCH_UP_S`.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import imageio.v3 as iio

from sweep.config.compose import compose_config
from sweep.overrides import check_overrides
from sweep.trial.actuator import board_of
from sweep.trial.spec import TrialSpec, trial_spec
from sweep.trial.video import (
    GIF_MAX_FPS,
    PoseRecorder,
    floor_texture,
    render_poses,
    render_top_down,
    write_gif,
    write_mp4,
)

from ..vision.marker import CELLS, DICTIONARY, MARKER_ID, QUIET_CELLS, marker_image
from .board import Board
from .gaits import gait_lookup
from .port import Link, Pty
from .robot import Robot
from .rules import REPORT_TOKEN, Faults, Identity

STALL_S = 0.005
"""s of wall time between two passes of the loop beyond which the loop counts a stall (the machine kept it from
running): it normally passes every MAX_WAIT_S or sooner."""
STEPS_PER_PASS = 1
"""Physics steps between two looks at the port: bytes that came meanwhile are read at most that late."""
IO_FIRST_S = 0.001
"""s of wall time: when the board has something due within this, the loop waits for it instead of stepping the
physics (which catches up after), so a reply leaves when the board prints it."""
REPLY_WAIT_S = 0.0015
"""s of wall time the loop keeps to the port after the board printed, for the client's reply, before it steps the
physics again (which catches up after): the firmware, idle after an echo, reads the port on every pass of its loop,
so a streaming host's next frame is read when it comes, not after a physics step. A longer wait makes a longer
burst of catch-up, which a loaded scheduler makes the next echo pay for (docs/guide/virtual.md, "Timings behind
the loop's constants")."""
MAX_WAIT_S = 0.002
"""s of wall time the loop waits at most for a byte before it looks at the board and the physics again."""
CATCH_UP_S = 120.0
"""s of wall time the physics may take, at exit, to reach the board's time (a run that lagged)."""
DEFAULT_VERSIONS = {"nyboard": "N_250224", "biboard": "B10_250712"}
"""Firmware each board reports unless told: the versions the protocol notes were checked against."""
DEFAULT_MODELS = {"nyboard": "Bittle", "biboard": "Bittle X"}
GIF_SIZE = (320, 240)
"""px, width and height of the ``--gif`` frames."""
GIF_KEEP_S = 60.0
"""s of the robot's time the ``--gif`` holds at most: the last minute of a longer run."""
VIDEO_SIZE = (960, 720)
"""px, width and height of the ``--video`` frames: the marker a few tens of pixels wide, as a phone films it."""
VIDEO_FPS = 25.0
"""frames per second the ``--video`` films at most (the poses are kept at the sensing rate over this)."""
VIDEO_MARKER_MM = 40.0
"""mm, the side of the marker on the virtual Bittle's back (``python -m bittle marker``'s default)."""
DEFAULT_BOOT_S = 1.5
"""s from a NyBoard's reset (the port opening) to its ``Ready!``: "a few seconds" on a real one; the driver waits
up to 5 s."""


@dataclass(frozen=True)
class Options:
    """Everything a virtual Bittle is made of (the command line's options, checked by :func:`build`)."""

    board: str = "biboard"
    firmware: str | None = None  # None: DEFAULT_VERSIONS[board]
    model: str | None = None  # None: DEFAULT_MODELS[board]
    speed: float = 1.0
    overrides: tuple[str, ...] = ()  # robot.* and sim.* keys of the sweep's config
    boot_s: float = DEFAULT_BOOT_S
    seed: int = 0
    gyro_on: bool = True
    faults: Faults = field(default_factory=Faults)
    exit_after_s: float | None = None  # board s
    start: str = "rest"  # rest: powered on (the firmware's T_REST); balance: found standing, as a trial spawns it
    record_video: bool = False  # keep the robot's poses for a GIF (drawn at exit: write_gif)
    imu: bool = True  # False: the board prints no IMU (gyro absent or off)
    film: bool = False  # keep them at VIDEO_FPS for a video from above (drawn at exit: write_video)


def robot_spec(options: Options) -> TrialSpec:
    """The sweep's Bittle with the chosen board and the overrides (ConfigError naming a bad key, with suggestions)."""
    overrides = ["robot=bittle", "grid=none", f"robot.board.name={options.board}", *options.overrides]
    check_overrides(overrides)
    config = compose_config(overrides)
    return trial_spec(config)


class VirtualBittle:
    """One virtual Bittle: ``path`` is its serial port."""

    def __init__(self, options: Options, spec: TrialSpec) -> None:
        self.options = options
        version = options.firmware or DEFAULT_VERSIONS[options.board]
        model = options.model or DEFAULT_MODELS[options.board]
        self.identity = Identity.of(model, version)
        if self.identity.rules.name != options.board:
            raise ValueError(
                f"firmware {version} is a {self.identity.rules.name} version, not a {options.board} one "
                f"(N... NyBoard, B... BiBoard)"
            )
        self.spec = spec
        self.speed = options.speed
        control_hz = 1.0 / (spec.sim.dt * spec.sim.control_every)  # the robot is sensed at this rate
        every = math.ceil(control_hz / (VIDEO_FPS if options.film else GIF_MAX_FPS))
        self.gif_fps = control_hz / every  # the poses' rate (a GIF shows every n-th of them, at most GIF_MAX_FPS)
        keep = math.ceil(GIF_KEEP_S * self.gif_fps)
        recorder = PoseRecorder(every, keep) if options.record_video or options.film else None
        self.robot = Robot(spec.robot, spec.sim, recorder)
        self.board = Board(
            self.identity,
            motion=self.robot,
            faults=options.faults,
            gyro_on=options.gyro_on,
            seed=options.seed,
            motion_model=board_of(spec.robot.board),
            gaits=gait_lookup(options.board),
            extra={REPORT_TOKEN: lambda t, args: [json.dumps(self.report(), separators=(",", ":"))]},
        )
        self.board.has_imu = options.imu
        self.robot.on_imu = self.board.imu_sample
        self.pty = Pty()
        self.path = self.pty.path
        self._t0 = time.monotonic()
        boot_on_open = options.boot_s if self.identity.rules.resets_on_open else None
        if options.faults.banner_after_s is not None:  # a late banner, asked of either board
            boot_on_open = options.faults.banner_after_s
        self.link = Link(self.board, self.pty, self.clock, boot_on_open)
        if options.start == "rest":
            self.board.boot(0.0, 0.0)  # powered on: the rest posture, balance on
            self.board.run(0.0)
            self.board.take_output(0.0)  # nobody hears the power-on banner: no client has the port open yet
        else:  # stood up before: the robot holds balance as a trial spawns it
            self.board.standing("balance")
        self.max_lag_s = 0.0
        self.stalls: list[tuple[float, float]] = []  # (board t, wall s) of each stall of the loop
        self.stopped_by: str | None = None

    def clock(self) -> float:
        """Board time, s: wall time since the start times the speed factor."""
        return (time.monotonic() - self._t0) * self.speed

    def serve(self, stop: Callable[[], str | None]) -> None:
        """Serve the port until ``stop()`` names a reason (or ``exit_after_s`` of board time has passed)."""
        robot, board, link, dt = self.robot, self.board, self.link, self.robot.dt
        limit = self.options.exit_after_s
        last = time.monotonic()
        reply_until = 0.0  # wall time until which the loop waits for the client's reply instead of stepping
        while True:
            now = time.monotonic()
            if now - last > STALL_S:
                self.stalls.append((self.clock(), now - last))
            last = now
            reason = stop()
            written, received = link.events.lines_written, board.counters.bytes_received
            t = link.service()
            if reason is None and limit is not None and t >= limit:
                reason = f"--exit-after {limit:g} s"
            if reason is not None:
                self.stopped_by = reason
                break
            if board.counters.bytes_received > received:
                reply_until = 0.0
            elif link.events.lines_written > written and link.connected:
                reply_until = time.monotonic() + REPLY_WAIT_S
            due = board.next_due()
            replying = time.monotonic() < reply_until
            port_first = replying or (due is not None and due - t <= IO_FIRST_S * self.speed)
            if not port_first:  # a reply due now, or the client's to what was printed, is not kept waiting
                robot.advance_to(t, STEPS_PER_PASS)
                due = board.next_due()  # what the step printed (an IMU read) goes out now, not after the wait
            lag = t - robot.t
            self.max_lag_s = max(self.max_lag_s, lag)
            if lag > dt and not port_first:
                continue  # behind: step again after a look at the port
            wake = robot.t + dt if due is None else min(robot.t + dt, due)
            if port_first:
                wake = t + MAX_WAIT_S * self.speed if due is None else due
            wait = min(MAX_WAIT_S, max(0.0, (wake - t) / self.speed))
            if replying:
                wait = min(wait, reply_until - time.monotonic())
            if link.connected:
                self.pty.wait(wait)
            else:
                time.sleep(max(0.0, wait))

    def finish(self) -> None:
        """Let the physics reach the board's time and what the board has started (a rest that a client's leaving
        began: its servos off come after the move), at most CATCH_UP_S of wall time; end the walk under way."""
        t = max(self.clock(), self.robot.pending_until + 2 * self.robot.dt)  # the step that starts past it
        deadline = time.monotonic() + CATCH_UP_S
        while self.robot.t + self.robot.dt <= t and time.monotonic() < deadline:
            self.robot.advance_to(t, 200)
        self.robot.finish()

    def report(self) -> dict[str, object]:
        """What the robot did and what the board received, as plain data (the JSON report)."""
        c = self.board.counters
        tokens = Counter(m.token for m in self.board.messages)
        return {
            "board": {
                "name": self.identity.rules.name,
                "model": self.identity.model,
                "firmware": self.identity.version,
                "port": self.path,
                "speed": self.speed,
            },
            "time": {
                "board_s": round(self.clock(), 4),
                "sim_s": round(self.robot.t, 4),
                "max_physics_lag_s": round(self.max_lag_s, 4),
                "worst_late_command_s": round(self.robot.late_s, 4),
                "loop_stalls": len(self.stalls),
                "loop_stall_s": round(sum(d for _, d in self.stalls), 4),
                "longest_loop_stall_s": round(max((d for _, d in self.stalls), default=0.0), 4),
            },
            "robot": self.robot.summary(),
            "frames": {
                "received": c.frames_received,
                "played": c.frames_played,
                "merged": c.frames_merged,
                "cut_short": c.frames_cut_short,
                "echoes_dropped": c.echoes_dropped,
                "host_wait_s": round(c.host_wait_s, 4),
            },
            "serial": {
                "bytes_received": c.bytes_received,
                "bytes_lost": c.lost_bytes,
                "bytes_not_delivered": self.pty.dropped_output,
                "overflows": c.overflows,
                "imu_lines": self.board.imu_lines,
                "unknown_tokens": c.unknown_tokens,
                "unknown_skills": c.unknown_skills,
                "resets": c.resets,
                "commands": dict(sorted(tokens.items())),
                **asdict(self.link.events),
            },
            "state": {
                "gyro_balance": self.board.gyro_on,
                "resting": self.robot.resting,
                "playing": self.board.playing.name if self.board.playing is not None else None,
                "client_connected": self.link.connected,
            },
            "faults": {
                k: (sorted(v) if isinstance(v, frozenset) else v) for k, v in asdict(self.options.faults).items()
            },
            "stopped_by": self.stopped_by,
        }

    def write_gif(self, path: Path) -> int:
        """Draw the poses kept (at ``gif_fps``) and write them to ``path`` as a GIF, once the run is over; the number
        of frames. ValueError if none were kept or the video was not asked for."""
        recorder = self.robot.recorder
        if recorder is None or not recorder.poses:
            raise ValueError("no poses were kept for a GIF (the robot was never sensed, or --gif was not given)")
        world = self.robot.world
        frames = render_poses(world.robot_cfg, world.sim_cfg, list(recorder.poses), *GIF_SIZE)
        write_gif(frames, self.gif_fps, path)
        return len(frames)

    def write_video(self, path: Path) -> int:
        """Film the poses kept from straight above, the marker (:data:`VIDEO_MARKER_MM`) on the robot's back over a
        textured floor, and write them to ``path`` as an MP4 at ``gif_fps``; the number of frames. ValueError if
        none were kept or the video was not asked for."""
        recorder = self.robot.recorder
        if recorder is None or not recorder.poses or not self.options.film:
            raise ValueError("no poses were kept for a video (the robot was never sensed, or --video was not given)")
        world = self.robot.world
        decal_m = VIDEO_MARKER_MM / 1000.0 * (CELLS + 2 * QUIET_CELLS) / CELLS  # the marker with its white margin
        with tempfile.TemporaryDirectory() as tmp:
            marker, floor = Path(tmp) / "marker.png", Path(tmp) / "floor.png"
            iio.imwrite(marker, marker_image(32))
            iio.imwrite(floor, floor_texture(self.options.seed))
            frames = render_top_down(
                world.robot_cfg, world.sim_cfg, list(recorder.poses), *VIDEO_SIZE, marker, decal_m, floor
            )
        write_mp4(frames, self.gif_fps, path)
        return len(frames)

    @staticmethod
    def video_marker() -> str:
        return f"ArUco {DICTIONARY} id {MARKER_ID}, {VIDEO_MARKER_MM:g} mm"

    def close(self) -> None:
        self.pty.close()
        with contextlib.suppress(Exception):
            self.robot.close()


def write_report(report: dict[str, object], path: Path) -> None:
    """Write ``report`` as JSON to ``path`` atomically (a reader never sees half a file)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(report, indent=2) + "\n")
    os.replace(tmp, path)
