"""``python -m furniseg.predict model=RUN_ID_OR_DIR input=PATH [depth=PATH] [out=DIR]
[front=x1,y1,...,x4,y4] [overwrite=false]``: segment your own images with a trained model.

PATH is one image, a folder of images (depth matched by stem), or a dataset in the dataset
layout (then the predictions are also evaluated). See ``docs/predict.md``.
"""

from furniseg.predict.run import KEYS, main, predict_batch

__all__ = ["KEYS", "main", "predict_batch"]
