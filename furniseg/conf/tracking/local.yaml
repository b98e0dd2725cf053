# MLflow store in the working directory: sqlite:///<cwd>/runs/mlflow.db, artifacts in runs/.
uri: null
experiment: furniseg
