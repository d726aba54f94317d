# An OpenSim TRC file: python experiments/track.py data=trc data.path=FILE model.markerset=delaware markers=delaware
kind: trc
path: ???
up: y              # OpenSim files are y up
first_frame: 0
last_frame: null
static: null       # static trial for scaling (e.g. subject02_static.trc); null = the first 10 frames
scale: true        # estimate stature/segment factors from marker pairs and register the markers
register: motion   # re-register the marker offsets on the first second of the motion (static: keep the static ones)
