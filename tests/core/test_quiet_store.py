"""A new MLflow store is set up without narration on the terminal."""

import os
import subprocess
import sys


def test_a_new_store_is_set_up_without_narration_on_the_terminal(tmp_path):
    """Opening a fresh sqlite store prints nothing (MLflow narrates its table creation and
    migrations at INFO); a user's own level for those loggers is left alone."""
    code = (
        "import logging\n"
        "from furniseg.app import tracking as T\n"
        "T.client(None).search_experiments()\n"
        "print(logging.getLogger('mlflow.store.db.utils').level)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert "Creating initial MLflow database tables" not in out.stderr + out.stdout
    assert out.stdout.split() == ["30"]  # WARNING
    assert (tmp_path / "runs" / "mlflow.db").is_file()
