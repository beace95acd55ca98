"""Model angles -> firmware joints 8-15 in whole degrees, clamped to the description's safe limits, on known poses."""

import math

import numpy as np
import pytest

from bittle.config_file import project_bittle
from bittle.plan import balance_degrees
from sweep.config.errors import ConfigError
from sweep.config.schema import FirmwareConfig, FirmwareLegConfig
from sweep.trial.joint_map import ClampTracker, FirmwareMap

HIPS = (8, 9, 10, 11)
KNEES = (12, 13, 14, 15)
REST_HIP_DEG, REST_KNEE_DEG = 75, -55  # the firmware's rest posture


@pytest.fixture(scope="module")
def bittle():
    return project_bittle().firmware


def firmware(**kw) -> FirmwareConfig:
    legs = {
        "LF": FirmwareLegConfig(8, 12),
        "RF": FirmwareLegConfig(9, 13),
        "RH": FirmwareLegConfig(10, 14),
        "LH": FirmwareLegConfig(11, 15),
    }
    described = dict(hip_sign=1.0, knee_sign=1.0, hip_offset_deg=0.0, knee_offset_deg=0.0, balance_deg=30.0, source="")
    return FirmwareConfig(
        **{"legs": legs, "hip_limits_deg": [-40, 70], "knee_limits_deg": [-45, 85], **described, **kw}
    )


def test_balance_is_plus_30_on_joints_8_to_15(bittle):
    deg = balance_degrees(FirmwareMap.of(bittle))
    assert deg.tolist() == [0] * 8 + [30] * 8
    fw = FirmwareMap.of(bittle)
    clamped, excess = fw.clamp(deg)
    assert clamped.tolist() == deg.tolist() and not excess.any()


def test_legs_land_on_the_firmware_indices(bittle):
    fw = FirmwareMap.of(bittle)
    # legs LF, RF, LH, RH -> shoulders 8, 9, 11, 10 (the firmware counts LF, RF, RB, LB)
    hip = np.radians([1.0, 2.0, 3.0, 4.0])
    knee = np.radians([5.0, 6.0, 7.0, 8.0])
    deg = fw.degrees(hip, knee)
    assert deg[8:].tolist() == [1, 2, 4, 3, 5, 6, 8, 7]
    assert fw.joint_names()[10] == "RH hip" and fw.joint_names()[15] == "LH knee"


def test_rest_converts_then_clamps_to_the_safe_limits(bittle):
    fw = FirmwareMap.of(bittle)
    deg = fw.degrees(np.full(4, math.radians(REST_HIP_DEG)), np.full(4, math.radians(REST_KNEE_DEG)))
    assert deg[list(HIPS)].tolist() == [REST_HIP_DEG] * 4  # sign +1, offset 0 in conf/robot/bittle.yaml
    assert deg[list(KNEES)].tolist() == [REST_KNEE_DEG] * 4
    clamped, excess = fw.clamp(deg)
    hip_hi = math.floor(bittle.hip_limits_deg[1])
    knee_lo = math.ceil(bittle.knee_limits_deg[0])
    assert clamped[list(HIPS)].tolist() == [min(REST_HIP_DEG, hip_hi)] * 4
    assert clamped[list(KNEES)].tolist() == [max(REST_KNEE_DEG, knee_lo)] * 4
    assert excess[list(HIPS)].tolist() == [max(0, REST_HIP_DEG - hip_hi)] * 4
    assert excess[list(KNEES)].tolist() == [min(0, REST_KNEE_DEG - knee_lo)] * 4


def test_rounding_to_whole_degrees():
    fw = FirmwareMap.of(firmware())
    deg = fw.degrees(np.radians([29.4, 29.6, -0.4, -10.6]), np.radians([0.0, 0.0, 0.0, 0.0]))
    assert deg[[8, 9, 11, 10]].tolist() == [29, 30, 0, -11]
    assert deg.dtype.kind == "i"


def test_sign_and_offset_of_the_description_are_applied():
    fw = FirmwareMap.of(firmware(hip_sign=-1.0, hip_offset_deg=10.0, knee_offset_deg=-5.0))
    deg = fw.degrees(np.full(4, math.radians(20.0)), np.full(4, math.radians(40.0)))
    assert deg[list(HIPS)].tolist() == [-10] * 4  # -20 + 10
    assert deg[list(KNEES)].tolist() == [35] * 4  # 40 - 5


def test_clamp_tracker_reports_worst_excess_per_joint():
    fw = FirmwareMap.of(firmware())
    tracker = ClampTracker(fw)
    for t, knee in ((0.0, 30.0), (0.5, -50.0), (1.0, -60.0), (1.5, -52.0)):
        tracker.add(fw.clamp(fw.degrees(np.full(4, 0.3), np.full(4, math.radians(knee))))[1], t)
    report = tracker.report()
    assert [c.joint for c in report] == [12, 13, 14, 15]
    c = report[0]
    assert (c.excess_deg, c.limit_deg, c.t_s, c.frames) == (-15, -45, 1.0, 3)
    assert "joint 12 (LF knee) by 15 deg below its lower limit -45" in c.describe()


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"hip_limits_deg": [-40, 130]}, r"robot.firmware.hip_limits_deg must lie within -125..80 deg for joint 8"),
        ({"knee_limits_deg": [-90, 85]}, r"robot.firmware.knee_limits_deg must lie within -80..125"),
        ({"knee_limits_deg": [50, 10]}, r"knee_limits_deg must be \[lower, upper\] .* lower < upper"),
        ({"hip_sign": 2.0}, r"robot.firmware.hip_sign must be \+1 or -1, got 2.0"),
    ],
)
def test_bad_firmware_sections_are_refused(kw, match):
    with pytest.raises(ConfigError, match=match):
        FirmwareMap.of(firmware(**kw))


def test_swapped_or_foreign_indices_are_refused():
    cfg = firmware()
    cfg.legs["LF"] = FirmwareLegConfig(8, 13)
    with pytest.raises(ConfigError, match=r"legs.LF.knee_index must be its shoulder's index \+ 4 = 12, got 13"):
        FirmwareMap.of(cfg)
    cfg.legs["LF"] = FirmwareLegConfig(2, 6)  # the tail
    with pytest.raises(ConfigError, match=r"legs.LF.hip_index must be a shoulder joint 8-11, got 2"):
        FirmwareMap.of(cfg)
    cfg.legs["LF"] = FirmwareLegConfig(9, 13)
    with pytest.raises(ConfigError, match="hip_index must differ between legs"):
        FirmwareMap.of(cfg)
