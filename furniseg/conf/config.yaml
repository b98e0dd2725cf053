# furniseg root config. `energy` is deliberately not in the defaults: add it with
# `+energy=PRESET` (python -m furniseg +energy=full depth=on).
defaults:
  - data: synthetic
  - test_data: null      # used by protocol=transfer, e.g. test_data=coco test_data.root=DIR
  - protocol: cv
  - depth: "off"
  - edges: forest
  - lines: hough
  - proposer: line_pairs
  - augment: split_merge
  - weighting: codebook_svm
  - objectness: learned
  - moves: default
  - optimizer: rjmcmc
  - refine: snap         # the selected boxes' sides moved onto the element's edges
  - front: given         # where the front is: the dataset's quad (given), found (auto), whole image
  - handles: learned     # where to grasp each door and drawer (docs/robot.md)
  - articulation: learned  # which side each door is hinged on
  - tracking: local
  - _self_

seed: 0
n_jobs: -1              # cores for one run (-1: all available, 1: this process only): folds side
                        # by side (protocol.parallel_folds), else per-image work and the parallel
                        # parts of training; the result does not change (docs/experiments.md).
                        # In a sweep whose launcher runs jobs side by side, -1 is the job's
                        # share of the cores.
artifacts:
  overlays: 6           # how many test images per fold get overlay/edge/pool pictures
  traces: 3             # how many energy traces per fold are plotted

hydra:
  run:
    dir: runs/hydra/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/hydra/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    mlflow_sweep:
      _target_: furniseg.app.sweep.SweepCallback
  help:                 # python -m furniseg --help
    app_name: furniseg
    header: |-
      furniseg: segment the front of modular furniture (wardrobes, kitchen units, chests,
      lockers) into its doors, drawers and open shelves, from an RGB image and a depth map
      when there is one (Badami et al., WACV 2017: rjMCMC over line-pair rectangles).
    footer: |-
      Other commands (each takes --help):
        python -m furniseg.predict model=RUN_OR_DIR input=PHOTO_OR_FOLDER   segment your own images
        python -m furniseg.compare                                          the tables of a sweep
        python -m furniseg.datagen out=DIR n=N                              write the built-in set
      Hydra's own flags: --hydra-help. Manual: README.md and docs/.
    template: |-
      ${hydra.help.header}

      Usage:
        python -m furniseg +energy=PRESET [GROUP=OPTION ...] [KEY=VALUE ...]
        python -m furniseg +energy=full depth=on                  the main job (4-fold cv, MLflow)
        python -m furniseg -m +energy=cover,full depth=on,off     a sweep, one job per combination
        python -m furniseg +experiment=energy_ablation            a named sweep
      +energy=PRESET is required (the energy's terms and weights).

      == Config groups (GROUP=OPTION) ==
      $APP_CONFIG_GROUPS

      == Config (any KEY=VALUE; a plugin's parameters under its group's name) ==
      $CONFIG
      ${hydra.help.footer}
