# The front found from the image itself (docs/front.md): with depth, the nearest large
# vertical plane facing the camera and the extent of the furniture on it; several fronts
# when the plane holds several separate pieces. The dataset's front_quad is not read.
name: auto
long_side: 500          # the rectified front is resized so that its longer side has this many px
step: 3                 # depth readings used: every step-th pixel along rows and columns
band_m: 0.02            # a reading within this distance of a plane belongs to it (metres) ...
noise_k: 1.5            # ... plus this many times the sensor's noise at its depth (2.85 mm z^2)
max_planes: 5           # planes peeled off by RANSAC, one after another
iterations: 200         # RANSAC hypotheses per plane
max_tilt_deg: 52.0      # a front's normal is within this angle of the optical axis (a side panel
                        # seen past a 35-degree turn is at 55 or more)
max_up: 0.7             # ... and has less than this along the image's vertical (not a floor)
min_share: 0.03         # a candidate covers at least this share of the image
min_fill: 0.5           # ... and fills at least this share of its own rectangle (not the wall)
min_side_m: 0.2         # ... and is at least this wide and high (metres)
second_share: 0.25      # another part of the same plane this share of the front's size is a front too
close_m: 0.1            # gaps, handles and seams narrower than this are closed (metres)
seed: 0                 # RANSAC's random draws
lines_with_depth: true  # with depth, the line quads' scorer (below) also picks among the image's lines
pretrained: true        # a model trained without front=auto uses the scorer shipped with furniseg
scorer_from: fold       # the line quads' scorer: learned on the training fronts (fold), or the one shipped
                        # with furniseg (shipped: 300 generated views, no fitting)
rgb:                    # line quads ranked by a scorer learned on the training fronts (docs/front.md)
  work_side: 320        # lines are found on the image scaled to this longer side (px)
  lines: 12             # the longest this many near-vertical and near-horizontal lines are kept
  min_len: 0.05         # a line segment is at least this share of the longer side
  min_score: 0.3        # below this predicted IoU with the front, the whole image is the front
  power: 6.0            # the scorer learns IoU to this power: near-right quads stand out
  negatives: 400        # candidates below IoU 0.5 learned from, per training image
  mirror: true          # ... and per its mirror image (twice the training views)
  screen: 40            # the scorer's first this many trees screen the candidates ...
  keep: 300             # ... and its whole forest scores the best this many
  seed: 0
