#!/usr/bin/env bash
# Regenerate the shipped comparison results in docs/results/ (docs/results/README.md).
#
#   bash scripts/regen_results.sh [paper-matrix] [paper-4ctl] [followable-4ctl] [paper-commonroad-mb]
#                                 [paper-baselines] [followable-baselines]          (default: all)
#
# Each set is one `hilbench compare` run into a scratch directory; the files docs/results keeps
# (tables, CSV, JSON where shipped, PNG figures) are copied over, the per-run directories and
# the HTML report are not (rerun the command to get them). Uses every core (`--workers`).
set -euo pipefail
cd "$(dirname "$0")/.."
HB=".venv/bin/hilbench"
WORKERS="${WORKERS:-$(nproc)}"
SCRATCH="$(mktemp -d /tmp/hilbench-results.XXXXXX)"
trap 'rm -rf "$SCRATCH"' EXIT
ALL4="mpc,ampc,um-ampc,delay-predictor"
# the baselines beside MPC (the % baseline); AMPC, UM-AMPC and the delay predictor are the
# *-4ctl sets: the same scenario and seeds, so their MPC rows are identical
BASE4="mpc,stanley,pure-pursuit,lqr-preview"

run_set() {
    local name="$1"
    shift
    local out="$SCRATCH/$name"
    local t0=$SECONDS
    echo "== $name: $HB compare $* --out $out --workers $WORKERS --no-svg"
    "$HB" compare "$@" --out "$out" --workers "$WORKERS" --no-svg
    echo "   $((SECONDS - t0)) s, load average: $(cut -d' ' -f1-3 /proc/loadavg)"
    mkdir -p "docs/results/$name"
    case "$name" in
        paper-matrix)
            cp "$out/results.md" "$out/results.csv" "$out/results.json" "docs/results/$name/"
            mkdir -p "docs/results/$name/figures"
            cp "$out"/figures/*.png "docs/results/$name/figures/"
            ;;
        paper-4ctl | paper-commonroad-mb)
            cp "$out/results.md" "$out/results.csv" "$out/figures/percent_vs_baseline.png" \
                "docs/results/$name/"
            ;;
        followable-4ctl)
            cp "$out/results.md" "$out/results.csv" "$out/figures/percent_vs_baseline.png" \
                "$out/figures/fig13_16_traces.png" "docs/results/$name/"
            ;;
        paper-baselines | followable-baselines)
            cp "$out/results.md" "$out/results.csv" "$out/figures/percent_vs_baseline.png" \
                "docs/results/$name/"
            ;;
    esac
}

sets=("$@")
[ ${#sets[@]} -gt 0 ] || sets=(paper-matrix paper-4ctl followable-4ctl paper-commonroad-mb paper-baselines followable-baselines)
for s in "${sets[@]}"; do
    case "$s" in
        paper-matrix) run_set paper-matrix scenarios/paper-dlc-120.yaml ;;
        paper-4ctl) run_set paper-4ctl scenarios/paper-dlc-120.yaml --controllers "$ALL4" --peaks 3 ;;
        followable-4ctl)
            run_set followable-4ctl scenarios/followable-dlc-80.yaml --controllers "$ALL4" --peaks 3
            ;;
        paper-commonroad-mb)
            run_set paper-commonroad-mb scenarios/paper-dlc-120-commonroad-mb.yaml \
                --controllers mpc,um-ampc --peaks 3
            ;;
        paper-baselines)
            run_set paper-baselines scenarios/paper-dlc-120.yaml --controllers "$BASE4" --peaks 3
            ;;
        followable-baselines)
            run_set followable-baselines scenarios/followable-dlc-80.yaml --controllers "$BASE4" --peaks 3
            ;;
        *)
            echo "unknown set: $s (expected paper-matrix, paper-4ctl, followable-4ctl," \
                "paper-commonroad-mb, paper-baselines or followable-baselines)" >&2
            exit 2
            ;;
    esac
done
