"""The end-of-run table on stdout, in the shape of the paper's Tables 1-3."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

PAPER = {
    "[26] (Pohlen 2016)": (68.8, 49.8, 57.8, 91.9, 71.7, 15.5, 33.8),
    "paper 2017, RGB": (63.5, 68.7, 66.0, 76.4, 77.6, 40.9, 45.5),
    "paper 2017, RGB-D": (73.5, 79.9, 76.6, 99.3, 96.2, 98.8, 78.3),
}
KEYS = (
    "structure/precision",
    "structure/recall",
    "structure/f1",
    "label/acc_door",
    "label/acc_drawer",
    "label/acc_shelf",
    "segmentation/combined",
)
#: the robot-output line (where the data records handles, hinges and 3D corners)
ROBOT_KEYS = (
    "handles/f1",
    "handles/center_hit",
    "articulation/hinge_acc",
    "articulation/motion_acc",
    "geometry/corner_err_mm",
    "geometry/axis_err_deg",
)
HEAD = ("precision", "recall", "F1", "door", "drawer", "shelf", "combined")


def _fmt(v: float | None) -> str:
    return "  -  " if v is None else f"{100 * v:5.1f}"


def summary_table(
    m: Mapping[str, float], cfg: Mapping[str, Any], run_id: str, model_dir: Path | None = None
) -> str:
    """The paper's table with this run's row; for ``protocol=full`` (nothing held out, so
    no score) where the model went and the command that segments new images with it."""
    if cfg.get("protocol", {}).get("name") == "full":
        lines = [
            "protocol=full: trained on every image of data (none held out, so no score)",
            f"model: {model_dir}" if model_dir else "model: not saved",
            f"MLflow run: {run_id}",
        ]
        if model_dir:
            lines.append(
                f"segment your own images: python -m furniseg.predict model={model_dir} "
                "input=PHOTO_OR_FOLDER [front=x1,y1,x2,y2,x3,y3,x4,y4]"
            )
        return "\n".join(lines)
    depth = "RGB-D" if cfg.get("depth", {}).get("enabled") else "RGB"
    name = f"furniseg {cfg.get('optimizer', {}).get('name', '?')}, {depth}"
    width = max(len(name), max(len(k) for k in PAPER)) + 2
    lines = [" " * width + " ".join(f"{h:>9}" for h in HEAD)]
    lines.append(name.ljust(width) + " ".join(f"{_fmt(m.get(k)):>9}" for k in KEYS))
    for label, row in PAPER.items():
        lines.append(label.ljust(width) + " ".join(f"{v:9.1f}" for v in row))
    extra = [
        f"{k}={m[k]:.3f}"
        for k in (
            "proposals/recall_initial",
            "proposals/recall",
            "proposals/pool_size",
            "edges/f1",
            "time/per_image_s",
            "time/train_s",
            "time/total_s",
        )
        if k in m
    ]
    lines.append("  ".join(extra))
    robot = [
        f"{k}={m[k]:.1f}" if k.startswith("geometry/") else f"{k}={m[k]:.3f}"
        for k in ROBOT_KEYS
        if k in m
    ]
    if robot:
        lines.append("  ".join(robot))
    lines.append(f"MLflow run: {run_id}")
    return "\n".join(lines)


#: the per-fold columns of the run's description: (heading, key under ``folds/``)
FOLD_KEYS = (
    ("precision", "structure/precision"),
    ("recall", "structure/recall"),
    ("F1", "structure/f1"),
    ("label acc", "label/acc_mean"),
    ("combined", "segmentation/combined"),
)


def _md_row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def run_note(
    m: Mapping[str, float],
    folds: Sequence[Mapping[str, float]],
    cfg: Mapping[str, Any],
    n_images: int,
    model_dir: Path | None = None,
) -> str:
    """The run's description (MLflow's ``mlflow.note.content``, Markdown), which the run
    page shows above its metrics: the overall figures first (this run's row of the paper's
    table, in %, beside the paper's), then each fold's. MLflow lists the metrics themselves
    in its own order, ``folds/...`` among them; the keys are unchanged (docs/reference.md).
    For ``protocol=full``, where the model went and how to use it."""
    if cfg.get("protocol", {}).get("name") == "full":
        return "\n\n".join(
            ["**protocol=full**: trained on every image of data (none held out, so no score)"]
            + (
                [
                    f"model: `{model_dir}`",
                    f"`python -m furniseg.predict model={model_dir} input=PHOTO_OR_FOLDER`",
                ]
                if model_dir
                else ["model: not saved"]
            )
        )
    depth = "RGB-D" if cfg.get("depth", {}).get("enabled") else "RGB"
    name = f"furniseg {cfg.get('optimizer', {}).get('name', '?')}, {depth}"
    n_folds = len(folds)
    lines = [
        f"**Overall**: {n_images} test image(s) of {n_folds} fold(s), an element found at "
        "IoU > 0.65, in % (metrics `structure/precision` ... `segmentation/combined`)",
        "",
        _md_row(["", *HEAD]),
        _md_row(["---", *["---:"] * len(HEAD)]),
        _md_row([f"**{name}**", *(f"**{_fmt(m.get(k)).strip()}**" for k in KEYS)]),
    ]
    lines += [_md_row([label, *(f"{v:.1f}" for v in row)]) for label, row in PAPER.items()]
    extra = [
        f"`{k}` {m[k]:.3f}"
        for k in (
            "proposals/recall",
            "proposals/pool_size",
            "edges/f1",
            "time/per_image_s",
            "time/total_s",
        )
        if k in m
    ]
    if extra:
        lines += ["", ", ".join(extra)]
    if folds:
        lines += [
            "",
            "**Per fold** (metrics `folds/<key>` at step = fold), in %",
            "",
            _md_row(["fold", *(h for h, _ in FOLD_KEYS)]),
            _md_row(["---:", *["---:"] * len(FOLD_KEYS)]),
        ]
        lines += [
            _md_row([str(i), *(_fmt(f.get(k)).strip() for _, k in FOLD_KEYS)])
            for i, f in enumerate(folds)
        ]
    return "\n".join(lines)
