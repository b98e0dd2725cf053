"""Finding the front: ``front=auto`` against the built-in set's true front quads.

    python benchmarks/bench_front.py [--n 120] [--seed 1] [--n-train 120] [--depth on off]
                                     [--end-to-end] [--out DIR] [-- overrides]

For head-on views (``data.angled=0``) and views at an angle (``angled=1``: yaw and pitch up
to 35 degrees), generated with ``--seed``, prints the front finder's quad IoU with the true
front (mean, and the share of images at 0.90 or more; no front found counts 0), how many
images it found no front in, and its time per image on one core (median CPU seconds, BLAS
and OpenMP held to one thread). The line quads' scorer is first fitted on ``--n-train``
images of generator seed ``--seed + 1000`` (the same kind of view), as the main job fits it
on the training fold.

``--end-to-end`` also runs the real main job on each view (4-fold) with ``front=given`` and
``front=auto`` and prints structure F1 of both and the drop (the issue's target: at most
0.02 with depth, 0.04 without); each run has its own folder under ``--out``. Then, per
view, the images binned by the IoU of the front found: both runs' F1 in each bin and the
true elements ``auto`` loses there (a wrong front, or one a few pixels off). The overrides
go to those runs; the ``front.`` ones (``front.rgb.lines=16``) to the finder's table too.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lib_runs import run_furniseg  # noqa: E402

from furniseg.app.config import compose  # noqa: E402
from furniseg.app.experiment import load_samples  # noqa: E402
from furniseg.core import evaluation as ev  # noqa: E402
from furniseg.core.geometry import quad_iou, whole_image_quad, xywh_to_xyxy  # noqa: E402
from furniseg.core.registry import FRONT  # noqa: E402
from furniseg.core.types import LABELS  # noqa: E402
from furniseg.data.generator import generate_sample  # noqa: E402
from furniseg.data.params import GeneratorParams  # noqa: E402

VIEWS = {"head-on": 0.0, "angled": 1.0}


def finder_figures(
    n: int, seed: int, angled: float, depth: bool, n_train: int, overrides: list[str]
) -> dict[str, float]:
    finder = FRONT.build(_auto_config(overrides), use_depth=depth)
    # the line quads' scorer learns from the training fronts (another seed's images)
    train = GeneratorParams(n=n_train, seed=seed + 1000, angled=angled)
    finder.fit_samples([generate_sample(train, i) for i in range(n_train)])
    params = GeneratorParams(n=n, seed=seed, angled=angled)
    ious, secs, none = [], [], 0
    for i in range(n):
        s = generate_sample(params, i)
        blank = type(s)(id=s.id, stem=s.stem, rgb=s.rgb, depth=s.depth, meta=s.meta)
        with threadpool_limits(1):  # one core: no BLAS or OpenMP threads beside it
            t0 = time.process_time()
            found = finder.find(blank)
            secs.append(time.process_time() - t0)
        quads = found.quads or [whole_image_quad(s.width, s.height)]
        none += not found.quads
        ious.append(max(quad_iou(q, s.front_quad) for q in quads))
    a = np.asarray(ious)
    return {
        "iou": float(a.mean()),
        "at_0.9": float((a >= 0.9).mean()),
        "none": none,
        "s": float(np.median(secs)),
    }


BINS = (0.0, 0.8, 0.9, 0.95, 1.01)


def by_front_iou(given: Path, auto: Path, overrides: list[str]) -> list[str]:
    """Table rows: the test images binned by the IoU of the front ``auto`` found, with
    structure F1 of both runs over each bin's images and the true elements ``auto`` loses."""
    cfg = compose([*overrides, f"data.cache_dir={given / 'runs' / 'datasets'}"])
    truth = {s.id: s for s in load_samples(cfg["data"], "data")}
    runs = []
    for folder in (given, auto):
        (path,) = (folder / "runs" / "outputs").glob("*/predictions.jsonl")
        runs.append({r["image_id"]: r for r in map(json.loads, path.open())})
    rows = []  # (front iou, tp/pred/true of given, of auto)
    for sid, rec in runs[1].items():
        s = truth[sid]
        counts = []
        for run in runs:
            res = run[sid]["results"]
            boxes = xywh_to_xyxy([e["bbox"] for e in res])
            labels = np.array([LABELS.index(e["label"]) for e in res], dtype=np.int64)
            c = ev.evaluate_image(boxes, labels, s.boxes, s.labels)
            counts += [c.tp, c.n_pred, c.n_gt]
        whole = whole_image_quad(s.width, s.height)
        quads = [whole if q is None else np.asarray(q) for q in rec.get("front_quads") or [None]]
        rows.append((max(quad_iou(q, s.front_quad) for q in quads), *counts))
    a = np.array(rows, dtype=np.float64)
    out = []
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        m = (a[:, 0] >= lo) & (a[:, 0] < hi)
        if not m.any():
            continue
        f1 = [2 * a[m, k].sum() / max(a[m, k + 1].sum() + a[m, k + 2].sum(), 1) for k in (1, 4)]
        lost = int(a[m, 1].sum() - a[m, 4].sum())
        out.append(
            f"| [{lo:.2f}, {min(hi, 1):.2f}) | {m.sum()} | {f1[0]:.3f} | {f1[1]:.3f} | {lost} |"
        )
    return out


def _auto_config(overrides: list[str]) -> dict:
    """``front=auto`` as the config composes it, with the overrides of ``front.`` keys."""
    return compose(["front=auto", *(o for o in overrides if o.startswith("front."))])["front"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=120)  # sets of 40 differ by up to 0.1
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n-train", type=int, default=120)
    ap.add_argument("--depth", nargs="+", default=["on", "off"], choices=["on", "off"])
    ap.add_argument("--end-to-end", action="store_true")
    ap.add_argument("--out", default="")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    print(f"front=auto on {args.n} images of generator seed {args.seed}")
    print("| view | depth | front/iou | share >= 0.90 | no front | s/image (CPU, one core) |")
    print("|---|---|---|---|---|---|")
    for view, angled in VIEWS.items():
        for depth in args.depth:
            m = finder_figures(
                args.n, args.seed, angled, depth == "on", args.n_train, args.overrides
            )
            print(
                f"| {view} | {depth} | {m['iou']:.3f} | {m['at_0.9']:.2f} | {m['none']} | "
                f"{m['s']:.3f} |",
                flush=True,
            )
    if not args.end_to_end:
        return
    work = Path(args.out or tempfile.mkdtemp(prefix="furniseg-front-")).resolve()
    bins: dict[tuple[str, str], list[str]] = {}
    print("\n| view | depth | F1 given | F1 auto | drop | front/iou |")
    print("|---|---|---|---|---|---|")
    for view, angled in VIEWS.items():
        for depth in args.depth:
            f1 = {}
            for finder in ("given", "auto"):
                cwd = work / f"{view}_{depth}_{finder}"
                over = [
                    "+energy=full", f"depth={depth}", f"front={finder}",
                    f"data.angled={angled}", *args.overrides,
                ]  # fmt: skip
                f1[finder] = run_furniseg(cwd, over)
            g, a = f1["given"]["structure/f1"], f1["auto"]["structure/f1"]
            iou = f1["auto"].get("front/iou", float("nan"))
            print(
                f"| {view} | {depth} | {g:.3f} | {a:.3f} | {g - a:+.3f} | {iou:.3f} |", flush=True
            )
            bins[(view, depth)] = by_front_iou(
                work / f"{view}_{depth}_given",
                work / f"{view}_{depth}_auto",
                [f"data.angled={angled}", *args.overrides],
            )
    for (view, depth), rows in bins.items():
        print(f"\n{view}, depth {depth}: images by the found front's IoU")
        print("| front/iou | images | F1 given | F1 auto | true elements lost |")
        print("|---|---|---|---|---|")
        print("\n".join(rows))


if __name__ == "__main__":
    main()
