#!/bin/bash
# Kinescope on Slurm: one array task per shard of the frame list.
#
#   sbatch deploy/slurm/render.sbatch                       # 4 shards of the defaults below
#   SCENE=scenes/showcase.ron FRAMES=0-3 OUT=/shared/frames/showcase \
#       sbatch deploy/slurm/render.sbatch
#   sbatch --array=0-15 deploy/slurm/render.sbatch          # 16 shards instead of 4
#
# Which shard a task renders comes from Slurm itself: kinescope reads
# SLURM_ARRAY_TASK_ID with SLURM_ARRAY_TASK_COUNT (or _MIN/_MAX), so the script passes
# no --shard flag and the array size below *is* the shard count. Task i of an array of
# N renders frames i, i+N, i+2N, ... of the list (--shard-mode interleave, the default),
# so every shard gets a similar mix of cheap and expensive frames.
#
# The array must be contiguous and start at 0 (0-(N-1), an optional %throttle is fine):
# a step (0-15:2) or a list with gaps would leave shards unrendered, and kinescope
# refuses such an array. The check below says so before any work is done.
#
# Every task writes into the same folder ($OUT), which must be on a file system all
# compute nodes share: its frames (frame_NNNN.png, written atomically) and its own
# manifest (manifest.shard-I-of-N.json, rewritten after every frame). With --resume a
# task skips the frames any manifest in the folder records as done with an unchanged
# file, so a task that is requeued (node failure, preemption: --requeue below) or
# resubmitted by hand finishes the work instead of starting over, and rerunning the
# whole array after a partial failure only renders what is missing.
#
# Environment (sbatch exports the submitting shell's environment by default):
#   KINESCOPE    the binary                      [kinescope on PATH]
#   SCENE        the scene (.ron). Scenes may reference files next to them (textures,
#                OBJ meshes): keep the scene's folder (scenes/) whole
#                                                [scenes/motion_blur.ron]
#   OUT          the shared output folder, or a pattern (shots/sc010_####.exr)
#                                                [$SLURM_SUBMIT_DIR/out/<scene name>]
#   FRAMES       the frame list: 1-10, 1,3,5-9, 0..100:5, A..B, A..=B, N
#                                                [0-11]
#   RENDER_ARGS  more render flags, split on spaces (e.g. "--width 640 --height 360
#                --spp 64", "--shard-mode chunk")  [none]
# Relative paths are relative to the directory sbatch was run in (the job starts there).

#SBATCH --job-name=kinescope
#SBATCH --array=0-3
#SBATCH --cpus-per-task=8
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=kinescope-%A_%a.out

set -euo pipefail

KINESCOPE="${KINESCOPE:-kinescope}"
SCENE="${SCENE:-scenes/motion_blur.ron}"
FRAMES="${FRAMES:-0-11}"
scene_name="$(basename "$SCENE" .ron)"
OUT="${OUT:-${SLURM_SUBMIT_DIR:-$PWD}/out/$scene_name}"
# Threads: the CPUs Slurm gave this task (--cpus-per-task), never every core of a
# shared node.
THREADS="${SLURM_CPUS_PER_TASK:-${SLURM_CPUS_ON_NODE:-1}}"

# The shard count is the array's size. Refuse anything but a contiguous 0-(N-1) array.
if [[ -z "${SLURM_ARRAY_TASK_ID:-}" || -z "${SLURM_ARRAY_TASK_COUNT:-}" ]]; then
    echo "render.sbatch: not an array task (submit with sbatch; #SBATCH --array=0-(N-1))" >&2
    exit 2
fi
SHARDS="$SLURM_ARRAY_TASK_COUNT"
if [[ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 || "${SLURM_ARRAY_TASK_MAX:-}" != "$((SHARDS - 1))" ]]; then
    echo "render.sbatch: the array must be 0-$((SHARDS - 1)) with no step or gaps," \
        "got ${SLURM_ARRAY_TASK_MIN:-?}-${SLURM_ARRAY_TASK_MAX:-?} with $SHARDS task(s)" >&2
    exit 2
fi

# OUT is a folder, or a pattern such as /shared/shots/sc010_####.exr (its folder).
case "$OUT" in
    *'#'*) mkdir -p "$(dirname "$OUT")" ;;
    *) mkdir -p "$OUT" ;;
esac
echo "kinescope: shard $SLURM_ARRAY_TASK_ID of $SHARDS (job ${SLURM_ARRAY_JOB_ID:-?}," \
    "restart ${SLURM_RESTART_COUNT:-0}) on $(hostname -s): $SCENE frames $FRAMES" \
    "-> $OUT, $THREADS thread(s)"

# No --shard: kinescope takes it from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT.
# shellcheck disable=SC2086 # RENDER_ARGS is meant to be split into flags
exec "$KINESCOPE" render "$SCENE" \
    --out "$OUT" \
    --frames "$FRAMES" \
    --threads "$THREADS" \
    --resume \
    ${RENDER_ARGS:-}
