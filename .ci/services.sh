#!/usr/bin/env bash
# CI helpers for the sweep tests (tests/test_sweeps.py, tests/test_server.py).
# Source-free: `bash .ci/services.sh extras` installs the optional launcher extras into the
# active venv. Nothing here starts a long-lived service: the tracking-server test starts
# its own `mlflow server` on a free 127.0.0.1 port and always stops it.
set -euo pipefail
cd "$(dirname "$0")/.."

extras() {
  # [slurm]: hydra-submitit-launcher (also in [test]).
  pip install -q -e '.[slurm]' || echo "services.sh: [slurm] extra not installed" >&2
  # [ray]: hydra-ray-launcher pins cloudpickle<3 while joblib>=1.6 needs cloudpickle>=3;
  # the launcher itself works with cloudpickle 3 (it pickles through ray), so it is
  # installed without its pins and ray separately. On failure the ray test skips.
  if timeout 600 pip install -q 'ray[default]>=2.9,<3' \
     && timeout 300 pip install -q --no-deps 'hydra-ray-launcher>=1.2'; then
    pip install -q 'boto3' 'aiohttp<4' || true
  else
    echo "services.sh: [ray] extra not installed; tests/test_sweeps.py::test_ray_launcher_two_jobs skips" >&2
  fi
}

case "${1:-extras}" in
  extras) extras ;;
  *) echo "usage: bash .ci/services.sh [extras]" >&2; exit 2 ;;
esac
