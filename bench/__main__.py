"""``python -m bench [--part trial,e2e,scale,journal] [--repeats 5] [--quick]`` (``make bench``): the harness's speed,
as Markdown tables (docs/results/bench.md).

Parts: ``trial`` the trial loop against bare stepping (``bench.harness``); ``e2e`` start-up and whole grids against
bare stepping run beside them (``bench.e2e``); ``scale`` a synthetic run of 10^5 trials (``bench.scale``);
``journal`` the optimiser's time per trial as a study grows to 10^4 trials (``bench.journal``). All by default;
``--quick`` runs a smoke test of ``trial`` only.
"""

import argparse
import datetime as dt
from pathlib import Path

from bench.harness import machine, markdown, run

PARTS = ("trial", "e2e", "scale", "journal")

if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    ap.add_argument("--part", default=",".join(PARTS), help=f"comma-separated, of {', '.join(PARTS)} (default all)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of each figure of trial, e2e (default 5)")
    ap.add_argument("--quick", action="store_true", help="tiny sizes, no grid sweeps: checks the benchmark runs")
    args = ap.parse_args()
    parts = [p for p in args.part.split(",") if p]
    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        ap.error(f"--part must name parts among {', '.join(PARTS)}, got {', '.join(unknown)}")
    if args.quick:
        parts = ["trial"]
    out = Path("outputs/bench")
    out.mkdir(parents=True, exist_ok=True)
    sections = [f"Machine: {', '.join(f'{k} {v}' for k, v in machine().items())}.", ""]
    if "trial" in parts:
        figures, notes = run(args.repeats, args.quick)
        sections += ["## The trial loop", "", markdown(figures, machine(), notes, args.repeats)]
    if "e2e" in parts:
        from bench import e2e

        _, text = e2e.run(args.repeats)
        sections += ["## Start-up and end to end", "", text]
    if "scale" in parts:
        from bench import scale

        sections += ["## 10^5 trials", "", scale.markdown(scale.measure())]
    if "journal" in parts:
        from bench import journal

        _, text = journal.run(journal.SAMPLER_TRIALS)
        sections += ["## A study of 10^4 trials", "", text]
    text = "\n".join(sections)
    path = out / f"{dt.datetime.now().strftime('%Y-%m-%d_%H-%M-%S')}.md"
    path.write_text(text)
    print(text)
    print(f"wrote {path}")
