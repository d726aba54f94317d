# Hamner et al. (2010) subject 02 running (60 Hz, Delaware marker set), scaled from its static trial.
# Use with: model.markerset=delaware markers=delaware_flat (or markers=delaware: 7 levels)
defaults:
  - trc
  - _self_
path: ${oc.env:MDCWARP_SHARED_DATA,${mdcwarp_root:}/../shared/data}/opensim/Hamner/subject02_running.trc
static: ${oc.env:MDCWARP_SHARED_DATA,${mdcwarp_root:}/../shared/data}/opensim/Hamner/subject02_static.trc
opensim_model: ${oc.env:MDCWARP_SHARED_DATA,${mdcwarp_root:}/../shared/data}/opensim/Hamner/subject02_registered.osim
