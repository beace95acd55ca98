"""make cpg-plots: the paper's Figures 4 and 5 as PNG files a person can look at, and the phase table."""

import numpy as np
import pytest
from matplotlib.image import imread

from analysis import cpg_plots


def test_cpg_plots_write_non_blank_pngs_and_print_the_phase_table(tmp_path, capsys):
    assert cpg_plots.main(["--gait", "pace", "--out", str(tmp_path), "--duration", "2"]) == 0
    for name in ("pace_time_series.png", "pace_limit_cycle.png"):
        img = imread(tmp_path / name)
        assert img.shape[0] > 300 and img.shape[1] > 300
        assert np.var(img[..., :3]) > 0.001
    out = capsys.readouterr().out
    assert "| trot | 0.000 | 0.500 | 0.500 | 0.000 |" in out


def test_unknown_gait_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cpg_plots.main(["--gait", "gallop", "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "gait 'gallop' not found" in capsys.readouterr().err
