"""Leave one construction style out: train without it, test on it (the style-transfer protocol).

    python benchmarks/bench_styles.py [--families shaker raised glass face_frame bar filled]
                                      [--depth on off] [--n 160] [--test-n 40]
                                      [--out DIR] [-- more overrides]

For each style family and depth setting, the real command

    python -m furniseg +energy=full depth=D protocol=transfer
        data.styles=real data.leave_out=F data.n=N
        test_data=synthetic test_data.styles=real test_data.only=F test_data.seed=1 test_data.n=M

trains on ``--n`` images of the ``real`` mix without style F (``leave_out``: its share goes
to the rest of its kind) and tests on ``--test-n`` images of another seed where F is the
only choice of its kind (``only``) -- so a figure is how the method does on a construction
it never saw. Each run has its own folder (``--out``, default a temporary one) with its
MLflow store. Printed: structure F1 and precision, the combined score, and the share of
all predictions that are false positives lying inside one true element (more than 80 % of
the box: a panel, a frame, a fragment cut along a handle; ``bench_pipeline.error_kinds``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_pipeline import error_kinds  # noqa: E402
from lib_runs import run_furniseg  # noqa: E402

from furniseg.core.geometry import xywh_to_xyxy  # noqa: E402
from furniseg.data.cache import cached_set  # noqa: E402
from furniseg.data.coco import load_dataset  # noqa: E402
from furniseg.data.params import GeneratorParams  # noqa: E402
from furniseg.data.styles import FAMILIES  # noqa: E402

KEYS = [("structure/f1", "F1"), ("structure/precision", "P"), ("segmentation/combined", "comb")]


def command(family: str, depth: str, n: int, test_n: int, extra: list[str]) -> list[str]:
    return [
        "+energy=full", f"depth={depth}", "protocol=transfer",
        "data.styles=real", f"data.leave_out={family}", f"data.n={n}",
        "test_data=synthetic", "test_data.styles=real", f"test_data.only={family}",
        "test_data.seed=1", f"test_data.n={test_n}", *extra,
    ]  # fmt: skip


def inside_share(cwd: Path, family: str, test_n: int) -> tuple[float, int]:
    """(false positives inside one true element / all predictions, number of predictions)
    of the run in ``cwd``, against the test set's ground truth."""
    (pred_file,) = (cwd / "runs" / "outputs").glob("*/predictions.jsonl")
    params = GeneratorParams(n=test_n, seed=1, styles="real", only=family)
    truth = {s.id: s.boxes for s in load_dataset(cached_set(params, cwd / "runs" / "datasets"))}
    inside = total = 0
    for line in pred_file.read_text().splitlines():
        rec = json.loads(line)
        boxes = xywh_to_xyxy(np.array([r["bbox"] for r in rec["results"]], dtype=np.float64))
        fp, _, _, _ = error_kinds(boxes, truth[rec["image_id"]])
        inside += fp["fragment"]
        total += len(boxes)
    return inside / max(total, 1), total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", nargs="+", default=list(FAMILIES), choices=FAMILIES)
    ap.add_argument("--depth", nargs="+", default=["on", "off"], choices=["on", "off"])
    ap.add_argument("--n", type=int, default=160, help="training images")
    ap.add_argument("--test-n", type=int, default=40, help="test images of the left-out style")
    ap.add_argument("--out", default="", help="keep the runs here")
    ap.add_argument("overrides", nargs="*", help="more furniseg overrides (after --)")
    args = ap.parse_args()
    work = Path(args.out or tempfile.mkdtemp(prefix="furniseg-styles-")).resolve()
    rows = []
    for family in args.families:
        for depth in args.depth:
            cwd = work / f"{family}_depth_{depth}"
            m = run_furniseg(cwd, command(family, depth, args.n, args.test_n, args.overrides))
            share, n_pred = inside_share(cwd, family, args.test_n)
            rows.append((family, depth, m, share, n_pred))
            print(f"{family} depth {depth}: " + ", ".join(
                f"{short} {m.get(k, float('nan')):.3f}" for k, short in KEYS
            ) + f", inside one element {share:.3f} of {n_pred}", flush=True)  # fmt: skip
    print(f"\ntrained on {args.n} images of styles=real without the style, tested on "
          f"{args.test_n} of it (test_data.seed=1); runs in {work}")  # fmt: skip
    print(
        "| style left out | depth | "
        + " | ".join(s for _, s in KEYS)
        + " | FP inside one element |"
    )
    print("|---" * (len(KEYS) + 3) + "|")
    for family, depth, m, share, _ in rows:
        vals = " | ".join(f"{m.get(k, float('nan')):.3f}" for k, _ in KEYS)
        print(f"| {family} | {depth} | {vals} | {share:.3f} |")


if __name__ == "__main__":
    main()
