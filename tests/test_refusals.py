"""Command-line refusals that must be one line naming the key (issue 25): what the schema has, and where."""

import pytest

from sweep import ConfigError
from sweep.overrides import check_overrides


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (  # a group of keys given a scalar: Hydra's answer was a multi-line structured-config error
            ["robot=bittle", "robot.board=immediate"],
            "robot.board holds the keys name, pass_s, got 'immediate': set one of them, e.g. "
            "robot.board.name=immediate",
        ),
        (  # a key of another controller: name the controllers that have it, not the key itself as a suggestion
            ["controller.heading_gain=1"],
            "controller.heading_gain is not a key of controller=cpg; it is a key of controller=cpg_feedback, "
            "controller=cpg_imu",
        ),
        (["cpg.omega_stnce=3"], "cpg.omega_stnce is not a config key (did you mean cpg.omega_stance"),
    ],
)
def test_a_key_that_is_not_there_is_refused_saying_where_it_is(argv, message):
    with pytest.raises(ConfigError) as err:
        check_overrides(argv)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
    assert "did you mean controller.heading_gain" not in str(err.value)


def test_a_group_of_keys_takes_null_or_its_keys():
    check_overrides(["robot=bittle", "robot.board=null"])
    check_overrides(["robot=bittle", "robot.board.name=immediate"])
    check_overrides(["controller=cpg_feedback", "controller.heading_gain=1"])
