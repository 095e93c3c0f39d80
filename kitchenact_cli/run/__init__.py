"""Running sessions: the per-session pipeline, the batch, the default inputs and the Dask cluster."""
