# An OpenSim TRC file: python experiments/track.py data=trc data.path=FILE model.markerset=delaware markers=delaware
kind: trc
path: ???
up: y              # OpenSim files are y up
first_frame: 0
last_frame: null
static: null       # static trial for scaling (e.g. subject02_static.trc); null = the first 10 frames
functional: null   # functional trial (hip, trunk, head circles, knee bends; needs data.static): joint centres for the fit
scale: true        # fit stature, segment factors and marker offsets to the static trial (offsets optional in the marker set)
feet_flat: true    # the static frames stand with the feet flat: the feet are levelled there (ankle angle 0 = foot flat)
standing: true     # data.static stands upright: the fit leans its trunk, hips and knees toward upright (false: seated, lying)
register: auto     # static: offsets from the static trial only | motion: re-registered on the motion's first second | auto: static when data.static is given
