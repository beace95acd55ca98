"""controller=skill: Petoi's gaits read from OpenCat's skill format and played on the Bittle model."""

import math
import subprocess
import sys

import numpy as np
import pytest

from sweep import ConfigError, compose_config, simulate, trial_spec
from sweep.trial.controllers.base import Sensed
from sweep.trial.controllers.skill import SKILLS_FILE, SkillPlayer, load_skill, parse_skill, read_skills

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


def test_the_shipped_gaits_are_petois_tables_with_their_licence():
    text = SKILLS_FILE.read_text()
    assert "MIT License" in text and "Rongzhong Li" in text and "InstinctBittle.h" in text
    skills = read_skills(text)
    assert list(skills) == ["crF", "trF", "wkF"]
    trf = load_skill("trF", None)
    assert trf.period == 21 and trf.frames.shape == (21, 8)
    np.testing.assert_array_equal(trf.frames[0], [41, 47, 52, 59, 9, 0, 11, 3])  # OpenCat's first trF frame
    assert load_skill("wkF", None).period == 39


def test_frames_map_to_the_models_legs_through_the_firmware_index_and_the_ratio_applies():
    path_spec = spec_of()
    robot = path_spec.robot
    skill = parse_skill("myStep", read_skills(CUSTOM)["myStep"], "test")
    player = SkillPlayer(type(path_spec.controller.spec)(skill, 10.0, 0.0), robot)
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
    with pytest.raises(ConfigError, match=r"no skill 'trX' in InstinctBittle_gaits\.h \(skills: crF, trF, wkF\)"):
        spec_of("controller.skill=trX")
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
    for rate in ("0", "-5", "1001"):
        with pytest.raises(ConfigError, match=r"controller\.frame_rate_hz must be > 0 and at most the physics rate"):
            spec_of(f"controller.frame_rate_hz={rate}")
    with pytest.raises(ConfigError, match=r"controller\.instinct must name a readable Instinct\*\.h file"):
        spec_of(f"controller.instinct={tmp_path / 'none.h'}")
    with pytest.raises(ConfigError, match=r"controller=skill needs a robot with robot\.firmware"):
        trial_spec(compose_config(["controller=skill"]))


@pytest.mark.parametrize("skill", ["wkF", "trF", "crF"])
def test_petois_gaits_walk_forward_on_the_model_without_falling(skill):
    spec = spec_of(f"controller.skill={skill}", "trial.duration_s=4")
    row, _ = simulate(spec, 7)
    assert row["status"] == "ok", row["error"] or row["fall_cause"]
    assert row["distance_m"] > 0.05  # forward: crF, the slowest, walks about 0.03 m/s
    assert abs(row["yaw_rad"]) < 0.3
    assert 0 < row["frame_rate_hz"] <= 20.0 + 1e-9  # the board's pace, at most the gait's
    assert 0 <= row["slew_saturation"] <= 1 and 0 <= row["torque_saturation"] <= 1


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
