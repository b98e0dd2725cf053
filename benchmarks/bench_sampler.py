"""Sampler throughput and the choice of the default annealing schedule.

    python benchmarks/bench_sampler.py [--n 1000] [--side 5000] [--seeds 4] [--only PART]
    python benchmarks/bench_sampler.py --dump FILE   # the chains of a fixed set, to compare checkouts

1. Throughput on a fixed pool of ``--n`` random weighted rectangles (500x350 front, flat
   Dirichlet weights) with the full energy: the compiled kernel, the readable reference
   (incremental deltas) and a reference that recomputes the full energy twice per step,
   side by side on the *same chain* (same seed, same proposals, same decisions), so the
   ratio compares equal work. Rates are proposals per CPU second of this process (the
   machine is shared; wall-clock is printed too).
2. Schedules: best energy reached and seconds per image for the release's schedule and
   faster ones, on pools shaped like the proposer's (grid lines plus spurious lines) and on
   random pools; the gap is to the best energy any schedule found for that pool and seed.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from furniseg.app.config import compose  # noqa: E402
from furniseg.core import sampler  # noqa: E402
from furniseg.core.energy import EnergyContext, grid_pool, random_pool  # noqa: E402
from furniseg.core.pipeline import build_components  # noqa: E402
from furniseg.core.registry import ENERGY, MOVES  # noqa: E402

# the configured full energy (conf/energy/full.yaml), so the figures are the default's
FULL = compose(["+energy=full"])["energy"]["terms"]
MOVES_DEFAULT = {"exchange": {"weight": 0.78}, "birth": {"weight": 0.20}, "death": {"weight": 0.02}}
SCHEDULES = {  # name: (T0, T_min, alpha, steps per temperature)
    "release": (100.0, 0.01, 0.995, 1000),
    "T1_a0.97": (1.0, 0.001, 0.97, 1000),
    "T1_a0.95": (1.0, 0.001, 0.95, 1000),
    "T0.3_a0.95": (0.3, 0.001, 0.95, 1000),
    "T1_a0.9": (1.0, 0.001, 0.90, 1000),
}


def timed(fn, *args, **kwargs):  # noqa: ANN001, ANN201
    w, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - w, time.process_time() - c


def throughput(n: int, side: int) -> None:
    terms = build_components(FULL, ENERGY, "energy.terms")
    moves = build_components(MOVES_DEFAULT, MOVES, "moves.kernels")
    pool = random_pool(n, seed=0)
    EnergyContext.from_pool(pool).neighbours(0.3)  # warm-up: load the compiled helpers
    ctx, _, c_ctx = timed(EnergyContext.from_pool, pool)
    _, _, c_nb = timed(ctx.neighbours, 0.3)
    print(
        f"pool: {n} rectangles; per-image tables {c_ctx * 1e3:.0f} ms + neighbours "
        f"{c_nb * 1e3:.0f} ms CPU"
    )
    release = sampler.Schedule(*SCHEDULES["release"]).temperatures()
    # warm-up: compile (or load the on-disk cache) outside the timings
    sampler.run_fast(ctx, terms, moves, release[:2], 100, 0, [0])
    full, w_full, c_full = timed(sampler.run_fast, ctx, terms, moves, release, 1000, 0, [0])
    print(
        f"fast, release schedule: {full.proposals:,} proposals in {c_full:.2f} CPU s "
        f"({w_full:.2f} wall s) = {full.proposals / c_full:,.0f} proposals/s; "
        f"final K = {len(full.final_entries)}, acceptance "
        f"{sum(full.accepted.values()) / full.proposals:.3f}"
    )
    default = sampler.Schedule(1.0, 0.001, 0.97, 1000)
    sel, w_d, c_d = timed(sampler.run_fast, ctx, terms, moves, default.temperatures(), 1000, 0, [0])
    print(
        f"fast, default schedule: {sel.proposals:,} proposals in {c_d:.3f} CPU s "
        f"({w_d:.3f} wall s) = {sel.proposals / c_d:,.0f} proposals/s"
    )
    # side by side on the same chain: the same temperatures and seed, `side` proposals
    temps = release[-(side // 1000) :]  # the cold end, where the chain spends its time
    start = full.final_entries  # a realistic state size K
    rows = []
    for name, fn, kw in [
        ("fast (compiled)", sampler.run_fast, {}),
        ("reference (deltas)", sampler.run_reference, {}),
        ("reference (full recompute)", sampler.run_reference, {"recompute": True}),
    ]:
        res, w, c = timed(fn, ctx, terms, moves, temps, 1000, 1, start, **kw)
        rows.append((name, res, res.proposals / c, w))
    base = rows[-1][2]
    same = all(r[1].accepted == rows[0][1].accepted for r in rows)
    print(f"\nside by side, {side:,} proposals from K = {len(start)} (same chain: {same})")
    print("| path | proposals/s (CPU) | wall s | x full recompute |\n|---|---|---|---|")
    for name, _res, rate, w in rows:
        print(f"| {name} | {rate:,.0f} | {w:.2f} | {rate / base:.0f}x |")


def chains(path: str) -> None:
    """Every chain of a fixed set, written to ``path`` as JSON (best and final states, the
    best energy's repr, the trace, the per-move counts): the rjMCMC chain with the full,
    cover and paper energies and the baseline's fixed-K chain, on random and grid pools,
    three seeds each. Two checkouts that write the same file run the same chains, draw for
    draw: ``PYTHONPATH=A python benchmarks/bench_sampler.py --dump a.json``, the same for
    B, then ``cmp a.json b.json``."""
    import json

    from furniseg.plugins.optimizer import pohlen_chain

    moves = build_components(MOVES_DEFAULT, MOVES, "moves.kernels")
    out = []
    for preset in ("full", "cover", "paper"):
        terms = build_components(
            compose([f"+energy={preset}"])["energy"]["terms"], ENERGY, "energy.terms"
        )
        for seed in range(3):
            for pool in (random_pool(300, seed=seed), grid_pool(4, seed=seed)[0]):
                ctx = EnergyContext.from_pool(pool)
                temps = sampler.Schedule(1.0, 0.001, 0.97, 500).temperatures()
                r = sampler.run_fast(ctx, terms, moves, temps, 500, seed, [0], patience=5)
                out.append([preset, seed, r.best_entries, repr(r.best_energy), r.final_entries,
                            r.proposed, r.accepted, r.temps_run, r.trace.tolist()])  # fmt: skip
                labels = np.argmax(ctx.probs, axis=1)
                start = list(range(min(8, ctx.n_rects)))
                p = pohlen_chain.run_fast(ctx, terms, labels, temps, 200, seed, start)
                out.append(["pohlen", preset, seed, p.best_entries, repr(p.best_energy),
                            p.final_entries, p.proposed, p.accepted, p.trace.tolist()])  # fmt: skip
    with open(path, "w") as f:
        json.dump(out, f)
    print(f"{len(out)} chains written to {path}")


def schedules(n_seeds: int) -> None:
    terms = build_components(FULL, ENERGY, "energy.terms")
    moves = build_components(MOVES_DEFAULT, MOVES, "moves.kernels")
    pools = [("grid+lines", grid_pool(4, seed=s)[0]) for s in range(n_seeds)]
    pools += [("random300", random_pool(300, seed=s)) for s in range(n_seeds)]
    results: dict[str, list[tuple[str, float, float]]] = {k: [] for k in SCHEDULES}
    for kind, pool in pools:
        ctx = EnergyContext.from_pool(pool)
        energies = {}
        for name, sch in SCHEDULES.items():
            temps = sampler.Schedule(*sch).temperatures()
            res, w, c = timed(sampler.run_fast, ctx, terms, moves, temps, sch[3], 7, [0])
            energies[name] = (res.best_energy, c)
        best = min(e for e, _ in energies.values())
        for name, (e, c) in energies.items():
            results[name].append((kind, e - best, c))
    print(f"\nschedules ({n_seeds} pools of each kind; gap = best energy - best of all schedules)")
    print("| schedule | proposals | CPU s / image | mean gap grid | mean gap random | "
          "solved (gap < 1e-6) |\n|---|---|---|---|---|---|")  # fmt: skip
    for name, rows in results.items():
        n_prop = sampler.Schedule(*SCHEDULES[name]).n_proposals
        g = [gap for k, gap, _ in rows if k == "grid+lines"]
        r = [gap for k, gap, _ in rows if k == "random300"]
        secs = float(np.mean([c for _, _, c in rows]))
        solved = sum(gap < 1e-6 for _, gap, _ in rows)
        print(f"| {name} | {n_prop:,} | {secs:.3f} | {np.mean(g):.4f} | {np.mean(r):.4f} | "
              f"{solved}/{len(rows)} |")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--side", type=int, default=5000)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--only", choices=["throughput", "schedules"], help="run one part")
    ap.add_argument("--dump", metavar="FILE", help="only write every chain of a fixed set")
    args = ap.parse_args()
    if args.dump:
        chains(args.dump)
        return
    if args.only != "schedules":
        throughput(args.n, args.side)
    if args.only != "throughput":
        schedules(args.seeds)


if __name__ == "__main__":
    main()
