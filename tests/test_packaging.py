"""An installed wheel (not an editable checkout) runs a sweep from any directory, with the configs it carries."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_a_wheel_install_runs_a_sweep_in_an_empty_directory(tmp_path):
    wheels, target, work = tmp_path / "wheels", tmp_path / "site", tmp_path / "empty"
    work.mkdir()
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(wheels), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, build.stderr[-2000:]
    (wheel,) = wheels.glob("*.whl")
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target), str(wheel)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert install.returncode == 0, install.stderr[-2000:]
    env = {**os.environ, "PYTHONPATH": str(target)}  # the wheel's copy comes before the checkout's editable one
    where = subprocess.run(
        [sys.executable, "-c", "import sweep, sweep.config.compose as c; print(sweep.__file__); print(c.CONF_DIR)"],
        capture_output=True,
        text=True,
        cwd=work,
        env=env,
        check=True,
    ).stdout.split()
    assert len(where) == 2 and all(Path(p).is_relative_to(target) for p in where), where  # the package, its conf/
    data = (
        "from sweep.trial.controllers.petoi_skill import SKILLS_FILES; from sweep.config.compose import CONF_DIR; "
        "assert all(f.is_file() for f in SKILLS_FILES.values()), SKILLS_FILES; "
        "assert (CONF_DIR / 'robust' / 'bittle.yaml').is_file()"
    )
    subprocess.run([sys.executable, "-c", data], cwd=work, env=env, check=True)  # the data files came along
    run = subprocess.run(
        [sys.executable, "-m", "sweep", "grid=none", "seeds=1", "trial.duration_s=1", "progress=false"],
        capture_output=True,
        text=True,
        cwd=work,
        env=env,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    results = list((work / "outputs").glob("*/*/results/results.parquet"))
    assert len(results) == 1 and (work / "outputs" / "latest").is_symlink()
    assert "status" in run.stdout and " ok" in run.stdout


def test_the_wheel_lists_every_package_of_the_tree():
    """A package missing from pyproject.toml's list is left out of the wheel (an editable checkout hides it)."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("cpg", "sweep", "analysis", "bittle", "bench")
        for p in (ROOT / top).rglob("__init__.py")
    }
    assert found <= listed, sorted(found - listed)
