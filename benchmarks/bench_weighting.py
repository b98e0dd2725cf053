"""Weighting benchmark: oracle label accuracy on the true rectangles, timings, ablations.

    python benchmarks/bench_weighting.py [--quick] [--sizes 24,32,48,100] [--taus ...]

Built-in dataset (``data=synthetic``), 4-fold cross-validation with folds fixed by seed 0.
Prints, for depth on and off, the per-class oracle accuracy of each factor alone and of
all three together; fit time per fold; time to score 1,500 proposals per image; the effect
of the patch size M; robustness to lighting and noise changes of the test images; and
writes ``docs/images/codewords.png`` (the codewords learnt on the whole dataset).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# one core, as the targets are stated (and the machine is shared)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from furniseg.core.geometry import rectify  # noqa: E402
from furniseg.core.registry import DATA, WEIGHTING  # noqa: E402
from furniseg.core.types import LABELS, Front  # noqa: E402

cv2.setNumThreads(1)

ROOT = Path(__file__).resolve().parents[1]
ABLATIONS = {
    "appearance only": dict(appearance=True, shape=False, prior=False),
    "shape only": dict(appearance=False, shape=True, prior=False),
    "prior only": dict(appearance=False, shape=False, prior=True),
    "all": dict(appearance=True, shape=True, prior=True),
    "all, no context": dict(appearance=True, shape=True, prior=True, context=False),
    "shape only, no context": dict(appearance=False, shape=True, prior=False, context=False),
}


def folds(n: int, k: int = 4, seed: int = 0) -> list[np.ndarray]:
    return np.array_split(np.random.default_rng(seed).permutation(n), k)


def perturb(front: Front, rng: np.random.Generator) -> Front:
    """Another renderer's and sensor's look: global gain and gamma, a lighting ramp, blur,
    sensor noise; with depth, extra axial noise (a far Kinect) and dropouts."""
    img = front.rgb.astype(np.float64) / 255.0
    h, w = img.shape[:2]
    ramp = np.linspace(1 - 0.3, 1 + 0.1, w)[None, :, None] if rng.random() < 0.5 else 1.0
    img = np.clip(img * rng.uniform(0.6, 1.3) * ramp, 0, 1) ** rng.uniform(0.7, 1.5)
    sigma = rng.uniform(0.0, 1.5)
    if sigma > 0.3:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    img = img + rng.normal(0, rng.uniform(0.01, 0.04), img.shape)
    rgb = (np.clip(img, 0, 1) * 255).astype(np.uint8)
    depth = front.depth
    if depth is not None:
        depth = depth + rng.normal(0, rng.uniform(0.0, 0.004), depth.shape).astype(np.float32)
        depth[(rng.random(depth.shape) < rng.uniform(0.0, 0.1)) | (front.depth <= 0)] = 0.0
    return Front(front.sample_id, rgb, depth, front.H, front.gt_boxes, front.gt_labels)


def random_boxes(front: Front, n: int, rng: np.random.Generator) -> np.ndarray:
    h, w = front.height, front.width
    x0 = rng.uniform(0, w - 32, n)
    y0 = rng.uniform(0, h - 32, n)
    x1 = np.minimum(x0 + rng.uniform(32, w, n), w)
    y1 = np.minimum(y0 + rng.uniform(32, h, n), h)
    return np.stack([x0, y0, x1, y1], axis=1)


def oracle_cv(
    fronts: list[Front], cfg: dict, use_depth: bool, transform=None, preds: dict | None = None
):
    """Confusion matrix over all test folds, fit seconds per fold, models; with ``preds``
    also each test image's predicted labels (by image index)."""
    conf = np.zeros((3, 3), dtype=np.int64)
    fit_s, models = [], []
    rng = np.random.default_rng(1)
    for test_idx in folds(len(fronts)):
        test = set(test_idx.tolist())
        train = [f for i, f in enumerate(fronts) if i not in test]
        model = WEIGHTING.build(cfg, use_depth=use_depth)
        t = time.perf_counter()
        model.fit(train)
        fit_s.append(time.perf_counter() - t)
        for i in test_idx:
            f = fronts[i] if transform is None else transform(fronts[i], rng)
            pred = model.weigh(f, f.gt_boxes).probs.argmax(axis=1)
            np.add.at(conf, (f.gt_labels, pred), 1)
            if preds is not None:
                preds[int(i)] = pred
        models.append(model)
    return conf, fit_s, models


def per_class(conf: np.ndarray) -> np.ndarray:
    return np.diag(conf) / np.maximum(conf.sum(axis=1), 1)


def row(name: str, conf: np.ndarray, extra: str = "") -> str:
    acc = per_class(conf)
    mean = float(acc.mean())
    return f"| {name} | " + " | ".join(f"{a:.3f}" for a in acc) + f" | {mean:.3f} |{extra}"


def header(cols: str = "") -> str:
    head = "| config | " + " | ".join(LABELS) + " | mean |" + cols
    return head + "\n" + "|---" * (head.count("|") - 1) + "|"


def scoring_time(models, fronts, n_boxes: int = 1500, n_images: int = 10) -> tuple[float, float]:
    """Median (wall, CPU) seconds to weigh ``n_boxes`` random proposals of one image; CPU
    time is what one core costs when the machine is shared (wall time then inflates)."""
    rng = np.random.default_rng(2)
    wall, cpu = [], []
    for f in fronts[:n_images]:
        boxes = random_boxes(f, n_boxes, rng)
        t, c = time.perf_counter(), time.process_time()
        models[0].weigh(f, boxes)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return float(np.median(wall)), float(np.median(cpu))


def grip_cost(fronts: list[Front], n_images: int = 20) -> str:
    """CPU ms per front of the depth handle mass with and without the cut-in grips,
    interleaved on the same fronts (one side-by-side measurement)."""
    from furniseg.ops.handles import depth_handle_mass

    cost = {False: [], True: []}
    for f in fronts[:n_images]:
        for recess in (False, True):
            c = time.process_time()
            depth_handle_mass(f.depth, recess=recess)
            cost[recess].append(1e3 * (time.process_time() - c))
    off, on = float(np.median(cost[False])), float(np.median(cost[True]))
    return f"depth handle mass: {off:.1f} ms CPU per front, with grips {on:.1f} ms (median of 20)"


def save_codewords(model, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = model.patch_size
    books = model.appearance_.codebooks_
    n_cols = max(len(c) for c in books)
    fig, axes = plt.subplots(3, n_cols, figsize=(2.4 * n_cols, 4.6), squeeze=False)
    for lab, book in enumerate(books):
        for j in range(n_cols):
            ax = axes[lab, j]
            ax.set_xticks([])
            ax.set_yticks([])
            if j < len(book):
                chans = book[j].reshape(-1, m, m)  # oriented: |dx| left, |dy| right
                ax.imshow(np.concatenate(list(chans), axis=1), cmap="magma")
            else:
                ax.axis("off")
            if j == 0:
                ax.set_ylabel(LABELS[lab])
    what = "|dx| | |dy|" if model.channels == "oriented" else "gradient magnitude"
    fig.suptitle(f"codewords (M={m}, {what})")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def robustness(fronts: dict, base: dict) -> None:
    """Models trained on clean images, tested on perturbed ones (``perturb``)."""
    print("## robustness: test images with other gain/gamma/lighting ramp/blur/noise\n")
    print(header(" depth |"))
    for use_depth in (True, False):
        conf, _, _ = oracle_cv(fronts[use_depth], base, use_depth, transform=perturb)
        print(row("all, perturbed test", conf, f" {'on' if use_depth else 'off'} |"))
        conf, _, _ = oracle_cv(fronts[use_depth], {**base, "context": False}, use_depth, perturb)
        print(row("all, no context, perturbed", conf, f" {'on' if use_depth else 'off'} |"))
        conf, _, _ = oracle_cv(
            fronts[use_depth], {**base, "shape": False, "prior": False}, use_depth, perturb
        )
        print(row("appearance only, perturbed", conf, f" {'on' if use_depth else 'off'} |"))
        sys.stdout.flush()
    print()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="only the main tables")
    ap.add_argument("--sizes", default="24,32,48,100")
    ap.add_argument("--taus", default="")
    ap.add_argument("--codewords-only", action="store_true", help="only write the picture")
    ap.add_argument("--perturb", action="store_true", help="with --quick: add the robustness table")
    ap.add_argument("--errors", action="store_true", help="only the breakdown of the oracle errors")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    samples = DATA.build({"name": "synthetic"}).load()
    fronts = {d: [rectify(s, 500, use_depth=d) for s in samples] for d in (True, False)}
    n_ie = np.bincount(np.concatenate([f.gt_labels for f in fronts[False]]), minlength=3)
    print(
        f"{len(samples)} images, IEs per class {dict(zip(LABELS, n_ie.tolist(), strict=True))}, "
        f"loaded+rectified in {time.perf_counter() - t0:.1f}s\n"
    )

    base = {"name": "codebook_svm"}
    if args.errors:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from weighting_errors import error_breakdown

        for use_depth in (True, False):
            error_breakdown(samples, fronts[use_depth], base, use_depth)
        return 0
    for use_depth in () if args.codewords_only else (True, False):
        print(f"## oracle label accuracy, depth {'on' if use_depth else 'off'} (4-fold CV)\n")
        print(header(" fit s/fold |"))
        for name, abl in ABLATIONS.items():
            conf, fit_s, models = oracle_cv(fronts[use_depth], {**base, **abl}, use_depth)
            print(row(name, conf, f" {np.mean(fit_s):.2f} |"))
            if name == "all":
                all_conf, all_models = conf, models
        conf, fit_s, _ = oracle_cv(fronts[use_depth], {"name": "shape_only"}, use_depth)
        print(row("shape_only plugin", conf, f" {np.mean(fit_s):.2f} |"))
        print(f"\nconfusion (rows true, cols predicted; all factors):\n{all_conf}")
        wall, cpu = scoring_time(all_models, fronts[use_depth])
        print(
            f"scoring 1,500 proposals: {wall:.3f} s wall, {cpu:.3f} s CPU per image (median of 10)"
        )
        if use_depth:
            print(grip_cost(fronts[True]))
        sys.stdout.flush()

    if args.taus:
        print("## appearance temperature tau (all factors)\n")
        print(header(" depth |"))
        for tau in [float(v) for v in args.taus.split(",")]:
            for use_depth in (False, True):
                conf, _, _ = oracle_cv(fronts[use_depth], {**base, "tau": tau}, use_depth)
                print(row(f"tau={tau}", conf, f" {'on' if use_depth else 'off'} |"))
        print()

    if not (args.quick or args.codewords_only) or args.perturb:
        robustness(fronts, base)

    if not (args.quick or args.codewords_only):
        print("## patch size M (depth off, all factors; sigma and border scaled with M)\n")
        print(header(" fit s/fold | score s/img (CPU) |"))
        for m in [int(v) for v in args.sizes.split(",")]:
            cfg = {**base, "patch_size": m, "sigma": 4.0 * m / 100, "border": round(4 * m / 100)}
            conf, fit_s, models = oracle_cv(fronts[False], cfg, False)
            _, cpu = scoring_time(models, fronts[False], n_images=3)
            print(row(f"M={m}", conf, f" {np.mean(fit_s):.2f} | {cpu:.3f} |"))

    model = WEIGHTING.build(base, use_depth=False).fit(fronts[False])
    save_codewords(model, ROOT / "docs" / "images" / "codewords.png")
    print(f"\nwrote docs/images/codewords.png; total {time.perf_counter() - t0:.0f}s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
