#!/bin/bash
# Measures the batch targets of the pipeline (not run by CI; minutes on 2 cores): 4 copies of the
# fixture performance with different options through track -> animate -> texture
#   1. sequentially with `mvcap run` (one machine, one worker),
#   2. as Slurm job arrays on the one-node test cluster (slurm_test_cluster.sh), outputs compared
#      with 1 by the manifests' output digests (SHA-256 of every file),
#   3. re-submitting the finished batch (no work), changing one option of one take,
#   4. a fault run: one task scancel'ed and one SIGKILLed mid-run, status, resume, outputs vs 2,
#   5. a corrupted video in one take.
# Take t0 tracks with --hull-cut (its chained chunks share the hull box), every chunked animate
# loads its take's stored precompute (animate-precompute).
# Usage: measure_batch.sh BUILD_DIR WORK_DIR [FRAMES] [CHUNK]
set -u
build=$(cd "$1" && pwd); work=$2; frames=${3:-8}; chunk=${4:-4}
here=$(cd "$(dirname "$0")" && pwd); testdata=$(cd "$here/../../testdata" && pwd)
mvcap=$build/apps/mvcap
mkdir -p "$work"; work=$(cd "$work" && pwd)
export PATH=$PATH:/usr/sbin
log() { echo "[$(date +%T)] $*"; }

pipeline() {  # pipeline OUT_ROOT FILE [EXTRA_T2_ANIMATE_OPTIONS]
  cat > "$2" <<YAML
out: $1
take: $work/takes/perf
rig: $testdata/rig.yaml
template: $testdata/bodies/template.json
scan: $testdata/bodies/scan.ply
frames: $frames
stages: [track, animate, texture]
track: { chunk_frames: $chunk, overlap_frames: 2, options: { no-overlays: "" } }
animate: { chunk_frames: $chunk }
texture: { chunk_frames: $chunk, options: { atlas-size: 256, cameras: "cam00,cam01,cam02,cam03,cam04,cam05,cam06" } }
takes:
  - { name: t0, take: $work/takes/t0, track: { options: { hull-cut: "" } } }
  - { name: t1, take: $work/takes/t1, track: { options: { no-adapt-shape: "", failure-iou: 0.7 } } }
  - { name: t2, take: $work/takes/t2, track: { options: { no-adapt-shape: "", no-backward-pass: "" } }, animate: { options: { ${3:-} } } }
  - { name: t3, take: $work/takes/t3, track: { options: { no-adapt-shape: "" } }, animate: { options: { preserve-volume: "" } }, texture: { options: { atlas-size: 128 } } }
YAML
}

wait_queue() {
  while [[ -n "$(squeue -h 2>/dev/null)" ]]; do sleep 2; done
}

digests() {  # digests OUT_ROOT: one line per take and stage manifest
  for m in "$1"/t*/manifests/*.json; do
    echo "$(basename "$(dirname "$(dirname "$m")")") $(basename "$m" .json) $(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['outputs_digest'])" "$m")"
  done | grep -v chunk | sort
}

mkdir -p "$work/takes"
for t in t0 t1 t2 t3; do
  [[ -d $work/takes/$t ]] || cp -r "$testdata/performance" "$work/takes/$t"
done
uptime

log "1. sequential: mvcap run, one worker"
pipeline "$work/local" "$work/local.yaml"
start=$(date +%s.%N)
"$mvcap" run "$work/local.yaml" --jobs 1 > "$work/local.log" 2>&1 || { tail -3 "$work/local.log"; }
seq_s=$(echo "$(date +%s.%N) - $start" | bc)
log "sequential: $seq_s s for 4 takes"; tail -1 "$work/local.log"

log "2. Slurm: one-node cluster"
"$here/slurm_test_cluster.sh" stop "$work/cluster" >/dev/null 2>&1
eval "$("$here/slurm_test_cluster.sh" start "$work/cluster")" || { echo "no cluster"; exit 1; }
pipeline "$work/slurm" "$work/slurm.yaml"
start=$(date +%s.%N)
"$mvcap" batch submit "$work/slurm.yaml" --batch "$work/batch"
wait_queue
slurm_s=$(echo "$(date +%s.%N) - $start" | bc)
log "slurm: $slurm_s s for 4 takes"
"$mvcap" batch status --batch "$work/batch" | tail -1
if diff <(digests "$work/local") <(digests "$work/slurm") >/dev/null; then
  log "outputs: Slurm == mvcap run, bit-identical ($(digests "$work/slurm" | wc -l) stage manifests)"
else
  log "outputs: Slurm vs mvcap run, file by file:"; python3 "$here/compare_runs.py" "$work/local" "$work/slurm"
fi
echo "throughput: sequential $(echo "4 * 3600 / $seq_s" | bc -l | cut -c1-6) takes/h, slurm $(echo "4 * 3600 / $slurm_s" | bc -l | cut -c1-6) takes/h"

log "3. re-submit the finished batch"
start=$(date +%s.%N)
"$mvcap" batch submit "$work/slurm.yaml" --batch "$work/batch"
log "re-submit: $(echo "$(date +%s.%N) - $start" | bc) s"
start=$(date +%s.%N)
"$mvcap" run "$work/local.yaml" | tail -1
log "re-run (mvcap run): $(echo "$(date +%s.%N) - $start" | bc) s"
log "   change one option of take t2's animate"
pipeline "$work/slurm" "$work/slurm.yaml" 'max-markers: 40'
"$mvcap" batch submit "$work/slurm.yaml" --batch "$work/batch"
"$mvcap" batch status --batch "$work/batch" | grep -v " done " 
wait_queue
"$mvcap" batch status --batch "$work/batch" | tail -1
pipeline "$work/slurm" "$work/slurm.yaml"
"$mvcap" batch submit "$work/slurm.yaml" --batch "$work/batch" >/dev/null 2>&1; wait_queue

log "4. faults: scancel one task, SIGKILL another"
pipeline "$work/fault" "$work/fault.yaml"
"$mvcap" batch submit "$work/fault.yaml" --batch "$work/fbatch"
cancelled=""; killed=""
for _ in $(seq 300); do
  running=$(squeue -h -r -t RUNNING -o '%i %j' | sort)
  if [[ -z "$cancelled" ]]; then
    cancelled=$(echo "$running" | grep -m1 'mvcap.t1.track' | cut -d' ' -f1)
    [[ -n "$cancelled" ]] && { sleep 3; scancel "$cancelled"; log "scancel $cancelled (t1 track)"; }
  fi
  if [[ -z "$killed" ]]; then
    pid=$(pgrep -f "batch task --batch $work/fbatch --take t2 --stage track" | head -1)
    if [[ -n "$pid" ]]; then sleep 3; kill -9 "$pid"; killed=$pid; log "kill -9 $pid (t2 track task)"; fi
  fi
  [[ -n "$cancelled" && -n "$killed" ]] && break
  sleep 1
done
wait_queue
"$mvcap" batch status --batch "$work/fbatch" | grep -v " done "
log "resume"
"$mvcap" batch resume --batch "$work/fbatch"
wait_queue
"$mvcap" batch status --batch "$work/fbatch" | tail -1
if diff <(digests "$work/slurm") <(digests "$work/fault") >/dev/null; then
  log "outputs after faults + resume == undisturbed Slurm run, bit-identical"
else
  log "outputs after faults vs undisturbed, file by file:"; python3 "$here/compare_runs.py" "$work/slurm" "$work/fault"
fi

log "5. a corrupted video in one take"
rm -rf "$work/takes/bad"; cp -r "$work/takes/t0" "$work/takes/bad"; truncate -s 4096 "$work/takes/bad/cam03.avi"
sed -e "s|$work/takes/t1|$work/takes/bad|" "$work/fault.yaml" > "$work/bad.yaml"
"$mvcap" batch submit "$work/bad.yaml" --batch "$work/bbatch"
wait_queue
"$mvcap" batch status --batch "$work/bbatch" | grep -v " done "
"$here/slurm_test_cluster.sh" stop "$work/cluster"
uptime
