"""``python -m furniseg +energy=PRESET [overrides]`` — one experiment (or a sweep with -m)."""

from __future__ import annotations

import os
import sys
import warnings

import hydra
from omegaconf import DictConfig

from furniseg.app.cli import fail, guarded, interrupted
from furniseg.app.parallel import SWEEP_JOBS_ENV
from furniseg.app.signals import interrupt_in, terminated

# launcher YAMLs share their names with the launcher plugins' own schemas; the merge is intended
warnings.filterwarnings("ignore", message=r"(?s).*validated against ConfigStore schema")


def _precheck(argv: list[str]) -> None:
    """Compose and validate every job before Hydra launches anything, so that a bad
    config stops with exit code 2 and one line, and no run is started."""
    from furniseg.app.config import compose, expand_sweep, validate

    flags = [a for a in argv if a.startswith("-")]
    if any(f not in ("-m", "--multirun") for f in flags):
        return  # --help, --cfg, -cd ...: Hydra's own business
    overrides = [a for a in argv if not a.startswith("-")]
    # every job of a sweep, the config's own hydra.sweeper.params (+experiment=...) included
    jobs = expand_sweep(overrides, multirun=bool(flags))
    for job in jobs:
        validate(compose([o for o in job if not o.lstrip("+~").startswith("hydra")]))
    # the sweep's launching process shares the cores among the jobs (app/sweep.py)
    os.environ[SWEEP_JOBS_ENV] = str(len(jobs))


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def _task(cfg: DictConfig) -> float:
    from furniseg.app.config import require_energy
    from furniseg.app.experiment import run_experiment
    from furniseg.core.registry import to_plain

    plain = to_plain(cfg)
    guarded(require_energy, plain)
    result = guarded(run_experiment, plain)
    return float(result.get("segmentation/combined", 0.0)) if result else 0.0


def main() -> None:
    guarded(_precheck, sys.argv[1:])
    try:
        _task()
    except SystemExit as exc:
        raise exc
    except KeyboardInterrupt as exc:  # a sweep's launching process (a job's own is guarded)
        interrupted(exc)
    except Exception as exc:  # pragma: no cover - Hydra reports its own
        if interrupt_in(exc) or terminated(exc):
            interrupted(exc)
        fail(str(exc), 1)


if __name__ == "__main__":
    main()
