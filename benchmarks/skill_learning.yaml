# TrainConfig fields for every run of benchmarks/skill_learning.py (--config).
# typed_targets: at small budgets the paper's untyped prior gives no success at all.
typed_targets: true
