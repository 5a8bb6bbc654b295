"""What a user does with many runs: resolution studies (study), the coarsest
resolution that meets an error target (advise), ensembles on Dask (ensemble)
and throughput benchmarks (bench). Above fsi.validation."""
