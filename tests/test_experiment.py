"""``experiment=<name>``: a result shipped as a file of conf/experiment/, a global package that sets the
keys of the groups it needs, after config.yaml's own values and before the command line's."""

from __future__ import annotations

import pytest
import yaml

from sweep import ConfigError, compose_config
from sweep.cli import help_text
from sweep.config.compose import CONF_DIR
from sweep.config.identity import cell_key
from sweep.overrides import check_overrides
from sweep.trial.spec import trial_config

FAST = CONF_DIR / "experiment" / "laikago_fast.yaml"


def shipped_values() -> list[str]:
    """The file's values as command-line overrides (``cpg.omega_swing=6.77...``)."""
    data = yaml.safe_load(FAST.read_text())
    return [f"{g}.{k}={v!r}" for g in ("cpg", "mapping") for k, v in data[g].items()]


def test_the_experiment_is_its_values_set_on_the_default_laikago_trot():
    values = shipped_values()
    assert len(values) >= 8
    with_file = trial_config(compose_config(["experiment=laikago_fast", "grid=none"]))
    by_hand = trial_config(compose_config(["grid=none", *values]))
    assert with_file == by_hand
    assert cell_key(with_file) == cell_key(by_hand)  # the same trials: the study's point, rerun
    assert with_file["robot"]["name"] == "laikago" and with_file["gait"]["name"] == "trot"
    assert cell_key(with_file) != cell_key(trial_config(compose_config(["grid=none"])))


def test_the_command_line_wins_over_the_experiment_and_no_experiment_is_the_default():
    cfg = compose_config(["experiment=laikago_fast", "grid=none", "cpg.omega_swing=3.0", "seeds=5"])
    assert cfg.cpg.omega_swing == 3.0 and cfg.seeds == 5
    assert compose_config([]).cpg.omega_swing == 2.0  # conf/cpg/table1.yaml: no experiment unless asked


def test_an_unknown_experiment_is_refused_naming_the_options_and_help_lists_them():
    with pytest.raises(ConfigError) as refused:
        check_overrides(["experiment=laikago_fastest"])
    assert str(refused.value) == (
        "experiment must be one of bittle_skill, laikago_fast, laikago_real (files in conf/experiment/), "
        "got 'laikago_fastest'"
    )
    assert "  experiment  (none), bittle_skill, laikago_fast, laikago_real" in help_text()
