"""Built-in plugins. Importing this package imports every module below it, and each module
registers its plugins with the registry of its kind (``furniseg.core.registry``)."""

import importlib
import pkgutil


def _import_all() -> None:
    for info in pkgutil.walk_packages(__path__, prefix=__name__ + "."):
        importlib.import_module(info.name)


_import_all()
