"""Proposal stage on the built-in dataset, 4-fold: recall before/after augmentation, pool
size, edges/f1 and seconds per image, for depth on and off (issue 4's targets).

    python benchmarks/bench_proposals.py [--n 160] [--folds 4] [--edges forest canny]
        [--set lines.score=count ...] [--perturb] [--images DIR] [--root DATASET_DIR]
        [--variants "base:" "cap1000: proposer.max_proposals=1000" ...] [--cache DIR]
        [--misses]

Recall counts a true IE as found when some proposal has IoU > 0.65 with it; edges/f1 is the
run's metric (pixels pooled over all test images; the mean of per-image F-measures without
the front's outline is 0.07 higher). Times are per
image on one core: CPU seconds of this process (wall-clock is printed too; the machine is
shared, so wall time is noisy). ``--perturb`` also scores the test fronts after extra
blur, noise and contrast loss the models never saw in training (robustness, not tuning).

``--variants`` compares settings of the later stages (lines, proposer, augment) side by
side on the same edge maps: each image's edge map is computed once and every variant runs
on it in turn, so the time ratios are not skewed by the shared machine's load drifting
between runs. ``--cache DIR`` keeps the edge maps (clean and perturbed) on disk between
runs (keyed by the edge settings), so a new variant costs no forest training.
``--misses`` prints, per variant, why the final pool misses true boxes (``miss_causes``:
a side without a detected line, or all four lines there but no box), and how many of the
line-less misses have a side with no edge pixel the line detector could vote on.
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import yaml

from furniseg.app.experiment import cv_folds
from furniseg.core import evaluation as ev
from furniseg.core.evaluation import proposal_hit_mask, proposal_hits
from furniseg.core.geometry import rectify
from furniseg.core.registry import AUGMENT, DATA, EDGES, LINES, PROPOSER
from furniseg.core.types import EdgeMap, Front, Lines
from furniseg.plugins.lines.hough import HoughLines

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


def parse_variants(specs: list[str]) -> list[tuple[str, list[str]]]:
    """``"name: group.param=value ..."`` -> (name, overrides); none given = one variant
    with no overrides."""
    out = []
    for spec in specs or [":"]:
        name, _, rest = spec.partition(":")
        out.append((name.strip() or "-", rest.split()))
    return out


def apply_overrides(cfg: dict, overrides: list[str]) -> dict:
    cfg = {g: dict(c) for g, c in cfg.items()}
    for kv in overrides:
        key, val = kv.split("=", 1)
        group, param = key.split(".", 1)
        cfg[group][param] = yaml.safe_load(val) if val else ""
    return cfg


NO_EDGE = "no line, no edge on a side"


def side_evidence(mask: np.ndarray, box: np.ndarray, side: int, tol: float = 3.0) -> float:
    """Share of a box side's length (its middle 80 %: corners belong to the neighbours'
    sides too) with a pixel of ``mask`` within ``tol`` px across it; side 0-3 = top,
    bottom, left, right."""
    h, w = mask.shape
    x0, y0, x1, y1 = (float(v) for v in box)
    t = int(np.ceil(tol))
    if side < 2:
        pos, a, b = (y0, y1)[side], x0 + 0.1 * (x1 - x0), x1 - 0.1 * (x1 - x0)
        c, lo, hi = int(round(pos)), int(round(a)), int(round(b))
        band = mask[max(c - t, 0) : min(c + t + 1, h), max(lo, 0) : min(max(hi, lo + 1), w)]
        hit = band.any(axis=0)
    else:
        pos, a, b = (x0, x1)[side - 2], y0 + 0.1 * (y1 - y0), y1 - 0.1 * (y1 - y0)
        c, lo, hi = int(round(pos)), int(round(a)), int(round(b))
        band = mask[max(lo, 0) : min(max(hi, lo + 1), h), max(c - t, 0) : min(c + t + 1, w)]
        hit = band.any(axis=1)
    return float(hit.mean()) if hit.size else 0.0


def miss_causes(
    gt: np.ndarray,
    pool: np.ndarray,
    lines: Lines,
    evidence: np.ndarray | None = None,
    tol: float = 3.0,
    min_evidence: float = 0.5,
) -> dict[str, int]:
    """Why the pool misses a true box (``proposal_hit_mask``: no proposal with IoU > 0.65,
    the evaluation's threshold): ``no line`` when at least one of its four sides has no
    detected line within ``tol`` px (split further by how many sides lack one), else
    ``lines, no box`` (the four lines are there, but the proposer rejected, clustered away
    or capped the rectangle and augmentation did not recover it). With ``evidence`` (a bool
    map: the pixels the line detector votes on), a ``no line`` miss is also counted under
    ``NO_EDGE`` when some side without a line has edge pixels within
    ``tol`` px along less than ``min_evidence`` of its length (``side_evidence``): nothing
    a line detector could find there, in the edge map at least."""
    out: dict[str, int] = {}
    hit = proposal_hit_mask(pool, gt)
    hor, ver = np.asarray(lines.horizontal, float), np.asarray(lines.vertical, float)

    def near(pos: np.ndarray, v: float) -> bool:
        return bool(len(pos)) and float(np.abs(pos - v).min()) <= tol

    for box, ok in zip(gt, hit, strict=True):
        if ok:
            continue
        x0, y0, x1, y1 = box
        bare = [not near(p, v) for p, v in ((hor, y0), (hor, y1), (ver, x0), (ver, x1))]
        lacking = sum(bare)
        key = (
            f"no line on {lacking} side{'s' if lacking > 1 else ''}" if lacking else "lines, no box"
        )
        out[key] = out.get(key, 0) + 1
        if lacking and evidence is not None:
            if any(
                side_evidence(evidence, box, s, tol) < min_evidence for s in range(4) if bare[s]
            ):
                out[NO_EDGE] = out.get(NO_EDGE, 0) + 1
    return out


def line_evidence(em: EdgeMap, lines: HoughLines) -> np.ndarray:
    """The pixels a ``lines=hough`` detector votes on: its main map and its extra layers."""
    main, extra = lines.voting_masks(em)
    return np.logical_or.reduce([main, *extra])


def edge_maps(args: argparse.Namespace, cfg: dict, use_depth: bool, fronts: list) -> dict:
    """Per test image (all folds): its edge map (and the perturbed front's), the fit
    seconds and model size per fold, and the edge CPU seconds per image."""
    key = (args.n, args.folds, args.root, use_depth, sorted(cfg["edges"].items()), args.perturb)
    path = None
    if args.cache:
        tag = hashlib.sha1(repr(key).encode()).hexdigest()[:12]
        path = Path(args.cache) / f"edges_{tag}.pkl"
        if path.exists():
            with open(path, "rb") as fh:
                return pickle.load(fh)
    out: dict = {"folds": [], "em": {}, "em_p": {}, "edges_cpu": {}, "fit": [], "mb": 0.0}
    for fold, (train, test) in enumerate(cv_folds(len(fronts), args.folds, seed=0)):
        edges = EDGES.build(cfg["edges"], use_depth=use_depth)
        t0 = time.process_time()
        edges.fit([fronts[i] for i in train])
        out["fit"].append(time.process_time() - t0)
        if hasattr(edges, "forests_"):
            out["mb"] = max(out["mb"], len(pickle.dumps(edges.get_state())) / 1e6)
            if not use_depth:
                assert "depth" not in edges.forests_
        out["folds"].append(list(test))
        for i in test:
            c0 = time.process_time()
            out["em"][i] = edges.detect(fronts[i])
            out["edges_cpu"][i] = time.process_time() - c0
            if args.perturb:
                out["em_p"][i] = edges.detect(perturb(fronts[i], i))
        print(f"  fold {fold}: edge maps done", file=sys.stderr)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as fh:
            pickle.dump(out, fh, protocol=pickle.HIGHEST_PROTOCOL)
    return out


def run(args: argparse.Namespace, use_depth: bool, edges_name: str, samples: list) -> list:
    """One result dict per variant (see ``--variants``)."""
    fronts = [rectify(s, long_side=500, use_depth=use_depth) for s in samples]
    base = {g: yaml_cfg(g, n) for g, n in (("lines", "hough"), ("proposer", "line_pairs"))}
    base["edges"] = yaml_cfg("edges", edges_name)
    base["augment"] = yaml_cfg("augment", "split_merge")
    base = apply_overrides(base, args.set)
    ems = edge_maps(args, base, use_depth, fronts)
    variants = parse_variants(args.variants)
    stages = []
    for _, overrides in variants:
        cfg = apply_overrides(base, overrides)
        if cfg["edges"] != base["edges"]:
            raise SystemExit("--variants: edges.* overrides go in --set (edge maps are shared)")
        stages.append(
            (
                LINES.build(cfg["lines"]),
                PROPOSER.build(cfg["proposer"]),
                AUGMENT.build(cfg["augment"]),
            )
        )
    keys = ("gt", "hit0", "hit1", "p_hit0", "p_hit1")
    tots = [{k: 0 for k in keys} | {"pool": [], "cpu": [], "wall": [], "miss": {}}
            for _ in variants]  # fmt: skip
    edge_c = ev.Counts()
    for fold, test in enumerate(ems["folds"]):
        for i in test:
            f, em = fronts[i], ems["em"][i]
            edge_c += ev.edge_counts(em.binary, f.gt_boxes)
            for v, (lines, prop, aug) in enumerate(stages):
                tot = tots[v]
                w0, c0 = time.perf_counter(), time.process_time()
                found = lines.detect(f, em)
                pool0 = prop.propose(f, em, found)
                pool = aug.augment(f, em, pool0)
                tot["cpu"].append(time.process_time() - c0 + ems["edges_cpu"][i])
                tot["wall"].append(time.perf_counter() - w0)
                tot["gt"] += len(f.gt_boxes)
                tot["hit0"] += proposal_hits(pool0.boxes, f.gt_boxes)
                tot["hit1"] += proposal_hits(pool.boxes, f.gt_boxes)
                tot["pool"].append(len(pool))
                if args.misses:
                    ev_mask = line_evidence(em, lines)
                    for k, c in miss_causes(f.gt_boxes, pool.boxes, found, ev_mask).items():
                        tot["miss"][k] = tot["miss"].get(k, 0) + c
                if args.perturb:
                    g, em_p = perturb(f, i), ems["em_p"][i]
                    p0 = prop.propose(g, em_p, lines.detect(g, em_p))
                    tot["p_hit0"] += proposal_hits(p0.boxes, g.gt_boxes)
                    tot["p_hit1"] += proposal_hits(aug.augment(g, em_p, p0).boxes, g.gt_boxes)
                if args.images and fold == 0 and i == test[0] and v == 0:
                    from proposal_pictures import save_proposal_picture

                    save_proposal_picture(
                        f,
                        em,
                        pool,
                        Path(args.images)
                        / f"proposals_{edges_name}_depth-{'on' if use_depth else 'off'}.png",
                    )
        print(
            f"  fold {fold}: recall so far "
            + " ".join(f"{t['hit1'] / max(t['gt'], 1):.3f}" for t in tots),
            file=sys.stderr,
        )
    edges_cpu = float(np.mean(list(ems["edges_cpu"].values())))
    results = []
    for (name, _), tot in zip(variants, tots, strict=True):
        res = {
            "variant": name,
            "recall_initial": tot["hit0"] / tot["gt"],
            "recall": tot["hit1"] / tot["gt"],
            "pool": float(np.mean(tot["pool"])),
            "pool_max": int(np.max(tot["pool"])),
            "f1": float(ev.metrics(edge_c)["edges/f1"]),
            "cpu": float(np.mean(tot["cpu"])),
            "edges_cpu": edges_cpu,
            "wall": float(np.median(tot["wall"])),
            "fit": float(np.mean(ems["fit"])),
            "mb": ems["mb"],
            "miss": tot["miss"],
        }
        if args.perturb:
            res["p_recall_initial"] = tot["p_hit0"] / tot["gt"]
            res["p_recall"] = tot["p_hit1"] / tot["gt"]
        results.append(res)
    return results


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
    ap.add_argument(
        "--variants",
        nargs="*",
        default=[],
        help='"name: group.param=value ..." settings of lines/proposer/augment, side by side',
    )
    ap.add_argument("--cache", default="", help="keep the edge maps in this folder")
    ap.add_argument("--misses", action="store_true", help="why the pool misses true boxes")
    args = ap.parse_args()
    if args.root:
        samples = DATA.build({"name": "coco", "root": args.root}).load()[: args.n]
    else:
        samples = DATA.build({"name": "synthetic", "n": args.n}).load()
    print(f"{len(samples)} images, {args.folds}-fold, overrides: {' '.join(args.set) or '-'}")
    head = (
        "| variant | edges | depth | recall initial | recall | aug gain | pool mean (max) | edges/f1 "
        "| s/img CPU (edges) | s/img wall (no edges) | fit s/fold | model MB |"
    )
    if args.perturb:
        head += " perturbed recall initial / final |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for edges_name in args.edges:
        for depth in args.depth:
            for r in run(args, depth == "on", edges_name, samples):
                line = (
                    f"| {r['variant']} | {edges_name} | {depth} | {r['recall_initial']:.3f} | {r['recall']:.3f} "
                    f"| {r['recall'] - r['recall_initial']:+.3f} "
                    f"| {r['pool']:.0f} ({r['pool_max']}) | {r['f1']:.3f} "
                    f"| {r['cpu']:.3f} ({r['edges_cpu']:.3f}) | {r['wall']:.3f} "
                    f"| {r['fit']:.1f} | {r['mb']:.1f} |"
                )
                if args.perturb:
                    line += f" {r['p_recall_initial']:.3f} / {r['p_recall']:.3f} |"
                print(line, flush=True)
                if args.misses:
                    miss = dict(r["miss"])
                    bare = miss.pop(NO_EDGE, 0)
                    causes = ", ".join(f"{k} {v}" for k, v in sorted(miss.items()))
                    no_line = sum(v for k, v in miss.items() if k.startswith("no line"))
                    print(
                        f"  misses of {r['variant']}: {sum(miss.values())} ({causes}); of the "
                        f"{no_line} with no line, {bare} have a side with no edge pixel to vote on"
                    )


if __name__ == "__main__":
    main()
