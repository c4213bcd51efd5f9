#!/usr/bin/env bash
# The reproduction campaign's sweeps (docs: Reproducing the paper, "The campaign").
#
#   benchmarks/campaign.sh FAMILY [RUNS [SWEEP FLAGS...]]
#
# runs the sweep of FAMILY into RUNS/FAMILY (default RUNS: ~/skfric-runs/campaign); flags
# after RUNS go to skfric sweep (--workers 1, --only W2_P0.008 to run one case first, --status
# to print where each case stands, running nothing). Every
# case: preset iwashita2023-corrected (the default), the frictionless static relaxation,
# then the push until the bulk cycles are stationary or 8 bulk events are over.
#
# The cases run a pressure at a time (--order p_ext): every shape at P_ext/E = 0.002 first,
# where the cycles are shortest, so an interrupted family has the whole shape dependence
# at its lowest pressures.
#
# Running the same command again skips the finished cases and resumes the others from
# their checkpoints. The finished cases' case.json and summary.json are kept in the
# repository (benchmarks/results/campaign/FAMILY, by benchmarks/keep_campaign.py keep);
# the cases kept there that RUNS/FAMILY lacks are copied into it first, so on a new
# machine the sweep computes only the cases that are not kept.
#
# Families (dx = H/10 as h10-*, H/20 as h20-*):
#   *-W      Figs. 2(c), 3(d): L/H = 1, W/H in {1, 2, 4, 8}
#   *-L      Figs. 2(b), 3(c): W/H = 1, L/H in {2, 4, 8} (L/H = 1 is the W family's W/H = 1)
#   *-rod    the rod's side, 0.1 H and 0.2 H, for W/H = 2 and 4 at P_ext/E = 0.006
# each at P_ext/E in {0.002, 0.004, 0.006, 0.008, 0.012} (the rod family at 0.006 only).
set -euo pipefail
family=${1:?usage: benchmarks/campaign.sh FAMILY [RUNS]}
runs=${2:-$HOME/skfric-runs/campaign}
pressures="0.002 0.004 0.006 0.008 0.012"
case $family in
  h10-*) dx=0.1 ;;
  h20-*) dx=0.05 ;;
  *) echo "unknown family $family (h10-W, h10-L, h10-rod, h20-W, h20-L, h20-rod)" >&2; exit 2 ;;
esac
case ${family#*-} in
  W) grid=(--L 1 --W 1 2 4 8 --p-ext $pressures) ;;
  L) grid=(--W 1 --L 2 4 8 --p-ext $pressures) ;;
  rod) grid=(--W 2 4 --rod-side 0.1 0.2 --p-ext 0.006) ;;
  *) echo "unknown family $family" >&2; exit 2 ;;
esac
kept=$(dirname "$0")/results/campaign/$family
if [ -d "$kept/cases" ]; then
  mkdir -p "$runs/$family/cases"
  for case in "$kept"/cases/*/; do
    name=$(basename "$case")
    [ -e "$runs/$family/cases/$name" ] || cp -r "$case" "$runs/$family/cases/$name"
  done
fi
# The rod family's 0.1 H cases are the W family's W/H = 2 and 4 at 0.006 (0.1 H is the
# default rod, so the two share a key): a W family takes them where the rod family kept them.
if [ "${family#*-}" = W ]; then
  for w in 2 4; do
    rod_case=$(dirname "$0")/results/campaign/${family%-*}-rod/cases/W${w}_rod_side0.1
    mkdir -p "$runs/$family/cases"
    if [ -d "$rod_case" ] && [ ! -e "$runs/$family/cases/W${w}_P0.006" ]; then
      cp -r "$rod_case" "$runs/$family/cases/W${w}_P0.006"
    fi
  done
fi
exec skfric sweep "${grid[@]}" --order p_ext --dx $dx --relax static --until-stationary 8 --u-end 0.4 \
  --checkpoint-every-s 120 --out "$runs/$family" "${@:3}"
