# @package _global_
# Table 1-3, row "[26]": the baseline optimizer of Pohlen et al. 2016, RGB only.
defaults:
  - override /optimizer: pohlen
  - override /depth: "off"
