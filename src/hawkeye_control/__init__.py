"""Per-USV fuzzy adaptive terminal sliding-mode controller (Eq. 26-35) and its node."""
