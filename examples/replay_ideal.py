"""The ideal case (report section 5.1) in 3-D: a self-contained HTML replay.

Writes examples/output/replay_ideal.html: open it in any browser (from disk). It shows the
3R elbow, the four contact forces B, D, F, G as blue arrows while they act, the desired
(green) and actual (purple) tool-tip paths, and the detector's state (red lamp while
|sigma| > eps). Add ``#t=22`` to the page's URL to open it paused at t = 22 s.
"""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.viz import write_replay

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    run = run_scenario("ideal", progress=True)
    path = write_replay(run, out / "replay_ideal.html")
    print(f"wrote {path}: open it in a browser ({path.resolve().as_uri()}#t=22 starts at 22 s)")
