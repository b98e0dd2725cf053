# Train on all of `data` and save the fitted pipeline as a model (no test split).
name: full
out: null     # folder to write the model to; default runs/models/<run id>
