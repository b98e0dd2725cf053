"""Energy terms of the selection (paper Eq. 5-11), one per module."""
