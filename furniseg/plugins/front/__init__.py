"""Front finders: where the furniture's front faces are in an image, before rectifying."""
