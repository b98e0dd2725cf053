# No augmentation: the proposer's pool as is (ablation).
name: none
