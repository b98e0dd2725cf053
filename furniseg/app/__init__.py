"""The run machinery: experiments and their protocols, MLflow tracking, the model store,
sweeps, signals and worker processes, progress, versions, pictures, and the comparison of
runs. Built on the method (``furniseg.core``); the commands are thin faces over it."""
