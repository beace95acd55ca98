"""``python -m bittle.virtual`` end to end: the replay against the virtual Bittle walks as the sweep said and keeps the
pace the dry run predicts; plain pyserial clients; a client that leaves; garbage, over-long lines, unknown tokens;
signals; bad command lines; the faults it injects. Each virtual Bittle runs in its own process, as a user runs it."""

import dataclasses
import os
import re
import signal
import subprocess
import sys
import time

import imageio.v3 as iio
import numpy as np
import pytest
import serial
from support import BITTLE, resolved_config, wait_until
from virtual_support import command, cpu_wait_s, open_client, query, read_until, virtual

from bittle import cli
from bittle.config_file import load_config
from bittle.link import LinkTiming
from bittle.plan import make_plan
from bittle.replay import ReplaySession
from bittle.virtual import cli as virtual_cli
from bittle.virtual.app import Options, robot_spec
from bittle.virtual.board import Board
from bittle.virtual.robot import Robot
from bittle.virtual.rules import Identity
from opencat.postures import posture
from sweep import run_trial

VIRTUAL_LINK = LinkTiming(
    boot_timeout_s=3.0,  # the NyBoard's banner comes --boot-s 0.3 after the port opens
    query_timeout_s=3.0,
    skill_timeout_s=3.0,
    echo_timeout_s=2.0,
    silence_limit_s=4.0,
    rest_timeout_s=2.0,
)
"""Timeouts for a virtual board on a loaded machine: a reply is waited for longer than a stall."""
BIBOARD_LINK = dataclasses.replace(VIRTUAL_LINK, boot_timeout_s=0.5)
"""A BiBoard does not reset when the port opens, so no banner comes and the replay waits its boot timeout out
before it sends '?': half a second of that is enough to show it waits (the NyBoard's 3 s are for its banner)."""


def link_for(board: str) -> LinkTiming:
    return BIBOARD_LINK if board == "biboard" else VIRTUAL_LINK


DISTANCE_TOLERANCE = 0.15
"""The walked distance within +-15 % of the sweep's own trial of the config and seed."""
RATE_TOLERANCE = 0.10
"""The stream's achieved frame rate within +-10 % of the dry run's prediction."""
HOST_SHARE = 0.03
"""A streamed gait is only as the sweep said when each frame leaves as its echo comes: later, and the stream sends
other frames, bigger moves, and the walk is another gait. So the rate and the distance are compared when the
host's latency between an echo and the next frame stays under this share of the stream (docs/guide/virtual.md,
"Timings behind the loop's constants"). The board's own count of that time (``frames.host_wait_s``) holds the stream's
waits for a frame to fall due too (the board was ready before the plan's next frame), which the dry run counts and
the stream reports (``early_s``)."""
STREAM_ATTEMPTS = {"biboard": 3, "nyboard": 3}
"""Replays of the stream before its distance is judged. Which frames a stream sends depends on when each echo comes
back, to a fraction of a millisecond, and the streamed walk is a draw among the gaits those frames make (the sweep's
own trial draws alike when the pass time moves a little). Up to three replays keep the +-15 % check and fail only a
replay that is off every time (docs/guide/virtual.md, "Timings behind the loop's constants")."""
CPU_WAIT_SHARE = 0.02
"""A host's latency over HOST_SHARE is the machine's, and skips the comparisons, when the replay and the virtual
board waited, runnable, for a CPU that other jobs held (the kernel's run-queue waits of the two processes over the
session) for more than this share of the stream; without such waits it fails."""
STILL = 0.2
"""A robot that stopped moves, in the second after its rest, less than this share of the distance it walked per
second (it settles as it folds down)."""
QUIET = lambda _s: None  # noqa: E731


def last_walk(report: dict, kind: str) -> dict:
    walks = [w for w in report["robot"]["walks"] if w["kind"] == kind]
    assert walks, report["robot"]["walks"]
    return walks[-1]


# ---------------------------------------------------------------------------------------------- the replay, streamed
@pytest.mark.slow
@pytest.mark.parametrize("board", ["biboard", "nyboard"])
def test_the_streamed_replay_walks_as_the_sweep_said_at_the_pace_the_dry_run_predicts(board, tmp_path):
    config_file = resolved_config(tmp_path / "best.yaml", [*BITTLE, f"robot.board.name={board}"])
    config = load_config(config_file)
    duration = config["trial"]["duration_s"]
    plan = make_plan(config, rate_hz=50.0, duration_s=duration)
    trial = run_trial(config, plan.seed)  # the sweep's own trial of this config and seed
    assert trial["status"] == "ok", trial["error"]
    walked: list[float] = []  # the distances of the replays so far, m
    for attempt in range(STREAM_ATTEMPTS[board]):
        try:
            walked.append(_streamed_replay(board, plan, trial, tmp_path / f"attempt-{attempt}"))
        except pytest.skip.Exception as exc:
            if not walked:
                raise
            pytest.skip(f"the replays before walked {walked} m against the trial's {trial['distance_m']:.3f} m; {exc}")
        if abs(walked[-1] / trial["distance_m"] - 1) <= DISTANCE_TOLERANCE:
            return
    pytest.fail(f"every replay walked more than 15 % off the trial's {trial['distance_m']:.3f} m: {walked} m")


def _streamed_replay(board: str, plan, trial: dict, tmp_path) -> float:
    """One replay of ``plan`` streamed to a virtual ``board``: every check but the distance's; the distance walked."""
    tmp_path.mkdir()
    args = ("--board", board, "--boot-s", "0.3", "--seed", str(plan.seed))  # the trial's seed draws kbalance's shift
    with virtual(tmp_path, *args) as v:
        waited = cpu_wait_s(), cpu_wait_s(v.proc.pid)
        stream = ReplaySession(plan, v.port, timing=link_for(board), out=QUIET).run()
        waits = [
            now - before if None not in (now, before) else None
            for now, before in zip((cpu_wait_s(), cpu_wait_s(v.proc.pid)), waited, strict=True)
        ]
        report = v.stop()
    walk = last_walk(report, "stream")
    distance, expected = walk["distance_m"], trial["distance_m"]
    predicted, achieved = stream.predicted_hz, stream.achieved_hz
    span = stream.last_send_s - stream.first_send_s
    # the time between an echo and its next frame: the stream's waits for a frame to fall due, and the host's latency
    # (the replay's work, the pty, and whatever another job on the cores took from either process)
    host = report["frames"]["host_wait_s"]
    latency = host - stream.early_s
    paced = (stream.frames_sent - 1) / (span - host)  # the board's own pace: its moves only
    cpu = "an unknown time" if None in waits else f"{waits[0]:.3f} s the replay, {waits[1]:.3f} s the virtual board"
    print(
        f"\n{board}: walked {distance:.3f} m, the sweep's trial {expected:.3f} m ({distance / expected - 1:+.1%}); "
        f"frames at {achieved:.2f} Hz, the dry run predicts {predicted:.2f} Hz ({achieved / predicted - 1:+.1%}); "
        f"the board's own pace {paced:.2f} Hz ({paced / predicted - 1:+.1%}); {stream.frames_sent} sent, "
        f"{stream.skipped} skipped; the host's latency {latency:.3f} s ({latency / span:.1%}), waits for frames due "
        f"{stream.early_s:.3f} s; waited for a CPU: {cpu}; "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    assert achieved <= (1 + RATE_TOLERANCE) * predicted, (achieved, predicted)  # a host only slows a stream down
    # every frame the host sent ran alone, as a move, and none fell
    frames = report["frames"]
    assert frames["received"] == frames["played"] == stream.frames_sent == walk["frames"]
    assert frames["merged"] == 0 and stream.echo_misses == 0 and report["robot"]["falls"] == 0
    assert report["serial"]["commands"]["d"] == 1, report["serial"]["commands"]
    assert report["state"]["resting"], (report["state"], report["robot"]["walks"][-1], report["time"])
    waited = sum(waits) if None not in waits else None
    if latency > HOST_SHARE * span:  # which frames a stream sends depends on when each echo comes back
        assert waited is None or waited > CPU_WAIT_SHARE * span, (
            f"the host's latency took {latency:.3f} s of the {span:.1f} s stream, and the two processes did not wait "
            f"for a CPU ({cpu})"
        )
        pytest.skip(
            f"rate, pace and distance not compared: the host's frames came {latency:.2f} s after their echoes in "
            f"all ({latency / span:.1%} of the {span:.1f} s stream), and the replay and the virtual board waited "
            f"{cpu} for a CPU that other jobs held (load average {os.getloadavg()[0]:.1f}); walked {distance:.3f} m, "
            f"the trial {expected:.3f} m; {achieved:.2f} Hz, predicted {predicted:.2f} Hz, the board's own pace "
            f"{paced:.2f} Hz"
        )
    assert abs(paced / predicted - 1) <= RATE_TOLERANCE, (paced, predicted)
    assert abs(achieved / predicted - 1) <= RATE_TOLERANCE, (achieved, predicted)
    return distance


# ---------------------------------------------------------------------------------------------- the replay, as a skill
START = ("--start", "balance")
"""The robot found standing, as the sweep's trial spawns it (a BiBoard does not reset when the port opens; a NyBoard
does, and rests): the gait played on the board depends on its start (the BiBoard's walks 2.6 m or 1.0 m by how it
stood up), and this compares the board's play, not a stand-up the trial does not have."""
SKILL_SPEED = 8.0
"""The virtual board plays an uploaded skill on its own: at eight times real time, the replay's wait of --duration
s is an eighth of the board's (the robot's) time."""


@pytest.mark.slow
@pytest.mark.parametrize("board", ["biboard", "nyboard"])
def test_the_replay_as_a_skill_walks_as_the_sweep_said(board, tmp_path, capsys):
    # the skill sweep's best (experiment=bittle_skill: grid=bittle robot.delivery=skill's best cell), whose walk is
    # steady across starts (1.86-1.87 BL/s over 5 seeds); the streamed best played as a skill is not (0.50-1.29)
    overrides = ["experiment=bittle_skill", f"robot.board.name={board}"]
    config_file = resolved_config(tmp_path / "best.yaml", overrides)
    config = load_config(config_file)
    duration = config["trial"]["duration_s"]
    seed = make_plan(config, 50.0, duration).seed
    trial = run_trial(config, seed)  # the sweep's own trial: played on the board
    assert trial["status"] == "ok", trial["error"]
    # the trial's seed draws the virtual kbalance's shift as it drew the trial's (the gait is that sensitive)
    args = ("--board", board, "--boot-s", "0.3", "--speed", str(SKILL_SPEED), "--seed", str(seed), *START)
    with virtual(tmp_path, *args) as v:
        wall = duration / SKILL_SPEED
        replay = ["replay", str(config_file), "--port", v.port, "--duration", f"{wall:g}"]
        code = cli.main(replay, timing=link_for(board))
        report = v.stop()
    out = capsys.readouterr().out
    assert code == 0, out
    walk = last_walk(report, "skill")
    distance, expected = walk["distance_m"], trial["distance_m"]
    print(
        f"\n{board}, as a skill: walked {distance:.3f} m in {walk['duration_s']:.2f} s, "
        f"the sweep's trial {expected:.3f} m "
        f"({distance / expected - 1:+.1%}); {walk['frames']} gait frames"
    )
    assert abs(distance / expected - 1) <= DISTANCE_TOLERANCE, (distance, expected, walk)
    assert report["serial"]["commands"]["K"] == 1 and report["frames"]["received"] == 0  # one upload, no stream
    assert report["robot"]["falls"] == 0 and report["state"]["resting"]


# ---------------------------------------------------------------------------------------------- plain pyserial clients
def test_a_petoi_style_client_walks_the_robot_forward_and_stops_it(tmp_path):
    with virtual(tmp_path, "--board", "biboard", "--speed", "2") as v:
        client = open_client(v.port)  # as Petoi's serial tool: open, send a token, read until its echo
        command(client, b"kbalance\n", "k")
        command(client, b"kwkF\n", "k")
        walking = time.monotonic()
        wait_until(lambda: time.monotonic() > walking + 1.5, 5, "1.5 s of walking (3 s of the robot's)")
        command(client, b"d\n", "d")
        rested = wait_until(lambda: (r := query(client))["state"]["resting"] and r, 10, "the robot resting")
        later = wait_until(
            lambda: (r := query(client))["time"]["sim_s"] > rested["time"]["sim_s"] + 1.0 and r,
            10,
            "a second more of the robot",
        )
        client.close()
        v.stop()
    walk = last_walk(later, "skill")
    assert walk["name"] == "wkF" and walk["frames"] > 100  # 3 s of 12 ms frames
    assert walk["distance_m"] > 0.1 and abs(walk["lateral_m"]) < 0.5 * walk["distance_m"], walk  # forward
    moved = np.linalg.norm(np.subtract(later["robot"]["position_m"], rested["robot"]["position_m"]))
    speed = walk["distance_m"] / walk["duration_s"]  # m/s while it walked
    assert moved < STILL * speed * 1.0 and later["robot"]["falls"] == 0, (moved, speed)  # and stopped


def test_a_client_that_leaves_mid_walk_leaves_the_robot_resting(tmp_path):
    with virtual(tmp_path, "--board", "biboard") as v:
        client = open_client(v.port)
        command(client, b"kbalance\n", "k")
        command(client, b"gb\n", "g")  # gyro balance off (BiBoard from 241101)
        start = posture("balance")
        for k in range(30):  # a stream of frames swinging the shoulders, one in flight
            angles = start.copy()
            angles[8:12] = 30 + round(15 * np.sin(k / 3))
            command(client, b"L" + bytes(a & 0xFF for a in angles) + b"~", "L")
        client.close()  # gone, without a d
        time.sleep(0.3)  # the board notices the hang-up within a pass of its loop (ms); the rest takes ~0.4 s
        client = open_client(v.port)
        first = wait_until(lambda: (r := query(client))["state"]["resting"] and r, 10, "the robot resting")
        later = wait_until(
            lambda: (r := query(client))["time"]["sim_s"] > first["time"]["sim_s"] + 0.5 and r,
            10,
            "half a second more of the robot",
        )
        client.close()
        report = v.stop()
    assert first["serial"]["rests_on_disconnect"] == 1 and first["serial"]["disconnects"] == 1
    assert first["robot"]["walks"][-1]["frames"] == 30  # the stream ended when the client left
    moved = np.linalg.norm(np.subtract(later["robot"]["position_m"], first["robot"]["position_m"])[:2])
    assert moved < 0.01, moved  # resting, folded down: it does not walk on with no one there (a stream walks ~9 cm/s)
    assert not later["robot"]["servos_on"]  # and its servos are off, as shutServos() leaves them
    assert report["serial"]["commands"].get("d", 0) == 0  # the rest came from the hang-up, not from a client


def test_garbage_over_long_lines_and_unknown_tokens_are_answered_as_the_firmware_does(tmp_path):
    rng = np.random.default_rng(7)
    with virtual(tmp_path, "--board", "nyboard", "--boot-s", "0.2") as v:
        client = open_client(v.port)
        read_until(client, lambda line: line == "Ready!", 10, "the NyBoard's banner after the port opened")
        assert command(client, b"xq\n", "x") == ["x"]  # an unknown token: echoed as it came
        assert command(client, b"kjump\n", "k") == ["?jump", "k"]  # an unknown skill
        lines = command(client, b"m" + b"8 1 " * 200 + b"\n", "k", 15)  # 800 bytes: past the 467-byte buffer
        assert lines[0] == "OVF" and lines[1] == "m"  # then kup's echo
        client.write(bytes(rng.integers(0, 256, 300, dtype=np.uint8).tolist()))  # garbage
        client.write(b"\n~\n")  # end whatever command the garbage began
        time.sleep(0.5)  # a K or b in the garbage waits 200 ms for more bytes
        client.reset_input_buffer()
        # still there, and answering
        seen = wait_until(lambda: _query_reply(client), 20, "a reply to '?' after the garbage")
        assert seen[-3:] == ["Bittle", "N_250224", "?"]
        report = query(client)
        client.close()
        v.stop()
    assert report["serial"]["overflows"] >= 1 and report["serial"]["unknown_tokens"] >= 1
    assert report["serial"]["unknown_skills"] >= 1


def _query_reply(client) -> list[str] | None:
    client.write(b"?\n")
    try:
        return read_until(client, lambda line: line == "?", 2, "the echo of '?'")
    except AssertionError:
        return None


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_closes_the_port_and_writes_the_report(tmp_path, sig):
    with virtual(tmp_path, "--board", "biboard") as v:
        client = open_client(v.port)
        command(client, b"kbalance\n", "k")
        report = v.stop(sig)
        with pytest.raises(serial.SerialException):  # the line is gone
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                client.read(1)
                client.write(b"?\n")
        client.close()
    assert report["stopped_by"] == signal.Signals(sig).name
    assert report["serial"]["commands"] == {"k": 1} and report["serial"]["connects"] == 1
    assert "stopped (" in v.last_line and "walked" in v.last_line


@pytest.mark.slow
def test_the_speed_factor_scales_the_boards_timings(tmp_path):
    with virtual(tmp_path, "--board", "biboard", "--speed", "4") as v:
        client = open_client(v.port)
        start = time.monotonic()
        command(client, b"kbalance\n", "k")  # from rest: about 44 passes of 8 ms, 0.36 s at real time
        took = time.monotonic() - start
        first, t1 = query(client), time.monotonic()
        wait_until(lambda: time.monotonic() > t1 + 1.0, 5, "a second of wall time")
        second, t2 = query(client), time.monotonic()
        client.close()
        v.stop()
    assert took < 0.25, took  # four times faster than real time (0.09 s), with room for a loaded machine
    ratio = (second["time"]["board_s"] - first["time"]["board_s"]) / (t2 - t1)
    assert 3.5 < ratio < 4.5, ratio  # board time runs at four times the wall clock (the queries' own time aside)


# ---------------------------------------------------------------------------------------------- servos off
@pytest.mark.slow
def test_the_servos_go_limp_after_a_rest_and_the_next_command_powers_them():
    # d and krest make the same move (the same seed draws the same shift); d then shuts the servos (src/reaction.h,
    # case T_REST: loadFrame("rest"), shutServos()), krest holds the posture
    spec = robot_spec(Options(board="biboard"))
    robots = {token: Robot(spec.robot, spec.sim) for token in (b"d\n", b"krest\n")}
    try:
        boards = {}
        for token, robot in robots.items():
            board = boards[token] = Board(Identity.of("Bittle X", "B10_250712"), motion=robot, seed=3)
            board.feed(b"kbalance\n", 0.0)
            board.run(1.0)
            robot.advance_to(2.0, 10**6)
            board.feed(token, 2.0)
            board.run(2.1)  # read: the move to rest under way
        done = [max(at for at, _ in board.take_output(5.0)) for board in boards.values()]
        assert done[0] == done[1]  # one move
        limp, held = robots.values()
        for robot in robots.values():
            robot.advance_to(done[0] - 0.02, 10**6)
        assert limp.world.powered and not limp.resting  # not before the move is done
        for robot in robots.values():
            robot.advance_to(done[0] + 1.0, 10**6)
        assert not limp.world.powered and limp.resting and held.world.powered
        assert limp.pose.pos[2] < held.pose.pos[2] - 0.005, (limp.pose.pos, held.pose.pos)  # it sank, limp
        boards[b"d\n"].feed(b"kbalance\n", done[0] + 1.0)  # any command drives the servos again
        boards[b"d\n"].run(done[0] + 3.0)
        limp.advance_to(done[0] + 3.0, 10**6)
        assert limp.world.powered and limp.pose.pos[2] > held.pose.pos[2] + 0.03  # standing
    finally:
        for robot in robots.values():
            robot.close()


# ---------------------------------------------------------------------------------------------- the GIF
@pytest.mark.slow
def test_the_gif_shows_what_the_robot_did_at_the_robots_pace(tmp_path):
    gif = tmp_path / "walk.gif"
    with virtual(tmp_path, "--board", "biboard", "--speed", "4", "--start", "balance", "--gif", str(gif)) as v:
        client = open_client(v.port)
        command(client, b"kwkF\n", "k")
        walking = time.monotonic()
        wait_until(lambda: time.monotonic() > walking + 0.5, 5, "half a second of walking (2 s of the robot's)")
        client.close()
        report = v.stop()
    fps = 12.5  # the robot is sensed at 50 Hz (sim.dt 1 ms, control_every 20): every 4th pose, under GIF_MAX_FPS
    drawn = int(re.search(rf"wrote {re.escape(str(gif))}: (\d+) frames at 12.5 fps", v.proc_out)[1])
    assert abs(drawn - report["time"]["sim_s"] * fps) <= 2, (drawn, report["time"])  # the whole run, at that rate
    frames = iio.imread(gif, index=None)  # the GIF writer merges a frame that repeats the one before into it
    assert iio.immeta(gif)["duration"] == 1000 / fps  # ms a frame: the GIF plays at the robot's pace
    assert frames.shape[1:] == (240, 320, 3) and report["robot"]["walks"][-1]["distance_m"] > 0.05
    changes = [np.abs(a.astype(int) - b).mean() for a, b in zip(frames[:-1], frames[1:], strict=True)]
    assert len(frames) >= drawn // 2 and min(changes) > 0.1, (len(frames), drawn, changes)  # it walked


# ---------------------------------------------------------------------------------------------- bad command lines
@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--report", "/no/such/folder/r.json"], "folder /no/such/folder does not exist"),
        (["--gif", "/no/such/folder/v.gif"], "folder /no/such/folder does not exist"),
        (["--speed", "0"], "--speed must be in (0, 100]"),
        (["cpg.omega_swing=3"], "robot.*=VALUE or sim.*=VALUE"),
        (["robot.motor.force_nmm=1"], "robot.motor.force_nmm"),
        (["--firmware", "X_250101"], "firmware version must read as OpenCat's"),
        (["--seed", "-1"], "--seed must be a whole number >= 0, got -1"),
        (["--board", "nyboard", "--firmware", "B10_241013"], "--firmware B10_241013 is a biboard version"),
    ],
)
def test_bad_command_lines_are_one_line_and_open_nothing(args, says, capsys):
    # refused before any port or signal handler (in this process: no interpreter's start to wait for)
    assert virtual_cli.main(args) == virtual_cli.EXIT_USAGE
    out, err = capsys.readouterr()
    assert len(err.splitlines()) == 1 and says in err and out == "", (out, err)  # no port was opened


def test_a_firmware_of_the_other_board_is_one_line_from_the_process_and_opens_nothing():
    args = ["--board", "nyboard", "--firmware", "B10_250712"]
    proc = subprocess.run([sys.executable, "-m", "bittle.virtual", *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == virtual_cli.EXIT_USAGE, proc.stdout + proc.stderr
    err = [line for line in proc.stderr.splitlines() if line and not line.startswith("pybullet build")]
    assert len(err) == 1 and "is a biboard version" in err[0] and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stdout == ""  # no port was opened, and PyBullet's own prints stay off the port's line


def test_a_refused_command_line_leaves_no_report_file(tmp_path, capsys):
    report = tmp_path / "r.json"
    assert virtual_cli.main(["--report", str(report), "robot.motor.force_nmm=1"]) == virtual_cli.EXIT_USAGE
    assert "robot.motor.force_nmm" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # no empty report left behind by the check that it can be written


@pytest.mark.slow
def test_a_killed_virtual_bittle_leaves_no_empty_report(tmp_path):
    with virtual(tmp_path) as v:  # up: its port printed
        v.proc.kill()
        v.proc.wait(10)
    assert not v.report_path.exists()  # the report is written whole at exit, or not at all


def test_a_link_to_the_port_is_there_while_it_runs_and_gone_after(tmp_path):
    link = tmp_path / "ttyUSB0"  # where Petoi's tools look (/dev/ttyUSB*: root), here in a folder of the test's
    os.symlink("/dev/pts/no-such-port", link)  # a link a killed run left: replaced
    with virtual(tmp_path, "--link", str(link)) as v:
        assert link.is_symlink() and os.readlink(link) == v.port and str(link) in v.info
        client = open_client(str(link))  # a client that knows only the link's name
        assert command(client, b"?\n", "?")[-3:] == ["Bittle X", "B10_250712", "?"]
        client.close()
        v.stop(signal.SIGTERM)
    assert not os.path.lexists(link)


@pytest.mark.slow
def test_ctrl_c_removes_the_link_too(tmp_path):
    link = tmp_path / "ttyUSB0"
    with virtual(tmp_path, "--link", str(link)) as v:
        assert link.is_symlink()
        v.stop(signal.SIGINT)
    assert not os.path.lexists(link)


def test_a_link_over_a_file_is_refused_and_the_file_kept(tmp_path, capsys):
    taken = tmp_path / "ttyUSB0"
    taken.write_text("not a port")
    assert virtual_cli.main(["--link", str(taken)]) == virtual_cli.EXIT_USAGE
    out, err = capsys.readouterr()
    assert f"--link {taken} exists and is not a link" in err and len(err.splitlines()) == 1 and out == "", err
    assert taken.read_text() == "not a port"


# ---------------------------------------------------------------------------------------------- faults
@pytest.fixture(scope="module")
def short_plan(tmp_path_factory):
    path = resolved_config(tmp_path_factory.mktemp("virtual") / "best.yaml", BITTLE)
    return path, make_plan(load_config(path), rate_hz=50.0, duration_s=1.5)


@pytest.mark.slow
def test_a_dropped_echo_costs_the_replay_one_timeout(tmp_path, short_plan):
    _, plan = short_plan
    timing = dataclasses.replace(BIBOARD_LINK, echo_timeout_s=0.3)
    with virtual(tmp_path, "--drop-echo", "5") as v:
        stream = ReplaySession(plan, v.port, timing=timing, out=QUIET).run()
        report = v.stop()
    assert stream.echo_misses == 1 and report["frames"]["echoes_dropped"] == 1


def test_a_reset_mid_stream_stops_the_replay_and_rests_the_robot(tmp_path, short_plan, capsys):
    config_file, _ = short_plan
    with virtual(tmp_path, "--board", "nyboard", "--boot-s", "0.3", "--reset-after", "10") as v:
        code = cli.main(["replay", str(config_file), "--port", v.port, "--duration", "3"], timing=VIRTUAL_LINK)
        report = v.stop()
    assert code == cli.EXIT_FAULT
    assert "the board reset during the stream" in capsys.readouterr().err
    assert report["frames"]["played"] == 10 and report["serial"]["resets"] >= 3  # power-on, open, brown-out
    assert report["state"]["resting"]


@pytest.mark.slow
def test_old_biboard_gyro_semantics_are_handled_by_the_replay(tmp_path, short_plan, capsys):
    config_file, _ = short_plan
    with virtual(tmp_path, "--board", "biboard", "--firmware", "B10_241013") as v:
        code = cli.main(["replay", str(config_file), "--port", v.port, "--duration", "0.5"], timing=BIBOARD_LINK)
        report = v.stop()
    assert code == 0
    assert "gyro balance off (G: echo g)" in capsys.readouterr().out
    assert "g" not in report["serial"]["commands"]  # gb would only have toggled the fineness there


def test_a_silent_board_is_refused_within_the_query_timeouts(tmp_path, short_plan, capsys):
    config_file, _ = short_plan
    timing = dataclasses.replace(VIRTUAL_LINK, boot_timeout_s=0.2, query_timeout_s=0.5)
    with virtual(tmp_path, "--silent-query") as v:
        start = time.monotonic()
        code = cli.main(["replay", str(config_file), "--port", v.port], timing=timing)
        took = time.monotonic() - start
        v.stop()
    # boot 0.2 s and two '?' of 0.5 s: 1.2 s, where VIRTUAL_LINK's own timeouts take 9 s (a loaded machine adds)
    assert code == cli.EXIT_FAULT and took < 7, took
    assert "no reply to '?'" in capsys.readouterr().err


def test_byte_gaps_as_over_bluetooth_cut_frames_short(tmp_path):
    angles = posture("balance")
    angles[8] = ord("G")  # 71 deg: after the cut, this angle byte is read as the token G (gyro balance toggled)
    with virtual(tmp_path, "--board", "nyboard", "--boot-s", "0.2", "--byte-gaps", "9:30") as v:
        client = open_client(v.port)
        read_until(client, lambda line: line == "Ready!", 10, "the NyBoard's banner")
        client.write(b"L" + bytes(angles.tolist()) + b"~")  # a pause after its 9th byte: token and 8 angles
        lines = read_until(client, lambda line: line == "g", 5, "the frame's tail read as the command G")
        report = query(client)
        client.close()
        v.stop()
    assert lines[0] == "L" and report["frames"]["cut_short"] == 1 and not report["state"]["gyro_balance"]


def test_a_full_nyboard_receive_buffer_loses_bytes(tmp_path):
    with virtual(tmp_path, "--board", "nyboard", "--boot-s", "0.2", "--uart-bytes", "20") as v:
        client = open_client(v.port)
        read_until(client, lambda line: line == "Ready!", 10, "the NyBoard's banner")
        client.write(b"kbalance\n")  # a long move from rest; meanwhile three frames arrive
        time.sleep(0.05)
        client.write(b"".join(b"L" + bytes(posture("balance").tolist()) + b"~" for _ in range(3)))
        read_until(client, lambda line: line == "L", 5, "the echo of the frame that fit")
        report = query(client)
        client.close()
        v.stop()
    assert report["serial"]["bytes_lost"] == 3 * 18 - 20
