"""Every replay says what the sweep predicted for its delivery (the config's own rows in its run) beside what it
did, so a user can see a miss; a run swept with the other delivery has no prediction, and says which sweep makes
one."""

import pandas as pd
import pytest
import yaml
from fake_board import FakeBoard
from support import BITTLE, replay, resolved_config, store_row, sweep, wait_until

from bittle import cli
from bittle.config_file import load_config
from bittle.prediction import Prediction, outcome_lines, predict, predicted_line
from sweep.config.identity import cell_key


def _run_with_rows(tmp_path, overrides, distances, yaws, delivery):
    """A run directory: best.yaml of ``overrides`` and one stored row per seed of its cell."""
    best = resolved_config(tmp_path / "best.yaml", [*BITTLE, *overrides])
    key = cell_key(load_config(best))
    rows = [
        store_row(f"t{i}", cell_key=key, status="ok", fell=False, distance_m=d, yaw_rad=y, seed_index=i)
        | {"robot.delivery": delivery, "controller.name": "cpg", "trial.duration_s": 10.0}
        for i, (d, y) in enumerate(zip(distances, yaws, strict=True))
    ]
    (tmp_path / "results").mkdir()
    pd.DataFrame(rows).to_parquet(tmp_path / "results" / "part-0.parquet")
    return best


@pytest.mark.slow
def test_a_skill_replay_prints_the_sweeps_prediction_and_what_it_did(tmp_path, capsys):
    best = _run_with_rows(tmp_path, ["robot.delivery=skill"], [2.5, 2.4, 2.6], [0.02, -0.03, 0.01], "skill")
    with FakeBoard() as fake:
        code = replay(best, fake.port, "--duration", "0.5", "--walked-m", "0.12")
        wait_until(fake.settled, 5, "the board to have run the last command")
    out = capsys.readouterr().out
    assert code == cli.EXIT_OK
    # 0.5 s of a gait that walks 2.4-2.6 m in 10 s: 0.125 m (0.12 .. 0.13)
    assert "predicted (the sweep, 3 seed(s) as a skill, none fell): 0.12 (0.12 .. 0.13) m forward in 0.5 s" in out
    assert "did: " in out and "0.12 m walked (--walked-m)" in out
    assert "MISS" not in out


def test_a_stream_run_replayed_as_a_skill_has_no_prediction_and_names_the_sweep(tmp_path, capsys):
    best = _run_with_rows(tmp_path, [], [1.4], [0.2], None)
    assert cli.main(["replay", str(best), "--as-skill", "--dry-run", str(tmp_path / "skill.h")]) == cli.EXIT_OK
    out = capsys.readouterr().out
    assert "predicted: no prediction as a skill: the sweep's trials of this gait were streamed" in out
    assert f"--config-dir {tmp_path} --config-name best robot.delivery=skill` predicts it" in out
    assert "predicted (the sweep, 1 seed(s) streamed, none fell): 1.40 m forward in 10 s" in predicted_line(
        predict(load_config(best), best, "stream"), 10.0
    )


def test_a_replay_that_turns_where_the_sweep_walked_straight_is_called_a_miss():
    """The default skill gait's coin toss: the sweep's seeds walk 2.5 m straight, a replay 0.91 m turning 0.77 rad."""
    import numpy as np

    straight = Prediction("skill", 10.0, np.array([2.53, 2.50, 2.53]), np.array([0.015, -0.018, 0.030]), 0)
    miss = outcome_lines(straight, 10.0, 0.77, 0.91)
    assert miss[-1].startswith("MISS: not the gait the sweep predicted")
    assert "walked 0.91 m" in miss[-1] and "turned +0.77 rad" in miss[-1]
    assert outcome_lines(straight, 10.0, 0.02, 2.45)[-1].startswith("as predicted")


@pytest.mark.slow
def test_the_prediction_is_read_from_a_real_sweeps_rows(tmp_path, capsys):
    run = tmp_path / "run"
    sweep(run, *BITTLE, "robot.delivery=skill", "seeds=1", "trial.settle_s=0.2", "trial.duration_s=1", "progress=false")
    best = run / "best.yaml"
    best.write_text((run / "config.yaml").read_text())
    rows = pd.read_parquet(run / "results")
    said = predict(load_config(best), best, "skill")
    assert isinstance(said, Prediction), said
    assert said.distance_m.tolist() == rows["distance_m"].tolist() and said.trial_s == 1.0
    assert yaml.safe_load(best.read_text())["robot"]["delivery"] == "skill"
