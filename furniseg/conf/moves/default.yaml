# The release's move mixture (exchange 0.78, birth 0.20, death 0.02); exchange also relabels
# (joint label inference) and swaps to overlapping neighbours (data-driven, exact MHG ratio).
kernels:
  exchange: {weight: 0.78, p_relabel: 0.25, p_local: 0.5, local_iou: 0.3}
  birth: {weight: 0.20}
  death: {weight: 0.02}
