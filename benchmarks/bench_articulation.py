"""Robot-ready output on the built-in set: handles, hinge sides, motion, corners and axes.

    python benchmarks/bench_articulation.py [--depth on off] [--out DIR] [-- more overrides]

For each depth setting, the real main job

    python -m furniseg +energy=full depth=D [overrides]

(the built-in set, 4-fold), each in its own folder (``--out``, default a temporary one) with
its MLflow store. Printed per run: ``handles/f1`` and ``handles/center_hit`` (over
correctly found elements), ``articulation/hinge_acc`` (found doors) and ``motion_acc``,
``geometry/corner_err_mm`` and ``axis_err_deg`` (depth on), the element F1 they are
conditioned on, and the median time per image the refine (which places the boxes' sides
the corners inherit), handles, articulation and 3D stages add (from each image's
``timings`` in ``predictions.jsonl``), against the issue's targets.
Smaller runs for a quick look: ``-- data.n=40 protocol.folds=2``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lib_runs import run_furniseg  # noqa: E402

KEYS = [
    ("structure/f1", "element F1"),
    ("handles/f1", "handles F1"),
    ("handles/center_hit", "centre hit"),
    ("articulation/hinge_acc", "hinge acc"),
    ("articulation/motion_acc", "motion acc"),
    ("geometry/corner_err_mm", "corner err mm"),
    ("geometry/axis_err_deg", "axis err deg"),
]
# (key, depth) -> (bound, "ge" or "le")
TARGETS = {
    ("handles/f1", "on"): (0.90, "ge"),
    ("handles/f1", "off"): (0.80, "ge"),
    ("handles/center_hit", "on"): (0.95, "ge"),
    ("handles/center_hit", "off"): (0.90, "ge"),
    ("articulation/hinge_acc", "on"): (0.95, "ge"),
    ("articulation/hinge_acc", "off"): (0.90, "ge"),
    ("geometry/corner_err_mm", "on"): (15.0, "le"),
    ("geometry/axis_err_deg", "on"): (3.0, "le"),
}
STAGES = ("refine", "handles", "articulation", "geometry")
TIME_TARGET_S = 0.05


def added_seconds(cwd: Path) -> float:
    """Median over the run's test images of the time its robot stages took."""
    (pred_file,) = (cwd / "runs" / "outputs").glob("*/predictions.jsonl")
    per = []
    for line in pred_file.read_text().splitlines():
        t = json.loads(line).get("timings", {})
        per.append(sum(float(t.get(k, 0.0)) for k in STAGES))
    return float(np.median(per)) if per else float("nan")


def _cell(key: str, depth: str, m: dict[str, float]) -> str:
    if key not in m:
        return "–"
    v = m[key]
    text = f"{v:.1f}" if key.startswith("geometry/") else f"{v:.3f}"
    bound = TARGETS.get((key, depth))
    if bound is None:
        return text
    ok = v >= bound[0] if bound[1] == "ge" else v <= bound[0]
    return f"{text} {'≥' if bound[1] == 'ge' else '≤'} {bound[0]:g} {'met' if ok else 'NOT met'}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--depth", nargs="+", default=["on", "off"], choices=["on", "off"])
    ap.add_argument("--out", default="", help="keep the runs here")
    ap.add_argument("overrides", nargs="*", help="more furniseg overrides (after --)")
    args = ap.parse_args()
    work = Path(args.out or tempfile.mkdtemp(prefix="furniseg-articulation-")).resolve()
    rows = []
    for depth in args.depth:
        cwd = work / f"depth_{depth}"
        m = run_furniseg(cwd, ["+energy=full", f"depth={depth}", *args.overrides])
        rows.append((depth, m, added_seconds(cwd)))
    print(f"\nthe main job ({' '.join(args.overrides) or 'defaults'}); runs in {work}")
    print("| depth | " + " | ".join(s for _, s in KEYS) + " | added s/image |")
    print("|---" * (len(KEYS) + 2) + "|")
    for depth, m, added in rows:
        cells = " | ".join(_cell(k, depth, m) for k, _ in KEYS)
        ok = "met" if added <= TIME_TARGET_S else "NOT met"
        print(f"| {depth} | {cells} | {added:.3f} ≤ {TIME_TARGET_S} {ok} |")


if __name__ == "__main__":
    main()
