"""Hawk-eye perception: the colour detector (pixels to poses through the camera model of Eq. 1-5) and its node."""
