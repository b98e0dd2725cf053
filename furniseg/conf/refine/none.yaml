# The selected boxes as the selection chose them (the paper's output).
name: none
