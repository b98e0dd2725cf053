"""Entry point of ``python -m furniseg.predict`` (exit codes: docs/reference.md)."""

import sys

from furniseg.predict.run import main

if __name__ == "__main__":
    sys.exit(main())
