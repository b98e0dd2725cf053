# The built-in synthetic RGB-D set (generated on first use, cached under runs/datasets/).
name: synthetic
n: 160
seed: 0
cache_dir: null     # default <cwd>/runs/datasets
width: 640
height: 480
focal: 525.0        # pinhole focal length, px
distance_min: 0.8   # camera to front, metres
distance_max: 3.5
p_jpeg: 0.3         # share of images with JPEG artefacts
noise: 1.0          # RGB noise/blur scale (0 = clean)
p_objects: 0.5      # chance of objects inside an open compartment
depth_noise: true   # Kinect noise, quantisation, missing readings
supersample: 1      # rays per pixel side (3: 9 rays averaged, a sub-pixel gap shows faintly)
styles: real        # construction mix (furniseg/data/styles.py, docs/dataset.md): real (panels, frames, glass,
                    # louvres, mouldings, flaps, bar and edge pulls, filled shelves) or classic (slab, shaker and
                    # glass fronts drawn flat: the generator before styles, image for image)
leave_out: ""       # a style taken out of the mix (the style-transfer protocol: benchmarks/bench_styles.py)
only: ""            # a style made the only choice of its kind (shaker, raised, glass, face_frame, bar, filled, ...)
angled: 0.25        # share of images seen at an angle (docs/dataset.md, views at an angle); 0: all head-on
yaw_max: 35.0       # their camera turned up to this many degrees left or right
pitch_max: 35.0     # and up or down
height_min: 0.5     # camera height above the floor, metres: a crouch ...
height_max: 1.8     # ... to a standing person
