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
# checkpoint and stop. Submit the script again to go on; only what is missing runs.
# Set --time to what one shard needs: about {{ hours_per_shard }} h at 1.5e7 atom-steps/s
# per core (the rate measured on the paper's beds; check yours with one run).
#SBATCH --job-name=vibrobed-{{ name }}
#SBATCH --array=0-{{ shards - 1 }}
#SBATCH --cpus-per-task={{ cpus }}
#SBATCH --time={{ time }}
#SBATCH --signal=B:TERM@120
#SBATCH --output={{ out }}/slurm-%A_%a.log
set -euo pipefail
cd {{ workdir }}
exec {{ binary }} sweep {{ sweep }} --out {{ out }} \
    --shard "${SLURM_ARRAY_TASK_ID}/{{ shards }}" --jobs "${SLURM_CPUS_PER_TASK:-1}"
