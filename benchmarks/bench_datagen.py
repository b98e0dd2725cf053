"""Seconds per image of the synthetic generator on one core (render + sensors + writing).

python benchmarks/bench_datagen.py [n=20] [KEY=VALUE ...]

Any generator parameter can be set (``supersample=3``, ``width=1280``, ...; the list is
``GeneratorParams``); the default is the built-in set's (seed 0).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402

from furniseg.data.coco import write_dataset  # noqa: E402
from furniseg.data.generator import generate_sample  # noqa: E402
from furniseg.data.params import GeneratorParams  # noqa: E402


def main(argv: list[str]) -> None:
    cv2.setNumThreads(1)  # one core, as the requirement is stated
    args = dict(a.split("=", 1) for a in argv)
    args.setdefault("n", "20")
    params = GeneratorParams.from_strings(args)
    n = params.n
    generate_sample(params, 0)  # warm-up (imports, first allocations)
    wall, cpu = time.perf_counter(), time.process_time()
    samples = [generate_sample(params, i) for i in range(n)]
    gen_wall, gen_cpu = time.perf_counter() - wall, time.process_time() - cpu
    with tempfile.TemporaryDirectory() as tmp:
        wall, cpu = time.perf_counter(), time.process_time()
        write_dataset(tmp, samples)
        wr_wall, wr_cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(
        f"images: {n} ({params.width}x{params.height}, seed {params.seed}, "
        f"supersample {params.supersample})"
    )
    print(f"generate  s/image: wall {gen_wall / n:.3f}  cpu {gen_cpu / n:.3f}")
    print(f"write     s/image: wall {wr_wall / n:.3f}  cpu {wr_cpu / n:.3f}")
    total = (gen_cpu + wr_cpu) / n
    print(f"total     s/image: wall {(gen_wall + wr_wall) / n:.3f}  cpu {total:.3f}  (budget 0.25)")


if __name__ == "__main__":
    main(sys.argv[1:])
