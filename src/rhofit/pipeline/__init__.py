"""What the Snakemake scripts share: logging (:mod:`~rhofit.pipeline.scripting`) and the
provenance of results, with the source hashes that rerun jobs when code changes
(:mod:`~rhofit.pipeline.provenance`)."""
