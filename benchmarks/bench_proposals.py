"""Proposal stage on the built-in dataset, 4-fold: recall before/after augmentation, pool
size, edges/f1 and seconds per image, for depth on and off (issue 4's targets).

    python benchmarks/bench_proposals.py [--n 160] [--folds 4] [--edges forest canny]
        [--set lines.score=count ...] [--perturb] [--images DIR] [--root DATASET_DIR]

Recall counts a true IE as found when some proposal has IoU > 0.65 with it. Times are per
image on one core: CPU seconds of this process (wall-clock is printed too; the machine is
shared, so wall time is noisy). ``--perturb`` also scores the test fronts after extra
blur, noise and contrast loss the models never saw in training (robustness, not tuning).
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import yaml

from furniseg.core.evaluation import proposal_hits
from furniseg.core.experiment import cv_folds
from furniseg.core.geometry import rectify
from furniseg.core.registry import AUGMENTERS, DATASETS, EDGES, LINES, PROPOSERS
from furniseg.core.types import Front
from furniseg.plugins.edges.quality import edge_f1

CONF = Path(__file__).resolve().parents[1] / "furniseg" / "conf"


def yaml_cfg(group: str, name: str) -> dict:
    from omegaconf import OmegaConf

    return dict(OmegaConf.to_container(OmegaConf.load(CONF / group / f"{name}.yaml")))


def perturb(front: Front, seed: int) -> Front:
    """Blur, noise and halved contrast: conditions the training fronts did not have."""
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(front.rgb.astype(np.float32), (0, 0), 1.2)
    img = (img - img.mean()) * 0.5 + img.mean() + rng.normal(0, 6, img.shape)
    rgb = np.clip(img, 0, 255).astype(np.uint8)
    return Front(front.sample_id, rgb, front.depth, front.H, front.gt_boxes, front.gt_labels)


def run(args: argparse.Namespace, use_depth: bool, edges_name: str, samples: list) -> dict:
    fronts = [rectify(s, long_side=500, use_depth=use_depth) for s in samples]
    cfg = {g: yaml_cfg(g, n) for g, n in (("lines", "hough"), ("proposer", "line_pairs"))}
    cfg["edges"] = yaml_cfg("edges", edges_name)
    cfg["augment"] = yaml_cfg("augment", "split_merge")
    for kv in args.set:
        key, val = kv.split("=", 1)
        group, param = key.split(".", 1)
        cfg[group][param] = yaml.safe_load(val) if val else ""
    tot: dict = {"gt": 0, "hit0": 0, "hit1": 0, "p_hit0": 0, "p_hit1": 0}
    for key in ("pool", "f1", "cpu", "edges_cpu", "wall", "fit"):
        tot[key] = []
    size_mb = 0.0
    for fold, (train, test) in enumerate(cv_folds(len(fronts), args.folds, seed=0)):
        edges = EDGES.build(cfg["edges"], use_depth=use_depth)
        lines = LINES.build(cfg["lines"])
        prop = PROPOSERS.build(cfg["proposer"])
        aug = AUGMENTERS.build(cfg["augment"])
        t0 = time.process_time()
        edges.fit([fronts[i] for i in train])
        tot["fit"].append(time.process_time() - t0)
        if hasattr(edges, "forests_"):
            size_mb = max(size_mb, len(pickle.dumps(edges.get_state())) / 1e6)
            if not use_depth:
                assert "depth" not in edges.forests_
        for i in test:
            f = fronts[i]
            w0, c0 = time.perf_counter(), time.process_time()
            em = edges.detect(f)
            c1 = time.process_time()
            pool0 = prop.propose(f, em, lines.detect(f, em))
            pool = aug.augment(f, em, pool0)
            tot["cpu"].append(time.process_time() - c0)
            tot["edges_cpu"].append(c1 - c0)
            tot["wall"].append(time.perf_counter() - w0)
            tot["gt"] += len(f.gt_boxes)
            tot["hit0"] += proposal_hits(pool0.boxes, f.gt_boxes)
            tot["hit1"] += proposal_hits(pool.boxes, f.gt_boxes)
            tot["pool"].append(len(pool))
            tot["f1"].append(edge_f1(em.binary, f.gt_boxes, (f.height, f.width)))
            if args.perturb:
                g = perturb(f, i)
                em = edges.detect(g)
                p0 = prop.propose(g, em, lines.detect(g, em))
                tot["p_hit0"] += proposal_hits(p0.boxes, g.gt_boxes)
                tot["p_hit1"] += proposal_hits(aug.augment(g, em, p0).boxes, g.gt_boxes)
            if args.images and fold == 0 and i == test[0]:
                from furniseg.plugins.proposer.pictures import save_proposal_picture

                save_proposal_picture(
                    f,
                    em,
                    pool,
                    Path(args.images)
                    / f"proposals_{edges_name}_depth-{'on' if use_depth else 'off'}.png",
                )
        print(
            f"  fold {fold}: recall so far {tot['hit1'] / max(tot['gt'], 1):.3f}", file=sys.stderr
        )
    res = {
        "recall_initial": tot["hit0"] / tot["gt"],
        "recall": tot["hit1"] / tot["gt"],
        "pool": float(np.mean(tot["pool"])),
        "pool_max": int(np.max(tot["pool"])),
        "f1": float(np.mean(tot["f1"])),
        "cpu": float(np.mean(tot["cpu"])),
        "edges_cpu": float(np.mean(tot["edges_cpu"])),
        "wall": float(np.median(tot["wall"])),
        "fit": float(np.mean(tot["fit"])),
        "mb": size_mb,
    }
    if args.perturb:
        res["p_recall_initial"] = tot["p_hit0"] / tot["gt"]
        res["p_recall"] = tot["p_hit1"] / tot["gt"]
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=160)
    ap.add_argument("--folds", type=int, default=4)
    ap.add_argument("--edges", nargs="+", default=["forest", "canny"])
    ap.add_argument("--depth", nargs="+", default=["on", "off"])
    ap.add_argument("--set", nargs="*", default=[], help="group.param=value overrides")
    ap.add_argument("--perturb", action="store_true")
    ap.add_argument("--images", default="", help="write one edge+pool picture per setting here")
    ap.add_argument("--root", default="", help="read this dataset folder (data=coco) instead")
    args = ap.parse_args()
    if args.root:
        samples = DATASETS.build({"name": "coco", "root": args.root}).load()[: args.n]
    else:
        samples = DATASETS.build({"name": "synthetic", "n": args.n}).load()
    print(f"{len(samples)} images, {args.folds}-fold, overrides: {' '.join(args.set) or '-'}")
    head = (
        "| edges | depth | recall initial | recall | aug gain | pool mean (max) | edges/f1 "
        "| s/img CPU (edges) | s/img wall | fit s/fold | model MB |"
    )
    if args.perturb:
        head += " perturbed recall initial / final |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for edges_name in args.edges:
        for depth in args.depth:
            r = run(args, depth == "on", edges_name, samples)
            line = (
                f"| {edges_name} | {depth} | {r['recall_initial']:.3f} | {r['recall']:.3f} "
                f"| {r['recall'] - r['recall_initial']:+.3f} | {r['pool']:.0f} ({r['pool_max']}) "
                f"| {r['f1']:.3f} | {r['cpu']:.3f} ({r['edges_cpu']:.3f}) | {r['wall']:.3f} "
                f"| {r['fit']:.1f} | {r['mb']:.1f} |"
            )
            if args.perturb:
                line += f" {r['p_recall_initial']:.3f} / {r['p_recall']:.3f} |"
            print(line, flush=True)


if __name__ == "__main__":
    main()
