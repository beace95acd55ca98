"""The gait as a skill on the board: ``bittle replay --as-skill`` uploads the sweep's own table with ``K`` against a
fake board that reads it as the firmware does (tests/fake_board.py); ``bittle export`` writes it as a C array that
``controller.instinct`` reads back; bad input exits 2 with nothing sent."""

import signal
import threading
import time

import numpy as np
import pytest
from fake_board import FakeBoard
from support import FAST_LINK, replay, wait_until

from bittle import cli
from bittle.config_file import load_config
from bittle.skill_plan import skill_plan
from opencat import protocol
from opencat.imu import imu_print
from opencat.versions import parse_version
from sweep import compose_config, trial_spec

BITTLE = ["robot=bittle"]


def one_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line]
    assert "Traceback" not in err
    return lines[-1]


@pytest.mark.parametrize(("version", "board", "echo"), [("N_250224", "nyboard", "k"), ("B10_250712", "biboard", "K")])
def test_as_skill_uploads_the_sweeps_table_for_the_board_that_answers_and_rests_after(
    bittle_config_file, version, board, echo, capsys
):
    with FakeBoard(model="Bittle X" if board == "biboard" else "Bittle", version=version) as fake:
        code = replay(bittle_config_file, fake.port, "--as-skill", "--duration", "0.5")
        wait_until(fake.settled, 5, "the board to have run the last command")
    assert code == cli.EXIT_OK, capsys.readouterr().err
    tokens = fake.tokens()
    assert tokens[0] == "?" and tokens[1] == "k" and tokens[-1] == "d"  # the safe sequence, then rest
    uploads = [m for m in fake.messages if m.token == "K"]
    assert len(uploads) == 1 and fake.frames() == []  # one upload, no stream
    want = skill_plan(load_config(bittle_config_file), board)
    assert uploads[0].skill == want.array  # what the board stored is what the sweep's trial plays
    assert not uploads[0].gyro_on  # robot.board.balance false: balance off (and confirmed) before the upload
    out = capsys.readouterr().out
    assert f"skill uploaded and confirmed (echo {echo!r})" in out and f"predicted cycle on the {board}" in out


def test_ctrl_c_while_the_board_plays_rests_it(bittle_config_file, capsys):
    with FakeBoard() as fake:

        def interrupt_once_playing():
            wait_until(lambda: fake.playing is not None, 20, "the board to play the uploaded skill")
            time.sleep(0.2)
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

        threading.Thread(target=interrupt_once_playing, daemon=True).start()
        code = replay(bittle_config_file, fake.port, "--as-skill", "--duration", "30")
        wait_until(fake.settled, 5, "the board to have run the rest")
    assert code == cli.EXIT_INTERRUPTED
    assert fake.tokens()[-1] == "d" and fake.playing is None
    assert "robot sent to rest (d)" in one_line(capsys.readouterr().err)


def test_a_skill_over_the_boards_buffer_is_refused_before_the_port_opens(config_file, capsys):
    slow = config_file([*BITTLE, "cpg.omega_scale=1", "cpg.gamma=0.5"])  # 59 frames at the NyBoard's 30 ms
    with FakeBoard(version="N_250224") as fake:
        code = replay(slow, fake.port, "--as-skill", "--board", "nyboard", "--duration", "0.5")
    assert code == cli.EXIT_USAGE and fake.messages == []
    err = one_line(capsys.readouterr().err)
    assert "59 frames" in err and "command buffer of 467 bytes" in err and "at most 57 gait frames" in err


def test_a_board_other_than_the_one_asked_for_gets_nothing(bittle_config_file, capsys):
    with FakeBoard(version="N_250224") as fake:
        code = replay(bittle_config_file, fake.port, "--as-skill", "--board", "biboard", "--duration", "0.5")
    assert code == cli.EXIT_USAGE and fake.tokens() == ["?"]  # asked who it is, then nothing
    assert "no skill for the nyboard: not planned; robot untouched" in one_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    ("overrides", "extra", "message"),
    [
        (["controller=cpg_feedback"], (), "closes its loop through the robot's senses, but the board plays a fixed"),
        ([], ("--rate", "30"), "--rate does not apply to --as-skill: the board plays the table at its own pace"),
        ([], ("--seed", "3"), "--seed does not apply to --as-skill"),
        (["robot.board.run_delay_ms=-1"], (), "robot.board.run_delay_ms must be a whole number of ms within 0..20"),
    ],
)
def test_bad_skill_replays_exit_2_with_nothing_sent(config_file, overrides, extra, message, capsys):
    path = config_file([*BITTLE, *overrides])
    with FakeBoard() as fake:
        code = replay(path, fake.port, "--as-skill", *extra)
    assert code == cli.EXIT_USAGE and fake.messages == []
    assert message in one_line(capsys.readouterr().err)


def test_the_dry_run_writes_the_table_and_its_predicted_cycle(bittle_config_file, tmp_path, capsys):
    path = tmp_path / "skill.h"
    assert (
        cli.main(["replay", str(bittle_config_file), "--as-skill", "--board", "nyboard", "--dry-run", str(path)]) == 0
    )
    out = capsys.readouterr().out
    text = path.read_text()
    plan = skill_plan(load_config(bittle_config_file), "nyboard")
    assert f"predicted cycle on the nyboard: {plan.skill.gait_cycle_s:.3f} s" in text and "predicted cycle" in out
    assert f"const int8_t cpgF[] PROGMEM = {{\n{plan.array[0]}, 0, 0, 1," in text


@pytest.mark.parametrize("board", ["biboard", "nyboard"])
def test_an_exported_skill_reads_back_as_controller_instinct(bittle_config_file, tmp_path, board):
    out = tmp_path / f"Instinct_{board}.h"
    code = cli.main(["export", str(bittle_config_file), "--board", board, "-o", str(out), "--name", "myTrot"])
    assert code == 0
    spec = trial_spec(
        compose_config(
            [
                *BITTLE,
                "controller=skill",
                f"controller.instinct={out}",
                "controller.skill=myTrot",
                f"robot.board.name={board}",
            ]
        )
    )
    plan = skill_plan(load_config(bittle_config_file), board)
    np.testing.assert_array_equal(spec.onboard.frames_deg, plan.skill.frames_deg)  # the same table, byte for byte
    assert spec.onboard.cycle_s == pytest.approx(plan.skill.cycle_s)


def test_export_to_standard_output_and_its_refusals(bittle_config_file, config_file, capsys):
    assert cli.main(["export", str(bittle_config_file)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("// cpgF: exported by `python -m bittle export`") and "for the biboard" in text
    assert cli.main(["export", str(bittle_config_file), "--name", "1bad"]) == cli.EXIT_USAGE
    assert "--name must be a C identifier" in one_line(capsys.readouterr().err)
    closed = config_file([*BITTLE, "controller=cpg_imu"])
    assert cli.main(["export", str(closed)]) == cli.EXIT_USAGE
    assert "the board plays a fixed table" in one_line(capsys.readouterr().err)


def test_a_petoi_skill_config_replays_as_its_boards_table(config_file):
    path = config_file([*BITTLE, "controller=skill", "controller.skill=wkF"])
    with FakeBoard(model="Bittle X", version="B10_250712") as fake:
        assert replay(path, fake.port, "--as-skill", "--duration", "0.3", timing=FAST_LINK) == 0
        wait_until(fake.settled, 5, "the board to have run the last command")
    upload = next(m for m in fake.messages if m.token == "K")
    assert upload.skill[0] == 116  # the BiBoard's wkF: 116 frames


def test_a_config_swept_as_a_skill_replays_as_one_unless_told_to_stream(config_file):
    path = config_file([*BITTLE, "robot.delivery=skill"])
    with FakeBoard() as fake:
        assert replay(path, fake.port, "--duration", "0.3") == 0
        wait_until(fake.settled, 5, "the board to have run the last command")
    assert [m.token for m in fake.messages].count("K") == 1 and fake.frames() == []
    with FakeBoard() as fake:
        assert replay(path, fake.port, "--stream", "--duration", "0.3") == 0
        wait_until(fake.settled, 5, "the board to have run the last command")
    assert "K" not in fake.tokens() and fake.frames()


def test_with_balance_on_the_skill_goes_up_with_balance_confirmed_on(config_file, capsys):
    path = config_file([*BITTLE, "robot.board.balance=true"])
    with FakeBoard(model="Bittle X", version="B10_250712") as fake:
        assert replay(path, fake.port, "--as-skill", "--duration", "0.3") == 0
        wait_until(fake.settled, 5, "the board to have run the last command")
    upload = next(m for m in fake.messages if m.token == "K")
    assert upload.gyro_on and fake.messages[2].args == b"B?"  # gB?: balance on, its state line read
    assert "gyro balance on, as robot.board.balance says (gB?: Gyro state Balance-1)" in capsys.readouterr().out


def test_a_board_that_reboots_after_the_stand_gets_no_skill(bittle_config_file, capsys):
    with FakeBoard(version="N_250224") as fake:
        fake.reboot_on_token = "k"  # a brown-out as kbalance moves the robot
        code = replay(bittle_config_file, fake.port, "--as-skill", "--duration", "0.3")
    assert code == cli.EXIT_FAULT and "K" not in fake.tokens() and fake.tokens()[-1] == "d"
    assert "rebooted after kbalance" in one_line(capsys.readouterr().err)


def test_a_skill_upload_cut_short_on_the_wire_fails_and_rests_the_robot(bittle_config_file, capsys):
    # a pause of 250 ms after every 100 bytes (Bluetooth): over the 200 ms that close a K message, so the board
    # reads a short skill array, says so, and reads the rest of the payload as commands
    with FakeBoard(version="N_250224", gap_every_bytes=100, gap_s=0.25) as fake:
        code = replay(bittle_config_file, fake.port, "--as-skill", "--duration", "3")
        wait_until(fake.settled, 5, "the board to have run the last command")
    out, err = capsys.readouterr()
    assert code == cli.EXIT_FAULT, out + err
    assert "skill uploaded and confirmed" not in out and "played" not in out
    line = one_line(err)
    assert "skill array of" in line and "robot sent to rest (d)" in line, line  # the board's complaint, quoted
    tokens = fake.tokens()
    assert tokens[-1] == "d" and fake.playing is None and fake.after_rest, tokens  # d read as its own command
    assert not fake.board.imu_printing  # and the IMU print's off (V) too, not inside the payload's tail
    assert tokens.index("K") < len(tokens) - 2  # the tail did run as commands: the replay saw it and rested


def test_a_skill_whose_terminator_came_late_runs_a_stray_command_and_fails(bittle_config_file, capsys):
    # the pause falls just before the final ~: the array is whole (played), then '~' is read as a token of its own
    plan = skill_plan(load_config(bittle_config_file), "nyboard")
    imu_on = imu_print(parse_version("N_250224")).on
    before = len(protocol.QUERY) + len(protocol.BALANCE) + len(protocol.GYRO_TOGGLE) + len(imu_on)  # balance was on
    with FakeBoard(version="N_250224", gap_every_bytes=before + len(plan.message) - 1, gap_s=0.25) as fake:
        code = replay(bittle_config_file, fake.port, "--as-skill", "--duration", "3")
        wait_until(fake.settled, 5, "the board to have run the last command")
    out, err = capsys.readouterr()
    assert code == cli.EXIT_FAULT, out + err
    line = one_line(err)
    assert "'~'" in line and "robot sent to rest (d)" in line, line
    assert fake.tokens()[-1] == "d" and fake.playing is None


def test_a_nyboard_still_booting_after_the_boot_wait_plays_the_skill(bittle_config_file, capsys):
    # its banner comes after the replay's boot wait (0.2 s), while '?' waits unread: a late boot, not a reset
    with FakeBoard(version="N_250224", banner_after_s=0.6, boot_from_first_byte=True) as fake:
        code = replay(bittle_config_file, fake.port, "--as-skill", "--duration", "0.5")
        wait_until(fake.settled, 5, "the board to have run the last command")
    out, err = capsys.readouterr()
    assert code == cli.EXIT_OK, out + err
    assert "it was still booting" in out and "played 0.5 s" in out
    assert [m.token for m in fake.messages].count("K") == 1 and fake.tokens()[-1] == "d"
