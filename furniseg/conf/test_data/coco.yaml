# Any folder in the dataset layout (annotations.json, rgb/, depth/): set root=DIR.
name: coco
root: null
