"""Hawk-eye perception: camera model (Eq. 1-5), colour detector and its node."""
