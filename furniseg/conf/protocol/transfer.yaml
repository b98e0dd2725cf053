# Train on all of `data`, test on `test_data` (e.g. test_data=coco test_data.root=DIR).
name: transfer
