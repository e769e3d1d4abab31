"""Scale-out: independent chunks of Monte Carlo work on a process pool or a Dask cluster."""
