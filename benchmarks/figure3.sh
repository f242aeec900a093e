#!/bin/bash
# The paper's Figure 3 grid in parts (benchmarks/skill_learning.py on benchmarks/figure3.yaml,
# 10,000 steps, 3 seeds): ATR and Uniform on place-onto and pull-with first, then all six
# samplers there, then ATR and Uniform on place-nextto and push-under. Each part resumes
# the runs in runs/figure3 (finished ones are skipped), so calling it again continues the
# grid; it writes docs/figure3.png and the "figure3" section of docs/benchmarks.md (the
# other two skills: docs/figure3_other_skills.png, "figure3-other-skills"), and each
# finished run's small files in benchmarks/results/figure3. Then benchmarks/figure5.py.
#     JOBS=2 PYTHON=.venv/bin/python bash benchmarks/figure3.sh
# It needs Ray (pip install -e '.[ray]'); on one core a place-onto run takes about 35
# minutes and a pull-with run 70-100, so the whole grid is about 40 core-hours.
set -e
cd "$(dirname "$0")/.."
python=${PYTHON:-python}
common=(--seeds 0 1 2 --iterations 10000 --eval-every 1000 --eval-episodes 50
        --jobs "${JOBS:-2}" --runs runs/figure3 --config benchmarks/figure3.yaml
        --keep benchmarks/results/figure3)
six=(--plot docs/figure3.png --section figure3
     --title "Figure 3: success against steps, six samplers")
"$python" benchmarks/skill_learning.py --skills place-onto pull-with "${common[@]}" "${six[@]}" \
    --samplers atr uniform
"$python" benchmarks/skill_learning.py --skills place-onto pull-with "${common[@]}" "${six[@]}" \
    --samplers atr uniform vds plr feasibility-only diversity-only
"$python" benchmarks/skill_learning.py --skills place-nextto push-under "${common[@]}" \
    --plot docs/figure3_other_skills.png --section figure3-other-skills \
    --title "Figure 3: success against steps, ATR and Uniform on place-nextto and push-under" \
    --samplers atr uniform
