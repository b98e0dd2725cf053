"""rjMCMC with simulated annealing (paper §3.2.1) as an optimizer plugin."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from furniseg.core import sampler
from furniseg.core.energy import EnergyContext, State, best_entry
from furniseg.core.interfaces import Optimizer
from furniseg.core.registry import OPTIMIZER
from furniseg.core.types import Selection, WeightedPool


@OPTIMIZER.register("rjmcmc")
class RJMCMC(sampler.Annealing, Optimizer):
    """Anneal one reversible-jump chain over (rectangle, label) entries of the pool.

    Starts from the single best-weighted entry, cools geometrically (T0 -> T_min by
    ``alpha``, ``steps_per_temp`` proposals per temperature; ``patience`` > 0 stops once the
    best energy has not fallen for that many temperatures) and returns the best state seen.
    ``backend``: ``fast`` (compiled kernel), ``reference`` (Python), ``auto`` (fast when
    every term and move has a compiled twin). ``late_fraction``: the last share of
    temperature steps whose states give each selected element's confidence.
    ``max_elements`` caps the state size (at most 64: the compiled modularity tree keeps
    one 64-bit link mask per element); births beyond it are impossible moves.
    """

    def __init__(
        self,
        T0: float = 1.0,
        T_min: float = 0.001,
        alpha: float = 0.97,
        steps_per_temp: int = 1000,
        patience: int = 0,
        max_elements: int = 64,
        late_fraction: float = 0.1,
        backend: Literal["auto", "fast", "reference"] = "auto",
    ) -> None:
        self.T0 = T0
        self.T_min = T_min
        self.alpha = alpha
        self.steps_per_temp = steps_per_temp
        self.patience = patience
        self.max_elements = max_elements
        self.late_fraction = late_fraction
        self.backend = backend

    def select(
        self, pool: WeightedPool, terms: Sequence[Any], moves: Sequence[Any], seed: int
    ) -> Selection:
        terms, moves = list(terms), list(moves)
        temps = self.schedule().temperatures()
        if len(pool) == 0:
            info = {
                "trace": np.zeros(0),
                "acceptance": 0.0,
                "acceptance_by_move": {},
                "proposals": 0,
                "proposals_per_s": 0.0,
                "seconds": 0.0,
            }
            return Selection(entries=np.zeros(0, dtype=np.int64), energy=0.0, info=info)
        ctx = EnergyContext.from_pool(pool, max_elements=min(self.max_elements, 64))
        start = [best_entry(pool)]
        use_fast = self.backend == "fast" or (
            self.backend == "auto" and sampler.fast_supported(terms, moves)
        )
        run = sampler.run_fast if use_fast else sampler.run_reference
        res = run(
            ctx,
            terms,
            moves,
            temps,
            int(self.steps_per_temp),
            int(seed),
            start,
            late_fraction=self.late_fraction,
            patience=int(self.patience),
        )
        entries = np.asarray(res.best_entries, dtype=np.int64)
        best = State(ctx, res.best_entries)
        energy = float(sum(t.weight * t.total(ctx, best) for t in terms))
        conf = None
        if res.n_late > 0:
            conf = np.array([res.late_counts.get(int(e), 0) / res.n_late for e in entries])
        info = res.info()
        info["temperatures"] = temps
        return Selection(entries=entries, energy=energy, confidence=conf, info=info)
