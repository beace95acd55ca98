"""The run report's sim-versus-robot section: a run's replay records beside the model (``make report``).

It reads the files of the record format (``<run>/replays/*/record.yaml``, ``imu.csv``, ``measured.yaml``) and the
calibrations written into the run (``<run>/*calibration*.yaml`` with their ``.traces.csv`` and ``.speeds.csv``, from
``python -m bittle calibrate -o``) with pandas and YAML alone: the analysis does not import the replay (``bittle``).
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import pandas as pd
import yaml

from .figures import headless_pyplot

ANCHOR, TITLE = "sim-vs-robot", "Sim versus robot"
RECORDS_GLOB = "replays/*/record.yaml"
CALIBRATIONS_GLOB = "*calibration*.yaml"
MAX_TRACES = 4
"""Records whose traces are drawn (the first ones); the table lists all."""


def _yaml(path: Path) -> dict:
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError):
        return {}
    return data if isinstance(data, dict) else {}


def records_table(run_dir: Path) -> pd.DataFrame:
    """One row per record of the run: what was replayed, the IMU samples, what was measured."""
    rows = []
    for meta_path in sorted(Path(run_dir).glob(RECORDS_GLOB)):
        meta, measured = _yaml(meta_path), _yaml(meta_path.with_name("measured.yaml"))
        walked, duration = measured.get("walked_m"), meta.get("duration_s")
        rows.append(
            {
                "record": meta_path.parent.name,
                "board": meta.get("board"),
                "firmware": meta.get("firmware"),
                "delivery": meta.get("delivery"),
                "gait": meta.get("gait"),
                "duration_s": duration,
                "imu_samples": meta.get("imu_samples"),
                "imu": "yes" if meta.get("imu_available") else f"no: {meta.get('imu_reason', '')}",
                "walked_m": walked,
                "speed_m_s": walked / duration if walked is not None and duration else None,
                "surface": measured.get("surface"),
            }
        )
    return pd.DataFrame(rows)


def _figure(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    headless_pyplot().close(fig)
    return '<img src="data:image/png;base64,' + base64.b64encode(buf.getvalue()).decode() + '">'


def traces_figure(traces: pd.DataFrame) -> str:
    """Robot and model pitch and roll per record, side by side: one row of two plots a record."""
    plt = headless_pyplot()
    names = list(dict.fromkeys(traces["record"]))[:MAX_TRACES]
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 2.4 * len(names)), squeeze=False)
    for row, name in zip(axes, names, strict=True):
        t = traces[traces["record"] == name]
        for ax, angle in zip(row, ("pitch", "roll"), strict=True):
            ax.plot(t["t_s"], t[f"robot_{angle}_deg"], label="robot (its IMU)", lw=1.2)
            ax.plot(t["t_s"], t[f"model_{angle}_deg"], label="calibrated model", lw=1.0, ls="--")
            ax.set_ylabel(f"{angle}, deg")
            ax.set_title(f"{Path(name).parent.name}/{Path(name).name}: {angle}", fontsize=9)
        row[0].legend(fontsize=8, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("s from the start of motion")
    fig.tight_layout()
    return _figure(fig)


def imu_figure(run_dir: Path, records: pd.DataFrame) -> str | None:
    """The robot's own IMU pitch and roll of each record (without a calibration to compare with)."""
    plt = headless_pyplot()
    shown = [r for r in records["record"] if (Path(run_dir) / "replays" / r / "imu.csv").is_file()][:MAX_TRACES]
    tables = [(r, pd.read_csv(Path(run_dir) / "replays" / r / "imu.csv")) for r in shown]
    tables = [(r, t) for r, t in tables if len(t)]
    if not tables:
        return None
    fig, axes = plt.subplots(len(tables), 1, figsize=(11, 2.2 * len(tables)), squeeze=False)
    for (name, t), ax in zip(tables, axes[:, 0], strict=True):
        ax.plot(t["t_s"], t["pitch_deg"], label="pitch", lw=1)
        ax.plot(t["t_s"], t["roll_deg"], label="roll", lw=1)
        ax.set_title(f"{name}: the robot's IMU", fontsize=9)
        ax.set_ylabel("deg")
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("s from the replay's start")
    fig.tight_layout()
    return _figure(fig)


def _table(df: pd.DataFrame) -> str:
    return df.to_html(index=False, na_rep="", float_format=lambda v: f"{v:.4g}", border=0)


def calibration_parts(path: Path) -> list[str]:
    """A calibration's parameters, its fit, and its traces and speeds beside the robot's."""
    data = _yaml(path)
    params = data.get("parameters") or {}
    table = pd.DataFrame(
        [
            {
                "key": k,
                "value": p.get("value"),
                "uncertainty": p.get("uncertainty"),
                "low": p.get("low"),
                "high": p.get("high"),
                "pinned down": "yes" if p.get("pinned") else "no",
            }
            for k, p in params.items()
        ]
    )
    parts = [
        f"<h3>{html.escape(path.name)}</h3><p>{html.escape(str(data.get('board')))} "
        f"{html.escape(str(data.get('firmware')))}, from {len(data.get('records') or [])} record(s); residual "
        f"{data.get('residual')} (the model's own values: {data.get('start_residual')}); sweep with "
        f"<code>robot.calibration={html.escape(str(path))}</code></p>",
        _table(table),
    ]
    speeds = path.with_name(path.name + ".speeds.csv")
    if speeds.is_file():
        table = pd.read_csv(speeds)
        table["record"] = [Path(r).parent.name for r in table["record"]]
        parts.append(_table(table))
    traces = path.with_name(path.name + ".traces.csv")
    if traces.is_file():
        parts.append(traces_figure(pd.read_csv(traces)))
    return parts


def sim_vs_robot(run_dir: Path) -> tuple[str, str, str, str]:
    """(anchor, title, body, why): the section's HTML, or why it is left out."""
    records = records_table(run_dir)
    calibrations = sorted(Path(run_dir).glob(CALIBRATIONS_GLOB))
    if records.empty and not calibrations:
        return ANCHOR, TITLE, "", "no replay records in the run (python -m bittle replay writes <run>/replays/)"
    parts = []
    if not records.empty:
        parts += ["<h3>Replays recorded</h3>", _table(records)]
    for path in calibrations:
        parts += calibration_parts(path)
    if not calibrations and not records.empty:
        fig = imu_figure(run_dir, records)
        parts += [fig] if fig else []
        parts.append(
            "<p>No calibration in the run: <code>python -m bittle calibrate RECORD... -o "
            f"{html.escape(str(Path(run_dir) / 'calibration.yaml'))}</code> fits the model and draws it here.</p>"
        )
    return ANCHOR, TITLE, "".join(parts), ""


__all__ = ["records_table", "sim_vs_robot"]
