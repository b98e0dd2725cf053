# Multi-scale Canny (the release's settings): 5x5 blur sigma 1, high threshold min(200, Otsu),
# run at 0.75x and 1.3x and OR-ed; with depth on, also on the depth map.
name: canny
scales: [0.75, 1.3]
sigma: 1.0
high_max: 200.0
low_ratio: 0.5
border: 1          # px of the front's outline always marked as edge
threshold: otsu_gradient   # otsu_gray = the release (Otsu of grey levels; blind on low contrast)
ridge_sigma: 2.0           # px: scale of the gap-line (ridge) layer, furniseg/ops/images.py
ridge_k: 5.0               # ridge = |d2I| >= k x its median (0 = no ridge layer)
