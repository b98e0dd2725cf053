# @package _global_
# Table 1-3, row "our (3D)": rjMCMC with depth.
defaults:
  - override /optimizer: rjmcmc
  - override /depth: "on"
