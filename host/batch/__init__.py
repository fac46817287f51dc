"""Batch runs on Dask: a run is a scenario, a seed and a variant label
(runs.RunSpec), keyed by those inputs; the runs of the experiment and of
`rins sweep` go to a distributed cluster, an embedded LocalCluster by default
(cluster.py), with the navigation library checked on every worker
(fingerprint.py); execute.py submits them and reports each one done or
failed; store.py keeps a sweep's results in Parquet, one file per finished
run, so that a sweep stopped half way resumes where it stood."""
