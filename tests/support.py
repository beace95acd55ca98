"""Plain helpers shared by the tests (fixtures are in conftest.py): values from the project's own conf/."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import yaml

import cpg
from sweep.compose import CONF_DIR, gait_coupling

__all__ = ["gait_coupling", "same_row", "table1", "table1_mapping", "write_config"]


def table1(**changes) -> cpg.HopfParams:
    """The paper's Table I network (``conf/cpg/table1.yaml``), with ``changes``."""
    data = yaml.safe_load((CONF_DIR / "cpg" / "table1.yaml").read_text())
    names = {f.name for f in dataclasses.fields(cpg.HopfParams)}
    return cpg.HopfParams(**{**{k: v for k, v in data.items() if k in names}, **changes})


def table1_mapping(**changes) -> cpg.MappingParams:
    """The paper's Table I mapping (``conf/mapping/table1.yaml``), with ``changes``."""
    data = yaml.safe_load((CONF_DIR / "mapping" / "table1.yaml").read_text())
    return cpg.MappingParams(**{**data, **changes})


def same_row(a: dict, b: dict, ignore: tuple[str, ...] = ("wall_s",)) -> bool:
    """Two trial rows equal in every column but ``ignore`` (NaN equals NaN), and both ran: status ok or fell."""
    assert a["status"] in ("ok", "fell") and b["status"] in ("ok", "fell"), (a["error"], b["error"])
    for k in a:
        if k in ignore:
            continue
        x, y = a[k], b[k]
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y:
            return False
    return True


def write_config(path: Path, cfg) -> Path:
    """Write a resolved config (a DictConfig) as YAML to ``path``; return the path."""
    from omegaconf import OmegaConf

    path.write_text(OmegaConf.to_yaml(cfg, resolve=True))
    return path
