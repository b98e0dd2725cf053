"""Generate a synthetic set into a folder, atomically, and find it again by its parameters."""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

from tqdm import tqdm

from furniseg.core.errors import InputError
from furniseg.data.coco import write_dataset
from furniseg.data.generator import generate
from furniseg.data.params import GeneratorParams

_LAYOUT_ENTRIES = {"annotations.json", "rgb", "depth"}


def generate_to(
    out: str | Path, params: GeneratorParams, progress: bool | None = None, overwrite: bool = True
) -> Path:
    """Write the set to ``out`` via a temporary sibling folder renamed at the end, so an
    interrupted run never leaves a half-written set behind under the final name."""
    out = Path(out).resolve()
    if out.exists() and (not out.is_dir() or not set(os.listdir(out)) <= _LAYOUT_ENTRIES):
        # replacing a folder wipes it: only ever do that to an earlier dataset
        raise InputError(f"{out}: exists and is not a dataset folder; choose a new or empty folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        show = sys.stderr.isatty() if progress is None else progress
        it = tqdm(
            generate(params),
            total=params.n,
            desc="datagen",
            unit="img",
            file=sys.stderr,
            disable=not show,
        )
        write_dataset(tmp, it, info={"generator": "furniseg.data", **params.as_dict()})
        if out.exists() and not overwrite and (out / "annotations.json").is_file():
            shutil.rmtree(tmp, ignore_errors=True)  # another process made the same set first
            return out
        if out.exists():
            if not any(out.iterdir()):
                out.rmdir()
            else:
                old = out.parent / f".{out.name}.old-{os.getpid()}"
                out.rename(old)
                shutil.rmtree(old, ignore_errors=True)
        try:
            os.replace(tmp, out)
        except OSError:
            if overwrite or not (out / "annotations.json").is_file():
                raise
            shutil.rmtree(tmp, ignore_errors=True)  # lost the race to an identical set
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def cached_set(params: GeneratorParams, cache_dir: str | Path | None = None) -> Path:
    """The folder holding the set for ``params``, generated on first use."""
    base = Path(cache_dir) if cache_dir is not None else Path.cwd() / "runs" / "datasets"
    path = base / f"synthetic-{params.cache_key()}"
    if (path / "annotations.json").is_file():
        return path
    return generate_to(path, params, overwrite=False)
