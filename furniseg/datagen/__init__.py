"""``python -m furniseg.datagen out=DIR [n=160 seed=0 ...]``: write the synthetic set."""

from __future__ import annotations

import sys

from furniseg.app.signals import stop_on_sigterm, terminated
from furniseg.core.errors import FurnisegError
from furniseg.data.params import GeneratorParams

USAGE = (
    "usage: python -m furniseg.datagen out=DIR [n=160] [seed=0] ["
    + "] [".join(f"{k}=..." for k in GeneratorParams.keys() if k not in ("n", "seed"))
    + "]"
)


def parse_args(argv: list[str]) -> tuple[str, GeneratorParams]:
    args: dict[str, str] = {}
    for a in argv:
        key, sep, val = a.partition("=")
        if not sep or not key:
            raise FurnisegError(f"{a!r}: expected key=value; {USAGE}")
        if key in args:
            raise FurnisegError(f"{key}: given twice")
        args[key] = val
    out = args.pop("out", None)
    if not out:
        raise FurnisegError(f"out: required; {USAGE}")
    return out, GeneratorParams.from_strings(args)


def main(argv: list[str] | None = None) -> int:
    from furniseg.data.cache import generate_to

    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0
    try:
        out, params = parse_args(argv)
        with stop_on_sigterm():
            path = generate_to(out, params)
    except FurnisegError as exc:
        print(f"furniseg.datagen: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        stopped = "terminated" if terminated(exc) else "interrupted"
        print(f"furniseg.datagen: {stopped}, nothing written", file=sys.stderr)
        return 143 if terminated(exc) else 130
    print(f"wrote {params.n} images to {path}")
    return 0
