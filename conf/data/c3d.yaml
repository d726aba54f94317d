# A C3D file (read with ezc3d): python experiments/track.py data=c3d data.path=FILE model.markerset=cmu41 markers=full41
kind: c3d
path: ???          # the marker file
up: null           # vertical axis of the file: null = from POINT:Y_SCREEN (z for Vicon/CMU)
first_frame: 0
last_frame: null
static: null       # static trial for scaling; null = the first 10 frames of the file
functional: null   # functional trial (hip, trunk, head circles, knee bends; needs data.static): joint centres for the fit
scale: true        # fit stature, segment factors and marker offsets to the static trial (offsets optional in the marker set)
feet_flat: true    # the static frames stand with the feet flat: the feet are levelled there (ankle angle 0 = foot flat)
standing: true     # data.static stands upright: the fit leans its trunk, hips and knees toward upright (false: seated, lying)
register: auto     # static: offsets from the static trial only | motion: re-registered on the motion's first second | auto: static when data.static is given
