# The shipped recordings as one job: CMU 85_02 and 135_02 (120 Hz, CMU's 41 markers, scaled on
# their first frames) and Hamner's running trial (60 Hz, Delaware set, scaled on its static trial).
# The two CMU trials form one batch; the Hamner trial (another marker set and rate) a second; one
# results file holds all three (trial_rate, trial_frames, trial_time: mdcwarp/io/hdf5.py).
#   python experiments/track.py data=shipped
defaults:
  - c3d
  - _self_
path: null
paths:
  - path: ${oc.env:MDCWARP_SHARED_DATA,${mdcwarp_root:}/../shared/data}/cmu/85_02.c3d
    markerset: cmu41
    markers: full41_flat
  - path: ${oc.env:MDCWARP_SHARED_DATA,${mdcwarp_root:}/../shared/data}/cmu/135_02.c3d
    markerset: cmu41
    markers: full41_flat
  - path: ${oc.env:MDCWARP_SHARED_DATA,${mdcwarp_root:}/../shared/data}/opensim/Hamner/subject02_running.trc
    static: ${oc.env:MDCWARP_SHARED_DATA,${mdcwarp_root:}/../shared/data}/opensim/Hamner/subject02_static.trc
    markerset: delaware
    markers: delaware_flat
    up: y
