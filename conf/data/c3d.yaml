# A C3D file (read with ezc3d): python experiments/track.py data=c3d data.path=FILE model.markerset=cmu41 markers=full41
kind: c3d
path: ???          # the marker file
up: null           # vertical axis of the file: null = from POINT:Y_SCREEN (z for Vicon/CMU)
first_frame: 0
last_frame: null
static: null       # static trial for scaling; null = the first 10 frames of the file
scale: true        # estimate stature/segment factors from marker pairs and register the markers
register: motion   # re-register the marker offsets on the first second of the motion (static: keep the static ones)
