# The whole image is the front, on purpose (a given quad is not read).
name: image
long_side: 500          # the rectified front is resized so that its longer side has this many px
