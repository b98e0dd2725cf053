"""Appearance likelihood p(I | r, l) of Eq. 1–2: per-class codebooks over gradient patches.

The release turns the codebook residual into a likelihood with exp(−error/τ). The three
codebooks differ in size (J = 4, 4, 2) and in how varied their class is, so their raw
errors are not on one scale: a fixed τ biases the vote towards the class with the richest
codebook. With ``calibrate`` the residuals are mapped to log-likelihoods by a multinomial
logistic regression fitted on *held-out* residuals (codebooks learnt on the other inner
folds of the training set, balanced class weights) — Platt scaling of Eq. 2 with a
learnt τ and per-class offset. ``cues`` adds a few cheap region statistics to that
regression (brightness, contrast, texture and colour of the rectangle relative to the whole
front; open compartments are shaded and hold things), see ``features.appearance_cues``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

from furniseg.core.types import N_LABELS, Front
from furniseg.ops.handles import rgb_handle_cues
from furniseg.plugins.weighting.codebook import learn_codebook, simplex_fit
from furniseg.plugins.weighting.features import appearance_cues
from furniseg.plugins.weighting.patches import gradient_channels, gradient_patches


class AppearanceModel:
    """Codebooks (Eq. 2) and their calibration; parameters as in ``codebook_svm``."""

    def __init__(self, **params) -> None:
        self.p = params
        self.codebooks_: list[np.ndarray] = []
        self.present_ = np.zeros(N_LABELS, dtype=bool)
        self.scaler_: StandardScaler | None = None
        self.calib_: LogisticRegression | None = None

    # -- features ----------------------------------------------------------------------
    def patches(self, front: Front, boxes: np.ndarray) -> np.ndarray:
        """Eq. 2's f_{r,I}: (N, C·M·M) unit-RMS gradient patches of the boxes."""
        p = self.p
        grad = gradient_channels(front.gray, p["channels"])
        return gradient_patches(grad, boxes, p["patch_size"], p["sigma"], p["border"])

    def errors(self, x: np.ndarray, books=None, present=None) -> np.ndarray:
        """(N, 3) error_l = ‖x − C_l π*‖ / √D for every patch and class, vectorised."""
        books = self.codebooks_ if books is None else books
        present = self.present_ if present is None else present
        err = np.ones((len(x), N_LABELS))
        for lab, c in enumerate(books):
            if present[lab]:
                _, resid = simplex_fit(x, c, self.p["sum_to_one"])
                err[:, lab] = np.sqrt(resid / x.shape[1])
        if len(x) and present.any() and not present.all():
            # a class never seen in training is explained worse than any seen one
            err[:, ~present] = err[:, present].max(axis=1, keepdims=True) + 0.5
        return err

    def _learn(
        self, x_per_class: list[np.ndarray], restarts: int | None = None
    ) -> tuple[list[np.ndarray], np.ndarray]:
        p = self.p
        restarts = p["restarts"] if restarts is None else restarts
        rng = np.random.default_rng(p["seed"])
        books, present = [], []
        for lab in range(N_LABELS):
            x = x_per_class[lab]
            if len(x) > p["max_patches"]:
                x = x[rng.choice(len(x), p["max_patches"], replace=False)]
            j = int(p["words"][min(lab, len(p["words"]) - 1)])
            c, _ = learn_codebook(
                x, j, p["sum_to_one"], restarts, p["iterations"], seed=p["seed"] + lab
            )
            books.append(c)
            present.append(len(x) > 0)
        return books, np.asarray(present)

    def _split(self, x: np.ndarray, y: np.ndarray) -> list[np.ndarray]:
        m = self.p["patch_size"]
        if self.p["flip"]:  # doors hinge either side: mirrored copies (release)
            x = np.concatenate([x, x.reshape(-1, m, m)[:, :, ::-1].reshape(x.shape)])
            y = np.concatenate([y, y])
        return [x[y == lab] for lab in range(N_LABELS)]

    # -- learning ----------------------------------------------------------------------
    def fit(self, fronts: Sequence[Front]) -> AppearanceModel:
        xs, ys, cues, groups = [], [], [], []
        for i, f in enumerate(fronts):
            if len(f.gt_boxes) == 0:
                continue
            xs.append(self.patches(f, f.gt_boxes))
            ys.append(np.asarray(f.gt_labels, dtype=np.int64))
            if self.p["cues"]:
                cues.append(self._cues(f, f.gt_boxes, xs[-1]))
            groups.append(np.full(len(f.gt_boxes), i))
        d = self.p["patch_size"] ** 2 * (2 if self.p["channels"] == "oriented" else 1)
        x = np.concatenate(xs) if xs else np.zeros((0, d))
        y = np.concatenate(ys) if ys else np.zeros(0, dtype=np.int64)
        self.codebooks_, self.present_ = self._learn(self._split(x, y))
        self.calib_ = None
        self.held_out_log = None
        if not self.p["calibrate"] or len(np.unique(y)) < 2:
            return self
        # held-out residuals: codebooks of the other inner folds (split by image)
        g = np.concatenate(groups)
        k = int(self.p["inner_folds"])
        fold_of = np.random.default_rng(self.p["seed"]).permutation(len(fronts)) % k
        oof = np.zeros((len(y), N_LABELS))
        for fold in range(k):
            held = fold_of[g] == fold
            if not held.any() or held.all():
                continue
            # one restart: these codebooks only serve the calibration (fit time)
            books, present = self._learn(self._split(x[~held], y[~held]), restarts=1)
            oof[held] = self.errors(x[held], books, present)
        z = self._design(oof, np.concatenate(cues) if cues else None)
        self.scaler_ = StandardScaler().fit(z)
        zs = self.scaler_.transform(z)
        self.calib_ = self._calibrator().fit(zs, y)
        # calibrated log-likelihoods of rectangles the calibration did not see, for
        # learning the factor exponents (``pooling``); not part of the saved state
        self.held_out_log = np.full((len(y), N_LABELS), np.log(1e-6))
        for fold in range(k):
            held = fold_of[g] == fold
            if held.any() and len(np.unique(y[~held])) > 1:
                c = self._calibrator().fit(zs[~held], y[~held])
                self.held_out_log[np.ix_(held, c.classes_)] = c.predict_log_proba(zs[held])
        return self

    @staticmethod
    def _calibrator() -> LogisticRegression:
        return LogisticRegression(C=1.0, class_weight="balanced", max_iter=2000)

    def layout_cues(self, x: np.ndarray) -> np.ndarray:
        """(N, 4·C) where the gradient energy sits inside the patch, per channel: mean
        distance from the vertical centre line, mean height, and spreads. A door's handle
        is near its opening edge, a drawer's centred near the top (paper: handle position);
        the codebook residual alone reacts to it only weakly when texture dominates."""
        m = self.p["patch_size"]
        ring = max(2, m // 8)  # the rectangle's own border edges, blurred inwards
        p = x.reshape(len(x), -1, m, m)[:, :, ring:-ring, ring:-ring]
        k = p.shape[-1]
        t = (np.arange(k) + 0.5) / k
        w = p / np.maximum(p.sum(axis=(2, 3), keepdims=True), 1e-9)
        wu, wv = w.sum(axis=2), w.sum(axis=3)  # marginals over columns u and rows v
        off = np.einsum("ncu,u->nc", wu, np.abs(t - 0.5))
        mu, mv = np.einsum("ncu,u->nc", wu, t), np.einsum("ncv,v->nc", wv, t)
        su = np.sqrt(np.maximum(np.einsum("ncu,u->nc", wu, t * t) - mu**2, 0))
        sv = np.sqrt(np.maximum(np.einsum("ncv,v->nc", wv, t * t) - mv**2, 0))
        return np.concatenate([off, mv, su, sv], axis=1)

    def _cues(self, front: Front, boxes: np.ndarray, x: np.ndarray) -> np.ndarray | None:
        if not self.p["cues"]:
            return None
        parts = [appearance_cues(front, boxes), self.layout_cues(x)]
        if self.p.get("handles", False):
            parts.append(rgb_handle_cues(front.gray, boxes))
        return np.concatenate(parts, axis=1)

    @staticmethod
    def _design(err: np.ndarray, cues: np.ndarray | None) -> np.ndarray:
        # log errors: a codebook's residual scales multiplicatively with patch clutter
        z = np.log(np.maximum(err, 1e-6))
        return z if cues is None else np.concatenate([z, cues], axis=1)

    def log_likelihood(self, front: Front, boxes: np.ndarray) -> np.ndarray:
        """(N, 3) log p(I | r, l) up to a per-row constant."""
        x = self.patches(front, boxes)
        err = self.errors(x)
        if self.calib_ is None:
            return -err / self.p["tau"]
        z = self.scaler_.transform(self._design(err, self._cues(front, boxes, x)))
        out = np.full((len(boxes), N_LABELS), np.log(1e-6))
        out[:, self.calib_.classes_] = self.calib_.predict_log_proba(z)
        return out
