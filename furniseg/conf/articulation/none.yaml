# No hinge sides: doors are written without one (and get no revolute joint in the URDF).
name: none
