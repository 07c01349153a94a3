#!/usr/bin/env bash
# Every method on mrta-bench at the suites' default seeds and time limits, against
# instances/bench/bks.csv: per suite a results table, its summary and pairs, the printed
# summary, the performance profile (figure and rho table) and the primal-gap figure.
#
#   bash reports/bench/make.sh                 # small, medium and large: about 75 minutes on 2 cores
#   bash reports/bench/make.sh small           # one suite (small about 10, medium 37, large 25 min)
#
# Each suite's compare runs on every core (its default); rerunning runs only what is missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
R=reports/bench
METHODS=exact,milp,hga,ga,pyvrp,ortools
mkdir -p $R
for suite in "${@:-small medium large}"; do
  for s in $suite; do
    start=$(date +%s)
    mrta compare --suite "$s" --methods $METHODS --quiet --out $R/$s.csv > $R/$s.txt
    mrta plot profile $R/$s.csv --reference instances/bench/bks.csv \
      --out $R/$s-profile.png > $R/$s-profile.txt
    mrta plot integral $R/$s.csv --reference instances/bench/bks.csv --out $R/$s-integral.png
    echo "$s: $(( $(date +%s) - start )) s" | tee -a $R/timing.txt
  done
done
