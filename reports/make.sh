#!/usr/bin/env bash
# Regenerate every file in reports/ (11-17 minutes on 2 cores, reports/README.md):  bash reports/make.sh
set -euo pipefail
cd "$(dirname "$0")/.."
R=reports

# 1. The paper's 30-run table, for the paper's GA and the hybrid GA, and the proven optimum
#    drawn, animated (one frame per time step) and listed step by step
mkdir -p $R/paper
mrta solve instances/paper/li2017-open.toml --method exact --out $R/paper/exact.json \
  > $R/paper/exact.txt
# the proven optimum as a reference table (columns instance, optimum) for the convergence plots
python -c 'import json, sys; d = json.load(open(sys.argv[1])); assert d["status"] == "optimal"
print("instance,optimum,proven_by"); print(d["instance"], d["objective"], d["method"], sep=",")' \
  $R/paper/exact.json > $R/paper/optimum.csv
for m in ga hga; do
  mrta runs instances/paper/li2017-open.toml --method $m --runs 30 --quiet \
    --out $R/paper/$m-runs.csv > $R/paper/$m-runs.txt
  mrta plot convergence $R/paper/$m-runs.csv --reference $R/paper/optimum.csv \
    --out $R/paper/$m-convergence.png
done
mrta draw instances/paper/li2017-open.toml $R/paper/exact.json --out $R/paper/exact.png
mrta animate instances/paper/li2017-open.toml $R/paper/exact.json --out $R/paper/exact.gif
mrta steps instances/paper/li2017-open.toml $R/paper/exact.json --out $R/paper/exact-steps.csv
python $R/paper_table.py $R/paper > $R/paper/table.md

# 1b. The paper's published routes V1-V3 with its claims (340, 3 robots, 80 moves, no collision),
#     checked under SPEC's rules and under the paper's; the same routes on mrta's planner's paths;
#     then the sensitivity study of the lost gray cells (about 6 minutes; docs/paper.md)
python $R/paper/paper_routes.py instances/paper/li2017-paper-routes.json \
  $R/paper/paper-routes-planned.json
check() {  # mrta check, where exit 1 (claims that do not hold) is the expected answer
  echo "\$ mrta check $1 $2"
  mrta check "$1" "$2" 2>&1 && rc=0 || rc=$?
  [ "$rc" -le 1 ] && echo
}
{
  check instances/paper/li2017-open.toml instances/paper/li2017-paper-routes.json
  check instances/paper/li2017-open-paper-rules.toml instances/paper/li2017-paper-routes.json
  check instances/paper/li2017-open.toml $R/paper/paper-routes-planned.json
} > $R/paper/paper-routes-check.txt
python $R/sensitivity.py $R/paper

# 2. The small instances: MILP and exact (proofs) against ga and hga, with gaps (checked
#    against the exhaustive optima in instances/optima.csv) and method pairs; the corridor's
#    optimum, whose robots collide, drawn and animated
rm -rf $R/small && mkdir -p $R/small
mrta compare instances/small/*.toml --methods milp,exact,ga,hga --seeds 1-10 --quiet \
  --reference instances/optima.csv --out $R/small/results.csv > $R/small/summary.txt
mrta plot gaps $R/small/results.csv --reference instances/optima.csv --out $R/small/gaps.png
corridor=$(ls $R/small/results.solutions/corridor-3x3.exact.*.json)
mrta draw instances/small/corridor-3x3.toml "$corridor" --out $R/small/corridor-3x3.png
mrta animate instances/small/corridor-3x3.toml "$corridor" --fps 2 --out $R/small/corridor-3x3.gif

# 3. Scaling: generated instances of growing size, exact and milp against the GAs
rm -rf $R/scaling && mkdir -p $R/scaling/instances
for spec in "6 4" "8 6" "10 8" "12 10" "14 12" "16 14"; do
  set -- $spec
  mrta generate --size ${1}x${1} --blocked-ratio 0.1 --tasks $2 --robots $2 \
    --battery $((3 * $1)) --seed 1 --name grid${1}-t$2 --out $R/scaling/instances/grid${1}-t$2.toml
done
mrta compare $R/scaling/instances/*.toml --methods milp,exact,ga,hga --seeds 1-5 \
  --time-limit 30 --quiet --out $R/scaling/results.csv > $R/scaling/summary.txt
mrta plot scaling $R/scaling/results.csv --out $R/scaling/scaling.png
mrta plot gaps $R/scaling/results.csv --out $R/scaling/gaps.png
