# The release's move mixture: exchange 0.78, birth 0.20, death 0.02.
kernels:
  exchange: {weight: 0.78, p_relabel: 0.25}
  birth: {weight: 0.20}
  death: {weight: 0.02}
