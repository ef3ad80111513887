#!/usr/bin/env bash
# Smoke test of deploy/slurm/render.sbatch on a real, throwaway, single-node Slurm
# cluster on this machine:
#
#   1. installs slurm-wlm and munge with apt-get if they are missing (needs root);
#   2. starts a private munged and slurmctld/slurmd (no systemd, no cgroups) with all
#      their state, sockets, logs and config in a fresh temp folder, on free ports;
#   3. submits render.sbatch as an array of $SMOKE_SHARDS tasks over a tiny render and
#      waits for it (bounded);
#   4. renders the same frame list in one process and compares every frame byte for
#      byte, and checks every frame was rendered exactly once (one file, named in exactly
#      one shard manifest, no strays);
#   5. deletes one frame, requeues its array task (scontrol requeue, as after a node
#      failure) and checks --resume re-renders just that frame;
#   6. stops everything it started (trap on exit), whatever happened.
#
# Usage (from anywhere; run as root):
#   deploy/slurm/smoke.sh
#   KINESCOPE=/path/to/kinescope deploy/slurm/smoke.sh
#
# Exit status:
#   0  PASS
#   1  FAIL: a frame differs, is missing or doubled, or an array task failed or timed out
#   2  Slurm could not be installed or started here, or would not run the job (not root,
#      no apt-get, a daemon died, the node never became idle, tasks never left PENDING):
#      a CI job may report "slurm unavailable" and go on
#   3  no kinescope binary (the build failed or $KINESCOPE is not runnable)
#
# Binary: $KINESCOPE if set, else ${CARGO_TARGET_DIR:-target}/release/kinescope if it
# exists, else `cargo build --release`.
#
# Everything is bounded in time (seconds, all overridable):
#   SMOKE_APT_TIMEOUT=900     apt-get update + install
#   SMOKE_BUILD_TIMEOUT=1800  cargo build --release
#   SMOKE_START_TIMEOUT=60    daemons up and the node idle
#   SMOKE_JOB_TIMEOUT=180     the array job (and again the requeued task)
# (every scheduler command is under `timeout` too; with Slurm installed and a binary at
# hand the worst case is about 10 minutes, a pass about 15 seconds).
# Other knobs:
#   SMOKE_SHARDS=4  SMOKE_FRAMES="1-3,5,8..=11"  SMOKE_SCENE=scenes/motion_blur.ron
#   SMOKE_RENDER_ARGS="--width 64 --height 36 --spp 4"
#   SMOKE_REQUEUE=1 (0 skips step 5)   SMOKE_KEEP=0 (1 keeps the temp folder on a pass;
#   it is always kept on a failure, for its logs)
#   TMPDIR: where the temp folder goes [/tmp]; it must allow executing files (slurmd
#   runs the batch script from there)

set -uo pipefail

start_time=$SECONDS
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
SBATCH_SCRIPT="$ROOT/deploy/slurm/render.sbatch"

SHARDS="${SMOKE_SHARDS:-4}"
FRAMES="${SMOKE_FRAMES:-1-3,5,8..=11}"
SCENE="${SMOKE_SCENE:-$ROOT/scenes/motion_blur.ron}"
RENDER_ARGS="${SMOKE_RENDER_ARGS:---width 64 --height 36 --spp 4}"
APT_TIMEOUT="${SMOKE_APT_TIMEOUT:-900}"
BUILD_TIMEOUT="${SMOKE_BUILD_TIMEOUT:-1800}"
START_TIMEOUT="${SMOKE_START_TIMEOUT:-60}"
JOB_TIMEOUT="${SMOKE_JOB_TIMEOUT:-180}"
REQUEUE="${SMOKE_REQUEUE:-1}"
KEEP="${SMOKE_KEEP:-0}"

# A scheduler's variables from an outer job (CI running on Slurm or Kubernetes) would
# leak into the reference render and, through sbatch's --export=ALL, into the tasks.
unset SLURM_ARRAY_TASK_ID SLURM_ARRAY_TASK_COUNT SLURM_ARRAY_TASK_MIN SLURM_ARRAY_TASK_MAX \
    SLURM_ARRAY_JOB_ID SLURM_JOB_ID JOB_COMPLETION_INDEX KINESCOPE_SHARDS SLURM_CONF

log() { printf 'smoke: %s\n' "$*"; }
elapsed() { echo "$((SECONDS - start_time))s"; }

WORK=""
PIDS=()          # daemons we started, in start order
NAMES=()         # and their names
SLURM_UP=0
RESULT=""        # the summary line, printed by cleanup

finish() { # finish CODE MESSAGE: the verdict; cleanup prints it and exits with CODE
    RESULT="$2"
    exit "$1"
}
slurm_unavailable() {
    log "$*"
    dump_logs
    finish 2 "SLURM UNAVAILABLE: $* (exit 2: no verdict on the frames)"
}
fail() {
    log "FAIL: $*"
    finish 1 "FAIL: $*"
}

dump_logs() {
    [[ -n "$WORK" && -d "$WORK/log" ]] || return 0
    local f
    for f in "$WORK"/log/*; do
        [[ -s "$f" ]] || continue
        echo "----- last lines of $f -----"
        tail -n 15 "$f"
    done
}

# shellcheck disable=SC2317 # run by the EXIT trap
cleanup() {
    local rc=$?
    trap - EXIT INT TERM HUP
    if ((SLURM_UP)); then
        # Cancel whatever is left, so no slurmstepd outlives its slurmd.
        timeout 10 scancel --user="$(id -un)" >/dev/null 2>&1
        local i
        for ((i = 0; i < 15; i++)); do
            [[ -z "$(timeout 5 squeue -h -o %i 2>/dev/null)" ]] && break
            sleep 1
        done
    fi
    # Stop our daemons in reverse order: TERM, then KILL after 10 s.
    local p n
    for ((n = ${#PIDS[@]} - 1; n >= 0; n--)); do
        p="${PIDS[n]}"
        kill -TERM "$p" 2>/dev/null || continue
        for ((i = 0; i < 50; i++)); do
            kill -0 "$p" 2>/dev/null || break
            sleep 0.2
        done
        kill -KILL "$p" 2>/dev/null
        wait "$p" 2>/dev/null
    done
    # Any process still carrying this run's marker (a slurmstepd or a task that
    # survived the cancel) is ours: stop it by its pid.
    if [[ -n "$WORK" ]]; then
        local d
        unset KINESCOPE_SMOKE_RUN # the scan's own tr/grep must not carry it
        for d in /proc/[0-9]*; do
            p="${d#/proc/}"
            [[ "$p" == "$$" ]] && continue
            if { tr '\0' '\n' <"$d/environ"; } 2>/dev/null | grep -qxF "KINESCOPE_SMOKE_RUN=$WORK"; then
                kill -KILL "$p" 2>/dev/null
            fi
        done
    fi
    if [[ -n "$WORK" && -d "$WORK" ]]; then
        if [[ $rc == 0 && $KEEP != 1 ]]; then
            rm -rf "$WORK"
        else
            log "kept $WORK (logs in $WORK/log, frames in $WORK/sharded and $WORK/single)"
        fi
    fi
    [[ -n "$RESULT" ]] || RESULT="ABORTED (exit $rc)"
    echo "================================================================"
    echo "smoke: $RESULT [$(elapsed)]"
    echo "================================================================"
    exit "$rc"
}
trap cleanup EXIT
trap 'RESULT="INTERRUPTED"; exit 130' INT
trap 'RESULT="TERMINATED"; exit 143' TERM
trap 'RESULT="HUNG UP"; exit 129' HUP

# ---------------------------------------------------------------- the binary
if [[ -n "${KINESCOPE:-}" ]]; then
    BIN="$KINESCOPE"
else
    BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/kinescope"
    if [[ ! -x "$BIN" ]]; then
        log "no $BIN: cargo build --release (at most ${BUILD_TIMEOUT}s)"
        if ! (cd "$ROOT" && timeout "$BUILD_TIMEOUT" cargo build --release --locked); then
            log "cargo build --release failed or timed out"
            finish 3 "SETUP ERROR: no kinescope binary (exit 3)"
        fi
    fi
fi
BIN="$(command -v "$BIN" 2>/dev/null || true)"
[[ -n "$BIN" ]] && BIN="$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")"
if [[ -z "$BIN" ]] || ! timeout 20 "$BIN" --version >/dev/null 2>&1; then
    finish 3 "SETUP ERROR: kinescope binary '${KINESCOPE:-target/release/kinescope}' does not run (exit 3)"
fi
[[ -f "$SCENE" ]] || finish 3 "SETUP ERROR: no scene $SCENE (exit 3)"
SCENE="$(cd "$(dirname "$SCENE")" && pwd)/$(basename "$SCENE")"
if ! [[ "$SHARDS" =~ ^[1-9][0-9]*$ ]]; then
    finish 3 "SETUP ERROR: SMOKE_SHARDS=$SHARDS is not a positive number (exit 3)"
fi
log "binary $BIN ($("$BIN" --version 2>/dev/null | head -n 1))"

# ---------------------------------------------------------------- slurm + munge
tools=(munged munge sbatch squeue sinfo scontrol scancel slurmctld slurmd)
missing() {
    local t
    for t in "${tools[@]}"; do
        command -v "$t" >/dev/null 2>&1 || return 0
    done
    return 1
}
[[ "$(id -u)" == 0 ]] || slurm_unavailable "not root: the throwaway cluster's slurmd must run as root"
if missing; then
    command -v apt-get >/dev/null 2>&1 || slurm_unavailable "slurm-wlm/munge are missing and there is no apt-get"
    log "installing slurm-wlm and munge (apt-get, at most ${APT_TIMEOUT}s)"
    export DEBIAN_FRONTEND=noninteractive
    if ! timeout "$APT_TIMEOUT" apt-get update -q >/dev/null ||
        ! timeout "$APT_TIMEOUT" apt-get install -y -q slurm-wlm munge >/dev/null; then
        slurm_unavailable "apt-get install slurm-wlm munge failed or timed out"
    fi
    missing && slurm_unavailable "slurm-wlm/munge installed but some of ${tools[*]} are still missing"
fi
log "$(slurmctld -V 2>/dev/null), $(munged --version 2>/dev/null | head -n 1) [$(elapsed)]"

WORK="$(mktemp -d "${TMPDIR:-/tmp}/kinescope-slurm.XXXXXX")" || finish 3 "SETUP ERROR: mktemp failed (exit 3)"
chmod 700 "$WORK"
mkdir -p "$WORK"/{munge,state,spool,run,log,task-logs,sharded,single}
# slurmd executes the batch script from its spool folder (in $WORK): a noexec /tmp
# would fail every task.
printf '#!/bin/sh\nexit 0\n' >"$WORK/run/exec-check"
chmod 700 "$WORK/run/exec-check"
"$WORK/run/exec-check" 2>/dev/null ||
    slurm_unavailable "cannot execute files in $WORK (noexec?): set TMPDIR to another folder"
# Every process of this run (daemons, steps, tasks) inherits this marker; cleanup finds
# stragglers by it.
export KINESCOPE_SMOKE_RUN="$WORK"

# A free TCP port on localhost, from $1 upwards.
free_port() {
    local p="$1"
    while ((p < $1 + 200)); do
        if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
            echo "$p"
            return 0
        fi
        p=$((p + 1))
    done
    return 1
}

# munged: a private daemon with its own key and socket (never the system's).
MUNGE_SOCKET="$WORK/munge/munge.socket"
head -c 1024 /dev/urandom >"$WORK/munge/munge.key"
chmod 400 "$WORK/munge/munge.key"
munged --foreground --force --socket="$MUNGE_SOCKET" --key-file="$WORK/munge/munge.key" \
    --pid-file="$WORK/run/munged.pid" --log-file="$WORK/log/munged.log" \
    --seed-file="$WORK/munge/munged.seed" </dev/null >"$WORK/log/munged.out" 2>&1 &
PIDS+=($!)
NAMES+=(munged)
ok=0
for ((i = 0; i < 50; i++)); do
    if [[ -S "$MUNGE_SOCKET" ]] && timeout 5 munge -n -S "$MUNGE_SOCKET" 2>/dev/null |
        timeout 5 unmunge -S "$MUNGE_SOCKET" >/dev/null 2>&1; then
        ok=1
        break
    fi
    kill -0 "${PIDS[0]}" 2>/dev/null || break
    sleep 0.2
done
((ok)) || slurm_unavailable "munged did not start"

NODE="$(hostname -s 2>/dev/null)"
[[ -n "$NODE" ]] || NODE=localhost
CPUS="$(nproc)"
# RealMemory: 1 GiB, or less if the machine has less (a larger value drains the node).
mem_mb=$(($(awk '/^MemTotal:/ {print $2}' /proc/meminfo 2>/dev/null || echo 2097152) / 1024))
REAL_MEMORY=$((mem_mb < 2048 ? mem_mb / 2 : 1024))
CTLD_PORT="$(free_port 16817)" || slurm_unavailable "no free port for slurmctld"
SLURMD_PORT="$(free_port $((CTLD_PORT + 1)))" || slurm_unavailable "no free port for slurmd"

export SLURM_CONF="$WORK/slurm.conf"
cat >"$SLURM_CONF" <<EOF
# Throwaway single-node cluster written by deploy/slurm/smoke.sh.
ClusterName=kinescope-smoke
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
# cred_expire: a requeued job waits this long before it may start again (default 120 s).
AuthInfo=socket=$MUNGE_SOCKET,cred_expire=5
CredType=cred/munge
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# No cgroups, no systemd: plain process tracking, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
# Look at the queue every second or two, not every 30-60 s (a requeued task starts soon).
SchedulerParameters=bf_interval=1,sched_interval=2
# Trust this file's node description over what slurmd detects (containers lie).
SlurmdParameters=config_overrides
ReturnToService=2
# Keep finished jobs visible to scontrol for a while (their exit codes).
MinJobAge=600
KillWait=5
InactiveLimit=0
MessageTimeout=10
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$NODE CPUs=$CPUS RealMemory=$REAL_MEMORY State=UNKNOWN
PartitionName=smoke Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF

log "starting slurmctld (port $CTLD_PORT) and slurmd (port $SLURMD_PORT) for node $NODE, $CPUS CPU(s)"
slurmctld -D -i -f "$SLURM_CONF" </dev/null >"$WORK/log/slurmctld.out" 2>&1 &
PIDS+=($!)
NAMES+=(slurmctld)
SLURM_UP=1
slurmd -D -N "$NODE" -f "$SLURM_CONF" </dev/null >"$WORK/log/slurmd.out" 2>&1 &
PIDS+=($!)
NAMES+=(slurmd)

# Wait for the node to be idle.
deadline=$((SECONDS + START_TIMEOUT))
state=""
resumed=0
while :; do
    for n in "${!PIDS[@]}"; do
        kill -0 "${PIDS[n]}" 2>/dev/null || slurm_unavailable "${NAMES[n]} exited during start-up"
    done
    state="$(timeout 5 sinfo -h -N -n "$NODE" -o %t 2>/dev/null | head -n 1)"
    [[ "$state" == idle ]] && break
    if [[ "$state" =~ ^(drain|drng|inval|down)$ ]] && ((!resumed)); then
        timeout 5 scontrol update nodename="$NODE" state=resume >/dev/null 2>&1
        resumed=1
    fi
    if ((SECONDS >= deadline)); then
        timeout 5 scontrol show node "$NODE" 2>&1 | grep -E 'State=|Reason=' | sed 's/^/smoke:   /'
        slurm_unavailable "node $NODE not idle after ${START_TIMEOUT}s (state '${state:-none}')"
    fi
    sleep 1
done
log "node $NODE idle [$(elapsed)]"

# ---------------------------------------------------------------- the job
# Waits for job (or task) $1 to leave the queue, at most $2 seconds. Returns 0 when it
# did, 1 if it timed out with a task running, 2 if it timed out with nothing started.
wait_job() {
    local id="$1" limit=$((SECONDS + $2)) q
    while :; do
        q="$(timeout 10 squeue -h -r -j "$id" -o '%i %T %r' 2>/dev/null)"
        if [[ $? == 0 && -z "$q" ]]; then
            return 0
        fi
        if ((SECONDS >= limit)); then
            echo "$q" | sed 's/^/smoke:   still queued: /'
            grep -qE 'RUNNING|COMPLETING' <<<"$q" && return 1
            return 2
        fi
        sleep 1
    done
}

# "TASK STATE EXITCODE" per array task of job $1, from scontrol (no accounting here).
task_states() {
    timeout 10 scontrol -o show job "$1" 2>/dev/null | while read -r line; do
        local t s e
        t="$(grep -o 'ArrayTaskId=[^ ]*' <<<"$line" | cut -d= -f2)"
        s="$(grep -o 'JobState=[^ ]*' <<<"$line" | cut -d= -f2)"
        e="$(grep -o ' ExitCode=[^ ]*' <<<"$line" | cut -d= -f2)"
        echo "${t:-?} ${s:-?} ${e:-?}"
    done | sort -n
}

SHARDED="$WORK/sharded"
SINGLE="$WORK/single"
submit_out="$(
    cd "$WORK" &&
        KINESCOPE="$BIN" SCENE="$SCENE" OUT="$SHARDED" FRAMES="$FRAMES" RENDER_ARGS="$RENDER_ARGS" \
            timeout 30 sbatch --parsable --array="0-$((SHARDS - 1))" --cpus-per-task=1 \
            --mem=64M --time=00:10:00 --output="$WORK/task-logs/task-%A_%a.out" \
            "$SBATCH_SCRIPT" 2>&1
)"
JOB="${submit_out%%;*}"
[[ "$JOB" =~ ^[0-9]+$ ]] || slurm_unavailable "sbatch failed: $submit_out"
log "submitted array job $JOB: $SHARDS shards of frames $FRAMES ($RENDER_ARGS)"

wait_job "$JOB" "$JOB_TIMEOUT"
case $? in
    1) fail "array job $JOB still running after ${JOB_TIMEOUT}s" ;;
    2) slurm_unavailable "array job $JOB never started in ${JOB_TIMEOUT}s" ;;
esac
states="$(task_states "$JOB")"
echo "$states" | sed 's/^/smoke:   task /'
[[ "$(grep -c . <<<"$states")" == "$SHARDS" ]] || fail "expected $SHARDS array tasks, scontrol shows: $states"
if grep -qv ' COMPLETED 0:0$' <<<"$states"; then
    for f in "$WORK"/task-logs/*; do
        echo "----- $f -----"
        tail -n 20 "$f"
    done
    fail "an array task did not complete with exit code 0"
fi
log "array job $JOB done [$(elapsed)]"

# ---------------------------------------------------------------- the reference
# shellcheck disable=SC2086 # RENDER_ARGS is meant to be split into flags
if ! timeout 120 "$BIN" render "$SCENE" --out "$SINGLE" --frames "$FRAMES" --threads "$CPUS" \
    $RENDER_ARGS >"$WORK/log/single.out" 2>&1; then
    tail -n 20 "$WORK/log/single.out"
    fail "the single-process reference render failed"
fi

# ---------------------------------------------------------------- the comparison
# Compares $SHARDED with $SINGLE; echoes problems, returns their count (capped).
compare() {
    local problems=0 f name count
    local expected actual
    expected="$(cd "$SINGLE" && ls frame_*.png 2>/dev/null | sort)"
    actual="$(cd "$SHARDED" && ls frame_*.png 2>/dev/null | sort)"
    if [[ -z "$expected" ]]; then
        echo "the reference render wrote no frames"
        return 1
    fi
    for name in $expected; do
        if [[ ! -f "$SHARDED/$name" ]]; then
            echo "missing: $name"
            problems=$((problems + 1))
        elif ! cmp -s "$SINGLE/$name" "$SHARDED/$name"; then
            echo "differs: $name"
            problems=$((problems + 1))
        fi
        # Exactly one shard manifest names the frame.
        count="$(cat "$SHARDED"/manifest.shard-*-of-"$SHARDS".json 2>/dev/null |
            grep -cE "\"file\": *\"$name\"")"
        if [[ "$count" != 1 ]]; then
            echo "$name is in $count shard manifest(s), not 1"
            problems=$((problems + 1))
        fi
    done
    for name in $actual; do
        if [[ ! -f "$SINGLE/$name" ]]; then
            echo "stray: $name (not in the frame list)"
            problems=$((problems + 1))
        fi
    done
    local manifests
    manifests="$(cd "$SHARDED" && ls manifest*.json 2>/dev/null | wc -l)"
    for ((f = 0; f < SHARDS; f++)); do
        if [[ ! -f "$SHARDED/manifest.shard-$f-of-$SHARDS.json" ]]; then
            echo "no manifest.shard-$f-of-$SHARDS.json"
            problems=$((problems + 1))
        fi
    done
    if [[ "$manifests" != "$SHARDS" ]]; then
        echo "$manifests manifest(s) in the output folder, expected $SHARDS"
        problems=$((problems + 1))
    fi
    return $((problems > 100 ? 100 : problems))
}

report="$(compare)"
problems=$?
n_frames="$(cd "$SINGLE" && ls frame_*.png 2>/dev/null | wc -l)"
if ((problems)); then
    echo "$report" | sed 's/^/smoke:   /'
    fail "$problems problem(s) comparing $SHARDS shards with one process over $n_frames frame(s)"
fi
log "$n_frames frames from $SHARDS shards are byte-identical to one process, each rendered once [$(elapsed)]"

# ---------------------------------------------------------------- requeue + resume
requeue_note=""
if [[ "$REQUEUE" == 1 && "$SHARDS" -ge 2 ]]; then
    task=1
    victim="$(grep -oE '"file": *"frame_[0-9]+\.png"' "$SHARDED/manifest.shard-$task-of-$SHARDS.json" |
        head -n 1 | grep -oE 'frame_[0-9]+\.png')"
    [[ -n "$victim" ]] || fail "shard $task's manifest names no frame"
    # The shard's other frames must be left alone: remember their inodes (a rewrite is
    # an atomic rename, a new inode).
    keep="$(grep -oE '"file": *"frame_[0-9]+\.png"' "$SHARDED/manifest.shard-$task-of-$SHARDS.json" |
        grep -oE 'frame_[0-9]+\.png' | grep -vx "$victim")"
    declare -A inode=()
    for name in $keep; do inode[$name]="$(stat -c %i "$SHARDED/$name")"; done
    rm -f "$SHARDED/$victim"
    timeout 10 scontrol requeue "${JOB}_$task" >/dev/null 2>&1 ||
        slurm_unavailable "scontrol requeue ${JOB}_$task failed"
    log "deleted $victim and requeued task ${JOB}_$task"
    wait_job "${JOB}_$task" "$JOB_TIMEOUT"
    case $? in
        1) fail "requeued task ${JOB}_$task still running after ${JOB_TIMEOUT}s" ;;
        2) slurm_unavailable "requeued task ${JOB}_$task never started in ${JOB_TIMEOUT}s" ;;
    esac
    line="$(timeout 10 scontrol -o show job "${JOB}_$task" 2>/dev/null)"
    if ! grep -q 'JobState=COMPLETED' <<<"$line" || ! grep -q ' ExitCode=0:0' <<<"$line"; then
        fail "requeued task ${JOB}_$task: $(grep -oE '(JobState|ExitCode|Restarts)=[^ ]*' <<<"$line" | tr '\n' ' ')"
    fi
    restarts="$(grep -oE 'Restarts=[0-9]+' <<<"$line" | cut -d= -f2)"
    [[ "${restarts:-0}" -ge 1 ]] || fail "task ${JOB}_$task shows Restarts=${restarts:-?} after the requeue"
    report="$(compare)"
    problems=$?
    if ((problems)); then
        echo "$report" | sed 's/^/smoke:   /'
        fail "$problems problem(s) after the requeued task resumed"
    fi
    for name in $keep; do
        [[ "$(stat -c %i "$SHARDED/$name")" == "${inode[$name]}" ]] ||
            fail "the requeued task re-rendered $name, which was done (--resume should skip it)"
    done
    requeue_note=", requeued task re-rendered only the deleted frame"
    log "requeued task ${JOB}_$task (Restarts=$restarts) re-rendered $victim only [$(elapsed)]"
fi

finish 0 "PASS: $n_frames frames, $SHARDS Slurm array tasks, byte-identical to one process, each once$requeue_note"
