"""Trained models: a fitted :class:`~furniseg.core.pipeline.Pipeline` saved as a folder.

Layout of a model folder (format version :data:`FORMAT_VERSION`)::

    model.json              format, versions, the resolved config, one entry per component
    <component>.npz         numpy arrays of the component's learned state (compressed)
    <component>.json        JSON values of the state, with references into the .npz/.pkl
    <component>.pkl         only objects that are neither arrays nor JSON (scikit-learn
                            estimators); unpickled only from this folder, after a checksum

A component is a stage plugin (``edges``, ``weighting`` ...) or a built energy term / move
(``energy.terms.<key>``, ``moves.kernels.<key>``); its state is what ``get_state()`` returns
(the attributes ending in ``_``). ``model.json`` is written last, so an interrupted save
leaves a folder that is not (yet) a model rather than a broken one.

Security: a ``.pkl`` file can run code when it is loaded. **Models are code: load only
models from trusted sources.** The checksums in ``model.json`` catch corruption, not malice.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import pickle
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from furniseg import __version__
from furniseg.app.versions import differences, library_versions, machine
from furniseg.core.errors import ConfigError, InputError

FORMAT = "furniseg-model"
FORMAT_VERSION = 4  # 2: the objectness stage without its removed options (docs/objectness.md);
# 3: the handles and articulation stages; 4: the refine stage
MODEL_FILE = "model.json"
MAX_MODEL_BYTES = 100 * 1024 * 1024
RUN_ID_RE = re.compile(r"^[0-9a-fA-F]{32}$")
_JSON_SCALARS = (bool, int, float, str, type(None))
log = logging.getLogger("furniseg.model")


# --- encoding of state values ---------------------------------------------------------------


class _Encoder:
    """State value -> JSON tree; arrays go to ``arrays``, other objects to ``pickled``.

    Every non-list container is tagged (``{"$dict": ...}``, ``{"$tuple": ...}``), so a
    decoded value has exactly the type it had (a tuple stays a tuple, an int64 scalar an
    int64) and a state key that happens to look like a tag cannot be misread.
    """

    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}
        self.pickled: dict[str, Any] = {}

    def encode(self, value: Any, where: str) -> Any:
        if isinstance(value, bool | str | type(None)) or type(value) in (int, float):
            return value
        if isinstance(value, np.ndarray | np.generic) and np.asarray(value).dtype != object:
            name = f"a{len(self.arrays)}"
            self.arrays[name] = np.asarray(value)
            return {"$array": name, "scalar": isinstance(value, np.generic)}
        if type(value) is list:
            return [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if type(value) is tuple:
            return {"$tuple": [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]}
        if type(value) is dict and all(isinstance(k, str) for k in value):
            return {"$dict": {k: self.encode(v, f"{where}.{k}") for k, v in value.items()}}
        name = f"p{len(self.pickled)}"
        self.pickled[name] = value
        return {"$pickle": name, "type": f"{type(value).__module__}.{type(value).__qualname__}"}


def _decode(node: Any, arrays: Any, pickled: dict[str, Any], where: str) -> Any:
    if isinstance(node, _JSON_SCALARS):
        return node
    if isinstance(node, list):
        return [_decode(v, arrays, pickled, where) for v in node]
    if not isinstance(node, dict) or len(node) < 1:
        raise InputError(f"{where}: unreadable state entry {node!r}")
    if "$array" in node:
        name = node["$array"]
        if arrays is None or name not in arrays:
            raise InputError(f"{where}: array {name!r} is missing from the .npz file")
        arr = arrays[name]
        return arr[()] if node.get("scalar") else arr
    if "$tuple" in node:
        return tuple(_decode(v, arrays, pickled, where) for v in node["$tuple"])
    if "$dict" in node:
        return {k: _decode(v, arrays, pickled, where) for k, v in node["$dict"].items()}
    if "$pickle" in node:
        name = node["$pickle"]
        if name not in pickled:
            raise InputError(
                f"{where}: object {name!r} ({node.get('type')}) is missing from the .pkl file"
            )
        return pickled[name]
    raise InputError(f"{where}: unreadable state entry with keys {sorted(node)}")


# --- components ---------------------------------------------------------------------------


def components(pipe: Any) -> Iterator[tuple[str, Any]]:
    """(component name, object) of every part of a pipeline that can hold learned state."""
    yield from pipe.plugins.items()
    for t in pipe.terms:
        yield f"energy.terms.{t.key}", t
    for m in pipe.moves:
        yield f"moves.kernels.{m.key}", m


def _plugin_name(obj: Any) -> str:
    return str(getattr(obj, "plugin_name", type(obj).__name__))


def _get_state(obj: Any) -> dict[str, Any]:
    if hasattr(obj, "get_state"):
        return dict(obj.get_state())
    return {k: v for k, v in vars(obj).items() if k.endswith("_") and not k.startswith("_")}


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _versions() -> dict[str, str]:
    return {"furniseg": __version__, **library_versions()}


# --- save ---------------------------------------------------------------------------------


def save_model(pipe: Any, path: str | os.PathLike[str]) -> Path:
    """Write the fitted pipeline (config + every component's learned state) to ``path``.

    Raises ConfigError when the model would exceed :data:`MAX_MODEL_BYTES` (the parts
    written are removed again, so the folder does not look like a model)."""
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / MODEL_FILE).unlink(missing_ok=True)
    entries: dict[str, Any] = {}
    written: list[Path] = []
    for comp, obj in components(pipe):
        enc = _Encoder()
        state = {k: enc.encode(v, f"{comp}.{k}") for k, v in _get_state(obj).items()}
        entry: dict[str, Any] = {"plugin": _plugin_name(obj), "keys": sorted(state), "files": {}}
        if state:
            parts = {"json": json.dumps(state, indent=1).encode()}
            if enc.arrays:
                buf = io.BytesIO()
                np.savez_compressed(buf, **enc.arrays)
                parts["npz"] = buf.getvalue()
            if enc.pickled:
                parts["pkl"] = pickle.dumps(enc.pickled, protocol=pickle.HIGHEST_PROTOCOL)
            for ext, data in parts.items():
                f = folder / f"{comp}.{ext}"
                f.write_bytes(data)
                written.append(f)
                entry["files"][ext] = {
                    "name": f.name,
                    "sha256": hashlib.sha256(data).hexdigest(),
                    "bytes": len(data),
                }
        entries[comp] = entry
    sizes = {f.name: f.stat().st_size for f in written}
    total = sum(sizes.values())
    if total > MAX_MODEL_BYTES:
        biggest = max(sizes, key=sizes.__getitem__)
        for f in written:
            f.unlink(missing_ok=True)
        raise ConfigError(
            f"model {folder}: the fitted pipeline takes {total / 2**20:.0f} MB, above the "
            f"{MAX_MODEL_BYTES // 2**20} MB limit (largest part {biggest}: {sizes[biggest] / 2**20:.0f} MB)"
        )
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "furniseg_version": __version__,
        "versions": _versions(),
        "machine": machine(),  # informational: another CPU can round differently
        "fitted": bool(getattr(pipe, "fitted_", False)),
        "config": pipe.cfg,
        "components": entries,
        "note": "models are code: load only models from trusted sources (the .pkl files run on load)",
    }
    tmp = folder / (MODEL_FILE + ".tmp")
    tmp.write_text(json.dumps(meta, indent=2, default=str))
    os.replace(tmp, folder / MODEL_FILE)
    return folder


# --- load ---------------------------------------------------------------------------------


def read_meta(folder: Path) -> dict[str, Any]:
    """The checked ``model.json`` of a model folder."""
    where = f"model {folder}"
    if not folder.is_dir():
        raise InputError(f"{where}: not a folder")
    f = folder / MODEL_FILE
    if not f.is_file():
        raise InputError(
            f"{where}: not a furniseg model (no {MODEL_FILE}; save one with protocol=full)"
        )
    try:
        meta = json.loads(f.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{where}: {MODEL_FILE} is not readable JSON ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise InputError(f"{where}: {MODEL_FILE} is not a furniseg model description")
    if meta.get("format_version") != FORMAT_VERSION:
        raise InputError(
            f"{where}: model format version {meta.get('format_version')!r}, this furniseg "
            f"reads version {FORMAT_VERSION}; retrain the model with this furniseg"
        )
    if meta.get("furniseg_version") != __version__:
        raise InputError(
            f"{where}: saved by furniseg {meta.get('furniseg_version')!r}, this is furniseg "
            f"{__version__}; retrain the model or install that version"
        )
    for key in ("config", "components"):
        if not isinstance(meta.get(key), dict):
            raise InputError(f"{where}: {MODEL_FILE} has no {key!r} section")
    return meta


def _read_part(folder: Path, comp: str, ext: str, info: dict[str, Any]) -> bytes:
    name = str(info.get("name", ""))
    f = (folder / name).resolve()
    # only the model's own folder: a name like "../x.pkl" or a symlink out is refused
    if f.parent != folder.resolve() or name != f"{comp}.{ext}":
        raise InputError(f"model {folder}: part {name!r} of {comp} is outside the model folder")
    if not f.is_file():
        raise InputError(f"model {folder}: missing part {name} (state of {comp})")
    data = f.read_bytes()
    if hashlib.sha256(data).hexdigest() != info.get("sha256"):
        raise InputError(f"model {folder}: {name} is corrupt (checksum differs from {MODEL_FILE})")
    return data


def _load_state(folder: Path, comp: str, entry: dict[str, Any]) -> dict[str, Any]:
    files = entry.get("files") or {}
    if not entry.get("keys"):
        return {}
    if "json" not in files:
        raise InputError(f"model {folder}: {MODEL_FILE} lists state of {comp} but no {comp}.json")
    where = f"model {folder}: {comp}.json"
    try:
        tree = json.loads(_read_part(folder, comp, "json", files["json"]))
    except json.JSONDecodeError as exc:
        raise InputError(f"{where} is not readable JSON ({exc})") from exc
    arrays = None
    if "npz" in files:
        try:
            with np.load(
                io.BytesIO(_read_part(folder, comp, "npz", files["npz"])), allow_pickle=False
            ) as z:
                arrays = {k: z[k] for k in z.files}
        except (ValueError, OSError) as exc:
            raise InputError(
                f"model {folder}: {comp}.npz is not a readable array file ({exc})"
            ) from exc
    pickled: dict[str, Any] = {}
    if "pkl" in files:
        data = _read_part(folder, comp, "pkl", files["pkl"])
        try:
            pickled = pickle.loads(data)  # noqa: S301 - models are code; see the module docstring
        except Exception as exc:  # unpickling can fail in many ways (missing class, version)
            raise InputError(
                f"model {folder}: {comp}.pkl cannot be loaded with this installation "
                f"({type(exc).__name__}: {exc})"
            ) from exc
    if sorted(tree) != sorted(entry["keys"]):
        raise InputError(
            f"{where}: state keys {sorted(tree)} differ from {MODEL_FILE} ({entry['keys']})"
        )
    return {k: _decode(v, arrays, pickled, f"{where}: {k}") for k, v in tree.items()}


def load_folder(folder: str | os.PathLike[str]) -> Any:
    """A fitted pipeline from a model folder (see the module docstring)."""
    from furniseg.core.pipeline import Pipeline

    folder = Path(folder).expanduser()
    meta = read_meta(folder)
    try:
        pipe = Pipeline(meta["config"])
    except ConfigError as exc:
        raise InputError(f"model {folder}: its config no longer builds here: {exc}") from exc
    built = dict(components(pipe))
    saved = meta["components"]
    if set(built) != set(saved):
        missing, extra = sorted(set(built) - set(saved)), sorted(set(saved) - set(built))
        raise InputError(
            f"model {folder}: components differ from its config (missing {missing}, unexpected {extra})"
        )
    for comp, obj in built.items():
        entry = saved[comp]
        if entry.get("plugin") != _plugin_name(obj):
            raise InputError(
                f"model {folder}: {comp} was saved as plugin {entry.get('plugin')!r}, "
                f"the config builds {_plugin_name(obj)!r}"
            )
        state = _load_state(folder, comp, entry)
        if state:
            if hasattr(obj, "set_state"):
                obj.set_state(state)
            else:
                for k, v in state.items():
                    setattr(obj, k, v)
    pipe.fitted_ = bool(meta.get("fitted", True))
    pipe.model_dir_ = str(folder)
    saved_versions = meta.get("versions")
    changed = differences(saved_versions) if isinstance(saved_versions, dict) else []
    if changed:
        # the model still loads and runs; its outputs may differ from the saving run's in
        # the last digits, which thresholds can turn into another box (docs/results.md)
        log.warning(
            "model %s was saved with other library versions (%s): predictions can differ "
            "slightly from those of the run that saved it",
            folder,
            ", ".join(changed),
        )
    pipe.model_id_ = hashlib.sha256((folder / MODEL_FILE).read_bytes()).hexdigest()[:16]
    return pipe


def default_tracking_uri() -> str:
    """``MLFLOW_TRACKING_URI`` or the default (docs/reference.md) ``sqlite:///<cwd>/runs/mlflow.db``."""
    return os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{Path.cwd() / 'runs' / 'mlflow.db'}"


def load_run(run_id: str, uri: str | None = None) -> Any:
    """A fitted pipeline saved by the MLflow run ``run_id`` (protocol=full): from the
    folder in its ``furniseg.model_dir`` tag if that still exists, else from the run's
    ``model`` artifact (downloaded to a temporary folder, removed after loading)."""
    from furniseg.app.tracking import quiet_mlflow

    uri = uri or default_tracking_uri()
    if uri.startswith("sqlite:///") and not Path(uri[len("sqlite:///") :]).is_file():
        raise InputError(
            f"model {run_id}: no such model folder, and no MLflow database at {uri[10:]} "
            "(run from the folder that holds runs/, or set MLFLOW_TRACKING_URI)"
        )
    quiet_mlflow()
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    cl = MlflowClient(tracking_uri=uri)
    try:
        run = cl.get_run(run_id)
    except MlflowException as exc:
        raise InputError(f"model {run_id}: no such model folder or MLflow run at {uri}") from exc
    tagged = run.data.tags.get("furniseg.model_dir")
    if tagged and (Path(tagged) / MODEL_FILE).is_file():
        return load_folder(tagged)
    tmp = tempfile.mkdtemp(prefix="furniseg-model-")
    try:
        try:
            local = cl.download_artifacts(run_id, "model", tmp)
        except (MlflowException, OSError) as exc:
            raise InputError(
                f"model {run_id}: the run has no 'model' artifact (was it run with protocol=full?)"
            ) from exc
        pipe = load_folder(local)
        pipe.model_dir_ = f"runs:/{run_id}/model"
        return pipe
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def load_model(path_or_run_id: str | os.PathLike[str]) -> Any:
    """A fitted pipeline from a model folder or the id of the MLflow run that saved it."""
    s = str(path_or_run_id).strip()
    if not s:
        raise InputError("model: empty; give a model folder or an MLflow run id")
    p = Path(s).expanduser()
    if p.is_file() and p.name == MODEL_FILE:
        p = p.parent
    if p.exists():
        return load_folder(p)
    if RUN_ID_RE.match(s) or s.startswith("runs:/"):
        return load_run(s.removeprefix("runs:/").split("/")[0])
    raise InputError(f"model {s}: no such folder (and not an MLflow run id)")


__all__ = ["FORMAT_VERSION", "MAX_MODEL_BYTES", "load_model", "save_model"]
