"""``python -m furniseg.compare [experiment=NAME] [parent=RUN_ID] [out=DIR] [tracking_uri=URI]
[overlays=4]``

Compares the children of the sweep ``parent`` (default: the latest sweep, in experiment
NAME when given, else in any experiment); without a sweep, the latest top-level finished
runs of NAME (or of the experiment used last). Prints the tables and says where it wrote
them. The tracking URI is ``tracking_uri=``, else ``MLFLOW_TRACKING_URI``, else
``sqlite:///<cwd>/runs/mlflow.db``. Nothing to compare: one line on stderr, exit code 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

from furniseg.app.cli import fail, guarded, parse_kv
from furniseg.core.errors import InputError

KEYS = {"experiment": None, "parent": None, "out": None, "tracking_uri": None, "overlays": "4"}


def main(argv: list[str] | None = None) -> None:
    args = parse_kv(sys.argv[1:] if argv is None else argv, KEYS, "furniseg.compare")
    from furniseg.app.tracking import tracking_uri

    uri = tracking_uri(args["tracking_uri"]) if args["tracking_uri"] else None
    if uri is None and not _has_store():
        fail(
            f"no runs: no MLflow store at {Path.cwd() / 'runs' / 'mlflow.db'} "
            "(pass tracking_uri=URI or set MLFLOW_TRACKING_URI)"
        )
    try:
        n = int(args["overlays"])
    except ValueError:
        fail(f"overlays: expected an int, got {args['overlays']!r}")
    from furniseg.app.compare import compare

    rep = guarded(compare, args["experiment"], args["parent"], args["out"], uri, n)
    print(rep.markdown)
    print(
        f"wrote {rep.out}"
        + (
            f" (logged to run {rep.selection.parent_id} as compare/)"
            if rep.selection.parent_id
            else ""
        )
    )


def _has_store() -> bool:
    """Reading must not create an empty default store in a folder that has none."""
    import os

    return (
        bool(os.environ.get("MLFLOW_TRACKING_URI")) or (Path.cwd() / "runs" / "mlflow.db").exists()
    )


if __name__ == "__main__":
    try:
        main()
    except InputError as exc:  # pragma: no cover - guarded maps these already
        fail(str(exc))
