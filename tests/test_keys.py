"""A trial's key: one recipe whichever way a trial is reached (a grid cell, a search point, a resume), made of what
the trial reads (a user's skill table by its contents, not only its path)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pybullet_data
import pytest
from support import defined_trial_key, key_of

from sweep import compose_config
from sweep.cli import run_sweep
from sweep.config.errors import ConfigError
from sweep.config.identity import cell_key, trial_seed
from sweep.run.grid import model_key, tasks
from sweep.run.search.loop import search_point
from sweep.run.store import load_results
from sweep.trial.model import model_fingerprint
from sweep.trial.spec import trial_config

CELL_KEY, TRIAL_KEY = "3c974313b0bfd186", "49161bb09b86748a"
"""The default trial's cell key, and the key of its first trial with the model "model" (harness
7: the effort log's contacts once a control step)."""
SKILL = ["robot=bittle", "controller=skill", "grid=none", "seeds=1"]


def step(a: int) -> str:
    """A user's two-frame gait whose first frame's outer shoulders are at ``a`` deg."""
    frames = f"{a}, 40, 40, {a}, 10, 10, 10, 10, 20, 40, 40, 20, 10, 10, 10, 10"
    return f"const int8_t myStep[] PROGMEM = {{2, 0, 0, 1, {frames}}};\n"


def keys(path) -> list[str]:
    cfg = compose_config([*SKILL, "controller.skill=myStep", f"controller.instinct={path}"])
    return [t.key for t in tasks(cfg)[2]]


@pytest.mark.parametrize(
    "fixed, values",
    [
        (["gait=trot"], {"cpg.omega_swing": 3.0, "cpg.omega_stance": 4.5}),
        (["robot=bittle", "seed_offset=3"], {"robot.board.run_delay_ms": 8}),
        (["robot=bittle", "controller=skill", "robot.delivery=skill"], {"controller.skill": "wkF"}),
    ],
)
def test_a_grid_cell_and_a_search_point_of_one_trial_have_one_key(fixed, values):
    """``python -m sweep key=value`` plans a grid cell, a search asks a point: the same trial, the same key."""
    cfg = compose_config([*fixed, "grid=none", "seeds=2", *(f"{k}={v}" for k, v in values.items())])
    planned = tasks(cfg)[2]
    base = compose_config([*fixed, "grid=none"])
    point = search_point(trial_config(base), 7, values, range(cfg.seed_offset, cfg.seed_offset + 2))
    assert [(t.cell_key, t.seed_index, t.seed, t.key) for t in planned] == [
        (t.cell_key, t.seed_index, t.seed, t.key) for t in point.tasks
    ]
    config = trial_config(cfg)
    assert point.cell.key == cell_key(config)
    model = model_key(point.cell.spec)
    assert [t.key for t in point.tasks] == [defined_trial_key(config, t.seed, model) for t in planned]


def test_the_keys_of_stored_runs_stay_as_they_were():
    """A resume finds an old run's rows by these keys: the default trial's cell and trial key, as stored."""
    config = trial_config(compose_config(["grid=none"]))
    assert cell_key(config) == CELL_KEY
    assert key_of(config, 0, "model") == TRIAL_KEY == defined_trial_key(config, trial_seed(config, 0), "model")


def test_an_edited_skill_file_is_another_trial_and_the_shipped_tables_keep_their_keys(tmp_path):
    path = tmp_path / "InstinctMine.h"
    path.write_text(step(20))
    first = keys(path)
    path.write_text("// a comment changes nothing the trial plays\n" + step(20))
    assert keys(path) == first
    path.write_text(step(25))
    assert keys(path) != first
    shipped = compose_config(SKILL)  # Petoi's tables: the key is the config's, as before (old runs resume)
    (task,) = tasks(shipped)[2]
    assert task.key == defined_trial_key(trial_config(shipped), task.seed, model_fingerprint(task.spec.robot))


def test_a_resume_after_editing_the_skill_file_is_refused_and_keeps_the_old_rows(tmp_path):
    """It ran the edited table's trials beside the old ones under one cell key: "mean of 4 seed(s)" for seeds=2."""
    path = tmp_path / "InstinctMine.h"
    path.write_text(step(20))
    run = tmp_path / "run"
    args = [*SKILL, "seeds=2", "controller.skill=myStep", f"controller.instinct={path}", "n_jobs=1"]
    args += ["trial.settle_s=0.1", "trial.duration_s=0.2", "progress=false"]
    run_sweep(compose_config(args), run, say=lambda m: None)
    before = load_results(run)
    path.write_text(step(35))  # one angle edited
    again = compose_config([*args, f"resume={run}"])
    with pytest.raises(ConfigError, match=rf"holds trials of this config run on other inputs.*{path.name}"):
        run_sweep(again, run, say=lambda m: None)
    after = load_results(run)
    assert len(after) == 2 and set(after["trial_key"]) == set(before["trial_key"])  # nothing ran
    path.write_text(step(20))  # the file as it was: the resume finds every trial done
    assert run_sweep(again, run, say=lambda m: None)["trials_run"] == 0


@pytest.mark.slow
def test_a_resume_after_editing_the_skill_file_is_refused_on_the_command_line(tmp_path):
    """The same through ``python -m sweep``: one line naming the file, exit 2, the old rows kept."""
    path = tmp_path / "InstinctMine.h"
    path.write_text(step(20))
    run = tmp_path / "run"
    args = [sys.executable, "-m", "sweep", *SKILL, "controller.skill=myStep", f"controller.instinct={path}"]
    args += ["trial.duration_s=1", "progress=false", f"hydra.run.dir={run}"]
    subprocess.run(args, check=True, capture_output=True, timeout=300)
    path.write_text(step(35))
    proc = subprocess.run([*args, f"resume={run}"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "other inputs" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    df = pd.read_parquet(run / "results")
    assert len(df) == 1 and df["status"].eq("ok").all()


@pytest.mark.slow
def test_a_resumed_study_whose_urdf_was_edited_is_refused(tmp_path):
    """A study's points are made again on resume: an edited model under the same config would mix two robots."""
    root = tmp_path / "models"
    shutil.copytree(Path(pybullet_data.getDataPath()) / "laikago", root / "laikago")
    args = ["search=random", "search.budget=2", "seeds=1", "n_jobs=1", f"robot.urdf_root={root}"]
    args += ["trial.settle_s=0.2", "trial.duration_s=0.3", "progress=false"]
    run = tmp_path / "run"
    run_sweep(compose_config(args), run, overrides=args, say=lambda m: None)
    urdf = root / "laikago" / "laikago_toes_zup.urdf"
    urdf.write_text(urdf.read_text() + "\n<!-- edited -->\n")  # other bytes: another model fingerprint
    more = [*args[:1], "search.budget=3", *args[2:]]
    with pytest.raises(ConfigError, match="holds trials of this config run on other inputs"):
        run_sweep(compose_config(more), run, overrides=more, say=lambda m: None)
    assert len(load_results(run)) == 2


@pytest.mark.slow
def test_the_shipped_skills_grid_runs_and_draws_its_heatmap(tmp_path):
    """make sweep ARGS="robot=bittle controller=skill grid=skills" ended in a traceback (a skill name as a tick)."""
    run = tmp_path / "run"
    args = [*SKILL[:2], "grid=skills", "seeds=1", "trial.duration_s=0.5", "progress=false", f"hydra.run.dir={run}"]
    subprocess.run([sys.executable, "-m", "sweep", *args], check=True, capture_output=True, timeout=300)
    drawn = subprocess.run([sys.executable, "-m", "analysis.heatmap", str(run)], capture_output=True, text=True)
    assert drawn.returncode == 0 and "Traceback" not in drawn.stderr, drawn.stderr[-2000:]
    assert list(run.glob("heatmap_*.png"))
