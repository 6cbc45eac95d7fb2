"""Writes tests/ui/valid/prev_sources.{reward,inputs.json,expected.json}: inputs
read before the step (`prev.observation[A:B]`, `prev.achieved_goal`) are
inputs like any other in a batch, under their own names.

The expected values are computed here with numpy, never with rewardc:

    .venv/bin/python tests/ui/gen/prev_cases.py
"""

import json
import math
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent.parent / "valid"

SOURCE = """\
# Sources read in the observation before the step.
reward prev_sources
input o: vec3 from prev.observation[0:3]
input before: vec3 from prev.achieved_goal
input after: vec3 from achieved_goal
input goal: vec3 from desired_goal
input torque: scalar from action[0:1]
let th = atan2(o[1], o[0])
term state_cost = -(th * th + 0.1 * (o[2] * o[2]))
term progress = dist(before, goal) - dist(after, goal)
term ctrl = -(0.001 * (torque * torque))
"""

ROWS = [
    # o (cos th, sin th, thdot), before, after, goal, torque
    ([math.cos(0.5), math.sin(0.5), 1.5], [1.0, 0.5, 0.4], [1.1, 0.6, 0.4], [1.2, 0.7, 0.5], 0.5),
    ([math.cos(3.0), math.sin(3.0), -8.0], [1.3, 0.7, 0.42], [1.3, 0.7, 0.42], [1.0, 1.0, 1.0], -2.0),
    ([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], 0.0),
]


def main() -> None:
    names = ("o", "before", "after", "goal", "torque")
    inputs = {n: [r[i] for r in ROWS] for i, n in enumerate(names)}
    terms: dict[str, list[float]] = {"state_cost": [], "progress": [], "ctrl": []}
    totals = []
    for o, before, after, goal, torque in ROWS:
        o, before, after, goal = (np.array(v) for v in (o, before, after, goal))
        th = math.atan2(o[1], o[0])
        state_cost = -(th * th + 0.1 * (o[2] * o[2]))
        # rewardc's `dist` is the square root of the left-to-right sum of squares.
        d = lambda a, b: math.sqrt(((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) + (a[2] - b[2]) ** 2)  # noqa: E731
        progress = d(before, goal) - d(after, goal)
        ctrl = -(0.001 * (torque * torque))
        for k, v in zip(terms, (state_cost, progress, ctrl), strict=True):
            terms[k].append(float(v))
        totals.append(float((state_cost + progress) + ctrl))
    (OUT / "prev_sources.reward").write_text(SOURCE)
    (OUT / "prev_sources.inputs.json").write_text(json.dumps(inputs, indent=1) + "\n")
    expected = {"total": totals, "terms": terms, "success": None}
    (OUT / "prev_sources.expected.json").write_text(json.dumps(expected, indent=1) + "\n")


if __name__ == "__main__":
    main()
