"""opencat: the one home of the firmware's rules. Its numbers are written once in the source tree, it imports
nothing of the project, and the IMU lines a board prints read back as the readings they were printed from."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from opencat import boards, imu, versions

ROOT = Path(__file__).resolve().parent.parent
FIRMWARE_NUMBERS = {
    "the baud rate": str(boards.BAUD),
    **{f"the {name}'s command buffer": str(n) for name, n in boards.BUFFER_BYTES.items()},
    "the NyBoard's G cut-over": str(versions.NYBOARD_G_SINCE),
    "the BiBoard's gb cut-over": str(versions.BIBOARD_GB_SINCE),
    "the BiBoard's gb? cut-over": str(versions.BIBOARD_GB_QUERY_SINCE),
}
JOINT_COUNT_DEFINITION = re.compile(r"^\s*[A-Z_]*(JOINTS|DOF)\s*(:[^=]*)?=\s*\d+", re.M)
"""A module constant for a joint count, as ``N_JOINTS = 16``."""


def _source_files(under: str = "") -> list[Path]:
    """The project's .py files (tests and the virtual environment aside)."""
    skip = ("tests", ".venv", "outputs", "build", "docs")
    return [p for p in sorted((ROOT / under).rglob("*.py")) if p.relative_to(ROOT).parts[0] not in skip]


def _hits(pattern: re.Pattern, files: list[Path]) -> list[str]:
    return [
        f"{p.relative_to(ROOT)}:{text[: m.start()].count(chr(10)) + 1}"
        for p in files
        for text in [p.read_text()]
        for m in pattern.finditer(text)
    ]


def test_firmware_numbers_live_in_opencat_only():
    outside = [p for p in _source_files() if p.relative_to(ROOT).parts[0] != "opencat"]
    assert len(outside) > 50  # the search saw the project, not an empty folder
    for what, number in FIRMWARE_NUMBERS.items():
        assert _hits(re.compile(rf"(?<![\w.]){number}(?![\w.])"), outside) == [], f"{what} ({number}) outside opencat/"
    assert _hits(JOINT_COUNT_DEFINITION, outside) == [], "a joint count defined outside opencat/"


@pytest.mark.parametrize(
    ("what", "pattern"),
    [
        ("the baud rate", r"^BAUD\s*=\s*\d+"),
        ("the joint count", r"^N_JOINTS\s*=\s*\d+"),
        ("the command buffers", r"^BUFFER_BYTES\s*="),
        ("the version pattern", r"re\.compile\(.*\\d\{6\}"),
        ("the NyBoard's G cut-over", r"^NYBOARD_G_SINCE\s*="),
        ("the BiBoard's gb cut-over", r"^BIBOARD_GB_SINCE\s*="),
    ],
)
def test_each_firmware_rule_is_defined_once(what, pattern):
    found = _hits(re.compile(pattern, re.M), _source_files())
    assert len(found) == 1 and found[0].startswith("opencat/"), f"{what}: {found}"


def test_the_search_finds_a_number_where_it_is():
    """The check above can fail: the baud rate is found in opencat/boards.py, where it is written."""
    assert _hits(re.compile(rf"(?<![\w.]){boards.BAUD}(?![\w.])"), _source_files("opencat")) == ["opencat/boards.py:16"]


def test_opencat_imports_only_numpy_and_the_standard_library():
    code = (
        "import sys, pkgutil, importlib, opencat\n"
        "for m in pkgutil.iter_modules(opencat.__path__): importlib.import_module('opencat.' + m.name)\n"
        "bad = sorted({n.split('.')[0] for n in sys.modules} & {'sweep', 'bittle', 'cpg', 'analysis', 'bench', "
        "'pybullet', 'omegaconf', 'hydra', 'serial', 'pandas'})\n"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_biboard_imu_line_reads_back():
    line = imu.biboard_line((0.1, -2.3, 9.8), (-170.5, 12.3, -4.5))
    assert line == "ICM:   0.1  -2.3   9.8 -170.5   12.3   -4.5\t"
    got = imu.parse_biboard_line(line)
    assert got == imu.ImuLine(pitch_deg=12.3, roll_deg=-4.5, yaw_deg=-170.5, accel=(0.1, -2.3, 9.8), chip="ICM")
    touching = imu.biboard_line((-100.5, -200.5, -300.5), (-179.9, -89.9, -179.9), chip="MCU")
    assert touching.startswith("MCU:-100.5-200.5-300.5")  # the fields touch: read by width, not split on spaces
    got = imu.parse_biboard_line(touching)
    assert got.accel == (-100.5, -200.5, -300.5) and got.roll_deg == -179.9 and got.chip == "MCU"


@pytest.mark.parametrize("line", ["ICM: 1.0", "k", "Gyro state: Balance-0", "ICM:   0.1  -2.3   9.8 -170.5   12.3"])
def test_other_lines_are_not_biboard_imu_lines(line):
    assert imu.parse_biboard_line(line) is None


def test_nyboard_imu_line_reads_back():
    assert imu.nyboard_line(1.25, -3.5) == "1.25000\t-3.50000"
    assert imu.parse_nyboard_line("1.25000\t-3.50000\r\n") == imu.ImuLine(pitch_deg=1.25, roll_deg=-3.5)
    with_accel = imu.parse_nyboard_line(imu.nyboard_line(0.5, 0.25, (12.0, -3.0, 40.0)))
    assert with_accel.accel == (12.0, -3.0, 40.0) and with_accel.pitch_deg == 0.5
    for other in ("v", "=0\t1\t", "1.0\t2.0\t3.0", "nan\t1.0"):
        assert imu.parse_nyboard_line(other) is None


def test_imu_convention_levels_with_the_firmware():
    """Nose up is positive pitch for the firmware, negative about the model's y (left) axis; roll as the model's."""
    roll, pitch = imu.imu_deg(0.1, -0.2)
    assert roll == pytest.approx(5.729577951) and pitch == pytest.approx(11.459155903)
