"""Usage: python scripts/strain_figures.py

Print the ring strain figures that justify the scorer's stretch threshold: at rest, carried
cleanly, held by both arms in a clean hand-off, pulled sideways on its peg, pulled apart.
"""

from __future__ import annotations

import sys

import numpy as np

from telescale.scoring import STRETCH_THRESHOLD
from telescale.tools.scripted import Script, grasp, pick
from telescale.world import World


def _max_strain(script: Script, action) -> float:
    vals = []
    script.observer = lambda w: vals.append(w.ring_strain("ring_front"))
    action()
    script.observer = None
    return max(vals)


def run() -> list[str]:
    """Measure each situation in the real scene; return the lines."""
    out = []
    w = World()
    s = Script(w)
    out.append(f"at rest on its peg        {_max_strain(s, lambda: s.hold(1.0)) * 100:6.3f} %")
    pick(s, "left", "ring_front")
    carry = _max_strain(
        s, lambda: s.move("left", s.target["left"][0] + [0.03, 0.01, 0], duration=1.0)
    )
    out.append(f"carried cleanly           {carry * 100:6.3f} %")
    centre = w.ring_points("ring_front").mean(axis=0)
    s.move("left", s.target["left"][0] + (np.array([0.05, 0.045, 0.035]) - centre), duration=1.0)

    def take():
        grasp(s, "right", "ring_front")
        s.hold(0.5)

    out.append(f"held by both (clean)      {_max_strain(s, take) * 100:6.3f} %")
    left0 = s.target["left"][0].copy()
    apart = _max_strain(s, lambda: s.move("left", left0 + [-0.008, 0, 0], duration=0.5))
    out.append(f"pulled apart 8 mm         {apart * 100:6.3f} %")
    for pull in (0.005, 0.0075, 0.010, 0.014):
        w2 = World()
        s2 = Script(w2)
        t = grasp(s2, "left", "ring_front")
        s2.move("left", t + [0, 0, 0.004], duration=0.3)
        v = _max_strain(
            s2, lambda s2=s2, t=t, pull=pull: s2.move("left", t + [-pull, 0, 0.004], duration=0.5)
        )
        out.append(
            f"pulled {pull * 1e3:4.1f} mm on its peg  {v * 100:6.3f} %   (grasp {'held' if w2.holders('ring_front') else 'slipped'})"
        )
    out.append(f"stretch threshold         {STRETCH_THRESHOLD * 100:6.3f} %")
    return out


def main() -> int:
    """Print the figures."""
    for line in run():
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
