# The front: the dataset's front_quad, else front= on the command line (predict), else the
# whole image.
name: given
long_side: 500          # the rectified front is resized so that its longer side has this many px
