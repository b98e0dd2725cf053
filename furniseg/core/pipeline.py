"""The pipeline: configured plugins run in order, ``fit(samples)`` / ``predict(sample)``.

sample -> front (rectify) -> edges -> lines -> proposals -> augmentation -> weighting
-> selection -> its boxes' sides refined -> elements (mapped back to image pixels) -> their
handles -> their hinge sides.
"""

from __future__ import annotations

import copy
import dataclasses
import time
import zlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from furniseg.core import registry as R
from furniseg.core.errors import ConfigError, InputError
from furniseg.core.geometry import front_to_image, rectify
from furniseg.core.interfaces import EdgeDetector
from furniseg.core.metric import FrontGeometry, Intrinsics, describe
from furniseg.core.types import (
    N_LABELS,
    EdgeMap,
    Elements,
    Found,
    Front,
    Lines,
    Prediction,
    ProposalPool,
    Sample,
    WeightedPool,
)

STAGES: tuple[tuple[str, R.Registry], ...] = (
    ("edges", R.EDGES),
    ("lines", R.LINES),
    ("proposer", R.PROPOSER),
    ("augment", R.AUGMENT),
    ("weighting", R.WEIGHTING),
    ("objectness", R.OBJECTNESS),
    ("optimizer", R.OPTIMIZER),
    ("refine", R.REFINE),
    ("handles", R.HANDLES),
    ("articulation", R.ARTICULATION),
)


def build_components(
    node: Mapping[str, Any] | None, registry: R.Registry, where: str, **context: Any
) -> list[Any]:
    """Build a named collection (energy terms, moves): ``{key: {weight: w, **params}}``.
    The key is the plugin name unless the entry has its own ``name``; ``weight`` is set
    on the built object (term weight, or a move's share of the mixture)."""
    built = []
    for key, params in dict(R.to_plain(node) or {}).items():
        params = dict(params or {})
        weight = params.pop("weight", 1.0)
        if not isinstance(weight, int | float) or isinstance(weight, bool) or weight < 0:
            raise ConfigError(f"{where}.{key}.weight: expected a number >= 0, got {weight!r}")
        params.setdefault("name", key)
        obj = registry.build(params, where=f"{where}.{key}", **context)
        obj.weight = float(weight)
        obj.key = key
        built.append(obj)
    return built


def image_seed(seed: int, sample_id: int) -> int:
    """A per-image seed that does not depend on the order images are processed in."""
    return zlib.crc32(f"{seed}:{sample_id}".encode()) & 0x7FFFFFFF


class Pipeline:
    """All configured plugins of one experiment. Build from the composed config (plain dict
    or DictConfig); ``fit`` trains the learning plugins; ``predict`` segments one sample."""

    def __init__(self, cfg: Mapping[str, Any]) -> None:
        cfg = R.to_plain(cfg)
        self.cfg: dict[str, Any] = cfg
        if "energy" not in cfg or cfg["energy"] is None:
            raise ConfigError("energy: no preset chosen; add +energy=PRESET (e.g. +energy=full)")
        self.use_depth = bool(cfg.get("depth", {}).get("enabled", False))
        self.seed = int(cfg.get("seed", 0))
        self.n_jobs = int(cfg.get("n_jobs", 1))
        self.plugins: dict[str, Any] = {}
        if "front" not in cfg:
            raise ConfigError(
                f"front: missing config group; choose one of: {', '.join(R.FRONT.names())}"
            )
        self.plugins["front"] = R.FRONT.build(cfg["front"], where="front", use_depth=self.use_depth)
        for key, reg in STAGES:
            if key not in cfg:
                raise ConfigError(
                    f"{key}: missing config group; choose one of: {', '.join(reg.names())}"
                )
            # n_jobs reaches plugins that ask for it (parallel training), like use_depth
            self.plugins[key] = reg.build(
                cfg[key], where=key, use_depth=self.use_depth, n_jobs=self.n_jobs
            )
        energy = cfg["energy"]
        if not isinstance(energy, Mapping) or set(energy) - {"terms"}:
            raise ConfigError(
                f"energy: expected a preset with only 'terms', got keys {sorted(energy)}"
            )
        self.terms = build_components(
            energy.get("terms"), R.ENERGY, "energy.terms", use_depth=self.use_depth
        )
        if not self.terms:
            raise ConfigError("energy.terms: the preset has no energy terms")
        moves = cfg.get("moves") or {}
        if set(moves) - {"kernels"}:
            raise ConfigError(f"moves: expected only 'kernels', got keys {sorted(moves)}")
        self.moves = build_components(moves.get("kernels"), R.MOVES, "moves.kernels")
        if not self.moves or sum(m.weight for m in self.moves) <= 0:
            raise ConfigError("moves.kernels: need at least one move with weight > 0")
        self.fitted_ = False

    def __getattr__(self, name: str) -> Any:
        plugins = self.__dict__.get("plugins", {})
        if name in plugins:
            return plugins[name]
        raise AttributeError(name)

    @property
    def long_side(self) -> int:
        return int(self.plugins["front"].long_side)

    def front(self, sample: Sample) -> Front:
        """The sample's front rectified from its own ``front_quad`` (whole image without
        one): how training fronts are made, whatever the front finder."""
        return rectify(sample, self.long_side, use_depth=self.use_depth)

    @property
    def finds_front(self) -> bool:
        """Whether the front stage finds the front itself (any finder but ``given``)."""
        return getattr(self.plugins["front"], "plugin_name", "") != "given"

    def find_fronts(self, sample: Sample) -> Found:
        """The front quads the front stage finds in ``sample``. A finder other than
        ``given`` sees the sample without its annotations (quad, boxes, labels, attributes),
        so a test image's truth can never steer it."""
        if self.finds_front:
            sample = dataclasses.replace(
                sample,
                front_quad=None,
                boxes=np.zeros((0, 4)),
                labels=np.zeros(0, dtype=np.int64),
                attrs=[],
            )
        found = self.plugins["front"].find(sample)
        quads = [np.asarray(q, dtype=np.float64).reshape(4, 2) for q in found.quads]
        return Found(quads, found.note)

    def fit(self, samples: Sequence[Sample]) -> Pipeline:
        self.plugins["front"].fit_samples(samples)
        fronts = [self.front(s) for s in samples]
        return self.fit_fronts(fronts)

    def fit_fronts(self, fronts: Sequence[Front]) -> Pipeline:
        """Fit every stage in order; ``fit_seconds_`` keeps each stage's wall time (the
        objectness's includes running the fitted proposal stages on its training fronts).
        When the objectness learns from held-out edge maps (``Objectness.held_out_edges``)
        those half edge stages are fitted first, and the edge stage is made from them if it
        can be (``EdgeDetector.fit_from``; the edges' time then includes them)."""
        self.fit_seconds_: dict[str, float] = {}
        propose = _Propose(self, fronts)
        for key, _ in STAGES:
            t0 = time.perf_counter()
            if key == "articulation":
                self._fit_articulation(fronts)
            elif not (key == "edges" and self._edges_from_held_out(propose)):
                self.plugins[key].fit(fronts)
            self.fit_seconds_[key] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self.plugins["objectness"].fit_pools(fronts, propose)
        self.fit_seconds_["objectness"] += time.perf_counter() - t0
        self.fitted_ = True
        return self

    def _fit_articulation(self, fronts: Sequence[Front]) -> None:
        """The articulation learns from the fitted handle stage's detections on the true
        boxes (what it will be given on a new front), not from the annotated handles."""
        detect = self.plugins["handles"].detect
        found = [detect(f, f.gt_boxes, f.gt_labels) for f in fronts]
        self.plugins["articulation"].fit_detected(fronts, found)

    def _edges_from_held_out(self, propose: _Propose) -> bool:
        if not getattr(self.plugins["objectness"], "held_out_edges", False):
            return False
        halves = propose.edge_halves()
        if len(halves) < 2:
            return False
        fit_from = getattr(self.plugins["edges"], "fit_from", None)
        return bool(fit_from is not None and fit_from([e for _, e in halves]))

    def proposals(self, front: Front) -> tuple[EdgeMap, np.ndarray]:
        """The edge map and the augmented proposal boxes of a front (fitted stages)."""
        edges, _, pool = self._propose(front)
        return edges, pool.boxes

    def proposal_boxes(self, fronts: Sequence[Front]) -> list[np.ndarray]:
        """The augmented proposal boxes of each front (``map_pools`` without a reader)."""
        return self.map_pools(fronts)

    def map_pools(
        self,
        fronts: Sequence[Front],
        read: Callable[[Front, EdgeMap, np.ndarray], Any] | None = None,
    ) -> list[Any]:
        """``read(front, edge map, augmented proposal boxes)`` of each front (the boxes
        themselves without ``read``), in ``n_jobs`` worker processes when that is > 1: one
        chunk per worker, so the fitted models (and ``read``, pickled) are shipped once per
        worker, and only what ``read`` returns comes back (no edge maps held for all fronts
        at once). Same result as the serial loop (no proposal stage draws random numbers)."""
        from joblib import effective_n_jobs

        n = min(effective_n_jobs(self.n_jobs), len(fronts))
        if n <= 1:
            return _pools_of(self, fronts, read)
        from joblib import Parallel, delayed

        parts = Parallel(n_jobs=n)(delayed(_pools_of)(self, fronts[i::n], read) for i in range(n))
        out: list[Any] = [None] * len(fronts)
        for i, part in enumerate(parts):
            out[i::n] = part
        return out

    def _propose(
        self, front: Front, lap: Callable[[str], None] = lambda name: None
    ) -> tuple[EdgeMap, Lines, ProposalPool]:
        """edges -> lines -> proposals -> augmentation; ``lap(stage)`` after each."""
        p = self.plugins
        edges = p["edges"].detect(front)
        lap("edges")
        lines = p["lines"].detect(front, edges)
        lap("lines")
        pool = p["proposer"].propose(front, edges, lines)
        lap("proposer")
        pool = p["augment"].augment(front, edges, pool)
        lap("augment")
        return edges, lines, pool

    def weigh(self, front: Front, edges: EdgeMap, boxes: np.ndarray) -> WeightedPool:
        """The weighted pool: p(l | r, I) from the weighting, objectness from its stage."""
        return self._with_objectness(front, edges, self.plugins["weighting"].weigh(front, boxes))

    def _with_objectness(
        self, front: Front, edges: EdgeMap, weighted: WeightedPool
    ) -> WeightedPool:
        obj = self.plugins["objectness"].score(front, edges, weighted.boxes)
        if obj is not None:
            weighted.objectness = np.asarray(obj, dtype=np.float64).reshape(-1)
        return weighted

    def predict(self, sample: Sample, seed: int | None = None) -> Prediction:
        """Segment every front the front stage finds in ``sample`` (the whole image when it
        finds none) and describe the elements in 3D. With several fronts, the elements of
        all are returned (``Elements.front_index`` says whose); the other outputs
        (``front``, pool, selection) are the first front's, ``fronts`` has them all."""
        t0 = time.perf_counter()
        found = self.find_fronts(sample)
        t_find = time.perf_counter() - t0
        quads: list[np.ndarray | None] = list(found.quads) or [None]
        preds = []
        for k, quad in enumerate(quads):
            t: dict[str, float] = {}
            t1 = time.perf_counter()
            front = rectify(
                dataclasses.replace(sample, front_quad=quad), self.long_side, self.use_depth
            )
            s = seed
            if s is None:  # the first front keeps the image's own seed
                s = image_seed(self.seed, sample.id if k == 0 else sample.id * 1009 + k)
            preds.append(self.predict_front(front, sample.id, seed=s, timings=t, t0=t1))
        pred = preds[0]
        if len(preds) > 1:
            pred.elements = _merge_elements([p.elements for p in preds])
            for p in preds[1:]:
                for key, v in p.timings.items():
                    pred.timings[key] = pred.timings.get(key, 0.0) + v
        pred.timings["front"] = t_find
        pred.timings["total"] += t_find
        pred.front_quads = quads
        pred.fronts = [p.front for p in preds]
        pred.front_note = found.note
        t1 = time.perf_counter()
        pred.geometry = self.geometry(sample, pred.elements, quads[0])
        pred.timings["geometry"] = time.perf_counter() - t1
        pred.timings["total"] += pred.timings["geometry"]
        return pred

    def geometry(
        self, sample: Sample, e: Elements, quad: np.ndarray | None = None
    ) -> FrontGeometry:
        """The elements of ``sample`` in 3D: on the front plane fitted to its depth inside
        ``quad`` (the front used; None: the whole image) when depth is on, with the
        image's intrinsics (``meta["intrinsics"]``, else the default)."""
        k = Intrinsics.of(sample.meta, sample.width, sample.height)
        depth = sample.depth if self.use_depth else None
        return describe(e.quads, e.motions, e.hinges, e.handles, k, depth, quad)

    def predict_front(
        self,
        front: Front,
        sample_id: int,
        seed: int | None = None,
        timings: dict[str, float] | None = None,
        t0: float | None = None,
    ) -> Prediction:
        t = timings if timings is not None else {}
        t0 = time.perf_counter() if t0 is None else t0
        p = self.plugins

        last = [t0]

        def lap(name: str) -> None:
            now = time.perf_counter()
            t[name] = now - last[0]
            last[0] = now

        lap("rectify")
        edges, lines, pool = self._propose(front, lap)
        weighted = p["weighting"].weigh(front, pool.boxes)
        lap("weighting")
        weighted = self._with_objectness(front, edges, weighted)
        lap("objectness")
        seed = image_seed(self.seed, sample_id) if seed is None else seed
        selection = p["optimizer"].select(weighted, self.terms, self.moves, seed)
        lap("selection")
        rect = selection.entries // N_LABELS
        labels = (selection.entries % N_LABELS).astype(np.int64)
        probs = weighted.probs[rect].reshape(-1, N_LABELS)
        fboxes = np.asarray(
            p["refine"].refine(front, weighted.boxes[rect].reshape(-1, 4), labels), np.float64
        ).reshape(-1, 4)
        lap("refine")
        if len(fboxes) != len(rect):  # before the later stages are handed them
            raise ValueError(f"refine stage gave {len(fboxes)} boxes for {len(rect)} elements")
        front_handles = [
            np.asarray(h, dtype=np.float64).reshape(-1, 4)
            for h in p["handles"].detect(front, fboxes, labels)
        ]
        lap("handles")
        hinges = [str(h) for h in p["articulation"].infer(front, fboxes, labels, front_handles)]
        lap("articulation")
        t["total"] = last[0] - t0
        if len(front_handles) != len(fboxes) or len(hinges) != len(fboxes):
            raise ValueError(
                f"handles/articulation stages gave {len(front_handles)}/{len(hinges)} answers "
                f"for {len(fboxes)} elements"
            )
        quads, boxes = front_to_image(fboxes, front.H)
        elements = Elements(
            sample_id=sample_id,
            boxes=boxes,
            labels=labels,
            probs=probs,
            scores=probs[np.arange(len(labels)), labels] if len(labels) else np.zeros(0),
            quads=quads,
            front_boxes=fboxes,
            confidence=selection.confidence,
            front_handles=front_handles,
            handles=[front_to_image(h, front.H)[1] for h in front_handles],
            hinges=hinges,
        )
        return Prediction(
            elements=elements,
            front=front,
            edges=edges,
            lines=lines,
            pool=pool,
            weighted=weighted,
            selection=selection,
            timings=t,
        )


def _merge_elements(parts: Sequence[Elements]) -> Elements:
    """The elements of several fronts of one image as one set, ``front_index`` saying whose."""
    cat = np.concatenate
    conf = [p.confidence for p in parts]
    return Elements(
        sample_id=parts[0].sample_id,
        boxes=cat([p.boxes for p in parts]).reshape(-1, 4),
        labels=cat([p.labels for p in parts]).astype(np.int64),
        probs=cat([p.probs for p in parts]).reshape(-1, N_LABELS),
        scores=cat([p.scores for p in parts]),
        quads=cat([p.quads for p in parts]).reshape(-1, 4, 2),
        front_boxes=cat([p.front_boxes for p in parts]).reshape(-1, 4),
        confidence=None if any(c is None for c in conf) else cat(conf),
        front_handles=[h for p in parts for h in p.front_handles],
        handles=[h for p in parts for h in p.handles],
        hinges=[h for p in parts for h in p.hinges],
        front_index=cat([np.full(len(p), k, dtype=np.int64) for k, p in enumerate(parts)]),
    )


def _pools_of(
    pipe: Pipeline, fronts: Sequence[Front], read: Callable[..., Any] | None
) -> list[Any]:
    out = []
    for f in fronts:
        edges, _, pool = pipe._propose(f)
        out.append(pool.boxes if read is None else read(f, edges, pool.boxes))
    return out


class _Propose:
    """The ``propose`` handed to ``Objectness.fit_pools``: ``propose(front)`` runs the fitted
    proposal stages on one front; ``propose.boxes(fronts)`` gives several fronts' boxes and
    ``propose.pools(fronts, read, held_out)`` what ``read(front, edges, boxes)`` makes of
    each, both in parallel with ``n_jobs``.

    ``held_out=True`` gives every training front the edge map (and so the lines and
    proposals) of an edge stage that never saw it, as a test front gets: the training
    fronts are split in two halves (every other one), an edge stage of the configured kind
    is fitted on each, and each half's fronts are run with the other half's. Cues read from
    a learned edge map then look on the training fronts as they will on new ones (the
    pipeline's own edge stage, fitted on all of them, is overconfident there). A front not
    among the training fronts, fewer than four training fronts, or a half whose edge stage
    cannot be fitted (no front with true boxes) fall back to the pipeline's own edges (which
    the pipeline may have made from the two halves' stages: ``Pipeline.fit_fronts``). A
    front belongs to the training front with its ``sample_id``, so a photometric copy
    (``jittered``) of a training front is run with the same half's edge stage as the front."""

    def __init__(self, pipe: Pipeline, fronts: Sequence[Front] = ()) -> None:
        self.pipe = pipe
        self.fronts = list(fronts)
        self._halves: list[tuple[set[int], EdgeDetector]] | None = None
        self._held: list[tuple[set[int], Pipeline]] | None = None

    def __call__(self, front: Front) -> tuple[EdgeMap, np.ndarray]:
        return self.pipe.proposals(front)

    def boxes(self, fronts: Sequence[Front]) -> list[np.ndarray]:
        return self.pipe.map_pools(fronts)

    def pools(
        self,
        fronts: Sequence[Front],
        read: Callable[[Front, EdgeMap, np.ndarray], Any],
        held_out: bool = False,
    ) -> list[Any]:
        if not held_out:
            return self.pipe.map_pools(fronts, read)
        out: list[Any] = [None] * len(fronts)
        rest = list(range(len(fronts)))
        for members, pipe in self._held_out():
            idx = [i for i in rest if fronts[i].sample_id in members]
            rest = [i for i in rest if fronts[i].sample_id not in members]
            for i, r in zip(idx, pipe.map_pools([fronts[i] for i in idx], read), strict=True):
                out[i] = r
        for i, r in zip(rest, self.pipe.map_pools([fronts[i] for i in rest], read), strict=True):
            out[i] = r
        return out

    def edge_halves(self) -> list[tuple[set[int], EdgeDetector]]:
        """(sample ids of one half's fronts, an edge stage of the configured kind fitted on
        the other half), fitted once; empty for fewer than four fronts, without the half
        whose stage cannot be fitted."""
        if self._halves is None:
            self._halves = []
            if len(self.fronts) >= 4:
                p = self.pipe
                for k in (0, 1):
                    edges = R.EDGES.build(
                        p.cfg["edges"], where="edges", use_depth=p.use_depth, n_jobs=p.n_jobs
                    )
                    try:
                        edges.fit(self.fronts[1 - k :: 2])
                    except InputError:
                        continue
                    self._halves.append(({f.sample_id for f in self.fronts[k::2]}, edges))
        return self._halves

    def _held_out(self) -> list[tuple[set[int], Pipeline]]:
        """(sample ids of one half's fronts, a copy of the fitted pipeline whose edge stage
        is the one fitted on the other half)."""
        if self._held is None:
            self._held = []
            for members, edges in self.edge_halves():
                twin = copy.copy(self.pipe)
                twin.plugins = dict(self.pipe.plugins, edges=edges)
                self._held.append((members, twin))
        return self._held
