"""``python -m bench [--repeats 3] [--quick]`` (``make bench``): the harness's speed, as a Markdown table."""

import argparse
import datetime as dt
from pathlib import Path

from bench.harness import machine, markdown, run

if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__)
    ap.add_argument("--repeats", type=int, default=5, help="repeats of each figure (default 5)")
    ap.add_argument("--quick", action="store_true", help="tiny sizes, no grid sweeps: checks the benchmark runs")
    args = ap.parse_args()
    out = Path("outputs/bench")
    out.mkdir(parents=True, exist_ok=True)
    figures, notes = run(args.repeats, args.quick)
    text = markdown(figures, machine(), notes, args.repeats)
    path = out / f"{dt.datetime.now().strftime('%Y-%m-%d_%H-%M-%S')}.md"
    path.write_text(text)
    print(text)
    print(f"wrote {path}")
