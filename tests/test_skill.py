"""controller=skill: Petoi's gaits, each board's own table, read from OpenCat's skill format and played on the Bittle
model as the board plays them (opencat/gait.py), or streamed (robot.delivery=stream)."""

import math
import subprocess
import sys

import numpy as np
import pytest

from sweep import ConfigError, compose_config, simulate, trial_spec
from sweep.trial.controllers.base import Sensed
from sweep.trial.controllers.petoi_skill import SKILLS_FILES, SkillPlayer, load_skill, parse_skill, read_skills

BITTLE_SKILL = ["robot=bittle", "controller=skill"]
CUSTOM = """// a user's skill, as Petoi's Skill Composer exports it
const int8_t myStep[] PROGMEM = {
2, 0, 0, 2,
  10, 11, 12, 13, 1, 2, 3, 4,
  20, 21, 22, 23, -5, -6, -7, -8,
};
"""


def spec_of(*overrides: str):
    return trial_spec(compose_config([*BITTLE_SKILL, *overrides]))


def test_the_shipped_gaits_are_petois_tables_of_each_board_with_their_licence():
    for board, source in (("nyboard", "InstinctBittle.h"), ("biboard", "InstinctBittleESP.h")):
        text = SKILLS_FILES[board].read_text()
        assert "MIT License" in text and "Rongzhong Li" in text and source in text
    assert sorted(read_skills(SKILLS_FILES["nyboard"].read_text())) == ["bk", "crF", "trF", "trL", "wkF", "wkL"]
    assert sorted(read_skills(SKILLS_FILES["biboard"].read_text())) == ["bkF", "crF", "trF", "trL", "wkF", "wkL"]
    # frame counts from the firmware files: trF 21 / 48, wkF 39 / 116, bk 22 / 43, crF 34 / 103
    periods = {b: [load_skill(n, None, b).period for n in ("trF", "wkF", "bk", "crF")] for b in SKILLS_FILES}
    assert periods == {"nyboard": [21, 39, 22, 34], "biboard": [48, 116, 43, 103]}
    trf = load_skill("trF", None, "nyboard")
    np.testing.assert_array_equal(trf.frames[0], [41, 47, 52, 59, 9, 0, 11, 3])  # OpenCat's first trF frame
    esp = load_skill("trF", None, "biboard")
    np.testing.assert_array_equal(esp.frames[0], [31, 35, 55, 61, 9, 0, 11, 2])  # OpenCatEsp32's first trF frame
    assert load_skill("bk", None, "biboard").name == "bkF"  # the BiBoard runs kbk as bkF
    assert load_skill("crF", None, "nyboard").expected_rp == (0, 2)  # the header's expected pitch


def test_frames_map_to_the_models_legs_through_the_firmware_index_and_the_ratio_applies():
    path_spec = spec_of()
    robot = path_spec.robot
    skill = parse_skill("myStep", read_skills(CUSTOM)["myStep"], "test")
    player = SkillPlayer(type(path_spec.controller.spec)(skill, 10.0), robot)
    player.reset(0)
    q = np.degrees(player.targets(Sensed.blind(0.0)))
    # skill columns: shoulders LF, RF, RB, LB, knees LF, RF, RB, LB; the model: LF, RF, LH, RH (LH = LB, RH = RB)
    np.testing.assert_allclose(q, np.array([10, 11, 13, 12, 1, 2, 4, 3]) * 2)
    np.testing.assert_allclose(
        np.degrees(player.targets(Sensed.blind(0.1))), np.array([20, 21, 23, 22, -5, -6, -8, -7]) * 2
    )
    np.testing.assert_allclose(np.degrees(player.targets(Sensed.blind(0.2))), q)  # the cycle repeats


def test_a_skill_is_read_from_a_users_instinct_file(tmp_path):
    path = tmp_path / "InstinctMine.h"
    path.write_text(CUSTOM)
    spec = spec_of(f"controller.instinct={path}", "controller.skill=myStep")
    assert spec.controller.spec.skill.period == 2 and spec.controller.spec.skill.source == "InstinctMine.h"


def test_bad_skills_and_rates_are_refused_in_one_line_naming_what_is_wrong(tmp_path):
    with pytest.raises(
        ConfigError, match=r"no skill 'trX' in InstinctBittleESP_gaits\.h, the biboard's gaits \(skills: "
    ):
        spec_of("controller.skill=trX")
    with pytest.raises(ConfigError, match=r"robot\.board\.name must be one of nyboard, biboard for controller=skill's"):
        spec_of("robot.board.name=immediate")
    with pytest.raises(ConfigError, match=r"must hold 20 values \(4 \+ period 2 x 8 angles\), got 19"):
        parse_skill("short", read_skills(CUSTOM)["myStep"][:-1], "test")
    bad = read_skills(CUSTOM)["myStep"]
    bad[4 + 8 + 5] = 200
    with pytest.raises(ConfigError, match=r"frame 1, joint 13 is 200, outside the firmware's int8 angles"):
        parse_skill("bad", bad, "test")
    with pytest.raises(ConfigError, match=r"has period -3: .* not behaviours \(period < 0\)"):
        parse_skill("hi", [-3, 0, 0, 1, *([0] * 3 * 20)], "test")
    with pytest.raises(ConfigError, match=r"has period 0: controller=skill plays gaits \(period > 1\) and postures"):
        parse_skill("none", [0, 0, 0, 1], "test")  # said "period 0 < 0"
    with pytest.raises(ConfigError, match=r"skill 'typo': value 6 must be an integer, got '1O'"):  # the bad token
        read_skills("const int8_t typo[] PROGMEM = {2, 0, 0, 1, 10, 20, 1O, 30, 40, 50, 60, 70};")
    past = read_skills(CUSTOM)["myStep"]  # angleRatio 2: 70 -> 140 deg
    past[4 + 3] = 70
    with pytest.raises(ConfigError, match=r"frame 0, joint 11 is 140 deg \(x angleRatio 2\), past the servos' reach"):
        parse_skill("far", past, "test")  # +-254 deg were accepted
    with pytest.raises(ConfigError, match=r"skill 'twice' is defined twice in the file"):  # the last won silently
        read_skills("int8_t twice[] = {1, 0, 0, 1};\nint8_t twice[] = {1, 0, 0, 2};")
    with pytest.raises(ConfigError, match=r"controller\.instinct must name a readable Instinct\*\.h file"):
        spec_of(f"controller.instinct={tmp_path / 'none.h'}")
    with pytest.raises(ConfigError, match=r"controller=skill needs a robot with an OpenCat board"):
        trial_spec(compose_config(["controller=skill"]))


WHERE = {"wkF": "forward", "trF": "forward", "crF": "forward", "bk": "backward", "trL": "left", "wkL": "left"}


@pytest.mark.parametrize("board", ["biboard", "nyboard"])
@pytest.mark.parametrize("skill", list(WHERE))
def test_petois_gaits_go_where_their_names_say_on_each_board_without_falling(skill, board):
    """The acceptance test of the board's playback: each board's own table, at its own pace (the README's table
    holds 5 seeds of 10 s; here one seed of 4 s)."""
    spec = spec_of(f"controller.skill={skill}", f"robot.board.name={board}", "trial.duration_s=4")
    assert spec.delivery == "skill" and spec.onboard.period == load_skill(skill, None, board).period
    for seed in (7,):
        row, _ = simulate(spec, seed)
        assert row["status"] == "ok", row["error"] or row["fall_cause"]
        if WHERE[skill] == "forward":
            assert row["distance_m"] > 0.05 and abs(row["yaw_rad"]) < 0.6
        elif WHERE[skill] == "backward":
            assert row["distance_m"] < -0.05 and abs(row["yaw_rad"]) < 0.6
        else:
            assert row["yaw_rad"] > 0.03  # counter-clockwise seen from above: left (BiBoard trL turns slowly)
        assert row["frames_skipped"] == 0  # nothing is streamed: the board plays every frame
        assert row["frame_rate_hz"] == pytest.approx(1.0 / spec.onboard.pace.frame_s, rel=0.02)
        assert 0 <= row["slew_saturation"] <= 1 and 0 <= row["torque_saturation"] <= 1


def test_a_skill_streamed_runs_at_the_boards_frame_pace_through_the_l_easing():
    spec = spec_of("controller.skill=trF", "robot.delivery=stream", "trial.duration_s=2")
    assert spec.delivery == "stream" and spec.onboard is None
    assert spec.controller.spec.frame_rate_hz == pytest.approx(1000.0 / 12.0)  # 3 + 8 ms delay + 1 ms loop
    row, _ = simulate(spec, 7)
    assert row["status"] == "ok" and row["frames_skipped"] > 0  # the eased L moves cannot keep 83 frames a second


@pytest.mark.slow
def test_a_shipped_skill_plays_from_the_command_line(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "sweep",
            *BITTLE_SKILL,
            "controller.skill=wkF",
            "grid=none",
            "seeds=1",
            "n_jobs=1",
            "trial.duration_s=2",
            f"hydra.run.dir={tmp_path}",
            "progress=false",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    import pandas as pd

    row = pd.read_parquet(tmp_path / "results" / "results.parquet").iloc[0]
    assert row["controller"] == "skill" and row["status"] == "ok" and row["distance_m"] > 0
    assert not math.isnan(row["frame_rate_hz"])
