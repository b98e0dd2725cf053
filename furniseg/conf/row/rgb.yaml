# @package _global_
# Table 1-3, row "our (2D)": rjMCMC without depth.
defaults:
  - override /optimizer: rjmcmc
  - override /depth: "off"
