"""Image and box operations that any plugin kind may use: integral images and box sums, box
IoU and clustering (``boxes``), ridge filters and edge neighbourhoods (``images``), the depth
front plane (``depth``), handle cues in RGB and depth (``handles``). They import nothing of
furniseg but each other."""
