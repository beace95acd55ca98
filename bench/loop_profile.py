"""``python -m bench.loop_profile``: where a walking trial's work goes, counted in machine instructions (valgrind's
callgrind), so that the answer does not depend on what else the machine is running.

Wall-time profiles of the trial loop move with the machine's load; instruction counts do not. The walking cell of
``bench.e2e`` (``WALKING_CELL``, 0.5 s settle + 2 s run) runs twice under callgrind: once warming up only (imports,
the world, one trial), once warming up and then running two more trials. The difference is the two trials' own
instructions, split by the PyBullet calls the trial makes (inclusive of everything each runs) and the rest (the
Python of the controller, the actuator, the sensing and the metrics).

Needs ``valgrind`` on the PATH; slow (callgrind runs code tens of times slower).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CALLS = {
    "stepSimulation": "stepSimulation",
    "getJointStates": "getJointStates",
    "getContactPoints": "getContactPointData",
    "getBasePositionAndOrientation": "getBasePositionAndOrientation",
    "setJointMotorControlArray": "setJointMotorControlArray",
    "restoreState": "restoreState",
}
"""The PyBullet calls of a trial that are counted on their own: the API's name, pybullet.c's ``pybullet_<name>``."""

TRIALS = 2
SCRIPT = """
import sys
from bench.e2e import WALKING_CELL
from sweep import compose_config, simulate, trial_spec
from sweep.config.identity import trial_seed
from sweep.trial.spec import trial_config
from sweep.trial.world import get_world

cfg = trial_config(compose_config([*WALKING_CELL, "trial.settle_s=0.5", "trial.duration_s=2"]))
spec = trial_spec(cfg)
world = get_world(spec.robot, spec.sim)
simulate(spec, trial_seed(cfg, 0), world=world)  # warm: numba's cache, the world, a first trial
for _ in range(int(sys.argv[1])):
    simulate(spec, trial_seed(cfg, 0), world=world)
"""


def counts(out_file: Path) -> dict[str, int]:
    """Total instructions and each of :data:`CALLS`' inclusive count, from a callgrind output file."""
    text = subprocess.run(
        ["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(out_file)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    found = {"total": int(re.search(r"([\d,]+) \(100\.0%\)\s+PROGRAM TOTALS", text).group(1).replace(",", ""))}
    for name, c_name in CALLS.items():
        m = re.search(rf"^\s*([\d,]+) \([^)]*\)\s+\S*pybullet\.c:pybullet_{c_name}\b", text, re.M)
        found[name] = int(m.group(1).replace(",", "")) if m else 0
    return found


def profile(trials: int, work: Path) -> dict[str, int]:
    """The callgrind counts of the script running ``trials`` trials after its warm-up."""
    script = work / "loop.py"
    script.write_text(SCRIPT)
    out = work / f"callgrind.{trials}.out"
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, str(script), str(trials)]
    subprocess.run(cmd, check=True, capture_output=True, cwd=Path(__file__).resolve().parent.parent)
    return counts(out)


def run() -> tuple[dict[str, int], str]:
    """The two trials' instructions by call, and the Markdown table."""
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        raise SystemExit("bench.loop_profile needs valgrind (callgrind, callgrind_annotate) on the PATH")
    with tempfile.TemporaryDirectory(prefix="cpg-loop-") as tmp:
        profile(0, Path(tmp))  # numba compiles once for valgrind's CPU: both counted runs then load its cache
        warm = profile(0, Path(tmp))
        both = profile(TRIALS, Path(tmp))
    diff = {k: both[k] - warm[k] for k in both}
    rest = diff["total"] - sum(diff[c] for c in CALLS)
    lines = [
        f"| part of {TRIALS} walking trials (0.5 s settle + 2 s run each) | instructions | share |",
        "|---|---|---|",
    ]
    lines += [f"| PyBullet `{c}` | {diff[c]:,} | {diff[c] / diff['total']:.1%} |" for c in CALLS]
    share = rest / diff["total"]
    lines += [f"| the harness's Python (controller, actuator, sensing, metrics) | {rest:,} | {share:.1%} |"]
    lines += [f"| all | {diff['total']:,} | 100 % |"]
    return diff, "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(prog="python -m bench.loop_profile", description=__doc__.splitlines()[0]).parse_args(argv)
    _, text = run()
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
