"""Base classes of the plugin kinds: the method each stage calls, nothing else.

Subclassing is optional (duck typing works), but the base classes document the contract
and give the defaults. See ``furniseg.core.registry`` for the construction rules.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from furniseg.core.types import (
    EdgeMap,
    Found,
    Front,
    Lines,
    ProposalPool,
    Sample,
    Selection,
    WeightedPool,
)


class Plugin:
    """Common behaviour: ``fit`` is a no-op, state save/restore for trained models."""

    def fit(self, fronts: Sequence[Front]) -> Plugin:
        return self

    def get_state(self) -> dict[str, Any]:
        """Learned state (attributes ending in ``_``) for saving a trained model."""
        return {k: v for k, v in vars(self).items() if k.endswith("_") and not k.startswith("_")}

    def set_state(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            setattr(self, k, v)

    def __repr__(self) -> str:
        params = {
            k: v for k, v in vars(self).items() if not k.endswith("_") and not k.startswith("_")
        }
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in params.items())})"


class Dataset(Plugin):
    def load(self) -> list[Sample]:
        raise NotImplementedError

    def check(self) -> None:
        """Optional: raise ConfigError (naming the parameter) for a value ``load`` would
        refuse, without reading or generating anything; run before any run starts."""


class FrontFinder(Plugin):
    """Where the furniture's front faces are in an image (before anything is rectified).
    Every finder has ``long_side``, the rectified front's longer side in pixels."""

    long_side: int = 500

    def fit_samples(self, samples: Sequence[Sample]) -> FrontFinder:
        """Learn from the training images and their ``front_quad``. Default: nothing."""
        return self

    def find(self, sample: Sample) -> Found:
        """The front quads of ``sample`` (image pixels, TL TR BR BL), largest first; none:
        the whole image is the front (with ``Found.note`` saying why, when that is not the
        finder's choice). A finder that works from the image alone is given the sample
        without its annotations (``front_quad``, boxes, labels)."""
        raise NotImplementedError


class EdgeDetector(Plugin):
    def detect(self, front: Front) -> EdgeMap:
        raise NotImplementedError

    def fit_from(self, parts: Sequence[EdgeDetector]) -> bool:
        """Optional: become fitted from ``parts``, detectors of this configuration fitted on
        disjoint subsets of the training fronts (the pipeline's held-out edge stages, when
        the objectness asks for them), instead of fitting on all of them; True when done.
        Default: False, and the pipeline calls ``fit``."""
        return False


class LineDetector(Plugin):
    def detect(self, front: Front, edges: EdgeMap) -> Lines:
        raise NotImplementedError


class Proposer(Plugin):
    def propose(self, front: Front, edges: EdgeMap, lines: Lines) -> ProposalPool:
        raise NotImplementedError


class Augmenter(Plugin):
    def augment(self, front: Front, edges: EdgeMap, pool: ProposalPool) -> ProposalPool:
        raise NotImplementedError


class WeightingModel(Plugin):
    def weigh(self, front: Front, boxes: np.ndarray) -> WeightedPool:
        """Label distribution p(l | r, I) for each box (front pixels), rows summing to 1."""
        raise NotImplementedError


class Objectness(Plugin):
    """How much each proposal looks like one whole element (not a fragment, not a merge):
    the factor p(l | r, I) lacks, since it is normalised over the labels. The pipeline
    multiplies it into the entry weights (``WeightedPool.objectness``)."""

    def fit_pools(
        self, fronts: Sequence[Front], propose: Callable[[Front], tuple[EdgeMap, np.ndarray]]
    ) -> Objectness:
        """Learn from real proposal pools: called after every stage's ``fit`` with the
        training fronts and ``propose(front) -> (edge map, proposal boxes)``, which runs the
        fitted edge/line/proposal/augmentation stages on a front (pick the fronts to spend
        it on). The pipeline's ``propose`` also has ``propose.boxes(fronts) -> [boxes]``,
        which runs several fronts in the run's ``n_jobs`` worker processes, and
        ``propose.pools(fronts, read, held_out=False) -> [read(front, edges, boxes)]``,
        which calls a picklable ``read`` in those processes (only its results come back);
        ``held_out=True`` gives each training front the edge map of an edge stage fitted
        without it, as a new front would get. Default: nothing to learn."""
        return self

    @property
    def held_out_edges(self) -> bool:
        """Whether ``fit_pools`` will ask for ``propose.pools(..., held_out=True)``: the
        pipeline then fits those held-out edge stages before its own, which may be made
        from them (``EdgeDetector.fit_from``). Default: False."""
        return False

    def score(self, front: Front, edges: EdgeMap, boxes: np.ndarray) -> np.ndarray | None:
        """(N,) objectness in [0, 1] for the boxes; None leaves the weighting's own."""
        raise NotImplementedError


class Optimizer(Plugin):
    def select(
        self,
        pool: WeightedPool,
        terms: Sequence[Any],
        moves: Sequence[Any],
        seed: int,
    ) -> Selection:
        """Choose entries of ``pool`` minimising ``sum(term.weight * term.total(state))``.
        ``moves`` are built move kernels, each with a mixture ``.weight``."""
        raise NotImplementedError


class BoxRefiner(Plugin):
    """Where the selected boxes' sides end up: the selection's boxes, moved."""

    def refine(self, front: Front, boxes: np.ndarray, labels: np.ndarray) -> np.ndarray:
        """The (N, 4) boxes (front pixels, xyxy) of the selected elements and their labels
        -> the same N boxes, each side where the element's face ends."""
        raise NotImplementedError


class HandleDetector(Plugin):
    """Where to grasp: the handles, knobs or grips of each selected element."""

    def detect(self, front: Front, boxes: np.ndarray, labels: np.ndarray) -> list[np.ndarray]:
        """Per element box (front pixels) and label, a (k, 4) array of its handles' boxes in
        front pixels (k = 0: none found, e.g. a push-to-open front or an open shelf)."""
        raise NotImplementedError


class Articulation(Plugin):
    """Which way each door opens: the side its hinge axis is on."""

    def fit_detected(
        self, fronts: Sequence[Front], handles: Sequence[list[np.ndarray]]
    ) -> Articulation:
        """Learn from the training fronts, with ``handles[i]`` the fitted handle stage's
        detections on front ``i``'s true boxes (what it will see at test time, not the
        annotated handles). Default: ``fit(fronts)``."""
        self.fit(fronts)
        return self

    def infer(
        self, front: Front, boxes: np.ndarray, labels: np.ndarray, handles: list[np.ndarray]
    ) -> list[str]:
        """Per element, its hinge side (``HINGES``: left, right, top, bottom, seen from the
        front) for a door and "" for a drawer or shelf."""
        raise NotImplementedError
