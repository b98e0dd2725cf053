# No handle stage: elements carry no handles (and the URDF no grasp points).
name: none
