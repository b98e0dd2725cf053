"""The oracle label errors of ``bench_weighting.py --errors``, broken down by what the image
offers each misclassified rectangle (handle kind, side and size regenerated from the built-in
generator's layout, which cue sees it, shape, true neighbours, style, distance), and a
perception ceiling. Split from ``bench_weighting.py`` (which imports it for ``--errors``)."""

from __future__ import annotations

import sys

import numpy as np
from bench_weighting import folds, header, oracle_cv, row

from furniseg.core.types import LABELS, Front

# -- error breakdown: what the image offers each misclassified rectangle ------------------


def scene_facts(sample, front: Front) -> list[dict]:
    """Per true rectangle of a built-in sample, what the generator put there (regenerated
    from the sample's index; the COCO ground truth does not carry it): handle kind, panel
    style, the handle's smallest size in rectified front pixels, the camera distance."""
    from furniseg.data.generator import layout_for
    from furniseg.data.params import GeneratorParams

    layout, _ = layout_for(GeneratorParams(), sample.id - 1)
    if len(layout.cells) != len(front.gt_boxes):
        raise RuntimeError(f"{sample.stem}: regenerated layout does not match the ground truth")
    out = []
    for cell, box, lab in zip(layout.cells, front.gt_boxes, front.gt_labels, strict=True):
        if LABELS[int(lab)] != cell.kind:
            raise RuntimeError(f"{sample.stem}: regenerated layout does not match the labels")
        kind, size_px, side = "none", 0.0, ""
        # a perfect handle detector's output: count, where the handles sit across and down
        # the front, their extent relative to it, sticking out or cut in
        vec = np.zeros(6)
        if cell.handles and cell.front is not None:
            fx0, fy0, fx1, fy1 = cell.front
            fw, fh = max(fx1 - fx0, 1e-6), max(fy1 - fy0, 1e-6)
            px_per_m = (box[2] - box[0]) / fw
            hr = cell.handles[0].rect
            kind = cell.handles[0].kind
            size_px = float(min(hr[2] - hr[0], hr[3] - hr[1]) * px_per_m)
            fx = np.mean([((h.rect[0] + h.rect[2]) / 2 - fx0) / fw for h in cell.handles])
            fy = np.mean([((h.rect[1] + h.rect[3]) / 2 - fy0) / fh for h in cell.handles])
            side = "edge" if abs(fx - 0.5) > 0.25 else "centre"
            vec = np.array(
                [
                    len(cell.handles),
                    abs(fx - 0.5),
                    fy,
                    (hr[2] - hr[0]) / fw,
                    (hr[3] - hr[1]) / fh,
                    -1.0 if kind == "grip" else 1.0,
                ]
            )
        out.append(
            dict(
                kind=kind,
                style=cell.style,
                size_px=size_px,
                side=side,
                handle_vec=vec,
                distance=float(sample.meta.get("distance_m", 0.0)),
            )
        )
    return out


def neighbours(boxes: np.ndarray, labels: np.ndarray, size: tuple[int, int]) -> list[str]:
    """Per true rectangle, whether a same-width neighbour is stacked on it ("stack"), a
    same-height one beside it ("row"), both or neither ("alone"); ground truth, not a cue."""
    tol_gap = 0.04 * max(size)
    out = []
    for i, a in enumerate(boxes):
        stack = row = False
        for j, b in enumerate(boxes):
            if i == j or labels[j] == 2:
                continue
            wa, wb, ha, hb = a[2] - a[0], b[2] - b[0], a[3] - a[1], b[3] - b[1]
            ox = min(a[2], b[2]) - max(a[0], b[0])
            oy = min(a[3], b[3]) - max(a[1], b[1])
            gap_v = max(a[1], b[1]) - min(a[3], b[3])
            gap_h = max(a[0], b[0]) - min(a[2], b[2])
            if ox > 0.9 * max(wa, wb) and gap_v < tol_gap:
                stack = True
            if oy > 0.9 * max(ha, hb) and gap_h < tol_gap:
                row = True
        out.append(
            {(True, True): "both", (True, False): "stack", (False, True): "row"}.get(
                (stack, row), "alone"
            )
        )
    return out


def _tally(records: list[dict], key, title: str) -> None:
    """Per class and value of ``key``: rectangles, errors, accuracy (doors and drawers)."""
    print(f"\n{title}\n")
    print("| class | " + key.__name__ + " | n | errors | accuracy | share of class errors |")
    print("|---|---|---|---|---|---|")
    for lab in (0, 1):
        rs = [r for r in records if r["label"] == lab]
        n_err = sum(not r["ok"] for r in rs)
        for v in sorted({key(r) for r in rs}):
            sub = [r for r in rs if key(r) == v]
            e = sum(not r["ok"] for r in sub)
            print(
                f"| {LABELS[lab]} | {v} | {len(sub)} | {e} | {1 - e / len(sub):.3f} |"
                f" {e / max(n_err, 1):.2f} |"
            )


def true_handle_mass(sample, front: Front, scale: float = 0.5) -> np.ndarray:
    """A perfect handle detector's mass map: the generator's handle rectangles drawn into
    the rectified front (each front's metres mapped linearly onto its true box), on the
    depth cue's half-resolution grid."""
    from furniseg.data.generator import layout_for
    from furniseg.data.params import GeneratorParams

    layout, _ = layout_for(GeneratorParams(), sample.id - 1)
    h, w = round(front.height * scale), round(front.width * scale)
    mass = np.zeros((h, w), np.float32)
    for cell, box in zip(layout.cells, front.gt_boxes, strict=True):
        if cell.front is None:
            continue
        fx0, fy0, fx1, fy1 = cell.front
        sx = (box[2] - box[0]) / max(fx1 - fx0, 1e-6) * scale
        sy = (box[3] - box[1]) / max(fy1 - fy0, 1e-6) * scale
        for hd in cell.handles:
            c0 = int(np.floor(box[0] * scale + (hd.rect[0] - fx0) * sx))
            c1 = int(np.ceil(box[0] * scale + (hd.rect[2] - fx0) * sx))
            r0 = int(np.floor(box[1] * scale + (hd.rect[1] - fy0) * sy))
            r1 = int(np.ceil(box[1] * scale + (hd.rect[3] - fy0) * sy))
            mass[max(r0, 0) : max(r1, r0 + 1), max(c0, 0) : max(c1, c0 + 1)] = 0.03
    return mass


def with_true_handles(samples, fronts: list[Front], cfg: dict) -> np.ndarray:
    """Oracle confusion of ``cfg`` (depth on) with the depth handle cue replaced by a
    perfect detector's (``true_handle_mass``), everything else as it is."""
    import furniseg.ops.handles as handles_mod

    masses = {id(f.depth): true_handle_mass(s, f) for s, f in zip(samples, fronts, strict=True)}
    real = handles_mod.depth_handle_cues

    def perfect(depth, boxes, scale=0.5, recess=True):
        mass = masses.get(id(depth))
        if mass is None:  # a depth map that is not one of the fronts
            return real(depth, boxes, scale, recess)
        return handles_mod._features_at(mass, depth.shape[:2], boxes)

    handles_mod.depth_handle_cues = perfect
    try:
        return oracle_cv(fronts, cfg, True)[0]
    finally:
        handles_mod.depth_handle_cues = real


def perception_ceiling(records: list[dict], n_images: int) -> None:
    """The same SVM as the shape prior given what a perfect detector would read: the box
    shape, the image layout context, the generator's true handles (``scene_facts``) and
    the true neighbours; its errors are what the image does not carry."""
    from sklearn.ensemble import HistGradientBoostingClassifier

    from furniseg.plugins.weighting.shape_prior import ShapePrior

    y = np.array([r["label"] for r in records])
    img = np.array([r["img"] for r in records])
    nb = np.array([[r["nb"] in ("stack", "both"), r["nb"] in ("row", "both")] for r in records])
    base = np.array([r["geo"] for r in records])
    hv = np.array([r["handle_vec"] for r in records])
    none = np.array([r["kind"] == "none" for r in records])
    variants = {
        "shape + context (image) + depth": base,
        "+ true handles": np.concatenate([base, hv], axis=1),
        "+ true handles + true neighbours": np.concatenate([base, hv, nb], axis=1),
    }
    print("\nperception ceiling: shape-prior SVM on perfect cues (4-fold, same folds)\n")
    print("| features | door | drawer | shelf | door, no handle | drawer, no handle |")
    print("|---|---|---|---|---|---|")
    for name, x in variants.items():
        for learner in ("SVM", "trees"):
            pred = np.zeros_like(y)
            for test_idx in folds(n_images):
                te = np.isin(img, test_idx)
                if learner == "SVM":
                    model = ShapePrior(C=3.0).fit(x[~te], y[~te])
                    pred[te] = model.predict(x[te]).argmax(axis=1)
                else:
                    trees = HistGradientBoostingClassifier(class_weight="balanced", random_state=0)
                    pred[te] = trees.fit(x[~te], y[~te]).predict(x[te])
            acc = [np.mean(pred[y == c] == c) for c in range(3)]
            acc += [np.mean(pred[(y == c) & none] == c) for c in (0, 1)]
            print(f"| {name}, {learner} | " + " | ".join(f"{a:.3f}" for a in acc) + " |")
    for lab in (0, 1):
        n, n_none = int(np.sum(y == lab)), int(np.sum((y == lab) & none))
        need = 1 - 0.03 * n / n_none
        print(
            f"{LABELS[lab]}: {n_none} of {n} handle-less; 0.97 needs >= {need:.3f} on them "
            "even with every front with a handle right"
        )


def error_breakdown(samples, fronts: list[Front], cfg: dict, use_depth: bool) -> None:
    """The oracle errors of ``cfg`` (4-fold CV) broken down by what the image offers."""
    from furniseg.ops.handles import depth_handle_cues, rgb_handle_cues
    from furniseg.plugins.weighting.context import context_features
    from furniseg.plugins.weighting.features import depth_shape_features, rgb_shape_features

    preds: dict = {}
    conf, _, _ = oracle_cv(fronts, cfg, use_depth, preds=preds)
    print(f"## error breakdown, depth {'on' if use_depth else 'off'} (all factors, 4-fold)\n")
    print(header())
    print(row("all", conf))
    records = []
    for i, (s, f) in enumerate(zip(samples, fronts, strict=True)):
        facts = scene_facts(s, f)
        nb = neighbours(f.gt_boxes, f.gt_labels, (f.height, f.width))
        geo = [
            rgb_shape_features(f.gt_boxes, (f.height, f.width)),
            context_features(f.gray, f.gt_boxes),
        ]
        if use_depth:  # the paper's depth cues, without the handle cue (replaced by the truth)
            geo.append(depth_shape_features(f.gt_boxes, f.depth))
        geo = np.concatenate(geo, axis=1)
        rgb_mass = rgb_handle_cues(f.gray, f.gt_boxes)[:, 0]
        d_mass = depth_handle_cues(f.depth, f.gt_boxes)[:, 0] if use_depth else rgb_mass * 0
        for k, (box, lab) in enumerate(zip(f.gt_boxes, f.gt_labels, strict=True)):
            w, h = box[2] - box[0], box[3] - box[1]
            records.append(
                dict(
                    label=int(lab),
                    pred=int(preds[i][k]),
                    ok=bool(preds[i][k] == lab),
                    shape="tall (h > 1.2 w)"
                    if h > 1.2 * w
                    else "wide (w > 1.2 h)"
                    if w > 1.2 * h
                    else "squarish",
                    nb=nb[k],
                    img=i,
                    geo=geo[k],
                    seen=(
                        "depth+rgb"
                        if d_mass[k] > 0 and rgb_mass[k] > 0
                        else "depth"
                        if d_mass[k] > 0
                        else "rgb"
                        if rgb_mass[k] > 0
                        else "neither"
                    ),
                    **facts[k],
                )
            )

    def handle(r):
        return r["kind"] + ("" if r["kind"] == "none" else f" @{r['side']}")

    def shape(r):
        return r["shape"]

    def neighbour(r):
        return r["nb"]

    def handle_px(r):
        if r["kind"] == "none":
            return "no handle"
        return "< 4 px" if r["size_px"] < 4 else "4-8 px" if r["size_px"] < 8 else ">= 8 px"

    def distance(r):
        d = r["distance"]
        return "< 1.5 m" if d < 1.5 else "1.5-2.5 m" if d < 2.5 else ">= 2.5 m"

    def cue_sees(r):
        return r["seen"]

    def style(r):
        return r["style"]

    def handle_and_shape(r):
        return ("no handle, " if r["kind"] == "none" else "handle, ") + r["shape"]

    _tally(records, handle, "by handle kind (and where it sits across the front)")
    _tally(records, handle_px, "by the handle's smallest size in the rectified front")
    _tally(records, cue_sees, "by which handle cue sees mass inside the rectangle")
    _tally(records, shape, "by shape")
    _tally(records, handle_and_shape, "by handle presence and shape")
    _tally(records, neighbour, "by true neighbours (same width stacked / same height beside)")
    _tally(records, style, "by panel style")
    _tally(records, distance, "by camera distance")
    if use_depth:
        perception_ceiling(records, len(fronts))
        print("\nthe model itself with a perfect handle detector in place of the depth cue\n")
        print(header())
        print(row("all, true handles", with_true_handles(samples, fronts, cfg)))
        print(
            row(
                "all, true handles, no context",
                with_true_handles(samples, fronts, {**cfg, "context": False}),
            )
        )
    err = [r for r in records if not r["ok"] and r["label"] < 2]
    none = [r for r in err if r["kind"] == "none"]
    tiny = [r for r in err if r["kind"] != "none" and r["size_px"] < 4]
    print(
        f"\ndoor/drawer errors: {len(err)}; handle-less {len(none)}, handle < 4 px {len(tiny)}, "
        f"other {len(err) - len(none) - len(tiny)}"
    )
    for lab in (0, 1):
        n = sum(r["label"] == lab for r in records)
        e = [r for r in err if r["label"] == lab]
        e_none = sum(r["kind"] == "none" for r in e)
        # no handle and the other class's outline: only layout and surface are left
        other_shape = "tall" if lab == 1 else "wide"
        blind = [
            r
            for r in e
            if r["kind"] == "none" and not r["shape"].startswith("tall" if lab == 0 else "wide")
        ]
        n_blind = sum(
            r["label"] == lab
            and r["kind"] == "none"
            and not r["shape"].startswith("tall" if lab == 0 else "wide")
            for r in records
        )
        print(
            f"{LABELS[lab]}: accuracy {1 - len(e) / n:.3f}; if every error on a front with a "
            f"handle were mended: {1 - e_none / n:.3f}; handle-less and {other_shape} or "
            f"squarish: {len(blind)} errors of {n_blind}, if every other error were mended: "
            f"{1 - len(blind) / n:.3f}"
        )
    print()
    sys.stdout.flush()
