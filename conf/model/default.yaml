# Default human (de Leva 1996), scaled by stature [m] and body mass [kg]. Keys and their defaults:
# ModelConf in mdcwarp/experiment/config.py.
#   stature [m], mass [kg] (default: de Leva's reference male), sex (male | female: de Leva column),
#   root (floating: 6 pelvis coordinates with residual forces | fixed), markerset (a bundled set's
#   name or the path of a marker-set YAML), segment_scale (per-segment length factors, e.g.
#   {upper_arm: 1.05, thigh_l: 0.98})
