#!/bin/bash
# Slurm job array for the sweep {{ name }}: {{ runs }} runs in {{ shards }} shards,
# one array task per shard, written by `vibrobed sweep --slurm`.
#
# Submit it from the folder it was written for:    sbatch {{ script }}
# Every task runs its shard into the one shared folder {{ out }}; each run is
# recorded into {{ out }}/results.csv under a file lock, in plan order, so the
# file is the one a single process writes. The folder must be on a file system
# all nodes share with working locks (flock: local, NFSv4, Lustre, GPFS).
#
# A task cut short by its time limit gets SIGTERM 120 s before: its runs save a
# checkpoint within about a second and stop, and the task exits with code 75
# (EX_TEMPFAIL), which Slurm shows as FAILED 75:0; its log says "interrupted".
# Submit the script again to go on; only what is missing runs, nothing twice.
# To stop the array by hand: `scancel JOBID` (SIGTERM to each task, SIGKILL only
# KillWait later, 30 s by default: time enough to save), or, to signal without
# cancelling, `scancel --batch --signal=TERM JOBID` (a plain --signal=TERM reaches
# only job steps, and this script starts none: the sweep is the batch step).
# One shard needs about {{ hours_per_shard }} h at 1.5e7 atom-steps/s per core (the rate
# measured on the paper's beds; check yours with one run); --time below is twice
# that and 10 minutes more, for slower nodes: set your own if you know better.
#SBATCH --job-name=vibrobed-{{ name }}
#SBATCH --array=0-{{ shards - 1 }}
#SBATCH --cpus-per-task={{ cpus }}
#SBATCH --time={{ time }}
#SBATCH --signal=B:TERM@120
#SBATCH --output={{ out }}/slurm-%A_%a.log
set -euo pipefail
cd {{ workdir }}
exec {{ binary }} sweep {{ sweep }} --out {{ out }} \
    --shard "${SLURM_ARRAY_TASK_ID}/{{ shards }}" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --threads "${SLURM_CPUS_PER_TASK:-1}"
