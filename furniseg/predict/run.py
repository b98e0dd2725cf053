"""The predict batch: every image is read, checked, segmented and written on its own, so
one bad file costs one line and the batch goes on (docs/reference.md: exit codes and bad input)."""

from __future__ import annotations

import os
import statistics
import sys
import traceback
from pathlib import Path
from typing import Any, TextIO

from furniseg.app.parallel import WorkerDied, ordered_map
from furniseg.app.signals import interrupt_in, terminated
from furniseg.core import evaluation as ev
from furniseg.core.errors import InputError
from furniseg.predict.inputs import Inputs, discover, load
from furniseg.predict.outputs import Writer, counts_from_json
from furniseg.predict.reading import MAX_PIXELS, parse_quad

KEYS: dict[str, Any] = {
    "model": None,  # a model folder or the MLflow run id of a protocol=full run
    "input": None,  # an image, a folder of images, or a dataset (folder with annotations.json)
    "depth": "",  # a depth folder (or file, for one image); default: the input's ../depth
    "out": "",  # output folder; default predictions/<input name>
    "front": "",  # x1,y1,...,x4,y4: the front quad (TL TR BR BL) in image pixels; or auto (find it), image (whole image), given (the dataset's); default: the model's front stage
    "intrinsics": "",  # fx,fy,cx,cy of the camera in image pixels (default: the dataset's, else 525 px at 640 px width)
    "urdf": "true",  # write OUT/urdf/<stem>.urdf, one articulated model per image
    "overwrite": "false",  # redo images an earlier run already finished
    "depth_scale": "",  # units per metre of integer depth files (default 1000 = mm)
    "depth_nan": "error",  # error | zero: NaN/inf in float depth files
    "max_mp": str(MAX_PIXELS // 1_000_000),  # largest image accepted, in megapixels
    "n_jobs": "1",  # images segmented at once, one worker process each (-1: all cores)
}
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # SIGTERM: 128 + 15


def _bool(key: str, text: str) -> bool:
    t = str(text).strip().lower()
    if t in ("true", "1", "yes", "on"):
        return True
    if t in ("false", "0", "no", "off", ""):
        return False
    raise InputError(f"{key}={text}: expected true or false")


def _float(key: str, text: str, minimum: float = 0.0) -> float:
    try:
        v = float(text)
    except ValueError as exc:
        raise InputError(f"{key}={text}: expected a number") from exc
    if not v > minimum:
        raise InputError(f"{key}={text}: expected a number > {minimum:g}")
    return v


def _n_jobs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1 and n != -1:
        raise InputError(f"n_jobs={text}: expected a whole number >= 1, or -1 for all cores")
    return n


def _intrinsics(text: str) -> dict[str, float]:
    parts = [t for t in str(text).replace(" ", ",").split(",") if t]
    try:
        fx, fy, cx, cy = (float(t) for t in parts)
    except ValueError:
        raise InputError(
            f"intrinsics={text}: expected fx,fy,cx,cy (four numbers, pixels)"
        ) from None
    if not (fx > 0 and fy > 0):
        raise InputError(f"intrinsics={text}: fx and fy must be > 0")
    return {"fx": fx, "fy": fy, "cx": cx, "cy": cy}


def _internal(item: Any, exc: BaseException) -> str:
    return f"{item.image}: internal error ({type(exc).__name__}: {exc})"


def _segment(
    pipe: Any, item: Any, max_pixels: int, depth_nan: str, has_truth: bool
) -> tuple[Any, ...]:
    """One image read, checked, segmented and scored: ``("ok", loaded, prediction, counts)``,
    ``("input", message)`` for bad input, ``("internal", message, traceback)`` for a bug."""
    from furniseg.app.experiment import score_prediction

    try:
        loaded = load(item, pipe.use_depth, max_pixels, depth_nan, has_truth)
        pred = pipe.predict(loaded.sample)
        counts = score_prediction(loaded.sample, pred, pipe) if has_truth else None
        return ("ok", loaded, pred, counts)
    except InputError as exc:
        return ("input", str(exc).splitlines()[0])
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as exc:  # one image's internal failure must not end the batch
        if interrupt_in(exc):  # Ctrl-C inside compiled code
            raise KeyboardInterrupt from exc
        return ("internal", _internal(item, exc), traceback.format_exc())


def default_out(input_path: str) -> Path:
    p = Path(input_path).expanduser().resolve()
    return Path.cwd() / "predictions" / (p.stem if p.is_file() else p.name)


def predict_batch(
    args: dict[str, Any], out: TextIO | None = None, err: TextIO | None = None
) -> int:
    """Run the batch described by the parsed ``key=value`` arguments; the exit code."""
    from furniseg.app.model import load_model

    out, err = out or sys.stdout, err or sys.stderr
    for key in ("model", "input"):
        if not args.get(key):
            raise InputError(
                f"{key}: required (python -m furniseg.predict model=RUN_ID_OR_DIR input=PATH)"
            )
    if args["depth_nan"] not in ("error", "zero"):
        raise InputError(f"depth_nan={args['depth_nan']}: expected error or zero")
    overwrite = _bool("overwrite", args["overwrite"])
    max_pixels = int(_float("max_mp", args["max_mp"]) * 1_000_000)
    finder = args["front"].strip().lower() if args["front"] else ""
    front = None
    if finder not in ("", "auto", "image", "given"):
        front, finder = parse_quad(args["front"]), "given"
    pipe = load_model(args["model"])
    if finder and finder != getattr(pipe.plugins["front"], "plugin_name", ""):
        from furniseg.core.registry import FRONT

        pipe.plugins["front"] = FRONT.build(
            {"name": finder, "long_side": pipe.long_side}, where="front", use_depth=pipe.use_depth
        )
    inputs: Inputs = discover(args["input"], args["depth"] or None, front)
    if args["depth_scale"]:
        scale = _float("depth_scale", args["depth_scale"])
        for it in inputs.items:
            it.depth_scale = scale
    if args["intrinsics"]:
        k = _intrinsics(args["intrinsics"])
        for it in inputs.items:
            it.intrinsics = dict(k)
    folder = Path(args["out"]).expanduser() if args["out"] else default_out(args["input"])
    writer = Writer(
        folder, getattr(pipe, "model_id_", "unknown"), overwrite, urdf=_bool("urdf", args["urdf"])
    )
    if not pipe.use_depth and any(it.depth is not None for it in inputs.items):
        print("note: the model was trained without depth; depth files are not read", file=out)
    items = inputs.items
    n_jobs = _n_jobs(args["n_jobs"])
    n_failed = n_internal = n_skipped = 0
    total, per_image = ev.Counts(), []

    def keep(item: Any, rec: dict[str, Any]) -> None:
        nonlocal total
        writer.add(item, rec)
        writer.flush(items)
        if "eval" in rec:
            total += counts_from_json(rec["eval"])
        per_image.append(float(rec.get("timings", {}).get("total", 0.0)))

    todo = []
    for item in items:
        rec = writer.done(item)
        if rec is None:
            todo.append(item)
        else:
            n_skipped += 1
            keep(item, rec)
    number = {id(item): k for k, item in enumerate(items, 1)}
    job = (max_pixels, args["depth_nan"], inputs.has_truth)
    try:
        # n_jobs > 1: worker processes that hold the model for the whole batch
        results = ordered_map(_segment, pipe, [(item, *job) for item in todo], n_jobs, what="image")
        for item, res in zip(todo, results, strict=True):
            if res[0] == "input":
                n_failed += 1
                print(f"error: {res[1]}", file=err, flush=True)
                continue
            if res[0] == "internal":
                n_internal += 1
                print(f"error: {res[1]}", file=err, flush=True)
                if os.environ.get("HYDRA_FULL_ERROR") == "1":
                    print(res[2], file=err, end="", flush=True)
                continue
            _, loaded, pred, counts = res
            try:
                rec = writer.write(item, loaded, pred, counts)
            except Exception as exc:  # e.g. a full disk: this image fails, the batch goes on
                n_internal += 1
                print(f"error: {_internal(item, exc)}", file=err, flush=True)
                continue
            print(
                f"[{number[id(item)]}/{len(items)}] {item.file_name}: {rec['n_elements']} "
                f"elements ({rec['timings'].get('total', 0.0):.2f} s)",
                file=out,
                flush=True,
            )
            if rec.get("front_note"):
                print(f"warning: {item.file_name}: {rec['front_note']}", file=err, flush=True)
            keep(item, rec)
    except WorkerDied as exc:
        writer.flush(items)
        print(
            f"error: {exc}; {len(writer.records)} of {len(items)} images done (kept in "
            f"{folder}); rerun the same command to finish the rest",
            file=err,
            flush=True,
        )
        return 1
    except KeyboardInterrupt as exc:
        # an image whose record was written just as the interrupt landed, before it was
        # kept: it is done (a rerun skips it), so the COCO files list it too
        for it in todo:
            if it.stem not in writer.records and (rec := writer.done(it)) is not None:
                writer.add(it, rec)
        # always rewritten: the interrupt may also have landed between keep()'s add and the
        # end of its flush, which leaves the COCO files one image short (or a .tmp behind)
        writer.flush(items)
        writer.remove_partial()
        done = len(writer.records)
        stopped = "terminated" if terminated(exc) else "interrupted"
        print(
            f"{stopped}: {done} of {len(items)} images done (kept in {folder}); rerun the same "
            "command to finish the rest",
            file=err,
            flush=True,
        )
        return EXIT_TERMINATED if terminated(exc) else EXIT_INTERRUPTED
    writer.flush(items)
    if inputs.has_truth and writer.records:
        metrics = ev.metrics(total)
        if per_image:
            metrics["time/per_image_s"] = float(statistics.median(per_image))
        writer.write_metrics(metrics)
        scope = (
            f" over {len(writer.records)} of {len(items)} images"
            if len(writer.records) < len(items)
            else ""
        )
        print(f"metrics{scope} (written to {folder / 'metrics.json'}):", file=out)
        for key in sorted(metrics):
            print(f"  {key:28s} {metrics[key]:.4f}", file=out)
    n_bad = n_failed + n_internal
    skipped = f", {n_skipped} already done" if n_skipped else ""
    print(
        f"{len(items) - n_bad} of {len(items)} images segmented{skipped} -> {folder}",
        file=out,
        flush=True,
    )
    if n_bad:
        print(f"{n_bad} of {len(items)} images failed", file=err, flush=True)
    return 1 if n_internal else 2 if n_failed else 0


def main(argv: list[str] | None = None) -> int:
    from furniseg.app.cli import guarded, parse_kv

    args = parse_kv(list(sys.argv[1:] if argv is None else argv), KEYS, "furniseg.predict")
    return int(guarded(predict_batch, args))
