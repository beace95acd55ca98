"""What identifies a result: stable hashes of configs, the key of a cell and of a trial, the seed of a trial.

A trial key hashes the trial's physical config, its seed, the model's fingerprint (URDF bytes, engine release)
and :data:`HARNESS_VERSION`, so a resumed run never mixes results that mean different things.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

HARNESS_VERSION = 7
"""Bumped whenever a trial's result changes meaning (the loop, a metric, a model default); its history is in
``docs/results/changelog.md``."""

NOT_IN_KEYS = ("trial.record", "robot.firmware", "robot.body_length.definition", "robot.foot_sensors")
"""Trial parameters that do not change what is simulated (what is kept, the replay's firmware map, a label, what a
controller may sense: a controller that uses a sensor says so in its own keys)."""


READ_BY_CONTROLLER = {"skill": ("hip_sign", "knee_sign", "hip_offset_deg", "knee_offset_deg", "legs")}
"""Parts of ``robot.firmware`` (in NOT_IN_KEYS) that a controller reads, by ``controller.name``: controller=skill
maps Petoi's frames through the firmware's joint map, so for it they decide the simulation and are in the keys."""

ABSENT_IF_NULL = ("robot.board", "robot.delivery", "perturb.max_speed_rad_s")
"""Keys added after results existed whose null means what their absence meant (no firmware board): hashed as
absent when null, so the keys and seeds of older configs (the Laikago's) stay as they were."""


def _canonical(data: Any) -> str:
    def norm(v: Any) -> Any:
        if isinstance(v, dict):
            return {str(k): norm(v[k]) for k in sorted(v)}
        if isinstance(v, (list, tuple)):
            return [norm(x) for x in v]
        if isinstance(v, bool) or v is None or isinstance(v, str):
            return v
        if isinstance(v, (int, float, np.integer, np.floating)):
            return float(v)  # 2 and 2.0 are the same value in a config
        return str(v)

    return json.dumps(norm(data), sort_keys=True, separators=(",", ":"))


def config_hash(data: Any, length: int = 16) -> str:
    """A stable hex digest of plain config data (key order and int/float spelling do not matter)."""
    return hashlib.sha256(_canonical(data).encode()).hexdigest()[:length]


def physical_config(trial_cfg: dict[str, Any]) -> dict[str, Any]:
    """The trial config without NOT_IN_KEYS: what decides the simulation."""
    out = {g: dict(v) if isinstance(v, dict) else v for g, v in trial_cfg.items()}
    robot = out.get("robot")
    read = _read_by(trial_cfg)
    firmware = robot.get("firmware") if isinstance(robot, dict) else None
    for dotted in NOT_IN_KEYS:
        _drop(out, dotted)
    if read and isinstance(firmware, dict):
        out["robot"]["firmware"] = {k: firmware[k] for k in read if k in firmware}
    for dotted in ABSENT_IF_NULL:
        group, _, leaf = dotted.partition(".")
        node = out.get(group)
        if isinstance(node, dict) and leaf in node and node[leaf] is None:
            out[group] = {k: v for k, v in node.items() if k != leaf}
    return out


def cell_key(trial_cfg: dict[str, Any]) -> str:
    """Stable key of a grid cell: the hash of its physical config (its seeds derive from it)."""
    return config_hash(physical_config(trial_cfg))


SEED_FREE_GROUPS = ("controller", "perturb")
"""Groups a trial's seed does not depend on: a gait under a push, or under another controller, starts from the
same initial states as without (common random numbers: differences come from the change, not the draw)."""
SEED_FREE_KEYS = (
    "robot.delivery",
    "robot.board.loop_ms",
    "robot.board.skill_pass_ms",
    "robot.board.run_delay_ms",
    "robot.board.balance",
    "robot.board.link_latency_s",
    "robot.motors",
    "robot.motor.name",
    "robot.motor.law",
    "robot.motor.envelope_clip",
    "robot.motor.pd",
    "robot.envelope",
    "robot.feasibility",
)
"""Keys a trial's seed does not depend on either: how the gait reaches the board (streamed or as a skill, and the
board's skill loop). A gait delivered another way starts from the same initial state, and a streamed trial keeps
the seed it had before these keys existed."""


class SharedTexts:
    """The canonical texts of the groups a grid's cells share with its fixed config, each made once.

    The cells of a grid differ only in the groups an axis sets; the others are the very objects of the fixed
    config (``base``), whose texts, once made, serve every cell (a group of a cell is the base's when it ``is``
    it). The physical text of ``robot`` also depends on the controller (:data:`READ_BY_CONTROLLER`): it is shared
    only with a cell whose controller reads what the base's reads.
    """

    def __init__(self, base: dict[str, Any]) -> None:
        self.base = base
        self._read = _read_by(base)
        self._physical: dict[str, str] = {}
        self._seeded: dict[str, str] = {}

    def physical(self, trial_cfg: dict[str, Any], group: str, value: Any) -> str:
        """The text of ``value``, the physical form of ``trial_cfg[group]``."""
        if trial_cfg[group] is not self.base.get(group) or _read_by(trial_cfg) != self._read:
            return _canonical(value)
        if group not in self._physical:
            self._physical[group] = _canonical(value)
        return self._physical[group]

    def seeded(self, trial_cfg: dict[str, Any], group: str, value: Any) -> str:
        """The text of ``value``, the form of ``trial_cfg[group]`` that seeds derive from."""
        if trial_cfg[group] is not self.base.get(group):
            return _canonical(value)
        if group not in self._seeded:
            self._seeded[group] = _canonical(value)
        return self._seeded[group]


def _read_by(trial_cfg: dict[str, Any]) -> tuple[str, ...]:
    controller = trial_cfg.get("controller")
    return READ_BY_CONTROLLER.get(controller.get("name", "") if isinstance(controller, dict) else "", ())


@dataclass(frozen=True)
class CellText:
    """What a cell's keys are made from (:func:`cell_text`): its key, its config's canonical text and the basis
    of its seeds."""

    key: str
    config: str
    basis: str


def cell_text(trial_cfg: dict[str, Any], shared: SharedTexts | None = None) -> CellText:
    """The cell's key and the texts its trials' keys and seeds are made from, each group of its config serialised
    once (not at all if ``shared`` holds its text).

    Canonical text is built from the inside out: a mapping's text is its keys' texts in sorted order, so the
    config's text is its groups' texts joined (tested equal to the definitions).
    """
    physical = physical_config(trial_cfg)
    if shared is None:
        texts = {g: _canonical(v) for g, v in physical.items()}
    else:
        texts = {g: shared.physical(trial_cfg, g, v) for g, v in physical.items()}
    config_text = _joined(physical, texts)
    seeded = physical_config(_seed_config(trial_cfg))
    if shared is None:
        seeded_texts = {g: texts[g] if v == physical[g] else _canonical(v) for g, v in seeded.items()}
    else:
        seeded_texts = {g: shared.seeded(trial_cfg, g, v) for g, v in seeded.items()}
    return CellText(
        hashlib.sha256(config_text.encode()).hexdigest()[:16],
        config_text,
        hashlib.sha256(_joined(seeded, seeded_texts).encode()).hexdigest()[:16],
    )


def cell_trials(
    trial_cfg: dict[str, Any] | CellText, seed_indices: range, model: str = "", shared: SharedTexts | None = None
) -> tuple[str, list[tuple[int, str]]]:
    """(the cell's key, (seed, trial key) of each of its trials ``seed_indices``), from the cell's config or its
    :func:`cell_text`: the one recipe of a trial's key.

    A trial key is the hash of ``{"config": .., "harness": .., "model": .., "seed": ..}`` as canonical text: the
    physical config, :data:`HARNESS_VERSION`, the model's fingerprint and the seed (:func:`trial_seed`). Each
    config group is serialised once and the hash of the keys' common head taken once for all the seeds.
    """
    text = trial_cfg if isinstance(trial_cfg, CellText) else cell_text(trial_cfg, shared)
    head = _key_head(text.config, model)
    out = []
    for index in seed_indices:
        seed = _seed_of(text.basis, index)
        out.append((seed, _keyed(head, seed)))
    return text.key, out


def _key_head(config_text: str, model: str) -> Any:
    """The running hash of a trial key's text up to its seed: the config's canonical text, harness and model."""
    head = '{"config":' + config_text + ',"harness":' + _canonical(HARNESS_VERSION) + ',"model":' + _canonical(model)
    return hashlib.sha256(head.encode())


def _keyed(head: Any, seed: int) -> str:
    """The trial key of ``seed`` from the hashed head of its text (:func:`_key_head`)."""
    digest = head.copy()
    digest.update((',"seed":' + _seed_text(seed) + "}").encode())
    return digest.hexdigest()[:16]


def _joined(groups: dict[str, Any], texts: dict[str, str]) -> str:
    """The canonical text of the mapping ``groups`` from its values' canonical ``texts``."""
    return "{" + ",".join(_quoted(str(g)) + ":" + texts[g] for g in sorted(groups, key=str)) + "}"


@functools.lru_cache(maxsize=256)
def _quoted(name: str) -> str:
    """A mapping key's canonical text (a JSON string), made once per name."""
    return json.dumps(name)


def _seed_text(seed: int) -> str:
    """A seed's canonical text, ``_canonical(seed)`` (a number's text is its float's repr, as JSON writes it)."""
    return repr(float(seed))


def _seed_of(basis: str, seed_index: int) -> int:
    digest = hashlib.sha256(f"{basis}/{int(seed_index)}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


def trial_seed(trial_cfg: dict[str, Any], seed_index: int) -> int:
    """The seed of trial ``seed_index`` of the cell whose trial config is ``trial_cfg`` (0 <= seed < 2**31).

    The one definition used by the sweep, the reruns of analysis, the GUI viewer and the replay: the replay's
    frame k is then the sweep's control step k of that trial.
    """
    return _seed_of(config_hash(physical_config(_seed_config(trial_cfg))), seed_index)


def _seed_config(trial_cfg: dict[str, Any]) -> dict[str, Any]:
    """The part of a trial config its seeds derive from: without SEED_FREE_GROUPS and SEED_FREE_KEYS (copies
    along the paths: the caller's dicts stay as they are)."""
    cfg = {g: v for g, v in trial_cfg.items() if g not in SEED_FREE_GROUPS}
    for dotted in SEED_FREE_KEYS:
        _drop(cfg, dotted)
    return cfg


def _drop(cfg: dict[str, Any], dotted: str) -> None:
    """Remove the key ``dotted`` (``group.a.b``) from ``cfg`` if it is there, copying the dicts along its path so
    that the caller's dicts stay as they are."""
    node: Any = cfg
    *path, leaf = dotted.split(".")
    for part in path:
        if not isinstance(node.get(part), dict):
            return
        node[part] = dict(node[part])
        node = node[part]
    node.pop(leaf, None)
